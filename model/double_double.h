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
