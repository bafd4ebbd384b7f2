#pragma once
// Force laws: what a spring, damper or tire pushes with, as a function of one
// input (a deflection or a velocity), evaluated in SI on the simulator's
// per-step path.
//
// Every law inside the simulator is held in *compression coordinates*: its
// input q is positive when the component shortens (deflection for springs and
// tires, shortening velocity for dampers) and its output F(q) is the force with
// which the component pushes its two ends apart. A law fitted in another sense
// (the paper's damper counts extension positive, and its force is the force
// resisting extension) is converted once, when it is loaded, by
//   F_compression(q) = -F_extension(-q),
// so that even powers of the input keep the physical meaning they had on the
// test rig. Applying a fitted law to the wrong sign of its argument is the error
// of the paper's equations (13)-(18), which this convention rules out.
//
// The coefficients live in a fixed-size array (degree <= kMaxLawDegree) so
// that evaluating a law never allocates and copying one is a memcpy.

#include <array>
#include <cmath>
#include <limits>
#include <span>
#include <string>

namespace qcar::model {

inline constexpr int kMaxLawDegree = 10;

// What a law does outside the domain its data covered.
enum class Extrapolation {
  kPolynomial,  // evaluate the polynomial anyway (what a fit "means" literally)
  kLinear,      // continue with the value and slope at the nearest domain end
  kError,       // stop the simulation the first time the domain is left
};
const char* ToString(Extrapolation policy);
// Accepts "polynomial", "linear", "error"; throws InputError naming `context`.
Extrapolation ParseExtrapolation(const std::string& text, const std::string& context);

// The sense in which a law's input is counted positive.
enum class Sense { kCompression, kExtension };
const char* ToString(Sense sense);
// Reads a sense from the words of a component model's `convention` (e.g.
// "compression positive", "positive velocity = extension"): it must name
// exactly one of "compression" and "extension". Throws InputError naming
// `context` when it names neither or both.
Sense ParseSense(const std::string& convention, const std::string& context);

class ForceLaw {
 public:
  static constexpr double kUnbounded = std::numeric_limits<double>::infinity();

  // The zero law on an unbounded domain.
  ForceLaw() = default;

  // sum_k c[k] q^k on [lower, upper] (SI, compression coordinates). Throws
  // InputError (naming `context`) for more than kMaxLawDegree + 1
  // coefficients, no coefficients, a non-finite coefficient or lower > upper.
  ForceLaw(std::span<const double> ascending_si, double lower, double upper,
           const std::string& context = "");

  // F(q), applying the extrapolation policy outside [lower, upper]. kError is
  // evaluated like kPolynomial here: stopping is the simulator's job, which
  // monitors the inputs after every step (an exception per evaluation would
  // not belong on the per-step path).
  double operator()(double q) const {
    if (extrapolation_ == Extrapolation::kLinear) {
      if (q < lower_) return LinearContinuation(value_at_lower_, slope_at_lower_, q, lower_);
      if (q > upper_) return LinearContinuation(value_at_upper_, slope_at_upper_, q, upper_);
    }
    return Polynomial(q);
  }

  // The straight line through (end, value) with `slope`, at q: the kLinear
  // rule. The batched engine (sim/batch.h) evaluates it for every lane and
  // selects per lane instead of branching, with this same arithmetic.
  // (T: double, or a vector of lanes.)
  template <typename T>
  static T LinearContinuation(const T& value, const T& slope, const T& q, const T& end) {
    return value + slope * (q - end);
  }
  // The value and slope the kLinear rule continues with at each end.
  double value_at_lower() const { return value_at_lower_; }
  double slope_at_lower() const { return slope_at_lower_; }
  double value_at_upper() const { return value_at_upper_; }
  double slope_at_upper() const { return slope_at_upper_; }

  // dF/dq under the same policy.
  double Slope(double q) const;

  // The polynomial itself, ignoring the domain (Horner). The low degrees the
  // fits produce are spelled out: a predictable switch is cheaper than a loop
  // with a run-time trip count on the per-step path.
  double Polynomial(double q) const {
    const double* c = coefficients_.data();
    switch (degree_) {
      case 0: return c[0];
      case 1: return c[0] + q * c[1];
      case 2: return c[0] + q * (c[1] + q * c[2]);
      case 3: return c[0] + q * (c[1] + q * (c[2] + q * c[3]));
      case 4: return c[0] + q * (c[1] + q * (c[2] + q * (c[3] + q * c[4])));
      default: {
        double sum = c[degree_];
        for (int k = degree_ - 1; k >= 0; --k) sum = sum * q + c[k];
        return sum;
      }
    }
  }

  int degree() const { return degree_; }
  const std::array<double, kMaxLawDegree + 1>& coefficients() const { return coefficients_; }
  double lower() const { return lower_; }
  double upper() const { return upper_; }
  bool Contains(double q) const { return q >= lower_ && q <= upper_; }
  bool bounded() const { return std::isfinite(lower_) && std::isfinite(upper_); }
  Extrapolation extrapolation() const { return extrapolation_; }
  void set_extrapolation(Extrapolation policy) { extrapolation_ = policy; }

  // G(q) = -F(-q): the same physical law counted in the opposite sense.
  ForceLaw Reversed() const;

  // G(q) = force_scale * F(q / input_scale), domain stretched by input_scale:
  // a rig-tested component mapped onto a vehicle (model/similarity.h).
  ForceLaw Scaled(double force_scale, double input_scale) const;

  // F(q) + factor G(q) on this law's domain, with its policy: a law whose
  // coefficients are affine in a scheduling input s, taken at another s,
  // F(q, s) = F(q, s0) + (s - s0) dF/ds(q) (model/vehicle.h, law_slope).
  // With G on the same domain the kLinear continuation of the result is
  // that of F plus factor times that of G (both are taken at the same ends).
  // Throws InputError when G has a higher degree than kMaxLawDegree allows.
  ForceLaw Plus(const ForceLaw& other, double factor) const;

  // F(q0) + F'(q0) (q - q0) on the same domain.
  ForceLaw TangentAt(double q0) const;

  // The least-squares straight line through F over its (bounded) domain, with
  // uniform weight: the linear law the same data would roughly have given.
  // Throws InputError for an unbounded domain.
  ForceLaw LeastSquaresLine() const;

 private:
  void UpdateEnds();

  std::array<double, kMaxLawDegree + 1> coefficients_{};
  int degree_ = 0;
  double lower_ = -kUnbounded;
  double upper_ = kUnbounded;
  Extrapolation extrapolation_ = Extrapolation::kPolynomial;
  double value_at_lower_ = 0, slope_at_lower_ = 0, value_at_upper_ = 0, slope_at_upper_ = 0;
};

}  // namespace qcar::model
