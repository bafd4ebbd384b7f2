#pragma once
// A polynomial in ascending powers, the form every fitted force law takes.
//
// Fits are computed in a scaled variable z = (x - center) / scale, where they
// are well conditioned; the same law is also kept in raw powers of x, which is
// what people read and what other tools import. Both forms are stored because
// converting between them loses digits for high degrees.

#include <vector>

namespace qcar::model {

struct Scaling {
  double center = 0.0;
  double scale = 1.0;  // > 0

  double ToScaled(double x) const { return (x - center) / scale; }
};

// Horner evaluation of sum_k c[k] x^k. Empty c gives 0.
double EvaluatePolynomial(const std::vector<double>& ascending, double x);

// Coefficients of d/dx of sum_k c[k] x^k.
std::vector<double> DifferentiatePolynomial(const std::vector<double>& ascending);

// Raw coefficients b of p(x) = sum_k a[k] ((x - center)/scale)^k, by binomial
// expansion in double-double arithmetic so that the conversion itself adds
// no error beyond the final rounding.
std::vector<double> ScaledToRaw(const std::vector<double>& scaled, const Scaling& scaling);

// The same for coefficients known to more than double precision, each given as
// the unevaluated sum scaled_hi[k] + scaled_lo[k] (a double-double number).
std::vector<double> ScaledToRaw(const std::vector<double>& scaled_hi,
                                const std::vector<double>& scaled_lo, const Scaling& scaling);

// The linear map from scaled to raw coefficients as a matrix T, raw = T scaled
// (ascending powers, degree + 1 square). Used to carry covariances across.
std::vector<std::vector<double>> ScaledToRawMatrix(int degree, const Scaling& scaling);

// Coefficients of the same polynomial in a variable measured in other units:
// given p(x) with x = u_in * x_si and p = u_out * p_si, returns the
// coefficients of p_si(x_si), i.e. b_k * out_to_si / in_to_si^k.
std::vector<double> ConvertPolynomialUnits(const std::vector<double>& ascending,
                                           double in_to_si, double out_to_si);

}  // namespace qcar::model
