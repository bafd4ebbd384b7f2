#include "sim/sampled_input.h"

#include <optional>
#include <stdexcept>

#include <boost/math/interpolators/cardinal_cubic_b_spline.hpp>

namespace qcar::sim {

const char* ToString(InputHold hold) {
  switch (hold) {
    case InputHold::kZeroOrder: return "zoh";
    case InputHold::kLinear: return "linear";
    case InputHold::kCubic: return "cubic";
  }
  return "linear";
}

InputHold ParseInputHold(const std::string& text) {
  if (text == "zoh") return InputHold::kZeroOrder;
  if (text == "linear") return InputHold::kLinear;
  if (text == "cubic") return InputHold::kCubic;
  throw std::invalid_argument("unknown input hold '" + text + "' (expected zoh, linear or cubic)");
}

namespace {

// The record's reconstruction (see the header): its value and its
// derivative in sample units (per sample period) at fractional sample index
// x = k + fraction of cell k, 0 <= fraction <= 1.
class Reconstruction {
 public:
  Reconstruction(const std::vector<double>& u, std::size_t first, std::size_t count, InputHold hold)
      : f_(u.data() + first), hold_(hold), cubic_(hold == InputHold::kCubic && count >= 5) {
    // The end slopes are five-point one-sided differences (exact for quartics,
    // error O(h^4)), given to the spline explicitly: its own estimate is far
    // less accurate on short records (0.7 of a quadratic's scale on 8 points).
    if (cubic_) {
      const double* f = f_;
      const std::size_t n = count;
      const double left = (-25 * f[0] + 48 * f[1] - 36 * f[2] + 16 * f[3] - 3 * f[4]) / 12;
      const double right = (25 * f[n - 1] - 48 * f[n - 2] + 36 * f[n - 3] - 16 * f[n - 4] + 3 * f[n - 5]) / 12;
      spline_.emplace(f, n, 0.0, 1.0, left, right);
    }
  }
  double Value(std::size_t k, double fraction) const {
    const double u0 = f_[k], u1 = f_[k + 1];
    if (hold_ == InputHold::kZeroOrder) return u0;
    // The end point of a step is the next sample itself, exactly.
    if (cubic_) return fraction == 1.0 ? u1 : (*spline_)(static_cast<double>(k) + fraction);
    return u0 + fraction * (u1 - u0);
  }
  double Derivative(std::size_t k, double fraction) const {
    if (hold_ == InputHold::kZeroOrder) return 0.0;
    if (cubic_) return spline_->prime(static_cast<double>(k) + fraction);
    return f_[k + 1] - f_[k];
  }

 private:
  const double* f_;
  InputHold hold_;
  bool cubic_;
  std::optional<boost::math::interpolators::cardinal_cubic_b_spline<double>> spline_;
};

void CheckRange(const std::vector<double>& u, std::size_t first, std::size_t count, int substeps, int stages) {
  if (substeps < 1 || stages < 1) throw std::invalid_argument("TabulateStageInputs: substeps and stages >= 1");
  if (first + count > u.size()) throw std::invalid_argument("TabulateStageInputs: range beyond the input");
}

// table[((k K + j) stages + i)] = at(k, (j + c[i]) / K). An entry whose
// argument equals the previous one's (RK4's two midpoint stages; a
// substep's end and the next one's start) takes its value: half the
// spline evaluations for RK4, the same values.
template <class At>
std::vector<double> Tabulate(std::size_t count, int substeps, const double* c, int stages, const At& at) {
  const std::size_t steps = count > 0 ? count - 1 : 0;
  std::vector<double> table(steps * static_cast<std::size_t>(substeps) * static_cast<std::size_t>(stages));
  std::size_t index = 0;
  for (std::size_t k = 0; k < steps; ++k) {
    double previous = -1;
    for (int j = 0; j < substeps; ++j) {
      for (int i = 0; i < stages; ++i, ++index) {
        const double fraction = (j + c[i]) / substeps;
        table[index] = fraction == previous ? table[index - 1] : at(k, fraction);
        previous = fraction;
      }
    }
  }
  return table;
}

}  // namespace

std::vector<double> TabulateStageInputs(const std::vector<double>& u, std::size_t first, std::size_t count,
                                        int substeps, InputHold hold, const double* c, int stages) {
  CheckRange(u, first, count, substeps, stages);
  const Reconstruction r(u, first, count, hold);
  return Tabulate(count, substeps, c, stages, [&](std::size_t k, double fraction) { return r.Value(k, fraction); });
}

std::vector<double> TabulateStageSlopes(const std::vector<double>& u, std::size_t first, std::size_t count,
                                        int substeps, InputHold hold, const double* c, int stages,
                                        double sample_period) {
  CheckRange(u, first, count, substeps, stages);
  const Reconstruction r(u, first, count, hold);
  const double per_second = 1.0 / sample_period;
  return Tabulate(count, substeps, c, stages,
                  [&](std::size_t k, double fraction) { return r.Derivative(k, fraction) * per_second; });
}

std::vector<double> SampleSlopes(const std::vector<double>& u, std::size_t first, std::size_t count,
                                 InputHold hold, double sample_period) {
  CheckRange(u, first, count, 1, 1);
  std::vector<double> out(count, 0.0);
  if (count < 2) return out;
  const Reconstruction r(u, first, count, hold);
  for (std::size_t k = 0; k < count; ++k) {
    out[k] = (k + 1 < count ? r.Derivative(k, 0.0) : r.Derivative(k - 1, 1.0)) / sample_period;
  }
  return out;
}

}  // namespace qcar::sim
