#pragma once
// G lanes of a batch as one GCC vector (G = 8 doubles: one AVX-512
// register; fewer lanes, down to the scalar path's one, otherwise). Loops
// over a block of samples that update per-lane accumulators hold them in
// such vectors, so they stay in registers across the block, where a loop
// over arrays of lanes would load and store them at every sample.
//
// Each operation is the one the scalar code performs, lane by lane: Max and
// Min are std::max and std::min (the first argument when neither is
// greater), Abs is std::abs (the sign bit cleared), so a lane's numbers do
// not depend on G.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace qcar::sim {

template <int G>
struct LaneVector {
  static_assert(G == 1 || G == 2 || G == 4 || G == 8);
  typedef double type __attribute__((vector_size(8 * G)));
  typedef std::int64_t mask __attribute__((vector_size(8 * G)));

  static type Load(const double* p) {
    type v;
    std::memcpy(&v, p, sizeof v);
    return v;
  }
  static void Store(double* p, const type& v) { std::memcpy(p, &v, sizeof v); }
  static type Splat(double x) { return type{} + x; }
  static type Abs(const type& x) {
    mask m;
    std::memcpy(&m, &x, sizeof m);
    m &= mask{} + std::int64_t{0x7fffffffffffffff};
    return Bits(m);
  }
  static type Max(const type& a, const type& b) { return a < b ? b : a; }
  static type Min(const type& a, const type& b) { return b < a ? b : a; }

 private:
  static type Bits(const mask& m) {
    type v;
    std::memcpy(&v, &m, sizeof v);
    return v;
  }
};

// The widest vector register of the target, bytes.
#if defined(__AVX512F__)
inline constexpr std::size_t kVectorRegisterBytes = 64;
#elif defined(__AVX__)
inline constexpr std::size_t kVectorRegisterBytes = 32;
#else
inline constexpr std::size_t kVectorRegisterBytes = 16;
#endif

// G lanes as one number: a LaneVector with the arithmetic operators and
// abs, so that code written for a scalar T (the effects' simulator forms,
// model/law_effects.h ForceOnGroup) runs on G lanes at once, lane by lane
// the same IEEE operations as on a double.
template <int G>
struct LaneDouble {
  using Vector = typename LaneVector<G>::type;
  Vector v;

  LaneDouble() = default;
  LaneDouble(double x) : v(LaneVector<G>::Splat(x)) {}  // NOLINT: a scalar is every lane's value
  explicit LaneDouble(const Vector& x) : v(x) {}

  static LaneDouble Load(const double* p) { return LaneDouble(LaneVector<G>::Load(p)); }
  static void Store(double* p, const LaneDouble& x) { LaneVector<G>::Store(p, x.v); }
  // Hides x's origin from the optimizer (no instruction while x fits one
  // vector register, else a store and a load): a product before this point
  // is not fused into an addition after it, as where the scalar path
  // computes the two in separate blocks.
  static void KeepUnfused(LaneDouble& x) {
    if constexpr (sizeof(Vector) <= kVectorRegisterBytes) {
      asm("" : "+v"(x.v));
    } else {
      asm("" : "+m"(x.v));
    }
  }

  friend LaneDouble operator+(const LaneDouble& a, const LaneDouble& b) { return LaneDouble(a.v + b.v); }
  friend LaneDouble operator-(const LaneDouble& a, const LaneDouble& b) { return LaneDouble(a.v - b.v); }
  friend LaneDouble operator*(const LaneDouble& a, const LaneDouble& b) { return LaneDouble(a.v * b.v); }
  friend LaneDouble operator/(const LaneDouble& a, const LaneDouble& b) { return LaneDouble(a.v / b.v); }
  friend LaneDouble operator-(const LaneDouble& a) { return LaneDouble(-a.v); }
  friend LaneDouble& operator+=(LaneDouble& a, const LaneDouble& b) {
    a.v += b.v;
    return a;
  }
  friend LaneDouble abs(const LaneDouble& a) { return LaneDouble(LaneVector<G>::Abs(a.v)); }

  // Lane-wise comparisons (all bits set where true) and the select on them.
  using Mask = typename LaneVector<G>::mask;
  friend Mask operator<(const LaneDouble& a, const LaneDouble& b) { return a.v < b.v; }
  friend Mask operator>(const LaneDouble& a, const LaneDouble& b) { return a.v > b.v; }
  friend LaneDouble Where(const Mask& m, const LaneDouble& a, const LaneDouble& b) { return LaneDouble(m ? a.v : b.v); }
};

// The same select for one lane.
inline double Where(bool m, double a, double b) { return m ? a : b; }

// The lanes starting at p as T: p[0] for one lane (double), else T::Load(p).
template <typename T>
T LoadLanes(const double* p) {
  if constexpr (std::is_same_v<T, double>) {
    return *p;
  } else {
    return T::Load(p);
  }
}

// The doubles of one vector register: the lane-vector width that keeps a
// whole state in registers (a wider LaneDouble is several registers, and
// KeepUnfused then goes through memory).
inline constexpr int kRegisterLanes = static_cast<int>(kVectorRegisterBytes / sizeof(double));

// The lane-vector width for a batch of W lanes.
template <int W>
inline constexpr int kLaneGroup = W < kRegisterLanes ? W : kRegisterLanes;

}  // namespace qcar::sim
