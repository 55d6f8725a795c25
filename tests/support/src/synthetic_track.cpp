#include "intercept/testing/synthetic_track.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "intercept/estimation/track.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/prediction/integrator.hpp"

namespace intercept::testing {
namespace {

// Truth at the sample times i * period under white acceleration noise of PSD
// q: rk4 steps of at most truth_dt_s (the last one before a sample shortened
// to land on it), each followed by the exact Brownian increments of the step.
std::vector<prediction::PathPoint> noisy_truth(const SyntheticTrackOptions& options, int samples,
                                               double period) {
  const prediction::FlightModel model(options.truth);
  const auto accel = [&](const Eigen::Vector3d& v) {
    return model.acceleration(v, options.spin_world);
  };
  std::mt19937 rng(options.seed ^ 0x9e3779b9u);
  std::normal_distribution<double> unit(0.0, 1.0);
  const double q = options.accel_noise_psd;
  Eigen::Vector3d p = options.p0_world;
  Eigen::Vector3d v = options.v0_world;
  double t = 0.0;
  std::vector<prediction::PathPoint> truth;
  truth.reserve(static_cast<std::size_t>(samples));
  for (int i = 0; i < samples; ++i) {
    const double t_sample = i * period;
    while (t_sample - t > 1e-12) {
      const double h = std::min(options.truth_dt_s, t_sample - t);
      prediction::rk4_step(p, v, h, accel);
      for (int axis = 0; axis < 3; ++axis) {
        const double dv = std::sqrt(q * h) * unit(rng);
        p(axis) += 0.5 * h * dv + std::sqrt(q * h * h * h / 12.0) * unit(rng);
        v(axis) += dv;
      }
      t += h;
    }
    t = t_sample;
    prediction::PathPoint point;
    point.t_s = t_sample;
    point.p_world = p;
    point.v_world = v;
    truth.push_back(point);
  }
  return truth;
}

}  // namespace

SyntheticTrack make_synthetic_track(const SyntheticTrackOptions& options) {
  if (options.accel_noise_psd > 0.0) {
    const double period = 1.0 / options.rate_hz;
    const auto samples = static_cast<int>(options.duration_s / period + 1e-9) + 1;
    std::mt19937 rng(options.seed);
    std::normal_distribution<double> noise(0.0, options.noise_sigma_m);
    SyntheticTrack track;
    track.truth = noisy_truth(options, samples, period);
    for (const prediction::PathPoint& truth : track.truth) {
      estimation::Measurement measurement;
      measurement.t_s = truth.t_s;
      measurement.p_world = truth.p_world + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      measurement.R = Eigen::Matrix3d::Identity() * options.noise_sigma_m * options.noise_sigma_m;
      track.measurements.push_back(measurement);
    }
    return track;
  }
  prediction::PredictorOptions predictor_options;
  predictor_options.integrator = prediction::IntegratorKind::kRk4;
  predictor_options.dt_s = options.truth_dt_s;
  predictor_options.stop = prediction::StopRule::horizon(options.duration_s);
  const prediction::Predictor predictor(prediction::FlightModel(options.truth), predictor_options);
  prediction::BallState start;
  start.p_world = options.p0_world;
  start.v_world = options.v0_world;
  start.spin_world = options.spin_world;
  const prediction::PredictedPath path = predictor.predict(start);

  std::mt19937 rng(options.seed);
  std::normal_distribution<double> noise(0.0, options.noise_sigma_m);
  SyntheticTrack track;
  const double period = 1.0 / options.rate_hz;
  const auto samples = static_cast<int>(options.duration_s / period + 1e-9) + 1;
  for (int i = 0; i < samples; ++i) {
    const prediction::PathPoint truth = path.at(i * period);
    estimation::Measurement measurement;
    measurement.t_s = truth.t_s;
    measurement.p_world = truth.p_world + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    measurement.R = Eigen::Matrix3d::Identity() * options.noise_sigma_m * options.noise_sigma_m;
    track.truth.push_back(truth);
    track.measurements.push_back(measurement);
  }
  return track;
}

void write_measurements(const std::string& path,
                        std::span<const estimation::Measurement> measurements) {
  estimation::Track track;
  track.source = path;
  for (const estimation::Measurement& m : measurements)
    track.samples.push_back({m.t_s, m.p_world, {}});
  estimation::write_track(path, track);
}

}  // namespace intercept::testing
