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
  // The spline needs at least 5 points (its end slopes are 4-point differences).
  const bool cubic = hold == InputHold::kCubic && count >= 5;
  std::optional<boost::math::interpolators::cardinal_cubic_b_spline<double>> spline;
  if (cubic) spline.emplace(u.data() + first, count, 0.0, 1.0);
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
