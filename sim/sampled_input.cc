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

std::vector<double> TabulateStageInputs(const std::vector<double>& u, std::size_t first, std::size_t count,
                                        int substeps, InputHold hold, const double* c, int stages) {
  if (substeps < 1 || stages < 1) throw std::invalid_argument("TabulateStageInputs: substeps and stages >= 1");
  if (first + count > u.size()) throw std::invalid_argument("TabulateStageInputs: range beyond the input");
  const std::size_t steps = count > 0 ? count - 1 : 0;
  std::vector<double> table(steps * static_cast<std::size_t>(substeps) * static_cast<std::size_t>(stages));
  // The end slopes are five-point one-sided differences (exact for quartics,
  // error O(h^4)), given to the spline explicitly: its own estimate is far
  // less accurate on short records (0.7 of a quadratic's scale on 8 points).
  const bool cubic = hold == InputHold::kCubic && count >= 5;
  std::optional<boost::math::interpolators::cardinal_cubic_b_spline<double>> spline;
  if (cubic) {
    const double* f = u.data() + first;
    const std::size_t n = count;
    const double left = (-25 * f[0] + 48 * f[1] - 36 * f[2] + 16 * f[3] - 3 * f[4]) / 12;
    const double right = (25 * f[n - 1] - 48 * f[n - 2] + 36 * f[n - 3] - 16 * f[n - 4] + 3 * f[n - 5]) / 12;
    spline.emplace(f, n, 0.0, 1.0, left, right);
  }
  std::size_t index = 0;
  for (std::size_t k = 0; k < steps; ++k) {
    const double u0 = u[first + k], u1 = u[first + k + 1];
    for (int j = 0; j < substeps; ++j) {
      for (int i = 0; i < stages; ++i, ++index) {
        const double fraction = (j + c[i]) / substeps;
        if (hold == InputHold::kZeroOrder) {
          table[index] = u0;
        } else if (cubic) {
          // The end point of a step is the next sample itself, exactly.
          table[index] = fraction == 1.0 ? u1 : (*spline)(static_cast<double>(k) + fraction);
        } else {
          table[index] = u0 + fraction * (u1 - u0);
        }
      }
    }
  }
  return table;
}

}  // namespace qcar::sim
