// Drag correlation and flight model: values from the paper, continuity,
// Jacobians against finite differences (manif-style property tests).

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include <cmath>
#include <random>

#include "intercept/prediction/error.hpp"
#include "intercept/prediction/flight_model.hpp"
#include "intercept/testing/matchers.hpp"

namespace intercept::prediction {
namespace {

TEST(MorrisonCd, MatchesThePapersValueAtRe2700) {
  // The seed paper, Step 2: Re ~ 2700 gives Cd ~ 0.420.
  EXPECT_NEAR(morrison_cd(2700.0), 0.420, 0.001);
}

// The paper's Eq. 2 written literally, as an independent reference.
double paper_eq2(double re) {
  const double y = re / 2.63e5;
  return 24.0 / re + 2.6 * (re / 5.0) / (1.0 + std::pow(re / 5.0, 1.52)) +
         0.411 * std::pow(y, -7.94) / (1.0 + std::pow(y, -8.0)) +
         0.25 * (re / 1e6) / (1.0 + re / 1e6);
}

TEST(MorrisonCd, EqualsThePapersEquation2) {
  for (double re = 0.01; re < 2e6; re *= 1.37) {
    ASSERT_NEAR(morrison_cd(re), paper_eq2(re), 1e-12 * paper_eq2(re)) << "Re = " << re;
  }
}

TEST(FlightModel, JacobianAtRestIsStokesDrag) {
  // As |v| -> 0 Morrison's drag becomes Stokes drag a = -(rho A / 2m)(24 nu / D) v.
  using Dual = Eigen::AutoDiffScalar<Eigen::Matrix<double, 3, 1>>;
  const FlightModel model;
  Eigen::Matrix<Dual, 3, 1> v;
  for (int i = 0; i < 3; ++i) v[i] = Dual(0.0, 3, i);
  const Eigen::Matrix<Dual, 3, 1> a = model.acceleration(v);
  const double stokes = model.drag_area_factor() * 24.0 * 1.48e-5 / 0.04;
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(a[i].derivatives()[i], -stokes, 1e-12 * stokes);
  }
  const double h = 1e-9;  // finite difference at rest agrees
  EXPECT_NEAR(model.acceleration(Eigen::Vector3d(h, 0, 0)).x() / h, -stokes, 1e-3 * stokes);
}

TEST(FlightModel, TabulatedMorrisonDragMatchesEquation2) {
  // The double path reads a table between 1 and 64 m/s; the templated path does not.
  using Dual = Eigen::AutoDiffScalar<Eigen::Matrix<double, 1, 1>>;
  const FlightModel model;
  double worst = 0.0;
  for (double speed = 0.01; speed < 100.0; speed += 0.0007) {
    const double tabulated = model.drag_times_speed(speed * speed);
    const double exact = model.drag_times_speed(Dual(speed * speed)).value();
    worst = std::max(worst, std::abs(tabulated / exact - 1.0));
    // Against the paper's formula: k |v| = rho A Cd |v| / (2 m).
    ASSERT_NEAR(tabulated,
                model.drag_area_factor() * paper_eq2(model.reynolds_per_speed() * speed) * speed,
                4e-10 * tabulated)
        << "speed " << speed;
  }
  EXPECT_LT(worst, 4e-10);
}

TEST(MorrisonCd, IsPositiveAndContinuousFromRe1To1e6) {
  double previous = morrison_cd(1.0);
  const int samples = 200000;
  const double log_step = std::log(1e6) / samples;
  for (int i = 1; i <= samples; ++i) {
    const double re = std::exp(i * log_step);
    const double cd = morrison_cd(re);
    ASSERT_GT(cd, 0.0) << "Re = " << re;
    ASSERT_TRUE(std::isfinite(cd)) << "Re = " << re;
    // A jump would show as a relative change much larger than the step (6.9e-5 in log Re).
    ASSERT_LT(std::abs(cd - previous) / previous, 1e-3) << "Re = " << re;
    previous = cd;
  }
}

TEST(MorrisonCd, StokesFormIsFiniteAtZeroAndAgreesElsewhere) {
  EXPECT_DOUBLE_EQ(morrison_cd_times_re(0.0), 1.0);
  for (double re : {0.5, 10.0, 2700.0, 3e5}) {
    EXPECT_NEAR(morrison_cd_times_re(re) * 24.0 / re, morrison_cd(re), 1e-12 * morrison_cd(re));
  }
  // Stokes limit: Cd -> 24 / Re.
  EXPECT_NEAR(morrison_cd(1e-4) * 1e-4 / 24.0, 1.0, 1e-3);
}

TEST(DragModel, ParsesTheCommandLineForms) {
  EXPECT_EQ(DragModel::parse("morrison").kind, DragModel::Kind::kMorrison);
  const DragModel cd = DragModel::parse("cd=0.5");
  EXPECT_EQ(cd.kind, DragModel::Kind::kConstantCd);
  EXPECT_DOUBLE_EQ(cd.cd, 0.5);
  const DragModel k = DragModel::parse("k=0.15");
  EXPECT_EQ(k.kind, DragModel::Kind::kDirectK);
  EXPECT_DOUBLE_EQ(k.k_per_m, 0.15);
  EXPECT_THROW(DragModel::parse("stokes"), Error);
  EXPECT_THROW(DragModel::parse("cd=abc"), Error);
  EXPECT_THROW(DragModel::parse("k=-1"), Error);
  EXPECT_THROW(DragModel::parse("k=nan"), Error);
}

TEST(FlightModel, RejectsNonPhysicalParametersAtConstruction) {
  FlightModel::Options options;
  options.ball.mass_kg = 0.0;
  EXPECT_THROW(FlightModel{options}, Error);
  options = {};
  options.ball.diameter_m = -0.04;
  EXPECT_THROW(FlightModel{options}, Error);
  options = {};
  options.air.kinematic_viscosity_m2_s = 0.0;
  EXPECT_THROW(FlightModel{options}, Error);
  options = {};
  options.air.gravity_m_s2 = std::nan("");
  EXPECT_THROW(FlightModel{options}, Error);
  try {
    options = {};
    options.ball.mass_kg = -1.0;
    FlightModel model(options);
    FAIL() << "expected intercept::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("mass_kg"), std::string::npos) << e.what();
  }
}

TEST(FlightModel, DragParameterFollowsItsDefinition) {
  // k = rho Cd A / (2 m) for the paper's ball: A = pi 0.02^2, m = 2.7 g.
  const double area = M_PI * 0.02 * 0.02;
  const double expected_factor = 1.225 * area / (2.0 * 0.0027);
  FlightModel::Options options;
  options.drag = DragModel::constant_cd(0.5);
  EXPECT_NEAR(FlightModel(options).drag_parameter(10.0), 0.5 * expected_factor, 1e-12);
  const FlightModel morrison;
  const double speed = 2700.0 * 1.48e-5 / 0.04;  // Re = 2700
  EXPECT_NEAR(morrison.drag_parameter(speed), expected_factor * morrison_cd(2700.0), 1e-12);
  // The real-ball range of NOTES: Cd 0.47..0.51 gives k of about 0.14..0.15 1/m.
  EXPECT_NEAR(0.49 * expected_factor, 0.14, 0.01);
}

TEST(FlightModel, AccelerationIsGravityMinusDragAlongVelocityPlusMagnus) {
  FlightModel::Options options;
  options.drag = DragModel::direct_k(0.15);
  const FlightModel model(options);
  const Eigen::Vector3d v(3.0, -4.0, 0.0);  // |v| = 5
  const Eigen::Vector3d spin(0.0, 0.0, 100.0);
  const Eigen::Vector3d a = model.acceleration(v, spin);
  const Eigen::Vector3d expected =
      Eigen::Vector3d(0, 0, -9.81) - 0.15 * 5.0 * v + model.magnus_coefficient() * spin.cross(v);
  EXPECT_VEC_NEAR(a, expected, 1e-12);
  // c_M = rho A r / (2 m) for C_M = 1.
  EXPECT_NEAR(model.magnus_coefficient(), 1.225 * M_PI * 0.0004 * 0.02 / 0.0054, 1e-15);
  // acceleration_with_k with the same k agrees.
  EXPECT_VEC_NEAR(model.acceleration_with_k(v, 0.15, spin), a, 1e-12);
  // Drag opposes the velocity in every octant (the paper's angle form does not).
  for (const Eigen::Vector3d& dir : {Eigen::Vector3d(-1, 2, 3), Eigen::Vector3d(1, -2, -3)}) {
    const Eigen::Vector3d drag = model.acceleration(dir) - Eigen::Vector3d(0, 0, -9.81);
    EXPECT_NEAR(drag.normalized().dot(dir.normalized()), -1.0, 1e-12);
  }
  // Zero velocity: gravity only, finite.
  EXPECT_VEC_NEAR(FlightModel().acceleration(Eigen::Vector3d::Zero().eval()),
                  Eigen::Vector3d(0, 0, -9.81), 1e-15);
}

// Property test over random states: the automatic Jacobian of a(v, w) (the
// template path estimators use) matches central finite differences.
TEST(FlightModel, TemplatedJacobianMatchesFiniteDifferences) {
  using Dual = Eigen::AutoDiffScalar<Eigen::Matrix<double, 6, 1>>;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> speed(-25.0, 25.0), spin(-300.0, 300.0);
  for (const DragModel drag : {DragModel::morrison(), DragModel::constant_cd(0.5)}) {
    FlightModel::Options options;
    options.drag = drag;
    const FlightModel model(options);
    for (int trial = 0; trial < 200; ++trial) {
      Eigen::Vector3d v(speed(rng), speed(rng), speed(rng));
      if (trial == 0) v = Eigen::Vector3d(1e-3, 0, 0);  // tiny state
      const Eigen::Vector3d w(spin(rng), spin(rng), spin(rng));
      Eigen::Matrix<Dual, 3, 1> vd, wd;
      for (int i = 0; i < 3; ++i) {
        vd[i] = Dual(v[i], 6, i);
        wd[i] = Dual(w[i], 6, 3 + i);
      }
      const Eigen::Matrix<Dual, 3, 1> ad = model.acceleration(vd, wd);
      Eigen::Matrix<double, 3, 6> J_a_vw;
      for (int i = 0; i < 3; ++i) J_a_vw.row(i) = ad[i].derivatives().transpose();
      Eigen::Matrix<double, 3, 6> numeric;
      for (int j = 0; j < 6; ++j) {
        const double h = 1e-6 * std::max(1.0, j < 3 ? std::abs(v[j]) : std::abs(w[j - 3]));
        Eigen::Vector3d vp = v, vm = v, wp = w, wm = w;
        if (j < 3) {
          vp[j] += h;
          vm[j] -= h;
        } else {
          wp[j - 3] += h;
          wm[j - 3] -= h;
        }
        numeric.col(j) = (model.acceleration(vp, wp) - model.acceleration(vm, wm)) / (2 * h);
      }
      ASSERT_LT((J_a_vw - numeric).cwiseAbs().maxCoeff(), 1e-6 * (1.0 + numeric.norm()))
          << "v = " << v.transpose() << "\nJ =\n"
          << J_a_vw << "\nnumeric =\n"
          << numeric;
      // Values of the dual path (Eq. 2 evaluated directly) equal the double path
      // (tabulated between 1 and 64 m/s) to the table's accuracy.
      const Eigen::Vector3d a = model.acceleration(v, w);
      for (int i = 0; i < 3; ++i) ASSERT_NEAR(ad[i].value(), a[i], 1e-9 * a.norm());
    }
  }
}

}  // namespace
}  // namespace intercept::prediction
