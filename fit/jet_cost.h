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
// The residuals of the last evaluation without derivatives are kept with
// its parameters and returned again for the same parameters (bit for bit):
// on a problem with bounds Ceres evaluates every trust-region step's point
// twice, first as its line search's first trial, then as the candidate
// point, and each evaluation is a whole simulation. Ceres evaluates one
// residual block from one thread at a time, so the cache needs no lock.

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
    if (jacobians == nullptr) return EvaluateValues(parameters, residuals);
    int total = 0;
    for (int size : parameter_block_sizes()) total += size;
    if (total <= 4) return EvaluateJets<4>(parameters, residuals, jacobians);
    if (total <= 8) return EvaluateJets<8>(parameters, residuals, jacobians);
    if (total <= 12) return EvaluateJets<12>(parameters, residuals, jacobians);
    if (total <= 16) return EvaluateJets<16>(parameters, residuals, jacobians);
    if (total <= 24) return EvaluateJets<24>(parameters, residuals, jacobians);
    if (total <= 32) return EvaluateJets<32>(parameters, residuals, jacobians);
    if (total <= 48) return EvaluateJets<48>(parameters, residuals, jacobians);
    if (total <= 64) return EvaluateJets<64>(parameters, residuals, jacobians);
    return false;  // more than 64 parameters in one block set: not supported
  }

  const Functor& functor() const { return functor_; }

 private:
  bool EvaluateValues(double const* const* parameters, double* residuals) const {
    const std::vector<int32_t>& sizes = parameter_block_sizes();
    if (!cached_parameters_.empty()) {
      bool same = true;
      std::size_t k = 0;
      for (std::size_t b = 0; b < sizes.size() && same; ++b) {
        same = std::memcmp(parameters[b], cached_parameters_.data() + k, sizeof(double) * sizes[b]) == 0;
        k += static_cast<std::size_t>(sizes[b]);
      }
      if (same) {
        if (cached_ok_) std::copy(cached_residuals_.begin(), cached_residuals_.end(), residuals);
        return cached_ok_;
      }
    }
    cached_ok_ = functor_(parameters, residuals);
    cached_parameters_.clear();
    for (std::size_t b = 0; b < sizes.size(); ++b) {
      cached_parameters_.insert(cached_parameters_.end(), parameters[b], parameters[b] + sizes[b]);
    }
    if (cached_ok_) cached_residuals_.assign(residuals, residuals + num_residuals());
    return cached_ok_;
  }

  template <int D>
  bool EvaluateJets(double const* const* parameters, double* residuals, double** jacobians) const {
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
    for (int r = 0; r < num_residuals(); ++r) residuals[r] = out[static_cast<std::size_t>(r)].a;
    offset = 0;
    for (std::size_t b = 0; b < sizes.size(); ++b) {
      if (jacobians[b] != nullptr) {
        for (int r = 0; r < num_residuals(); ++r) {
          const Jet& e = out[static_cast<std::size_t>(r)];
          for (int i = 0; i < sizes[b]; ++i) jacobians[b][r * sizes[b] + i] = e.v[offset + i];
        }
      }
      offset += sizes[b];
    }
    return true;
  }

  Functor functor_;
  mutable std::vector<double> cached_parameters_, cached_residuals_;
  mutable bool cached_ok_ = false;
};

}  // namespace qcar::fit::internal
