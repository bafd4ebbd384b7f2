#pragma once
// Whether a run of `qcar identify` (or Python's qcar.identify) reads each
// auxiliary input it was given. A named --aux column that nothing uses is an
// error, not silently ignored (issue 12): the user meant it to matter.

#include <string>

#include "fit/identify.h"
#include "fit/identify_report.h"

namespace qcar::fit {

// Empty when some part of the run reads the auxiliary input `role` of
// `record` under these settings and options; else "no part of this run reads
// the ROLE (...)" with why each possible reader does not.
// The displacement is read by position_dependence, by hysteresis and
// bouc_wen on a velocity input (their rho's scale is the displacement's
// range), each when tried (in the effect set, applicable, --max-effects > 0),
// and by a --joint law naming it. On a length input the displacement is x
// itself. A scheduling input (voltage, ...) is read by the scheduled baseline
// (unless --no-polynomial-schedule) and by the scheduled form of any effect
// tried (the lag acts only on a scheduled term).
std::string UnreadAuxReason(const std::string& role, const Record& record, const IdentifySettings& settings,
                            const IdentifyOptions& options);

}  // namespace qcar::fit
