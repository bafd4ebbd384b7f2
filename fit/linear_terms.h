#pragma once
// Parameters a law holds besides those of its ModelStructure, entering the
// force linearly, estimated together with the law's own: the joint
// monomials of a joint law fitted with the loop's effects
// (fit/joint_with_effects.h). Their uncertainty comes from the same
// estimator as every other law's (fit/uncertainty.h): one Jacobian over all
// the parameters at once -- a linear term's column is minus its regressor --
// so their covariance with the law's parameters is known.

#include <string>
#include <vector>

#include "fit/effect_model.h"
#include "fit/record.h"
#include "fit/uncertainty.h"

namespace qcar::fit {

// F += sum_k columns[s q + k] values[k] at sample s, q = values.size(),
// every sample of the record, SI.
struct LinearTerms {
  std::vector<std::string> names, units;
  std::vector<double> values;
  std::vector<double> columns;  // record.size() x q, row-major
};

// EstimateUncertainty (fit/uncertainty.h) for the law plus `linear`:
// `parameters` (the law's) and linear.values must be the optimum of both on
// `rows`. The linear terms are reported after the law's parameters (no
// bounds; the flags as for any parameter). Throws std::invalid_argument for
// invalid options or sizes.
ParameterUncertainty EstimateUncertaintyWithLinearTerms(const ModelStructure& structure,
                                                        const std::vector<double>& parameters, const Record& record,
                                                        const std::vector<int>& rows, const UncertaintyOptions& options,
                                                        const LinearTerms& linear);

}  // namespace qcar::fit
