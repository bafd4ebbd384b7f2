#include "model/similarity.h"

#include <cmath>
#include <sstream>

#include "model/error.h"
#include "model/format_number.h"

namespace qcar::model {

ScaleFactors SimilarityForLoadAndRate(const ForceLaw& rig, double x0, double load, double rate,
                                      const std::string& context) {
  if (!(load > 0) || !std::isfinite(load)) {
    throw InputError("", 0, context, "static load must be positive, got " + FormatNumber(load) + " N");
  }
  if (!(rate > 0) || !std::isfinite(rate)) {
    throw InputError("", 0, context, "nominal rate must be positive, got " + FormatNumber(rate));
  }
  const double force = rig.Polynomial(x0);
  const double slope = rig.Slope(x0);
  if (!(force > 0)) {
    throw InputError("", 0, context,
                     "the law's force at the operating point " + FormatNumber(x0) + " (SI) is " +
                         FormatNumber(force) + " N; similarity scaling needs a positive load there "
                         "(choose another operating_point)");
  }
  if (!(slope > 0)) {
    throw InputError("", 0, context,
                     "the law's rate at the operating point " + FormatNumber(x0) + " (SI) is " +
                         FormatNumber(slope) + "; similarity scaling needs a positive rate there "
                         "(choose another operating_point)");
  }
  ScaleFactors factors;
  factors.force = load / force;
  factors.input = factors.force * slope / rate;
  return factors;
}

ScaleFactors SimilarityForRate(const ForceLaw& rig, double v0, double rate, double input_scale,
                               const std::string& context) {
  if (!(rate > 0) || !std::isfinite(rate)) {
    throw InputError("", 0, context, "nominal damping must be positive, got " + FormatNumber(rate));
  }
  if (!(input_scale > 0) || !std::isfinite(input_scale)) {
    throw InputError("", 0, context, "input_scale must be positive, got " + FormatNumber(input_scale));
  }
  const double slope = rig.Slope(v0);
  if (!(slope > 0)) {
    throw InputError("", 0, context,
                     "the law's damping at the operating velocity " + FormatNumber(v0) + " m/s is " +
                         FormatNumber(slope) + " N*s/m; similarity scaling needs it positive");
  }
  ScaleFactors factors;
  factors.input = input_scale;
  factors.force = input_scale * rate / slope;
  return factors;
}

}  // namespace qcar::model
