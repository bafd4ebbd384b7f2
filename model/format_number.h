#pragma once

#include <string>

namespace qcar::model {

// A number as messages quote it: `significant` digits, %g style (1500,
// 0.00025, 1e+09), so an error or a warning names the value the user wrote
// in the form they would write it.
std::string FormatNumber(double value, int significant = 6);

}  // namespace qcar::model
