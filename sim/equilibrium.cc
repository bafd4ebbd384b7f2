#include "sim/equilibrium.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>

#include "model/error.h"
#include "model/format_number.h"

namespace qcar::sim {
namespace {

struct Root {
  double q = 0.0;
  int iterations = 0;
  bool inside_domain = true;
};

// First sign change of F - load with F increasing, scanning [lo, hi].
template <class Law>
std::optional<std::array<double, 2>> FindBracket(const Law& law, double load, double lo,
                                                 double hi, int intervals) {
  double q_prev = lo;
  double g_prev = law(lo) - load;
  if (g_prev == 0.0 && law.Slope(lo) > 0.0) return std::array<double, 2>{lo, lo};
  for (int i = 1; i <= intervals; ++i) {
    const double q = lo + (hi - lo) * i / intervals;
    const double g = law(q) - load;
    if (g_prev < 0.0 && g >= 0.0) return std::array<double, 2>{q_prev, q};
    q_prev = q;
    g_prev = g;
  }
  return std::nullopt;
}

// Newton inside [a, b] (F(a) < load <= F(b)), bisecting when Newton would leave.
template <class Law>
Root SolveInBracket(const Law& law, double load, double a, double b,
                    const EquilibriumOptions& options) {
  Root root;
  double q = 0.5 * (a + b);
  const double tolerance = options.relative_tolerance * std::max(1.0, std::abs(load));
  for (root.iterations = 1; root.iterations <= options.max_iterations; ++root.iterations) {
    const double g = law(q) - load;
    if (std::abs(g) <= tolerance || b - a <= 1e-15 * std::max(1.0, std::abs(q))) break;
    if (g < 0.0) a = q;
    else b = q;
    const double slope = law.Slope(q);
    double next = slope > 0.0 ? q - g / slope : 0.5 * (a + b);
    if (!(next > a && next < b)) next = 0.5 * (a + b);
    q = next;
  }
  root.q = q;
  return root;
}

template <class Law>
Root SolveLaw(const Law& law, double load, double min_q, const std::string& what,
              const EquilibriumOptions& options) {
  constexpr int kIntervals = 512;
  double lo = law.bounded() ? law.lower() : -1.0;
  double hi = law.bounded() ? law.upper() : 1.0;
  lo = std::max(lo, min_q);
  std::optional<std::array<double, 2>> bracket;
  if (lo < hi) bracket = FindBracket(law, load, lo, hi, kIntervals);
  bool inside = law.bounded() && bracket.has_value();
  if (!bracket) {
    const double width = law.bounded() ? law.upper() - law.lower() : 1.0;
    const double wide_lo = std::max(lo - 10 * width, min_q);
    const double wide_hi = hi + 10 * width;
    bracket = FindBracket(law, load, wide_lo, wide_hi, 20 * kIntervals);
    inside = false;
    if (!bracket) {
      throw model::InputError("", 0, what,
                              "no static equilibrium: the law never carries the static load of " +
                                  model::FormatNumber(load) + " N with a positive rate between " + model::FormatNumber(wide_lo) +
                                  " and " + model::FormatNumber(wide_hi) + " m of compression");
    }
  }
  Root root = SolveInBracket(law, load, (*bracket)[0], (*bracket)[1], options);
  root.inside_domain = inside || !law.bounded();
  return root;
}

}  // namespace

StaticEquilibrium SolveStaticEquilibrium(const QuarterCarParameters& p, const EquilibriumOptions& options) {
  StaticEquilibrium eq;
  eq.damper_force = p.damper(0.0);
  const double body_weight = p.sprung_mass * p.gravity;
  const double corner_weight = (p.sprung_mass + p.unsprung_mass) * p.gravity;
  const double spring_load = body_weight - eq.damper_force;
  const Root spring = SolveLaw(p.spring, spring_load, -std::numeric_limits<double>::infinity(), "spring",
                               options);
  // The tire must be in contact (compression > 0) to carry anything.
  const Root tire = SolveLaw(p.tire, corner_weight, 0.0, "tire", options);
  eq.spring_compression = spring.q;
  eq.tire_compression = tire.q;
  eq.spring_force = p.spring(spring.q);
  eq.tire_force = QuarterCar::ContactForce(p.tire, tire.q);
  eq.iterations = spring.iterations + tire.iterations;
  eq.spring_inside_domain = spring.inside_domain;
  eq.tire_inside_domain = tire.inside_domain;
  return eq;
}

StaticEquilibrium SolveStaticEquilibrium(const QuarterCarParameters& p, const EffectLaws& effects,
                                         const EquilibriumOptions& options) {
  if (!effects.any()) return SolveStaticEquilibrium(p, options);
  const StaticLaw spring_law(p.spring, effects.spring), damper_law(p.damper, effects.damper),
      tire_law(p.tire, effects.tire);
  StaticEquilibrium eq;
  eq.damper_force = damper_law(0.0);
  const double body_weight = p.sprung_mass * p.gravity;
  const double corner_weight = (p.sprung_mass + p.unsprung_mass) * p.gravity;
  const Root spring = SolveLaw(spring_law, body_weight - eq.damper_force,
                               -std::numeric_limits<double>::infinity(), "spring", options);
  const Root tire = SolveLaw(tire_law, corner_weight, 0.0, "tire", options);
  eq.spring_compression = spring.q;
  eq.tire_compression = tire.q;
  eq.spring_force = spring_law(spring.q);
  eq.tire_force = QuarterCar::ContactFromLaw(tire.q, tire_law(tire.q));
  eq.iterations = spring.iterations + tire.iterations;
  eq.spring_inside_domain = spring.inside_domain;
  eq.tire_inside_domain = tire.inside_domain;
  return eq;
}

EffectiveParameters Linearize(const QuarterCarParameters& p, const EffectLaws& effects) {
  if (!effects.any()) return Linearize(p);
  EffectiveParameters e;
  e.ms = p.sprung_mass;
  e.mus = p.unsprung_mass;
  e.ks = StaticLaw(p.spring, effects.spring).Slope(p.spring_static_compression);
  e.cs = p.damper.Slope(0.0);
  e.kt = StaticLaw(p.tire, effects.tire).Slope(p.tire_static_compression);
  e.natural_frequencies_hz = NaturalFrequencies(e.ms, e.mus, e.ks, e.kt);
  return e;
}

std::array<double, 2> NaturalFrequencies(double ms, double mus, double ks, double kt) {
  // det(K - w^2 M) = 0 for K = [[ks, -ks], [-ks, ks + kt]], M = diag(ms, mus).
  const double a = ks / ms;
  const double b = (ks + kt) / mus;
  const double c = ks * ks / (ms * mus);
  const double trace = a + b;
  const double det = a * b - c;
  const double disc = std::sqrt(std::max(0.0, trace * trace - 4 * det));
  const double low = std::max(0.0, 0.5 * (trace - disc));
  const double high = std::max(0.0, 0.5 * (trace + disc));
  return {std::sqrt(low) / (2 * std::numbers::pi), std::sqrt(high) / (2 * std::numbers::pi)};
}

EffectiveParameters Linearize(const QuarterCarParameters& p) {
  EffectiveParameters e;
  e.ms = p.sprung_mass;
  e.mus = p.unsprung_mass;
  e.ks = p.spring.Slope(p.spring_static_compression);
  e.cs = p.damper.Slope(0.0);
  e.kt = p.tire.Slope(p.tire_static_compression);
  e.natural_frequencies_hz = NaturalFrequencies(e.ms, e.mus, e.ks, e.kt);
  return e;
}

}  // namespace qcar::sim
