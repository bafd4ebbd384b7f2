#include "model/force_law.h"

#include <algorithm>
#include <cctype>

#include "model/error.h"

namespace qcar::model {
namespace {

std::string Lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

}  // namespace

const char* ToString(Extrapolation policy) {
  switch (policy) {
    case Extrapolation::kPolynomial: return "polynomial";
    case Extrapolation::kLinear: return "linear";
    case Extrapolation::kError: return "error";
  }
  return "?";
}

Extrapolation ParseExtrapolation(const std::string& text, const std::string& context) {
  if (text == "polynomial") return Extrapolation::kPolynomial;
  if (text == "linear") return Extrapolation::kLinear;
  if (text == "error") return Extrapolation::kError;
  throw InputError("", 0, context,
                   "unknown extrapolation policy '" + text + "' (use polynomial, linear or error)");
}

const char* ToString(Sense sense) {
  return sense == Sense::kCompression ? "compression" : "extension";
}

Sense ParseSense(const std::string& convention, const std::string& context) {
  const std::string words = Lower(convention);
  const bool compression = words.find("compression") != std::string::npos;
  const bool extension = words.find("extension") != std::string::npos;
  if (compression != extension) return compression ? Sense::kCompression : Sense::kExtension;
  throw InputError("", 0, context,
                   "sign convention '" + convention +
                       "' must name exactly one of 'compression' or 'extension' as the "
                       "positive direction (e.g. \"compression positive\")");
}

ForceLaw::ForceLaw(std::span<const double> ascending_si, double lower, double upper,
                   const std::string& context) {
  if (ascending_si.empty() || ascending_si.size() > coefficients_.size()) {
    throw InputError("", 0, context,
                     "a force law needs 1 to " + std::to_string(kMaxLawDegree + 1) +
                         " coefficients (degree <= " + std::to_string(kMaxLawDegree) + "), got " +
                         std::to_string(ascending_si.size()));
  }
  for (double c : ascending_si) {
    if (!std::isfinite(c)) throw InputError("", 0, context, "a coefficient is not finite");
  }
  if (std::isnan(lower) || std::isnan(upper) || lower > upper) {
    throw InputError("", 0, context, "domain lower bound exceeds upper bound");
  }
  std::copy(ascending_si.begin(), ascending_si.end(), coefficients_.begin());
  degree_ = static_cast<int>(ascending_si.size()) - 1;
  // Trailing zeros would only cost time on the per-step path.
  while (degree_ > 0 && coefficients_[degree_] == 0.0) --degree_;
  lower_ = lower;
  upper_ = upper;
  UpdateEnds();
}

void ForceLaw::UpdateEnds() {
  auto slope = [this](double q) {
    double sum = 0;
    for (int k = degree_; k >= 1; --k) sum = sum * q + k * coefficients_[k];
    return sum;
  };
  if (std::isfinite(lower_)) {
    value_at_lower_ = Polynomial(lower_);
    slope_at_lower_ = slope(lower_);
  }
  if (std::isfinite(upper_)) {
    value_at_upper_ = Polynomial(upper_);
    slope_at_upper_ = slope(upper_);
  }
}

double ForceLaw::Slope(double q) const {
  if (extrapolation_ == Extrapolation::kLinear) {
    if (q < lower_) return slope_at_lower_;
    if (q > upper_) return slope_at_upper_;
  }
  double sum = 0;
  for (int k = degree_; k >= 1; --k) sum = sum * q + k * coefficients_[k];
  return sum;
}

ForceLaw ForceLaw::Reversed() const {
  ForceLaw out = *this;
  // -F(-q) = sum_k (-1)^(k+1) c_k q^k.
  for (int k = 0; k <= degree_; ++k) out.coefficients_[k] = (k % 2 == 0) ? -coefficients_[k] : coefficients_[k];
  out.lower_ = -upper_;
  out.upper_ = -lower_;
  out.UpdateEnds();
  return out;
}

ForceLaw ForceLaw::Scaled(double force_scale, double input_scale) const {
  ForceLaw out = *this;
  double inverse_power = 1.0;
  for (int k = 0; k <= degree_; ++k) {
    out.coefficients_[k] = force_scale * coefficients_[k] * inverse_power;
    inverse_power /= input_scale;
  }
  out.lower_ = lower_ * input_scale;
  out.upper_ = upper_ * input_scale;
  out.UpdateEnds();
  return out;
}

ForceLaw ForceLaw::Plus(const ForceLaw& other, double factor) const {
  if (!std::isfinite(factor)) throw InputError("", 0, "", "a law's schedule shift is not finite");
  ForceLaw out = *this;
  out.degree_ = std::max(degree_, other.degree_);
  for (int k = 0; k <= other.degree_; ++k) out.coefficients_[k] += factor * other.coefficients_[k];
  out.UpdateEnds();
  return out;
}

ForceLaw ForceLaw::TangentAt(double q0) const {
  const double value = (*this)(q0);
  const double slope = Slope(q0);
  const double line[2] = {value - slope * q0, slope};
  ForceLaw out(line, lower_, upper_);
  out.extrapolation_ = extrapolation_;
  return out;
}

ForceLaw ForceLaw::LeastSquaresLine() const {
  if (!bounded()) {
    throw InputError("", 0, "", "a least-squares line needs a bounded domain");
  }
  // Project onto {1, t} with t = (q - mid) / half on [-1, 1] (orthogonal
  // Legendre basis P0 = 1, P1 = t), integrating F by Gauss-Legendre with
  // enough nodes to be exact for degree <= 2 * 8 - 1 = 15.
  static constexpr std::array<double, 8> kNodes = {
      -0.9602898564975363, -0.7966664774136267, -0.5255324099163290, -0.1834346424956498,
      0.1834346424956498,  0.5255324099163290,  0.7966664774136267,  0.9602898564975363};
  static constexpr std::array<double, 8> kWeights = {
      0.1012285362903763, 0.2223810344533745, 0.3137066458778873, 0.3626837833783620,
      0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};
  const double mid = 0.5 * (lower_ + upper_);
  const double half = 0.5 * (upper_ - lower_);
  double mean = 0, first = 0;
  for (std::size_t i = 0; i < kNodes.size(); ++i) {
    const double f = Polynomial(mid + half * kNodes[i]);
    mean += kWeights[i] * f;            // integral of F P0 over [-1, 1]
    first += kWeights[i] * f * kNodes[i];  // integral of F P1
  }
  mean /= 2.0;         // divided by the norm of P0, 2
  first *= 1.5;        // divided by the norm of P1, 2/3
  const double slope = half > 0 ? first / half : 0.0;
  const double line[2] = {mean - slope * mid, slope};
  ForceLaw out(line, lower_, upper_);
  out.extrapolation_ = extrapolation_;
  return out;
}

}  // namespace qcar::model
