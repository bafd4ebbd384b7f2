#include "experiments/paper/reconstruction.h"

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

#include "fit/polyfit.h"
#include "model/polynomial.h"

namespace qcar::experiments {
namespace {

// Standard normal draws from raw 32-bit words: std::normal_distribution's
// algorithm is implementation-defined, this is not.
class GaussianSource {
 public:
  explicit GaussianSource(unsigned seed) : engine_(seed) {}
  double Next() {
    const double u1 = (static_cast<double>(engine_()) + 1.0) / 4294967297.0;  // (0, 1)
    const double u2 = static_cast<double>(engine_()) / 4294967296.0;  // [0, 1)
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2);
  }

 private:
  std::mt19937 engine_;
};

Reconstruction Build(const ReconstructionSpec& spec, double half_width, double noise_sd) {
  Reconstruction r;
  r.half_width = half_width;
  r.noise_sd = noise_sd;
  GaussianSource noise(spec.seed);
  const int n = spec.points_per_branch;
  for (int branch = 0; branch < 2; ++branch) {
    const double sign = branch == 0 ? 1.0 : -1.0;
    for (int i = 0; i < n; ++i) {
      const double s = static_cast<double>(i) / (n - 1);
      const double x = branch == 0 ? spec.x_min + s * (spec.x_max - spec.x_min)
                                   : spec.x_max - s * (spec.x_max - spec.x_min);
      double h = half_width;
      if (spec.elliptical_loop) {
        const double half_range = (spec.x_max - spec.x_min) / 2;
        const double u = (x - (spec.x_min + half_range)) / half_range;
        h *= std::sqrt(std::max(0.0, 1 - u * u));
      }
      r.x.push_back(x);
      r.y.push_back(model::EvaluatePolynomial(spec.published, x) + sign * h + noise_sd * noise.Next());
    }
  }
  return r;
}

double PublishedDegreeR2(const ReconstructionSpec& spec, double half_width, double noise_sd) {
  const Reconstruction r = Build(spec, half_width, noise_sd);
  fit::PolynomialFitOptions options;
  options.degree = spec.published_degree;
  options.cv_folds = 0;
  return fit::FitPolynomial(r.x, r.y, {}, options).stats.r2;
}

}  // namespace

Reconstruction Reconstruct(const ReconstructionSpec& spec) {
  if (spec.points_per_branch < 2 || !(spec.x_max > spec.x_min) || !(spec.published_r2 > 0 && spec.published_r2 < 1)) {
    throw std::invalid_argument("invalid reconstruction spec for " + spec.component);
  }
  double f_min = INFINITY, f_max = -INFINITY;
  for (int i = 0; i <= 1000; ++i) {
    const double f = model::EvaluatePolynomial(spec.published, spec.x_min + (spec.x_max - spec.x_min) * i / 1000);
    f_min = std::min(f_min, f);
    f_max = std::max(f_max, f);
  }
  const double noise_sd = 0.002 * (f_max - f_min);
  // R^2 falls monotonically as the loop widens: bisect on H.
  double lo = 0, hi = f_max - f_min;
  while (PublishedDegreeR2(spec, hi, noise_sd) > spec.published_r2) hi *= 2;
  for (int it = 0; it < 200 && hi - lo > 1e-12 * hi; ++it) {
    const double mid = (lo + hi) / 2;
    (PublishedDegreeR2(spec, mid, noise_sd) > spec.published_r2 ? lo : hi) = mid;
  }
  return Build(spec, (lo + hi) / 2, noise_sd);
}

}  // namespace qcar::experiments
