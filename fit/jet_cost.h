#pragma once
// A Ceres cost function differentiated by forward-mode automatic
// differentiation in one pass.
//
// Why not ceres::DynamicAutoDiffCostFunction: it evaluates the functor once
// per `Stride` parameters, and a functor here is a whole simulation (tens of
// thousands of RK4 steps), so a model with 12 parameters and stride 8 would
// be simulated twice per Jacobian. JetCostFunction picks, at run time, the
// smallest of a few fixed Jet sizes that holds every parameter of the
// residual block and runs the functor once with it; the Jacobian is then
// exact (the derivative of the computed residuals, to rounding) in one pass.
//
// Internal to fit/ (it includes Ceres): used by fit/system_fit.cc.
//
// The functor is any object with
//   template <typename T> bool operator()(T const* const* blocks, T* residuals) const;
// returning false when the residuals cannot be computed (a diverging
// simulation): Ceres then rejects the step, and at the starting point the
// whole fit fails cleanly.
//
// The last evaluation without derivatives and the last one with them are
// each kept with their parameters and returned again for the same
// parameters (bit for bit; the values of a Jet pass are not taken for a
// value request, since the two instantiations may round differently). On
// a problem with bounds Ceres evaluates every trust-region step's point
// twice, first as its line search's first trial, then as the candidate
// point; fit/bounded_solver.h evaluates the gradient where Ceres then
// evaluates its Jacobian. Each evaluation is a whole simulation. Ceres
// evaluates one residual block from one thread at a time, so the caches
// need no lock.

#include <algorithm>
#include <cstring>
#include <utility>
#include <vector>

#include <ceres/ceres.h>

namespace qcar::fit::internal {

template <class Functor>
class JetCostFunction final : public ceres::CostFunction {
 public:
  JetCostFunction(Functor functor, const std::vector<int>& block_sizes, int residual_count)
      : functor_(std::move(functor)) {
    for (int size : block_sizes) mutable_parameter_block_sizes()->push_back(size);
    set_num_residuals(residual_count);
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    if (jacobians == nullptr) {
      if (values_.Holds(parameters, parameter_block_sizes())) return values_.Give(residuals, nullptr, {});
      values_.ok = functor_(parameters, residuals);
      values_.Keep(parameters, parameter_block_sizes(), residuals, num_residuals());
      return values_.ok;
    }
    if (jets_.Holds(parameters, parameter_block_sizes())) return jets_.Give(residuals, jacobians, parameter_block_sizes());
    int total = 0;
    for (int size : parameter_block_sizes()) total += size;
    if (total > 64) return false;  // more than 64 parameters in one block set: not supported
    // The Jacobian is written where it is kept (the buffer is reused).
    jets_.total = total;
    jets_.jacobian.resize(static_cast<std::size_t>(num_residuals()) * static_cast<std::size_t>(total));
    double* jacobian = jets_.jacobian.data();
    bool ok = false;
    if (total <= 4) ok = EvaluateJets<4>(parameters, residuals, jacobian);
    else if (total <= 8) ok = EvaluateJets<8>(parameters, residuals, jacobian);
    else if (total <= 12) ok = EvaluateJets<12>(parameters, residuals, jacobian);
    else if (total <= 16) ok = EvaluateJets<16>(parameters, residuals, jacobian);
    else if (total <= 24) ok = EvaluateJets<24>(parameters, residuals, jacobian);
    else if (total <= 32) ok = EvaluateJets<32>(parameters, residuals, jacobian);
    else if (total <= 48) ok = EvaluateJets<48>(parameters, residuals, jacobian);
    else ok = EvaluateJets<64>(parameters, residuals, jacobian);
    jets_.ok = ok;
    jets_.Keep(parameters, parameter_block_sizes(), residuals, num_residuals());
    return ok && jets_.Give(residuals, jacobians, parameter_block_sizes());
  }

  const Functor& functor() const { return functor_; }

 private:
  // One evaluation: its parameters, residuals and (for a Jet pass, written
  // in place) the Jacobian over every block, row r's entries at
  // [r * total, (r + 1) * total).
  struct Kept {
    std::vector<double> parameters, residuals, jacobian;
    int total = 0;
    bool ok = false;
    bool Holds(double const* const* p, const std::vector<int32_t>& sizes) const {
      if (parameters.empty()) return false;
      std::size_t k = 0;
      for (std::size_t b = 0; b < sizes.size(); ++b) {
        if (std::memcmp(p[b], parameters.data() + k, sizeof(double) * static_cast<std::size_t>(sizes[b])) != 0) {
          return false;
        }
        k += static_cast<std::size_t>(sizes[b]);
      }
      return true;
    }
    void Keep(double const* const* p, const std::vector<int32_t>& sizes, const double* r, int count) {
      parameters.clear();
      for (std::size_t b = 0; b < sizes.size(); ++b) parameters.insert(parameters.end(), p[b], p[b] + sizes[b]);
      if (ok) residuals.assign(r, r + count);
    }
    // The kept residuals and the requested Jacobian blocks (row-major each).
    bool Give(double* r, double** jacobians, const std::vector<int32_t>& sizes) const {
      if (!ok) return false;
      std::copy(residuals.begin(), residuals.end(), r);
      if (jacobians == nullptr) return true;
      const auto rows = static_cast<int>(residuals.size());
      int offset = 0;
      for (std::size_t b = 0; b < sizes.size(); ++b) {
        if (jacobians[b] != nullptr) {
          for (int row = 0; row < rows; ++row) {
            const double* from = jacobian.data() + static_cast<std::size_t>(row) * static_cast<std::size_t>(total) + offset;
            std::copy(from, from + sizes[b], jacobians[b] + static_cast<std::size_t>(row) * static_cast<std::size_t>(sizes[b]));
          }
        }
        offset += sizes[b];
      }
      return true;
    }
  };

  // Residuals and the Jacobian over every block (row-major, `total` columns).
  template <int D>
  bool EvaluateJets(double const* const* parameters, double* residuals, double* jacobian) const {
    using Jet = ceres::Jet<double, D>;
    const std::vector<int32_t>& sizes = parameter_block_sizes();
    std::vector<std::vector<Jet>> blocks(sizes.size());
    std::vector<const Jet*> pointers(sizes.size());
    int offset = 0;
    for (std::size_t b = 0; b < sizes.size(); ++b) {
      blocks[b].resize(static_cast<std::size_t>(sizes[b]));
      for (int i = 0; i < sizes[b]; ++i) blocks[b][static_cast<std::size_t>(i)] = Jet(parameters[b][i], offset + i);
      pointers[b] = blocks[b].data();
      offset += sizes[b];
    }
    std::vector<Jet> out(static_cast<std::size_t>(num_residuals()));
    if (!functor_(pointers.data(), out.data())) return false;
    const auto total = static_cast<std::size_t>(offset);
    for (int r = 0; r < num_residuals(); ++r) {
      const Jet& e = out[static_cast<std::size_t>(r)];
      residuals[r] = e.a;
      for (std::size_t i = 0; i < total; ++i) jacobian[static_cast<std::size_t>(r) * total + i] = e.v[static_cast<Eigen::Index>(i)];
    }
    return true;
  }

  Functor functor_;
  mutable Kept values_, jets_;  // the last evaluation without derivatives, and with
};

}  // namespace qcar::fit::internal
