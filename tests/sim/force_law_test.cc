// Force laws, their sign conventions and similarity scaling.

#include <cmath>

#include <gtest/gtest.h>

#include "model/error.h"
#include "model/force_law.h"
#include "model/similarity.h"
#include "sim/quarter_car.h"

namespace qcar::model {
namespace {

// The paper's damper in SI, extension positive: force resisting extension.
ForceLaw PaperDamperExtensionSense() {
  const double c[] = {-190.0, 1300.0, 2600.0, 2700.0};
  return ForceLaw(c, -0.6, 0.6);
}

TEST(ForceLaw, EvaluatesTheRawPolynomialAndItsSlope) {
  const double c[] = {60, -3.1, 0.081, -0.00044, 7.8e-7};  // the paper's spring, mm and N
  const ForceLaw law(c, 50, 350);
  EXPECT_NEAR(law(200), 408.0, 1e-9);
  EXPECT_NEAR(law.Slope(200), 1.46, 1e-12);
  // 11704.875 - 18865 + 9922.5 - 1085 + 60; Table 2 prints 1737.4.
  EXPECT_NEAR(law(350), 1737.375, 1e-9);
}

TEST(ForceLaw, ReversingTheSenseKeepsTheEvenPowersPhysical) {
  // Counted as compression, the damper resists compression (pushes apart,
  // positive) and resists extension (pulls together, negative), and, as the
  // paper says, more in extension than in compression.
  const ForceLaw compression = PaperDamperExtensionSense().Reversed();
  const ForceLaw extension = PaperDamperExtensionSense();
  const double v = 0.3;
  // -F_ext(-0.3) = -(-190 - 390 + 234 - 72.9) = 418.9 N
  EXPECT_NEAR(compression(v), 418.9, 1e-9);
  // -F_ext(0.3) = -(-190 + 390 + 234 + 72.9) = -506.9 N
  EXPECT_NEAR(compression(-v), -506.9, 1e-9);
  EXPECT_GT(std::abs(compression(-v)), std::abs(compression(v)));
  for (double q : {-0.5, -0.1, 0.0, 0.2, 0.55}) EXPECT_NEAR(compression(q), -extension(-q), 1e-12);
  EXPECT_DOUBLE_EQ(compression.lower(), -0.6);
  EXPECT_DOUBLE_EQ(compression.upper(), 0.6);
}

TEST(ForceLaw, EvenPowersFollowTheCompressionNotItsNegative) {
  // A pure quadratic spring about a static compression z0: compressing
  // further must push the body up, extending must let it down. Evaluated on
  // (x_s - x_u) as in the paper's (13)-(18), both would push the same way.
  const double c[] = {0.0, 0.0, 4e5};
  sim::QuarterCarParameters p;
  p.sprung_mass = 300;
  p.unsprung_mass = 40;
  p.gravity = 9.80665;
  p.spring = ForceLaw(c, 0, 0.5);
  const double linear_tire[] = {0.0, 2e5};
  p.tire = ForceLaw(linear_tire, -1, 1);
  p.spring_static_compression = std::sqrt(300 * 9.80665 / 4e5);
  p.tire_static_compression = 340 * 9.80665 / 2e5;
  const sim::QuarterCar car(p);
  sim::State rate;
  car({0, 0, 0, 0}, 0.0, rate);
  EXPECT_NEAR(rate[sim::kSprungVelocity], 0.0, 1e-12);
  car({-0.01, 0, 0, 0}, 0.0, rate);  // body down 1 cm: spring compressed
  EXPECT_GT(rate[sim::kSprungVelocity], 0.0);
  car({+0.01, 0, 0, 0}, 0.0, rate);  // body up 1 cm: spring extended
  EXPECT_LT(rate[sim::kSprungVelocity], 0.0);
}

TEST(ForceLaw, LinearExtrapolationContinuesValueAndSlope) {
  const double c[] = {0.0, 0.0, 0.0, 1.0};  // q^3 on [-1, 2]
  ForceLaw law(c, -1, 2);
  law.set_extrapolation(Extrapolation::kLinear);
  EXPECT_DOUBLE_EQ(law(3.0), 8.0 + 12.0 * 1.0);
  EXPECT_DOUBLE_EQ(law(-2.0), -1.0 + 3.0 * -1.0);
  EXPECT_DOUBLE_EQ(law.Slope(5.0), 12.0);
  EXPECT_DOUBLE_EQ(law(1.5), 3.375);
  law.set_extrapolation(Extrapolation::kPolynomial);
  EXPECT_DOUBLE_EQ(law(3.0), 27.0);
}

TEST(ForceLaw, ScaledAndTangentAndLeastSquaresLine) {
  const double c[] = {1.0, 2.0, 3.0};
  const ForceLaw law(c, -1, 1);
  const ForceLaw scaled = law.Scaled(10.0, 0.5);  // 10 F(q / 0.5)
  EXPECT_NEAR(scaled(0.25), 10 * law(0.5), 1e-12);
  EXPECT_DOUBLE_EQ(scaled.upper(), 0.5);
  const ForceLaw tangent = law.TangentAt(0.5);
  EXPECT_NEAR(tangent(0.5), law(0.5), 1e-12);
  EXPECT_NEAR(tangent.Slope(-0.7), law.Slope(0.5), 1e-12);
  // L2 projection of 1 + 2q + 3q^2 on [-1, 1] onto lines: 3q^2 -> mean 1.
  const ForceLaw line = law.LeastSquaresLine();
  EXPECT_EQ(line.degree(), 1);
  EXPECT_NEAR(line.coefficients()[0], 2.0, 1e-12);
  EXPECT_NEAR(line.coefficients()[1], 2.0, 1e-12);
}

TEST(ForceLaw, RejectsBadInput) {
  const double too_many[12] = {};
  EXPECT_THROW(ForceLaw(too_many, 0, 1), InputError);
  const double c[] = {1.0};
  EXPECT_THROW(ForceLaw(c, 1, 0), InputError);
  EXPECT_THROW(ParseExtrapolation("cubic", "--extrapolate"), InputError);
  EXPECT_EQ(ParseSense("compression positive", ""), Sense::kCompression);
  EXPECT_EQ(ParseSense("positive velocity = extension", ""), Sense::kExtension);
  EXPECT_THROW(ParseSense("positive up", "x"), InputError);
  EXPECT_THROW(ParseSense("compression or extension", "x"), InputError);
}

TEST(Similarity, ScaledLawCarriesTheLoadWithTheRateAtTheOperatingPoint) {
  const double c[] = {60, -3.1e3, 0.081e6, -0.00044e9, 7.8e-7 * 1e12};  // paper spring, SI
  const ForceLaw rig(c, 0.05, 0.35);
  const double x0 = 0.2, load = 2767.0, rate = 18000.0;
  const ScaleFactors s = SimilarityForLoadAndRate(rig, x0, load, rate, "spring");
  const ForceLaw vehicle = rig.Scaled(s.force, s.input);
  const double q0 = s.input * x0;
  EXPECT_NEAR(vehicle(q0), load, 1e-9);
  EXPECT_NEAR(vehicle.Slope(q0), rate, 1e-7);
  EXPECT_NEAR(q0, load / rate * x0 * rig.Slope(x0) / rig(x0), 1e-15);
  // The law must carry load with a positive rate there.
  EXPECT_THROW(SimilarityForLoadAndRate(rig, 0.01, load, rate, "spring"), InputError);  // rate < 0
  const ScaleFactors d = SimilarityForRate(PaperDamperExtensionSense().Reversed(), 0.0, 1200.0, 1.0, "damper");
  EXPECT_NEAR(d.force, 1200.0 / 1300.0, 1e-15);
  EXPECT_EQ(d.input, 1.0);
}

TEST(Similarity, DamperWithAnInputScaleKeepsItsNominalDamping) {
  // F_veh(v) = a F_rig(v / b) has the rate a F_rig'(v0) / b at v = b v0;
  // asking for c there gives a = b c / F_rig'(v0). With b = 2.5 (a damper
  // mounted at a motion ratio): a = 2.5 * 1200 / 1300, and the vehicle law's
  // slope at 0, by a central difference of a F_rig(v / b) written here, is c.
  const ForceLaw rig = PaperDamperExtensionSense().Reversed();
  const ScaleFactors d = SimilarityForRate(rig, 0.0, 1200.0, 2.5, "damper");
  EXPECT_EQ(d.input, 2.5);
  EXPECT_NEAR(d.force, 2.5 * 1200.0 / 1300.0, 1e-12);
  const double h = 1e-6;
  const double slope = d.force * (rig(h / d.input) - rig(-h / d.input)) / (2 * h);
  EXPECT_NEAR(slope, 1200.0, 1e-6);
}

}  // namespace
}  // namespace qcar::model
