#pragma once
// Why the identification loop (fit/identify.h) refused a candidate that
// passed its addition rule, and what a plausibility refusal would have needed.
// Two reasons, reported apart because they mean different things: the
// candidate's values break its component's rules (fit/plausibility.h), or its
// gain is a function of the input alone, a shape the polynomial lacks rather
// than what the effect claims (fit/confound.h).

#include <array>
#include <string>

namespace qcar::fit {

enum class Refusal { kNone, kImplausible, kInputShape };

// The report's name of a refusal: "implausible", "input_shape" ("" for kNone).
inline const char* RefusalName(Refusal refusal) {
  switch (refusal) {
    case Refusal::kImplausible: return "implausible";
    case Refusal::kInputShape: return "input_shape";
    case Refusal::kNone: break;
  }
  return "";
}

// A parameter value a candidate needed outside its component's rule.
struct NeededValue {
  std::string name;  // "position_dependence.stiffness" ("...force@voltage=0 V" at a schedule's end)
  std::string unit;  // SI
  double value = 0;  // SI
  std::array<double, 2> plausible{};  // the rule's range, SI; -inf or inf where it is open
};

}  // namespace qcar::fit
