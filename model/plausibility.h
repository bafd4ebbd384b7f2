#pragma once
// A check for units read wrong. A record in mm read as metres, or in N read
// as kN, fits as well as a right one; only its scale is absurd. So when a
// component's fitted domain lies far outside what the component sees on a
// road vehicle, `qcar fit` and `qcar identify` warn, naming the column and
// the unit it was read in. The limits are an order of magnitude or more
// beyond service values, so that no real test trips them:
//   damper velocity  20 m/s  (dampers see 1-2 m/s in service and about 5 m/s
//                             on the hardest pothole impacts; high-speed
//                             damper dynos stop near 5-10 m/s);
//   spring deflection 1 m    (suspension travel is 0.1-0.3 m on cars, up to
//                             about 0.5 m on off-road vehicles and trucks);
//   tire deflection  0.3 m   (a tire's section height: even large truck tires
//                             are about 0.3 m high, so more means the rim is
//                             through the road);
//   force            500 kN  (a 10 t truck axle puts 49 kN on each wheel;
//                             bump peaks reach about 3 times that).
// Small values are not flagged: scale-model and bench rigs are small, so a
// small scale is no sign of a wrong unit.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "model/component_model.h"

namespace qcar::model {

struct PlausibleRange {
  double input_si;   // largest |input| a road vehicle's component sees, SI
  double output_si;  // largest |force|, N
  const char* input_quantity;  // "velocity", "deflection"
};

// The limits above; nothing for a generic component.
std::optional<PlausibleRange> PlausibleRangeOf(ComponentKind kind);

// The warnings for a fitted record (empty when it is plausible). The ranges
// are [min, max] in SI; the names and units say what to check, e.g.
// ("velocity_mm_s", "m/s"), as the columns were read.
std::vector<std::string> PlausibilityWarnings(ComponentKind kind, const std::array<double, 2>& input_si,
                                              const std::array<double, 2>& output_si, const std::string& input_column,
                                              const std::string& input_unit, const std::string& output_column,
                                              const std::string& output_unit);

}  // namespace qcar::model
