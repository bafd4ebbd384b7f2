#pragma once
// The R factor of a tall matrix whose rows arrive one at a time (from a
// forward sweep through a record), in memory independent of the number of
// rows. The rows are gathered in blocks below the current R and the stack is
// reduced by Householder QR (a tall-skinny QR), so R^T R = A^T A to the
// accuracy of a QR of A itself, for O(n c^2) work.
//
// Internal to fit/: the joint fit reduces [J | e] with it (fit/joint_fit.cc)
// and the uncertainty J (fit/uncertainty.cc).

#include <algorithm>

#include <Eigen/Dense>

namespace qcar::fit::internal {

class StreamedQr {
 public:
  explicit StreamedQr(int columns)
      : columns_(columns), r_(Eigen::MatrixXd::Zero(0, columns)), block_(kBlock, columns) {}

  // Where the next row's `columns` values go; they count once written.
  double* NextRow() {
    if (filled_ == kBlock) Reduce();
    return block_.row(filled_++).data();
  }

  // R (min(rows so far, columns) x columns, upper triangular).
  const Eigen::MatrixXd& R() {
    Reduce();
    return r_;
  }

 private:
  static constexpr int kBlock = 256;
  void Reduce() {
    if (filled_ == 0) return;
    Eigen::MatrixXd stack(r_.rows() + filled_, columns_);
    stack << r_, block_.topRows(filled_);
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(stack);
    const Eigen::Index rows = std::min<Eigen::Index>(stack.rows(), columns_);
    r_ = qr.matrixQR().topRows(rows).triangularView<Eigen::Upper>();
    filled_ = 0;
  }

  int columns_;
  Eigen::MatrixXd r_;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> block_;
  int filled_ = 0;
};

}  // namespace qcar::fit::internal
