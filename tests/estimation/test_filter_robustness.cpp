// Issue 8, numerical robustness of the filters: a million random updates of
// every registered estimator that is a filter (Estimator::is_filter()), with
// measurement streams from plausible to absurd: ballistic flights with random
// noise and anisotropic, correlated R; positions anywhere within 1e6 m; R from
// 1e-12 to 1e6 m^2 with condition numbers up to 1e12; time steps from 1e-12 s to
// beyond the gap reset; repeated and backward times; NaN and inf; R that is not
// positive definite. Whatever the filter accepts or refuses, its estimate stays
// finite and its covariance symmetric positive definite (checked every 97th
// update and at the end).
//
// 1e6 updates per filter in an optimised build (~1-5 us each); 1e5 under the
// sanitizers or without optimisation, to keep each test within ~30 s there.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "intercept/estimation/estimator_registry.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define INTERCEPT_TEST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(undefined_behavior_sanitizer)
#define INTERCEPT_TEST_SANITIZED 1
#endif
#endif

namespace intercept::estimation {
namespace {

#if defined(INTERCEPT_TEST_SANITIZED) || !defined(__OPTIMIZE__)
constexpr long kUpdates = 100'000;
#else
constexpr long kUpdates = 1'000'000;
#endif
constexpr long kCheckEvery = 97;

// Random measurement streams in episodes of a few to a few thousand updates,
// each of one kind (fixed seed).
class RandomStream {
 public:
  explicit RandomStream(std::uint64_t seed) : rng_(seed) { new_flight(); }

  Measurement next() {
    if (left_ <= 0) {
      kind_ = static_cast<Kind>(pick(0, kKinds - 1));
      left_ = static_cast<int>(std::exp(uniform(std::log(3.0), std::log(3000.0))));
      if (kind_ == Kind::kFlight) new_flight();
    }
    --left_;
    Measurement m;
    switch (kind_) {
      case Kind::kFlight: {  // a ball with noise, 1 us to 50 ms apart
        advance(log_uniform(1e-6, 0.05));
        m.R = random_spd(log_uniform(1e-4, 0.05), 2.0);
        m.p_world = p_ + noise(m.R);
        break;
      }
      case Kind::kTinySteps: {  // the same flight at 1e-12 s to 1e-7 s steps
        advance(log_uniform(1e-12, 1e-7));
        m.R = random_spd(log_uniform(1e-4, 0.01), 1.0);
        m.p_world = p_ + noise(m.R);
        break;
      }
      case Kind::kAbsurd: {  // anywhere within 1e6 m, any R, steps up to past the gap reset
        t_ += log_uniform(1e-9, 0.4);
        m.p_world = Eigen::Vector3d::NullaryExpr([&] { return uniform(-1e6, 1e6); });
        m.R = random_spd(log_uniform(1e-6, 1e3), 12.0);
        break;
      }
      case Kind::kIllConditioned: {  // the flight, R with condition up to 1e12
        advance(log_uniform(1e-4, 0.02));
        m.R = random_spd(log_uniform(1e-3, 1.0), 12.0);
        m.p_world = p_ + noise(m.R);
        break;
      }
      case Kind::kBroken: {  // stale, duplicate, non-finite, R not positive definite
        advance(log_uniform(1e-4, 0.01));
        m.R = random_spd(0.002, 1.0);
        m.p_world = p_;
        switch (pick(0, 4)) {
          case 0:
            m.t_s = t_ - uniform(0.0, 0.1);  // backwards or a duplicate
            return m;
          case 1:
            m.p_world[pick(0, 2)] = std::numeric_limits<double>::quiet_NaN();
            break;
          case 2:
            m.R(pick(0, 2), pick(0, 2)) = std::numeric_limits<double>::infinity();
            break;
          case 3:
            m.R = -m.R;
            break;
          default:
            m.R(0, 1) = m.R(1, 0) = 10.0 * std::sqrt(m.R(0, 0) * m.R(1, 1));
            break;
        }
        break;
      }
    }
    m.t_s = t_;
    return m;
  }

 private:
  enum class Kind { kFlight, kTinySteps, kAbsurd, kIllConditioned, kBroken };
  static constexpr int kKinds = 5;

  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }
  double log_uniform(double a, double b) { return std::exp(uniform(std::log(a), std::log(b))); }
  int pick(int a, int b) { return std::uniform_int_distribution<int>(a, b)(rng_); }

  void new_flight() {
    p_ = Eigen::Vector3d(uniform(-5, 5), uniform(-5, 5), uniform(0.5, 3));
    v_ = Eigen::Vector3d(uniform(-15, 15), uniform(-15, 15), uniform(-5, 15));
  }
  void advance(double dt) {
    const Eigen::Vector3d g(0, 0, -9.81);
    p_ += v_ * dt + 0.5 * g * dt * dt;
    v_ += g * dt;
    t_ += dt;
    if (p_.z() < -50.0 || v_.norm() > 200.0) new_flight();
  }
  // sigma^2 Q diag(10^-u) Q^T, u in [0, decades]: a random rotation and spread.
  Eigen::Matrix3d random_spd(double sigma, double decades) {
    const Eigen::Matrix3d Q =
        Eigen::Quaterniond(Eigen::Vector4d::NullaryExpr([&] { return uniform(-1, 1); }))
            .normalized()
            .toRotationMatrix();
    Eigen::Vector3d lambda;
    for (int i = 0; i < 3; ++i) lambda[i] = sigma * sigma * std::pow(10.0, -uniform(0, decades));
    const Eigen::Matrix3d R = Q * lambda.asDiagonal() * Q.transpose();
    return 0.5 * (R + R.transpose());
  }
  Eigen::Vector3d noise(const Eigen::Matrix3d& R) {
    std::normal_distribution<double> n(0.0, 1.0);
    const Eigen::Vector3d z(n(rng_), n(rng_), n(rng_));
    const Eigen::LLT<Eigen::Matrix3d> llt(R);
    return llt.info() == Eigen::Success ? Eigen::Vector3d(llt.matrixL() * z)
                                        : Eigen::Vector3d::Zero();
  }

  std::mt19937_64 rng_;
  double t_ = 0.0;
  Eigen::Vector3d p_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_ = Eigen::Vector3d::Zero();
  Kind kind_ = Kind::kFlight;
  int left_ = 0;
};

// Finite, symmetric to rounding, and positive definite: the Cholesky factor of
// the correlation matrix D^-1/2 P D^-1/2 exists (a test of definiteness that
// does not depend on the scale of the variances, which range over decades).
::testing::AssertionResult symmetric_positive_definite(const Eigen::MatrixXd& P) {
  if (P.size() == 0) return ::testing::AssertionFailure() << "empty covariance";
  if (!P.allFinite()) return ::testing::AssertionFailure() << "not finite\n" << P;
  const double scale = P.cwiseAbs().maxCoeff();
  const double asymmetry = (P - P.transpose()).cwiseAbs().maxCoeff();
  if (asymmetry > 1e-12 * scale) {
    return ::testing::AssertionFailure() << "asymmetric by " << asymmetry << "\n" << P;
  }
  if (!(P.diagonal().array() > 0.0).all()) {
    return ::testing::AssertionFailure() << "diagonal not positive\n" << P;
  }
  const Eigen::VectorXd d = P.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd C = d.asDiagonal() * P * d.asDiagonal();
  const Eigen::LLT<Eigen::MatrixXd> llt(0.5 * (C + C.transpose()));
  if (llt.info() != Eigen::Success) {
    return ::testing::AssertionFailure() << "not positive definite\n" << P;
  }
  return ::testing::AssertionSuccess();
}

// FNV-1a: a seed per name, the same on every platform.
std::uint64_t seed_of(const std::string& name) {
  std::uint64_t h = 1469598103934665603ull;
  for (const char c : name) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  return h;
}

std::string test_name(const ::testing::TestParamInfo<std::string>& param_info) {
  std::string name = param_info.param;
  for (char& c : name) {
    if (c == '-') c = '_';
  }
  return name;
}

TEST(FilterProperty, TheKalmanTypeEstimatorsAndOnlyThoseAreFilters) {
  // The robustness test below selects its subjects by is_filter(); this pins
  // the property on the estimators the project has now.
  for (const char* name :
       {"ekf-ballistic", "ekf-drag", "ekf-drag-k", "ekf-drag-magnus", "ukf-drag"}) {
    EXPECT_TRUE(make_estimator(name)->is_filter()) << name;
  }
  for (const char* name : {"paper-queue", "ceres-drag", "ceres-drag-magnus", "smoother"}) {
    EXPECT_FALSE(make_estimator(name)->is_filter()) << name;
  }
}

class FilterRobustness : public ::testing::TestWithParam<std::string> {};

TEST_P(FilterRobustness, RandomStreamsKeepTheCovarianceSymmetricPositiveDefinite) {
  const auto filter = make_estimator(GetParam());
  // GIVEN a random stream, plausible to absurd (fixed seed per name)
  RandomStream stream(seed_of(GetParam()));
  std::map<UpdateStatus, long> statuses;
  long checks = 0;
  // WHEN the filter takes kUpdates of its measurements
  for (long i = 0; i < kUpdates; ++i) {
    const UpdateResult result = filter->update(stream.next());
    ++statuses[result.status];
    if (i % kCheckEvery != 0 && i + 1 != kUpdates) continue;
    // THEN whenever it has an estimate, the estimate is finite and its
    // covariance symmetric positive definite
    const std::optional<Estimate> estimate = filter->estimate();
    if (!estimate) continue;
    ++checks;
    ASSERT_TRUE(std::isfinite(estimate->t_s) && estimate->p_world.allFinite() &&
                estimate->v_world.allFinite())
        << "update " << i;
    if (estimate->drag_k) {
      ASSERT_TRUE(std::isfinite(*estimate->drag_k) && *estimate->drag_k >= 0.0) << "update " << i;
    }
    ASSERT_TRUE(symmetric_positive_definite(estimate->covariance)) << "update " << i;
  }
  // AND the stream exercised acceptance and every kind of refusal
  EXPECT_GT(checks, kUpdates / kCheckEvery / 2);
  EXPECT_GT(statuses[UpdateStatus::kAccepted], kUpdates / 10);
  EXPECT_GT(statuses[UpdateStatus::kReset], 10);
  EXPECT_GT(statuses[UpdateStatus::kStale], 10);
  EXPECT_GT(statuses[UpdateStatus::kNotFinite], 10);
  EXPECT_GT(statuses[UpdateStatus::kOutlier], 10);
  std::cout << "[ measured ] " << GetParam() << ": " << kUpdates << " updates, " << checks
            << " covariance checks;";
  for (const auto& [status, count] : statuses)
    std::cout << " " << to_string(status) << " " << count;
  std::cout << "\n";
}

// Every registered estimator that says it is a filter.
std::vector<std::string> filter_names() {
  std::vector<std::string> names;
  for (const std::string& name : estimator_names()) {
    if (make_estimator(name)->is_filter()) names.push_back(name);
  }
  return names;
}

INSTANTIATE_TEST_SUITE_P(AllFilters, FilterRobustness, ::testing::ValuesIn(filter_names()),
                         test_name);

}  // namespace
}  // namespace intercept::estimation
