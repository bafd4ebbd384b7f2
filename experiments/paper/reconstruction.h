#pragma once
// Documented reconstructions of the paper's digitized test curves.
//
// The paper's raw curves (its Figs. 3-14) are not available; only the fitted
// equations, their R^2 (Table 7) and the error-by-degree lists survive. A
// reconstruction is a synthetic record with a known construction:
//
//   loading / opening branch:    y = f(x) + h(x) + e
//   unloading / closing branch:  y = f(x) - h(x) + e
//
// f is the paper's published nonlinear fit, x runs uniformly over the
// published range (spring 50-350 mm, damper +-600 mm/s, tire +-3 mm) once up
// and once down, e is digitization noise, N(0, (0.2 % of the f range)^2), and
// h is the half-width of the hysteresis loop:
//   spring: h constant (quasi-static rig, Coulomb-like friction in the coils);
//   damper, tire: h(x) = H sqrt(1 - (x/X)^2), the elliptical loop a sinusoidal
//   dyno test gives when the force has a part in quadrature with x.
// H is the one free number: it is found by bisection so that the published
// degree's fit has exactly the published R^2 (Table 7). Everything else
// (the other degrees' errors, the linear fits) then follows and is compared
// with the paper, not tuned.
//
// What this cannot know: the real curves' point density, the real loop shape,
// any asymmetry between branches, outliers or digitizing errors. Because f is
// the published curve, the published degree is by construction where the
// error stops falling; the reconstruction supports the paper's choice of
// degree but cannot independently confirm it.

#include <string>
#include <vector>

namespace qcar::experiments {

struct ReconstructionSpec {
  std::string component;             // "spring", "damper", "tire"
  std::vector<double> published;     // the nonlinear fit, ascending powers (mm or mm/s, N)
  int published_degree = 0;
  double published_r2 = 0;           // Table 7, nonlinear column
  double x_min = 0, x_max = 0;
  bool elliptical_loop = false;      // false: constant half-width
  int points_per_branch = 200;
  unsigned seed = 0;
};

struct Reconstruction {
  std::vector<double> x, y;
  double half_width = 0;             // H, in N
  double noise_sd = 0;               // sigma of e, in N
};

// Builds the record; deterministic for a given spec (std::mt19937 and a
// Box-Muller transform written out, so no library distribution differs).
Reconstruction Reconstruct(const ReconstructionSpec& spec);

}  // namespace qcar::experiments
