#include "intercept/estimation/segmentation.hpp"

#include <ceres/jet.h>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <sstream>
#include <utility>

#include "intercept/prediction/error.hpp"
#include "intercept/prediction/integrator.hpp"

namespace intercept::estimation {
namespace {

constexpr int kParams = 9;  // p (3), v (3), acceleration bias b (3)
using Jet = ceres::Jet<double, kParams>;
using Vector9 = Eigen::Matrix<double, kParams, 1>;
using Matrix9 = Eigen::Matrix<double, kParams, kParams>;
using Matrix39 = Eigen::Matrix<double, 3, kParams>;
template <typename T>
using V3 = Eigen::Matrix<T, 3, 1>;

// Upper 99.9% quantile of chi-square with `dof` degrees of freedom (Wilson-Hilferty).
double chi_square_999(int dof) {
  constexpr double kZ = 3.090232306;  // standard normal 99.9% quantile
  const double k = static_cast<double>(dof);
  const double c = 2.0 / (9.0 * k);
  const double base = 1.0 - c + kZ * std::sqrt(c);
  return k * base * base * base;
}

struct Observation {
  double t_s = 0.0;
  Eigen::Vector3d z = Eigen::Vector3d::Zero();
  Eigen::Vector3d variance = Eigen::Vector3d::Ones();  // noise + model allowance [m^2]
};

// The reference model of one window: state at t_ref, Gauss-Newton fit.
class WindowFit {
 public:
  WindowFit(const prediction::FlightModel& model, double max_step_s, int max_steps,
            double bias_prior_sigma)
      : model_(model),
        max_step_s_(max_step_s),
        max_steps_(max_steps),
        bias_prior_information_(1.0 / (bias_prior_sigma * bias_prior_sigma)) {}

  // Starts from two observations' finite difference (first and last).
  void initialise(const std::vector<Observation>& window) {
    const Observation& first = window.front();
    const Observation& last = window.back();
    const double dt = last.t_s - first.t_s;
    theta_.setZero();
    theta_.head<3>() = last.z;
    theta_.segment<3>(3) = (last.z - first.z) / dt;
    // The chord slope is the velocity at mid-interval; move it to the end under gravity.
    theta_(5) -= model_.gravity() * 0.5 * dt;
    t_ref_ = last.t_s;
  }

  // Moves the reference time to t (state propagated; bias kept).
  void shift_to(double t_s) {
    V3<double> p = theta_.head<3>();
    V3<double> v = theta_.segment<3>(3);
    const V3<double> b = theta_.tail<3>();
    propagate(p, v, b, t_ref_, t_s);
    theta_.head<3>() = p;
    theta_.segment<3>(3) = v;
    t_ref_ = t_s;
  }

  // Gauss-Newton; returns the chi-square of the observations at the solution.
  double fit(const std::vector<Observation>& window, int iterations) {
    double chi2 = 0.0;
    for (int iteration = 0; iteration <= iterations; ++iteration) {
      Matrix9 H = Matrix9::Zero();
      Vector9 g = Vector9::Zero();
      chi2 = 0.0;
      for_each_prediction(window, [&](std::size_t i, const V3<Jet>& h) {
        const Observation& o = window[i];
        for (int a = 0; a < 3; ++a) {
          const double r = o.z[a] - h[a].a;
          const double w = 1.0 / o.variance[a];
          H.noalias() += w * h[a].v * h[a].v.transpose();
          g.noalias() += (w * r) * h[a].v;
          chi2 += w * r * r;
        }
      });
      for (int a = 6; a < kParams; ++a) {
        H(a, a) += bias_prior_information_;
        g(a) -= bias_prior_information_ * theta_(a);
      }
      information_ = H;
      if (iteration == iterations) break;
      const Vector9 step = H.ldlt().solve(g);
      if (!step.allFinite()) break;
      theta_ += step;
      if (step.head<6>().norm() < 1e-9) {
        iterations = iteration + 1;  // one more pass for H and chi2 at the solution
      }
    }
    ldlt_.compute(information_);
    return chi2;
  }

  // Predicted position at t and its covariance J P J^T (P = H^-1, by solving).
  void predict(double t_s, Eigen::Vector3d& mean, Eigen::Matrix3d& covariance) const {
    V3<Jet> p, v, b;
    seed(p, v, b);
    propagate(p, v, b, t_ref_, t_s);
    Matrix39 J;
    for (int a = 0; a < 3; ++a) {
      mean[a] = p[a].a;
      J.row(a) = p[a].v.transpose();
    }
    const Eigen::Matrix<double, kParams, 3> X = ldlt_.solve(J.transpose());
    covariance = J * X;
  }

  double t_ref() const { return t_ref_; }

 private:
  void seed(V3<Jet>& p, V3<Jet>& v, V3<Jet>& b) const {
    for (int a = 0; a < 3; ++a) {
      p[a] = Jet(theta_(a), a);
      v[a] = Jet(theta_(3 + a), 3 + a);
      b[a] = Jet(theta_(6 + a), 6 + a);
    }
  }

  template <typename T>
  void propagate(V3<T>& p, V3<T>& v, const V3<T>& b, double t_from, double t_to) const {
    const double span = t_to - t_from;
    if (span == 0.0) return;
    // The count is capped in double before the conversion (a span of 1e12 s would overflow int).
    const int steps = static_cast<int>(
        std::clamp(std::ceil(std::abs(span) / max_step_s_), 1.0, static_cast<double>(max_steps_)));
    const double h = span / steps;
    const auto accel = [&](const V3<T>& velocity) -> V3<T> {
      return model_.acceleration(velocity) + b;
    };
    for (int s = 0; s < steps; ++s) prediction::rk4_step(p, v, h, accel);
  }

  // Calls f(i, h_i) with the Jet prediction of every observation, integrating
  // outwards from t_ref (backwards to older samples, forwards to newer ones).
  template <typename F>
  void for_each_prediction(const std::vector<Observation>& window, const F& f) const {
    V3<Jet> p0, v0, b;
    seed(p0, v0, b);
    const auto split = std::upper_bound(window.begin(), window.end(), t_ref_,
                                        [](double t, const Observation& o) { return t < o.t_s; });
    const auto first_newer = static_cast<std::size_t>(split - window.begin());
    V3<Jet> p = p0, v = v0;
    double t = t_ref_;
    for (std::size_t k = first_newer; k-- > 0;) {
      propagate(p, v, b, t, window[k].t_s);
      t = window[k].t_s;
      f(k, p);
    }
    p = p0;
    v = v0;
    t = t_ref_;
    for (std::size_t k = first_newer; k < window.size(); ++k) {
      propagate(p, v, b, t, window[k].t_s);
      t = window[k].t_s;
      f(k, p);
    }
  }

  const prediction::FlightModel& model_;
  double max_step_s_;
  int max_steps_;
  double bias_prior_information_;
  Vector9 theta_ = Vector9::Zero();
  double t_ref_ = 0.0;
  Matrix9 information_ = Matrix9::Identity();
  Eigen::LDLT<Matrix9> ldlt_;
};

// d2 = r^T S^-1 r; o.variance holds noise plus model allowance, the fit adds J P J^T.
double normalised_residual(const WindowFit& fit, const Observation& o) {
  Eigen::Vector3d mean;
  Eigen::Matrix3d covariance;
  fit.predict(o.t_s, mean, covariance);
  const Eigen::Matrix3d S = covariance + Eigen::Matrix3d(o.variance.asDiagonal());
  const Eigen::Vector3d r = o.z - mean;
  const double d2 = r.dot(S.ldlt().solve(r));
  return std::isfinite(d2) ? d2 : std::numeric_limits<double>::infinity();
}

class Segmenter {
 public:
  // `noise`: the per-axis sigma of samples without their own (noise_sigma_m).
  Segmenter(const Track& track, const SegmentationOptions& options, const Eigen::Vector3d& noise)
      : track_(track), options_(options), model_(options.model) {
    const Eigen::Vector3d sigma = noise;
    const double model2 = options.model_sigma_m * options.model_sigma_m;
    observations_.resize(track.size());
    for (std::size_t i = 0; i < track.size(); ++i) {
      const TrackSample& s = track.samples[i];
      const Eigen::Vector3d sample_sigma = s.sigma_m ? *s.sigma_m : sigma;
      observations_[i] = {s.t_s, s.p_world,
                          sample_sigma.cwiseAbs2() + Eigen::Vector3d::Constant(model2)};
    }
  }

  std::vector<FlightSegment> run() {
    std::vector<FlightSegment> segments;
    std::size_t i = 0;
    while (i < track_.size()) {
      FlightSegment segment;
      i = run_segment(i, segment);
      if (segment.end > segment.begin &&
          segment.sample_count() >= static_cast<std::size_t>(options_.min_segment_samples)) {
        segments.push_back(std::move(segment));
      }
    }
    return segments;
  }

 private:
  bool gap_before(std::size_t j) const {
    return j > 0 && track_.samples[j].t_s - track_.samples[j - 1].t_s > options_.max_gap_s;
  }

  // First index >= start whose min_fit_samples samples form a consistent
  // window without a gap; the fit is left in `fit`. Returns size() if none.
  std::size_t find_start(std::size_t start, WindowFit& fit, std::vector<Observation>& window) {
    const auto m = static_cast<std::size_t>(options_.min_fit_samples);
    const double threshold = chi_square_999(3 * options_.min_fit_samples - 6);
    while (start + m <= track_.size()) {
      std::size_t gap = 0;
      for (std::size_t k = start + 1; k < start + m; ++k) {
        if (gap_before(k)) gap = k;
      }
      if (gap != 0) {
        start = gap;
        continue;
      }
      window.assign(observations_.begin() + static_cast<std::ptrdiff_t>(start),
                    observations_.begin() + static_cast<std::ptrdiff_t>(start + m));
      fit.initialise(window);
      const double chi2 = fit.fit(window, 5);
      if (chi2 <= threshold) return start;
      ++start;
    }
    return track_.size();
  }

  // Grows one segment from `start`; returns where the next one may start.
  std::size_t run_segment(std::size_t start, FlightSegment& segment) {
    WindowFit fit(model_, options_.max_step_s, options_.max_propagation_steps,
                  options_.accel_bias_prior_sigma);
    std::vector<Observation> window;
    const std::size_t begin = find_start(start, fit, window);
    if (begin >= track_.size()) return track_.size();
    const auto m = static_cast<std::size_t>(options_.min_fit_samples);
    std::deque<std::size_t> window_indices;
    for (std::size_t k = begin; k < begin + m; ++k) window_indices.push_back(k);
    std::vector<std::size_t> accepted(window_indices.begin(), window_indices.end());
    std::vector<std::size_t> outliers;
    std::vector<std::pair<std::size_t, double>> pending;  // failing samples and their d2
    segment.begin = begin;
    segment.end_reason = SegmentEnd::kTrackEnd;
    std::size_t next_start = track_.size();

    for (std::size_t j = begin + m; j < track_.size(); ++j) {
      if (gap_before(j)) {
        segment.end_reason = SegmentEnd::kGap;
        next_start = j;
        break;
      }
      const double d2 = normalised_residual(fit, observations_[j]);
      if (d2 <= options_.gate_chi2) {
        // A pass after fewer than confirm_samples failures: the failures were
        // noise (kept) or isolated outliers (left out).
        for (const auto& [k, d2_k] : pending) {
          if (d2_k > options_.outlier_chi2) {
            outliers.push_back(k);
          } else {
            accepted.push_back(k);
            window_indices.push_back(k);
          }
        }
        pending.clear();
        accepted.push_back(j);
        window_indices.push_back(j);
        const double t_oldest_kept = observations_[j].t_s - options_.window_s;
        const auto max_window = std::max(m, static_cast<std::size_t>(options_.max_window_samples));
        while (window_indices.size() > m &&
               (observations_[window_indices.front()].t_s < t_oldest_kept ||
                window_indices.size() > max_window)) {
          window_indices.pop_front();
        }
        window.clear();
        for (std::size_t k : window_indices) window.push_back(observations_[k]);
        fit.shift_to(observations_[j].t_s);
        fit.fit(window, 2);
        continue;
      }
      pending.emplace_back(j, d2);
      if (pending.size() >= static_cast<std::size_t>(options_.confirm_samples)) {
        segment.end_reason = SegmentEnd::kImpact;
        next_start = refine_cut(pending.front().first, fit, accepted, begin);
        break;
      }
    }
    // Pending failures at the end of the track or before a gap belong to no segment.
    while (!accepted.empty() && !outliers.empty() && outliers.back() > accepted.back()) {
      outliers.pop_back();
    }
    segment.end = accepted.back() + 1;
    segment.outliers = std::move(outliers);
    segment.t_start_s = track_.samples[segment.begin].t_s;
    segment.t_end_s = track_.samples[accepted.back()].t_s;
    return next_start;
  }

  // The impact was confirmed at `cut`. Moves up to max_refine_samples of the
  // segment's last accepted samples to the next segment while the next
  // segment's initial fit explains them better than the current fit.
  std::size_t refine_cut(std::size_t cut, const WindowFit& old_fit,
                         std::vector<std::size_t>& accepted, std::size_t begin) {
    WindowFit next_fit(model_, options_.max_step_s, options_.max_propagation_steps,
                       options_.accel_bias_prior_sigma);
    std::vector<Observation> next_window;
    if (find_start(cut, next_fit, next_window) != cut) return cut;
    const auto m = static_cast<std::size_t>(options_.min_fit_samples);
    for (int r = 0; r < options_.max_refine_samples; ++r) {
      if (accepted.size() <= m || accepted.back() <= begin) break;
      const std::size_t k = accepted.back();
      if (k + 1 != cut) break;  // only contiguous samples move (no outlier in between)
      const double d2_next = normalised_residual(next_fit, observations_[k]);
      const double d2_old = normalised_residual(old_fit, observations_[k]);
      if (!(d2_next < d2_old)) break;
      accepted.pop_back();
      cut = k;
    }
    return cut;
  }

  const Track& track_;
  const SegmentationOptions& options_;
  prediction::FlightModel model_;
  std::vector<Observation> observations_;
};

// The sigma of samples without sx, sy, sz: noise_sigma_m, or estimated from the track.
Eigen::Vector3d default_noise(const Track& track, const SegmentationOptions& options) {
  Eigen::Vector3d sigma = Eigen::Vector3d::Constant(options.noise_sigma_m);
  if (!(options.noise_sigma_m > 0.0) && !track.has_sigma()) {
    sigma = estimate_noise_sigma(track, options.max_gap_s);
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(sigma[a])) sigma[a] = 2e-3;  // too few samples to estimate
      sigma[a] = std::max(sigma[a], options.min_noise_sigma_m);
    }
  }
  return sigma;
}

template <typename V>
void require(bool ok, const char* field, const char* rule, V value) {
  if (!ok) {
    std::ostringstream msg;
    msg << "segmentation: " << field << " must be " << rule << ", got " << value;
    throw Error(msg.str());
  }
}

bool positive(double x) { return std::isfinite(x) && x > 0.0; }
bool non_negative(double x) { return std::isfinite(x) && x >= 0.0; }

}  // namespace

void SegmentationOptions::validate() const {
  model.validate();
  require(positive(max_gap_s), "max_gap_s", "> 0", max_gap_s);
  require(non_negative(noise_sigma_m), "noise_sigma_m", ">= 0", noise_sigma_m);
  require(non_negative(min_noise_sigma_m), "min_noise_sigma_m", ">= 0", min_noise_sigma_m);
  require(non_negative(model_sigma_m), "model_sigma_m", ">= 0", model_sigma_m);
  require(positive(window_s), "window_s", "> 0", window_s);
  require(min_fit_samples >= 4, "min_fit_samples", ">= 4", min_fit_samples);
  require(positive(gate_chi2), "gate_chi2", "> 0", gate_chi2);
  require(std::isfinite(outlier_chi2) && outlier_chi2 >= gate_chi2, "outlier_chi2", ">= gate_chi2",
          outlier_chi2);
  require(confirm_samples >= 1, "confirm_samples", ">= 1", confirm_samples);
  require(min_segment_samples >= min_fit_samples, "min_segment_samples", ">= min_fit_samples",
          min_segment_samples);
  require(positive(accel_bias_prior_sigma), "accel_bias_prior_sigma", "> 0",
          accel_bias_prior_sigma);
  require(max_refine_samples >= 0, "max_refine_samples", ">= 0", max_refine_samples);
  require(positive(max_step_s), "max_step_s", "> 0", max_step_s);
  require(max_propagation_steps >= 1, "max_propagation_steps", ">= 1", max_propagation_steps);
  require(max_window_samples >= min_fit_samples, "max_window_samples", ">= min_fit_samples",
          max_window_samples);
  require(positive(min_median_period_s) && std::isfinite(max_median_period_s) &&
              max_median_period_s > min_median_period_s,
          "min_median_period_s, max_median_period_s", "0 < min < max (finite)",
          min_median_period_s);
  require(positive(max_p95_speed_m_s), "max_p95_speed_m_s", "> 0", max_p95_speed_m_s);
  if (!(noise_sigma_m > 0.0 || min_noise_sigma_m > 0.0 || model_sigma_m > 0.0)) {
    throw Error("segmentation: one of noise_sigma_m, min_noise_sigma_m, model_sigma_m must be > 0");
  }
}

const char* to_string(SegmentEnd end) {
  switch (end) {
    case SegmentEnd::kImpact:
      return "impact";
    case SegmentEnd::kGap:
      return "gap";
    case SegmentEnd::kTrackEnd:
      return "track-end";
    case SegmentEnd::kSampleCap:
      return "sample-cap";
  }
  return "?";
}

std::vector<std::size_t> FlightSegment::sample_indices() const {
  std::vector<std::size_t> indices;
  indices.reserve(sample_count());
  auto outlier = outliers.begin();
  for (std::size_t i = begin; i < end; ++i) {
    while (outlier != outliers.end() && *outlier < i) ++outlier;
    if (outlier != outliers.end() && *outlier == i) continue;
    indices.push_back(i);
  }
  return indices;
}

namespace {

// The power of 1000 that brings the median period nearest 10 ms.
double suggested_time_scale(double median_period_s) {
  const double exponent = std::round(std::log10(0.01 / median_period_s) / 3.0) * 3.0;
  return std::pow(10.0, exponent);
}

[[noreturn]] void fail_time_column(const Track& track, const std::string& what, double scale) {
  std::ostringstream msg;
  msg << (track.source.empty() ? std::string("track") : track.source) << ": " << what
      << ": is the time column in another unit? --time-scale S multiplies it";
  if (std::isfinite(scale) && scale > 0.0 && scale != 1.0) {
    msg << " (try --time-scale " << scale
        << (scale == 1e-9   ? " for nanoseconds"
            : scale == 1e-6 ? " for microseconds"
            : scale == 1e-3 ? " for milliseconds"
                            : "")
        << ")";
  }
  throw Error(msg.str());
}

}  // namespace

void check_time_column(const Track& track, const SegmentationOptions& options) {
  const std::size_t n = track.size();
  if (n < 2) return;
  std::vector<double> periods(n - 1);
  std::vector<double> speeds(n - 1);
  for (std::size_t i = 1; i < n; ++i) {
    const double dt = track.samples[i].t_s - track.samples[i - 1].t_s;
    periods[i - 1] = dt;
    speeds[i - 1] = (track.samples[i].p_world - track.samples[i - 1].p_world).norm() / dt;
  }
  const auto middle = periods.begin() + static_cast<std::ptrdiff_t>(periods.size() / 2);
  std::nth_element(periods.begin(), middle, periods.end());
  const double median = *middle;
  if (!(median >= options.min_median_period_s && median <= options.max_median_period_s)) {
    std::ostringstream what;
    what << "median sample period " << median << " s lies outside [" << options.min_median_period_s
         << ", " << options.max_median_period_s << "] s";
    fail_time_column(track, what.str(), suggested_time_scale(median));
  }
  const auto p95 = speeds.begin() + static_cast<std::ptrdiff_t>(
                                        std::ceil(0.95 * static_cast<double>(speeds.size())) - 1);
  std::nth_element(speeds.begin(), p95, speeds.end());
  if (!(*p95 <= options.max_p95_speed_m_s)) {
    std::ostringstream what;
    what << "95th-percentile speed between consecutive samples " << *p95 << " m/s exceeds "
         << options.max_p95_speed_m_s << " m/s (median sample period " << median
         << " s; or are the positions not in metres?)";
    // A time scale of a power of 10 that brings that speed to <= 10 m/s.
    fail_time_column(track, what.str(), std::pow(10.0, std::ceil(std::log10(*p95 / 10.0))));
  }
}

std::vector<FlightSegment> segment_free_flights(const Track& track,
                                                const SegmentationOptions& options) {
  options.validate();
  track.validate();
  check_time_column(track, options);
  if (track.size() < static_cast<std::size_t>(options.min_fit_samples)) return {};
  return Segmenter(track, options, default_noise(track, options)).run();
}

void SegmentStreamOptions::validate(const SegmentationOptions& segmentation) const {
  const auto floor = std::max<std::size_t>(
      64, 8 * static_cast<std::size_t>(std::max(segmentation.min_segment_samples, 0)));
  if (max_block_samples < floor) {
    std::ostringstream msg;
    msg << "segmentation: max_block_samples must be >= " << floor << ", got " << max_block_samples;
    throw Error(msg.str());
  }
  // The re-scanned tail of a block must fit in its second half, so each block makes progress.
  const std::size_t tail =
      2 * static_cast<std::size_t>(std::max(segmentation.min_segment_samples, 0)) +
      static_cast<std::size_t>(std::max(segmentation.confirm_samples, 0)) +
      static_cast<std::size_t>(std::max(segmentation.max_refine_samples, 0));
  if (max_block_samples / 2 <= tail) {
    std::ostringstream msg;
    msg << "segmentation: max_block_samples must be > 2 x (2 min_segment_samples + confirm_samples"
        << " + max_refine_samples) = " << 2 * tail << ", got " << max_block_samples;
    throw Error(msg.str());
  }
}

SegmentStreamStats stream_free_flights(TrackReader& reader, const SegmentationOptions& options,
                                       const SegmentStreamOptions& stream,
                                       const SegmentBlockHandler& on_block) {
  options.validate();
  stream.validate(options);
  const std::size_t cap = stream.max_block_samples;
  const std::size_t half = cap / 2;
  // Samples re-scanned at the start of the next block when no segment is held
  // back: room for a segment that starts there and is too short to show yet.
  const std::size_t tail = 2 * static_cast<std::size_t>(options.min_segment_samples) +
                           static_cast<std::size_t>(options.confirm_samples) +
                           static_cast<std::size_t>(options.max_refine_samples);
  SegmentStreamStats stats;
  Track block;
  block.source = reader.source();
  block.samples.reserve(cap);
  std::optional<Eigen::Vector3d> noise;
  bool end_of_stream = false;
  // One sample read ahead, so a block that ends exactly with the stream is known to be the last.
  std::optional<TrackSample> ahead = reader.next();
  while (!end_of_stream) {
    while (block.samples.size() < cap && ahead) {
      block.samples.push_back(*ahead);
      ++stats.samples;
      ahead = reader.next();
    }
    end_of_stream = !ahead;
    if (block.samples.empty()) break;
    if (!noise) {
      check_time_column(block, options);  // the first block: the whole track up to cap samples
      noise = default_noise(block, options);
    }
    std::vector<FlightSegment> segments;
    if (block.size() >= static_cast<std::size_t>(options.min_fit_samples)) {
      segments = Segmenter(block, options, *noise).run();
    }
    ++stats.blocks;
    std::size_t keep_from = block.size();  // first sample of the next block
    if (!end_of_stream) {
      keep_from = cap - tail;
      if (!segments.empty()) {
        FlightSegment& last = segments.back();
        if (last.begin >= half) {
          keep_from = last.begin;  // held back: segmented again, whole, in the next block
          segments.pop_back();
        } else if (last.end_reason == SegmentEnd::kTrackEnd) {
          last.end_reason = SegmentEnd::kSampleCap;  // longer than half a block: split
          keep_from = last.end;
          ++stats.split_segments;
        } else {
          keep_from = std::max(last.end, cap - tail);
        }
      }
    }
    stats.segments += segments.size();
    on_block(block, segments);
    block.samples.erase(block.samples.begin(),
                        block.samples.begin() + static_cast<std::ptrdiff_t>(keep_from));
  }
  reader.require_rows();
  if (options.noise_sigma_m > 0.0 || !reader.has_sigma()) stats.noise_sigma_m = noise;
  return stats;
}

std::vector<Measurement> segment_measurements(const Track& track, const FlightSegment& segment,
                                              double default_sigma_m) {
  if (segment.end > track.size() || segment.begin > segment.end) {
    throw Error((track.source.empty() ? std::string("track") : track.source) +
                ": segment out of the track's range");
  }
  std::vector<Measurement> out;
  out.reserve(segment.sample_count());
  for (std::size_t i : segment.sample_indices())
    out.push_back(track.measurement(i, default_sigma_m));
  return out;
}

Eigen::Vector3d estimate_noise_sigma(const Track& track, double max_gap_s) {
  constexpr int kHalf = 3;
  std::vector<double> residuals[3];
  const auto& s = track.samples;
  for (std::size_t c = kHalf; c + kHalf < s.size(); ++c) {
    bool gap = false;
    for (std::size_t k = c - kHalf + 1; k <= c + kHalf; ++k) {
      if (s[k].t_s - s[k - 1].t_s > max_gap_s) gap = true;
    }
    if (gap) continue;
    Eigen::Matrix<double, 2 * kHalf + 1, 3> A;
    Eigen::Matrix<double, 2 * kHalf + 1, 3> Y;
    for (int r = 0; r < 2 * kHalf + 1; ++r) {
      const TrackSample& sample = s[c - kHalf + static_cast<std::size_t>(r)];
      const double dt = sample.t_s - s[c].t_s;
      A.row(r) << 1.0, dt, dt * dt;
      Y.row(r) = sample.p_world.transpose();
    }
    const Eigen::Matrix3d AtA = A.transpose() * A;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(AtA);
    const Eigen::Matrix3d coefficients = ldlt.solve(A.transpose() * Y);
    // The centre row of A is [1, 0, 0]: residual z_c - c0, leverage (AtA^-1)_00.
    const double leverage = ldlt.solve(Eigen::Vector3d::UnitX())(0);
    if (!(leverage < 1.0)) continue;
    const double scale = 1.0 / std::sqrt(1.0 - leverage);
    for (int a = 0; a < 3; ++a) {
      residuals[a].push_back(std::abs(s[c].p_world[a] - coefficients(0, a)) * scale);
    }
  }
  Eigen::Vector3d sigma = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  for (int a = 0; a < 3; ++a) {
    std::vector<double>& r = residuals[a];
    if (r.empty()) continue;
    const std::size_t mid = r.size() / 2;
    std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(mid), r.end());
    sigma[a] = 1.4826 * r[mid];
  }
  return sigma;
}

}  // namespace intercept::estimation
