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
#include <type_traits>

// QD's double-double operations on (hi, lo) pairs of plain doubles, with
// the same formulas as QD's defaults (sloppy addition, the product through
// a fused multiply-add), for loops over independent points that the compiler
// turns into vector instructions: dd_real's operators, called point by
// point, are not vectorized. T is double or a GCC vector of doubles (a
// kernel's lanes held in one register); each lane gets the scalar formula.
namespace qcar::dd {

// a * b - c with one rounding (lane by lane for a vector).
template <class T>
inline T MulSubtractFused(T a, T b, T c) {
  if constexpr (std::is_floating_point_v<T>) {
    return std::fma(a, b, -c);
  } else {
    T r;
    for (int l = 0; l < static_cast<int>(sizeof(T) / sizeof(double)); ++l) r[l] = std::fma(a[l], b[l], -c[l]);
    return r;
  }
}

template <class T>
inline void QuickTwoSum(T a, T b, T& sum, T& error) {
  sum = a + b;
  error = b - (sum - a);
}

template <class T>
inline void TwoSum(T a, T b, T& sum, T& error) {
  sum = a + b;
  const T bb = sum - a;
  error = (a - (sum - bb)) + (b - bb);
}

// (h, l) = (ah, al) + (bh, bl)
template <class T>
inline void Add(T ah, T al, T bh, T bl, T& h, T& l) {
  T s, e;
  TwoSum(ah, bh, s, e);
  e += al + bl;
  QuickTwoSum(s, e, h, l);
}

// (h, l) = (ah, al) * (bh, bl)
template <class T>
inline void Mul(T ah, T al, T bh, T bl, T& h, T& l) {
  const T p = ah * bh;
  T e = MulSubtractFused(ah, bh, p);
  e += ah * bl + al * bh;
  QuickTwoSum(p, e, h, l);
}

// (h, l) = (ah, al) * b
template <class T>
inline void MulDouble(T ah, T al, T b, T& h, T& l) {
  const T p = ah * b;
  T e = MulSubtractFused(ah, b, p);
  e += al * b;
  QuickTwoSum(p, e, h, l);
}

}  // namespace qcar::dd
