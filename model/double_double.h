#pragma once
// Double-double arithmetic (about 32 significant digits) from the QD library
// (Debian's libqd-dev), for the few places where double precision is not
// enough: least-squares residuals and basis conversions.
//
// QD's error-free product two_prod uses Dekker's splitting unless QD_FMS is
// defined; with a hardware fused multiply-add the same exact result costs two
// instructions instead of about seventeen. The results are identical either
// way, so this is purely a speed choice, made when the compiler targets FMA
// (e.g. -march=native, see QCAR_NATIVE in CMakeLists.txt).
#if defined(__FMA__) && !defined(QD_FMS)
#define QD_FMS(a, b, c) __builtin_fma((a), (b), -(c))
#endif
#include <qd/dd_real.h>

#include <cmath>

// QD's double-double operations on (hi, lo) pairs of plain doubles, with
// the same formulas as QD's defaults (sloppy addition, the product through
// a fused multiply-add), for loops over independent points that the compiler
// turns into vector instructions: dd_real's operators, called point by
// point, are not vectorized.
namespace qcar::dd {

inline void QuickTwoSum(double a, double b, double& sum, double& error) {
  sum = a + b;
  error = b - (sum - a);
}

inline void TwoSum(double a, double b, double& sum, double& error) {
  sum = a + b;
  const double bb = sum - a;
  error = (a - (sum - bb)) + (b - bb);
}

// (h, l) = (ah, al) + (bh, bl)
inline void Add(double ah, double al, double bh, double bl, double& h, double& l) {
  double s, e;
  TwoSum(ah, bh, s, e);
  e += al + bl;
  QuickTwoSum(s, e, h, l);
}

// (h, l) = (ah, al) * (bh, bl)
inline void Mul(double ah, double al, double bh, double bl, double& h, double& l) {
  const double p = ah * bh;
  double e = std::fma(ah, bh, -p);
  e += ah * bl + al * bh;
  QuickTwoSum(p, e, h, l);
}

// (h, l) = (ah, al) * b
inline void MulDouble(double ah, double al, double b, double& h, double& l) {
  const double p = ah * b;
  double e = std::fma(ah, b, -p);
  e += al * b;
  QuickTwoSum(p, e, h, l);
}

}  // namespace qcar::dd
