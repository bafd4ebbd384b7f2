#pragma once
// The component model file: the contract between `qcar fit`, `qcar sim` and
// `qcar identify`, and what scripts read. Schema "qcar.component_model":
//   version 1: a polynomial (what older qcar wrote; the paper's presets);
//   version 2: a polynomial plus `effects` (written by `qcar identify`);
//   version 3: a polynomial plus `uncertainty` (the coefficient covariance
//              that `qcar eval --interval` needs) and `robust` (the IRLS
//              summary of `qcar fit --robust`), each an object or null;
//   version 4: version 2 plus a scheduling input (`schedule`) on which some
//              effects' parameters depend affinely (each effect's
//              `schedule`: null, or the slopes of its parameters);
//   version 5: version 4 plus `coefficient_schedule`: the polynomial's
//              coefficients affine in the scheduling input too (effects
//              may then be plain or scheduled);
//   version 6: version 2 plus `joint`, a joint polynomial in several
//              regressors (model/joint_law.h) added to the polynomial;
//   version 7: version 4 or 5 (`coefficient_schedule` an object or null)
//              whose scheduling input is lagged: `schedule.lag`, the time
//              constant of tau du/dt = s - u (ScheduleLag).
// A model without effects is written as version 3, one with effects as
// version 2, one with scheduled effects as version 4, one with scheduled
// coefficients as version 5, one with a joint law as version 6, a scheduled
// one with a lagged input as version 7; all seven are read. A newer field gets a new version rather than
// an optional field, so an older qcar says "unsupported schema version"
// instead of "unknown field". Field names are fixed (see README, "The JSON
// model file"); the reader rejects unknown and missing fields, so a typo in a
// hand-edited file is reported instead of silently ignored.
//
// Units: `coefficients`, `scaling`, `scaled_coefficients`, `domain` and the
// error statistics are in the units of `input.unit` / `output.unit` as the
// data were given; `coefficients_si` and `domain_si` are in SI.

#include <array>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/joint_law.h"
#include "model/output_file.h"
#include "model/polynomial.h"
#include "model/units.h"

namespace qcar::model {

inline constexpr const char* kComponentModelSchema = "qcar.component_model";
inline constexpr int kComponentModelVersion = 1;             // polynomial only
inline constexpr int kComponentModelEffectsVersion = 2;      // with `effects`
inline constexpr int kComponentModelUncertaintyVersion = 3;  // with `uncertainty`, `robust`
inline constexpr int kComponentModelScheduleVersion = 4;     // with `schedule` (scheduled effects)
inline constexpr int kComponentModelCoefficientScheduleVersion = 5;  // with `coefficient_schedule`
inline constexpr int kComponentModelJointVersion = 6;        // with `joint` (model/joint_law.h)
inline constexpr int kComponentModelScheduleLagVersion = 7;  // with `schedule.lag`
inline constexpr int kComponentModelLatestVersion = kComponentModelScheduleLagVersion;

enum class ComponentKind { kSpring, kDamper, kTire, kGeneric };
const char* ToString(ComponentKind kind);
ComponentKind ParseComponentKind(const std::string& text, const std::string& context);

// A physical quantity at one side of a law.
struct Quantity {
  std::string name;        // e.g. "deflection", or the CSV column name
  std::string unit;        // unit symbol, e.g. "mm" (see model/units.h)
  std::string convention;  // sign convention in words, e.g. "compression positive"
};

// Statistics of one fitted degree (all errors in output units as given).
struct FitStatistics {
  int n = 0;           // points used
  int dof = 0;         // n - number of estimated coefficients
  double sse = 0;      // (weighted) residual sum of squares
  double sst = 0;      // (weighted) total sum of squares about the mean (about 0 through origin)
  double r2 = 0;
  double adj_r2 = 0;
  double rmse = 0;     // sqrt(sse / dof): the residual standard deviation
  double error_pct = 0;  // 100 (1 - r2), the paper's "level of fitting error"
  double aic = 0;
  double bic = 0;
  double cond = 0;     // 2-norm condition number of the scaled design
  int rank = 0;        // numerical rank of the scaled design
  double cv_rmse = 0;  // k-fold contiguous cross-validated RMSE (NaN if not computed)
  std::vector<double> stderr_raw;              // standard errors of `coefficients`
  std::vector<std::array<double, 2>> ci95;     // 95 % t-intervals of `coefficients`
};

// One line of the degree table.
struct DegreeSummary {
  int degree = 0;
  double r2 = 0, adj_r2 = 0, rmse = 0, error_pct = 0, aic = 0, bic = 0, cv_rmse = 0;
};

struct Provenance {
  std::string file;     // input file as given
  std::string sha256;   // of its bytes
  nlohmann::json columns = nlohmann::json::object();  // {"x": ..., "y": ..., "w": ...}
  nlohmann::json options = nlohmann::json::object();  // fit options used
  std::string version;  // qcar version that wrote the file
};

// An effect added to the polynomial by `qcar identify` (model/effects/*.h,
// registered in model/effects/registry.h). Parameters and settings are SI,
// in the order the effect's header lists them; their units are SI symbols.
// The model's force is the polynomial plus its effects, combined by stage
// (model/effects/effect.h), so `coefficients` of a model with effects are the
// polynomial part of a joint fit, not a polynomial fit on its own.
struct EffectTerm {
  std::string type;                          // e.g. "coulomb_friction"
  std::vector<std::string> parameter_names;
  std::vector<double> parameters;            // SI
  std::vector<std::string> parameter_units;  // SI symbols
  std::vector<std::array<double, 2>> intervals;  // 95 % intervals; NaN when unknown (or empty)
  std::vector<std::string> setting_names;    // fixed values chosen when the effect was added
  std::vector<double> settings;
  std::vector<std::string> setting_units;
  // A scheduled effect (version 4): every parameter is affine in the model's
  // scheduling input s (ComponentModel::schedule, SI), p_i(s) = parameters[i]
  // + slopes[i] s, so `parameters` are the intercepts p_i(0) and `intervals`
  // theirs. Empty for a plain effect.
  std::vector<double> slopes;                          // parameter's SI unit per SI unit of s
  std::vector<std::string> slope_units;                // e.g. "N/V"
  std::vector<std::array<double, 2>> slope_intervals;  // 95 %; NaN when unknown
  bool scheduled() const { return !slopes.empty(); }
};

// The scheduling input's first-order lag (version 7): every scheduled term
// (effects and coefficients alike) sees u instead of the measured s,
//   tau du/dt = s - u,   u(0) = s(0)
// (an MR fluid's field builds up behind the coil voltage; Spencer, Dyke,
// Sain and Carlson 1997). `qcar identify` fits tau (fit/identify.h,
// voltage_lag) with u = s at each segment start; `qcar sim` integrates u
// as one more state from u(0) = s(0).
struct ScheduleLag {
  double time_constant = 0;  // tau, s (> 0)
  std::array<double, 2> ci95{std::numeric_limits<double>::quiet_NaN(),
                             std::numeric_limits<double>::quiet_NaN()};  // 95 %, s; NaN when unknown
};
inline constexpr const char* kScheduleLagLaw = "tau du/dt = s - u, u(0) = s(0)";

// The input a scheduled law depends on (version 4). One per model: a law
// takes one scheduling input.
struct ScheduleInput {
  std::string role;        // "voltage", "current" or "temperature" (ScheduleRoleDimension)
  std::string name;        // the record's column it came from
  std::string unit;        // the SI symbol of the role's dimension ("V", "A", "K"): slopes are per this unit
  std::string convention;  // its sign convention in words
  std::array<double, 2> domain{0, 0};  // [min, max] over the record, SI: where the affine law was fitted
  std::optional<ScheduleLag> lag;      // version 7: the scheduled terms see the lagged input
};

// A scheduled polynomial (version 5): every coefficient affine in the
// model's scheduling input s (ComponentModel::schedule, SI),
//   c_k(s) = coefficients[k] + slopes[k] s,
// and likewise for coefficients_si and scaled_coefficients, so a version-5
// model's coefficients are the intercepts at s = 0. Each slope is in its
// coefficient's unit per SI unit of s (e.g. N / (mm/s)^k per V).
struct CoefficientSchedule {
  std::vector<double> slopes;         // of `coefficients` (given units)
  std::vector<double> slopes_si;      // of `coefficients_si`
  std::vector<double> scaled_slopes;  // of `scaled_coefficients` (output unit per SI unit of s)
  std::vector<std::array<double, 2>> slope_intervals_si;  // 95 % of slopes_si; NaN when unknown (or empty)
};

// The dimension of a scheduling role, nullopt for a name that is not one.
std::optional<Dimension> ScheduleRoleDimension(const std::string& role);


// One effect as the model files hold it (the `effects` entries, README "The
// JSON model file"): written with its stage and state size, read strictly
// (known type, exactly its parameters and settings). Shared with the system
// model file (model/system_model.h). `path` is the field path for messages.
nlohmann::json EffectTermToJson(const EffectTerm& effect);
EffectTerm EffectTermFromJson(const nlohmann::json& value, const std::string& source, const std::string& path);
// The `provenance` object, shared with the system model file the same way.
nlohmann::json ProvenanceToJson(const Provenance& provenance);
Provenance ProvenanceFromJson(const nlohmann::json& value, const std::string& source);

// What confidence and prediction intervals of the law need (fit/bands.h),
// in the basis the fit was computed in: the scaled variable z of `scaling`.
// The covariance rather than a triangular factor is stored because it does
// not depend on how the weights were scaled (w and 10 w give the same
// covariance) and because scripts can use it directly: Var(yhat(x)) =
// a^T C a with a = [1, z, ..., z^degree].
struct CoefficientUncertainty {
  // covariance[j][k] = Cov(scaled_coefficients[j], scaled_coefficients[k]),
  // (degree + 1) square, in output unit^2. The rows and columns of a term that
  // was not estimated (the constant through the origin or when fixed) are 0.
  std::vector<std::vector<double>> covariance;
  int parameters = 0;  // coefficients estimated: p in dof = n - p and in Working-Hotelling
  int dof = 0;         // residual degrees of freedom of the t and F quantiles
  // Residual scale at unit weight: a new observation of weight w has variance
  // sigma^2 / w. Output units for an unweighted fit; for a robust fit the
  // robust scale behind the covariance (RobustSummary::sigma).
  double sigma = 0;
  std::string method;  // "least squares" or "robust (bisquare)", ...
};

// How `qcar fit --robust` converged (fit/robust.h states the method).
struct RobustSummary {
  std::string method;          // "bisquare" or "huber"
  double tuning = 0;           // 4.685 or 1.345
  double scale = 0;            // MAD / 0.6745 of the final adjusted residuals (output unit)
  double ols_sigma = 0;        // RMSE of the least-squares start
  double robust_sigma = 0;     // DuMouchel-O'Brien estimate
  double sigma = 0;            // the sigma the covariance uses
  int iterations = 0;
  int max_iterations = 0;
  double tolerance = 0;        // relative coefficient change that counts as converged
  bool converged = false;
  int points = 0;              // points with a prior weight > 0
  int downweighted = 0;        // of them, robust weight < 0.5
  int rejected = 0;            // of them, robust weight 0 (bisquare only)
  double min_weight = 1;       // smallest robust weight
};

struct ComponentModel {
  ComponentKind component = ComponentKind::kGeneric;
  Quantity input;
  Quantity output;
  int degree = 0;
  std::vector<double> coefficients;         // ascending powers, given units
  std::vector<double> coefficients_si;      // ascending powers, SI
  Scaling scaling;                          // in input units
  std::vector<double> scaled_coefficients;  // ascending powers of (x - center)/scale
  std::array<double, 2> domain{0, 0};       // [min, max] of the data, input units
  std::array<double, 2> domain_si{0, 0};    // the same in SI
  FitStatistics stats;
  std::vector<DegreeSummary> degrees;       // every degree tried
  std::string selection;                    // how `degree` was chosen, e.g. "elbow(1)"
  std::vector<std::string> warnings;        // fit warnings, verbatim
  Provenance provenance;
  std::vector<EffectTerm> effects;          // empty: a polynomial model (version 1 or 3)
  std::optional<ScheduleInput> schedule;    // with scheduled effects (version 4) or coefficients (version 5)
  std::optional<CoefficientSchedule> coefficient_schedule;  // scheduled coefficients (version 5)
  std::optional<JointLaw> joint;            // a joint law in several regressors (version 6)
  std::optional<CoefficientUncertainty> uncertainty;  // none: not known (older file, dof 0, rank deficient)
  std::optional<RobustSummary> robust;                // none: a least-squares fit
};

// JSON conversion. Numbers are written so that they read back bit for bit
// (nlohmann's shortest round-trip form, at most 17 significant digits).
// Statistics (FitStatistics and DegreeSummary doubles, stderr, ci95) that are
// not finite are written as null and read back as NaN: NaN means "not known"
// (cv_rmse not computed, a law transcribed from a paper), and an infinite one
// (cond of a singular design, aic of an exact fit) has no JSON form either.
// A top-level "units" object spells out the units of each field for readers;
// ComponentModelFromJson requires it to be an object and ignores its content.
nlohmann::json ToJson(const ComponentModel& model);

// Validates and converts. `source` names the file for messages. Reads
// versions 1 to 7; `effects` must be present in versions 2, 4 to 7 only, with
// known types and exactly their parameters and settings; `schedule` in
// version 4 only, with a known role, the SI unit of its dimension, a domain
// [min, max], and at least one effect whose `schedule` holds exactly its
// parameters' slopes (the effect `schedule` is null or absent elsewhere);
// version 5 as version 4 with `coefficient_schedule` an object of degree + 1
// `slopes`, `slopes_si`, `scaled_slopes` and `slope_intervals_si` (and no
// scheduled effect needed); version 6 as version 2 with `joint`
// (model/joint_law.h: its first regressor the input's role); `uncertainty` and
// `robust` must be present (object or null) in version 3 only; version 7 as
// version 4 (`coefficient_schedule` null) or 5 (an object), with
// `schedule.lag` an object {time_constant > 0, unit "s", ci95 [lo, hi] (null
// entries when unknown), model kScheduleLagLaw} (a `lag` in an older
// version's schedule is an unknown field). An
// uncertainty must be square (degree + 1), symmetric, with a non-negative
// diagonal, sigma >= 0, 1 <= parameters <= degree + 1, dof >= 1.
// Throws InputError for a wrong schema name, an unknown version, a missing or unknown
// field, a value of the wrong type, a non-finite number or inconsistent sizes
// (coefficients not degree + 1 long, domain min > max, scale <= 0). Also
// rejected: an input/output unit that ParseUnit does not know, a negative
// degree, stats.n or stats.rank, and a provenance.sha256 that is neither ""
// nor 64 lower-case hex digits. Messages read "FILE: 'stats.rmse': ...".
ComponentModel ComponentModelFromJson(const nlohmann::json& json, const std::string& source);

// File I/O: the writer follows the output rules of model/output_file.h
// (atomic, "-" is standard output, inputs and non-regular files are never
// replaced); the reader parses with model/strict_json.h (syntax errors and
// numbers beyond the range of double with their line, duplicate keys and
// excessive nesting with their path). The writer first checks the model
// as the reader would and throws InputError instead of writing a file that
// could not be read back (a NaN coefficient, a size mismatch, effects
// together with an uncertainty, which no version holds); bytes in
// strings that are not UTF-8 are written as U+FFFD.
void WriteComponentModel(const std::string& path, const ComponentModel& model,
                         const OutputOptions& options = {});
// The bytes WriteComponentModel writes (checked the same way; `name` names
// the model in the error).
std::string ComponentModelText(const ComponentModel& model, const std::string& name);

// The polynomial at x (input units), from the accurate scaled form (see
// fit/polyfit.h). A version-2 model's effects are not included: they need a
// record's rates and time. `qcar eval` and the Python module evaluate here.
// Throws InputError (field coefficient_schedule) for scheduled coefficients,
// which need the scheduling input's value, and (field joint) for a joint
// law, which needs its other regressors.
double EvaluateModel(const ComponentModel& model, double x);
// Whether x (input units) lies in the fitted domain.
bool InModelDomain(const ComponentModel& model, double x);
// The factors that take a value in `unit` to the model's own input or output
// unit (value_in_model_unit = value * factor); the model's unit when `unit`
// is empty. Throws InputError naming `context` when `unit` is unknown or
// measures something else.
double InputUnitFactor(const ComponentModel& model, const std::string& unit, const std::string& context);
double OutputUnitFactor(const ComponentModel& model, const std::string& unit, const std::string& context);
ComponentModel ReadComponentModel(const std::string& path);

}  // namespace qcar::model
