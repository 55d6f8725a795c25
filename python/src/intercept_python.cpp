// intercept._core: the pybind11 extension under the `intercept` Python package
// (python/intercept/__init__.py is the API users call).
//
// Two kinds of binding:
// - run_cli(args): the command line itself (intercept::cli::run, tools/intercept)
//   with its stream output captured, for the commands whose `--json` document is
//   the Python result (list, fit, evaluate, compare, merge): one code path, so the
//   numbers are the CLI's by construction.
// - Library objects where NumPy arrays go in or out: the estimators (update,
//   update_many), predict (with the covariance tube), read_track, segment, detect.
//
// The GIL is released around every call into the library that does more than
// copy a few numbers. intercept::Error (bad input) becomes ValueError; any other
// std::exception becomes RuntimeError (pybind11's default translation).

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "cli_common.hpp"
#include "intercept/detection/colored_point.hpp"
#include "intercept/detection/detection.hpp"
#include "intercept/detection/detection_config.hpp"
#include "intercept/detection/detector.hpp"
#include "intercept/estimation/estimator_registry.hpp"
#include "intercept/estimation/flight_prior.hpp"
#include "intercept/estimation/segmentation.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/prediction/predictor.hpp"

namespace py = pybind11;

namespace intercept::python {
namespace {

using RowMatrixX3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// `value` as a C-contiguous float64 array of this shape (-1: any length);
/// intercept::Error (ValueError) naming `what` otherwise.
DoubleArray as_array(const py::handle& value, const std::vector<py::ssize_t>& shape,
                     const std::string& what) {
  DoubleArray a;
  try {
    a = py::cast<DoubleArray>(value);
  } catch (const py::cast_error&) {
    throw Error(what + ": expected an array of numbers");
  } catch (py::error_already_set& e) {  // NumPy's own conversion error
    const std::string message = e.what();
    e.restore();
    PyErr_Clear();
    throw Error(what + ": expected an array of numbers (" + message + ")");
  }
  if (!a) throw Error(what + ": expected an array of numbers");
  bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (std::size_t k = 0; ok && k < shape.size(); ++k) {
    ok = shape[k] < 0 || a.shape(static_cast<py::ssize_t>(k)) == shape[k];
  }
  if (!ok) {
    const auto text = [](const std::vector<py::ssize_t>& dims) {
      std::ostringstream out;
      out << "(";
      for (std::size_t k = 0; k < dims.size(); ++k) {
        if (k > 0) out << ", ";
        if (dims[k] < 0) {
          out << "N";
        } else {
          out << dims[k];
        }
      }
      out << (dims.size() == 1 ? ",)" : ")");
      return out.str();
    };
    throw Error(what + ": expected shape " + text(shape) + ", got " +
                text(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim())));
  }
  return a;
}

double to_double(const py::handle& value, const std::string& what) {
  try {
    return py::cast<double>(value);
  } catch (const py::cast_error&) {
    throw Error(what + ": expected a number");
  }
}

// ---------------------------------------------------------------------------
// The command line

/// `intercept ARGS...` with stdout and the error line captured: (exit code, out, err).
py::tuple run_cli(const std::vector<std::string>& args) {
  std::vector<const char*> argv = {"intercept"};
  for (const std::string& arg : args) argv.push_back(arg.c_str());
  std::ostringstream out;
  std::ostringstream err;
  int code = 1;
  {
    py::gil_scoped_release release;
    code = cli::run(static_cast<int>(argv.size()), argv.data(), out, err);
  }
  return py::make_tuple(code, out.str(), err.str());
}

// ---------------------------------------------------------------------------
// Estimators

/// The fields of EstimatorConfig users may set by name: make_estimator(name,
/// common={...}, kalman={...}, ...). Each setter converts and stores one value.
using Setter = std::function<void(estimation::EstimatorConfig&, const py::handle&)>;

template <typename T, typename Part>
Setter field(Part estimation::EstimatorConfig::*part, T Part::*member) {
  return [part, member](estimation::EstimatorConfig& c, const py::handle& v) {
    (c.*part).*member = v.cast<T>();
  };
}

const std::map<std::string, std::map<std::string, Setter>>& config_fields() {
  using C = estimation::EstimatorConfig;
  using Co = estimation::CommonOptions;
  using Q = estimation::PaperQueueOptions;
  using K = estimation::KalmanOptions;
  using W = estimation::WindowFitOptions;
  using S = estimation::SmootherOptions;
  static const std::map<std::string, std::map<std::string, Setter>> fields = {
      {"common",
       {{"gap_reset_s", field(&C::common, &Co::gap_reset_s)},
        {"gate_chi2", field(&C::common, &Co::gate_chi2)},
        {"recovery",
         [](C& c, const py::handle& v) { c.common.recovery.enabled = v.cast<bool>(); }}}},
      {"paper_queue", {{"queue_size", field(&C::paper_queue, &Q::queue_size)}}},
      {"kalman",
       {{"accel_noise_psd", field(&C::kalman, &K::accel_noise_psd)},
        {"spin_accel_noise_psd", field(&C::kalman, &K::spin_accel_noise_psd)},
        {"initial_velocity_sigma", field(&C::kalman, &K::initial_velocity_sigma)},
        {"k_initial", field(&C::kalman, &K::k_initial)},
        {"k_sigma", field(&C::kalman, &K::k_sigma)},
        {"k_noise_psd", field(&C::kalman, &K::k_noise_psd)},
        {"spin_sigma", field(&C::kalman, &K::spin_sigma)},
        {"spin_noise_psd", field(&C::kalman, &K::spin_noise_psd)},
        {"max_substep_s", field(&C::kalman, &K::max_substep_s)},
        {"ukf_alpha", field(&C::kalman, &K::ukf_alpha)},
        {"ukf_beta", field(&C::kalman, &K::ukf_beta)},
        {"ukf_kappa", field(&C::kalman, &K::ukf_kappa)}}},
      {"window_fit",
       {{"window_s", field(&C::window_fit, &W::window_s)},
        {"max_frames", field(&C::window_fit, &W::max_frames)},
        {"min_measurements", field(&C::window_fit, &W::min_measurements)},
        {"huber_scale_sigma", field(&C::window_fit, &W::huber_scale_sigma)},
        {"k_prior_mean", field(&C::window_fit, &W::k_prior_mean)},
        {"k_prior_sigma", field(&C::window_fit, &W::k_prior_sigma)},
        {"spin_prior_sigma", field(&C::window_fit, &W::spin_prior_sigma)},
        {"max_iterations", field(&C::window_fit, &W::max_iterations)},
        {"integration_dt_s", field(&C::window_fit, &W::integration_dt_s)},
        {"unmodelled_accel_sigma", field(&C::window_fit, &W::unmodelled_accel_sigma)}}},
      {"smoother",
       {{"window_states", field(&C::smoother, &S::window_states)},
        {"accel_noise_psd", field(&C::smoother, &S::accel_noise_psd)},
        {"spin_accel_noise_psd", field(&C::smoother, &S::spin_accel_noise_psd)},
        {"k_prior_mean", field(&C::smoother, &S::k_prior_mean)},
        {"k_prior_sigma", field(&C::smoother, &S::k_prior_sigma)},
        {"spin_prior_sigma", field(&C::smoother, &S::spin_prior_sigma)},
        {"max_iterations", field(&C::smoother, &S::max_iterations)}}},
  };
  return fields;
}

std::string known_keys(const std::map<std::string, Setter>& part) {
  std::string keys;
  for (const auto& [key, setter] : part) keys += (keys.empty() ? "" : ", ") + key;
  return keys;
}

/// EstimatorConfig from make_estimator's keywords: families as dicts, prior as a path.
estimation::EstimatorConfig make_config(const py::kwargs& config) {
  estimation::EstimatorConfig c;
  for (const auto& [key_handle, value] : config) {
    const std::string key = py::cast<std::string>(key_handle);
    if (key == "prior") {
      if (!value.is_none()) c.prior = estimation::read_flight_prior(py::cast<std::string>(value));
      continue;
    }
    const auto part = config_fields().find(key);
    if (part == config_fields().end()) {
      std::string families;
      for (const auto& [name, fields] : config_fields()) families += name + ", ";
      throw Error("make_estimator: unknown keyword '" + key + "' (expected " + families +
                  "or prior)");
    }
    if (!py::isinstance<py::dict>(value)) {
      throw Error("make_estimator: " + key + " must be a dict of option names to values");
    }
    for (const auto& [name_handle, item] : py::cast<py::dict>(value)) {
      const std::string name = py::cast<std::string>(name_handle);
      const auto setter = part->second.find(name);
      if (setter == part->second.end()) {
        throw Error("make_estimator: unknown " + key + " option '" + name + "' (expected " +
                    known_keys(part->second) + ")");
      }
      try {
        setter->second(c, item);
      } catch (const py::cast_error&) {
        throw Error("make_estimator: " + key + "." + name + ": wrong type");
      }
    }
  }
  c.validate();
  return c;
}

/// The Python names of the statuses (to_string), made once so update_many's
/// list holds references instead of N new strings. Never destroyed: the
/// interpreter may be gone by the time static destructors run.
const std::array<py::object, 7>& status_names() {
  static const auto* names = [] {
    auto* n = new std::array<py::object, 7>();
    for (std::size_t s = 0; s < n->size(); ++s) {
      (*n)[s] = py::str(estimation::to_string(static_cast<estimation::UpdateStatus>(s)));
    }
    return n;
  }();
  return *names;
}

class PyEstimator {
 public:
  PyEstimator(const std::string& name, const py::kwargs& config)
      : estimator_(estimation::make_estimator(name, make_config(config))) {}

  std::string update(const py::handle& t, const py::handle& p, const py::handle& R) {
    estimation::Measurement m;
    m.t_s = to_double(t, "update: t");
    m.p_world = Eigen::Map<const Eigen::Vector3d>(as_array(p, {3}, "update: p").data());
    if (!R.is_none()) {
      m.R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
          as_array(R, {3, 3}, "update: R").data());
    }
    return estimation::to_string(estimator_->update(m).status);
  }

  /// N measurements in one call: t (N,), P (N,3), R (N,3,3) or None; the GIL is
  /// released while the estimator runs.
  py::list update_many(const py::handle& t_in, const py::handle& P_in, const py::handle& R_in) {
    const DoubleArray t = as_array(t_in, {-1}, "update_many: t");
    const py::ssize_t n = t.shape(0);
    const DoubleArray P = as_array(P_in, {n, 3}, "update_many: P");
    std::optional<DoubleArray> R;
    if (!R_in.is_none()) R = as_array(R_in, {n, 3, 3}, "update_many: R");
    const double* tt = t.data();
    const double* pp = P.data();
    const double* rr = R ? R->data() : nullptr;
    std::vector<estimation::UpdateStatus> statuses(static_cast<std::size_t>(n));
    {
      py::gil_scoped_release release;
      estimation::Measurement m;
      for (py::ssize_t i = 0; i < n; ++i) {
        m.t_s = tt[i];
        m.p_world = Eigen::Map<const Eigen::Vector3d>(pp + 3 * i);
        if (rr != nullptr) {
          m.R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(rr + 9 * i);
        }
        statuses[static_cast<std::size_t>(i)] = estimator_->update(m).status;
      }
    }
    py::list out(static_cast<std::size_t>(n));
    const auto& names = status_names();
    for (std::size_t i = 0; i < statuses.size(); ++i) {
      out[i] = names[static_cast<std::size_t>(statuses[i])];
    }
    return out;
  }

  py::object estimate() const {
    const std::optional<estimation::Estimate> e = estimator_->estimate();
    if (!e) return py::none();
    py::dict d;
    d["t"] = e->t_s;
    d["p"] = Eigen::Vector3d(e->p_world);
    d["v"] = Eigen::Vector3d(e->v_world);
    d["covariance"] = Eigen::MatrixXd(e->covariance);
    if (e->drag_k) d["drag_k"] = *e->drag_k;
    if (e->spin_world) d["spin"] = Eigen::Vector3d(*e->spin_world);
    d["track_start"] = e->track_start_s;
    return d;
  }

  void reset() { estimator_->reset(); }
  std::string name() const { return estimator_->name(); }

 private:
  std::unique_ptr<estimation::Estimator> estimator_;
};

// ---------------------------------------------------------------------------
// Prediction

/// predict(p, v, spin, drag_k, t, integrator, dt, drag, until, covariance): the predictor of
/// `intercept predict` (cli::make_predictor, the same checks and defaults) run on
/// the state; the whole path with velocities and, given a covariance, the 6x6
/// (p, v) block per point.
py::dict predict(const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                 const std::optional<Eigen::Vector3d>& spin, std::optional<double> drag_k,
                 double t0, const std::string& integrator, double dt, const std::string& drag,
                 const std::string& until, const std::optional<Eigen::MatrixXd>& covariance) {
  cli::PredictArgs args;
  args.integrator = integrator;
  args.dt = dt;
  args.drag = drag;
  args.until = until;
  const prediction::Predictor predictor = cli::make_predictor(args);
  prediction::BallState state;
  state.t_s = t0;
  state.p_world = p;
  state.v_world = v;
  if (spin) state.spin_world = *spin;
  state.drag_k = drag_k;
  if (covariance) {
    // The predictor's layout: [p, v, k if drag_k is given, w if 9 or 10 wide].
    const Eigen::Index n = covariance->rows();
    const bool k = drag_k.has_value();
    if (covariance->cols() != n || !(n == (k ? 7 : 6) || n == (k ? 10 : 9))) {
      throw Error(std::string("predict: covariance must be ") +
                  (k ? "7x7 (p, v, k) or 10x10 (p, v, k, spin) with drag_k"
                     : "6x6 (p, v) or 9x9 (p, v, spin) without drag_k") +
                  ", got " + std::to_string(n) + "x" + std::to_string(covariance->cols()));
    }
    state.covariance = *covariance;
  }
  prediction::PredictedPath path;
  prediction::PredictStatus status;
  {
    py::gil_scoped_release release;
    status = predictor.predict(state, path);
  }
  if (status != prediction::PredictStatus::kOk) {
    throw Error(std::string("predict: the integration failed (") + prediction::to_string(status) +
                "); a smaller dt or a physical state may help");
  }
  const auto m = static_cast<py::ssize_t>(path.points.size());
  py::array_t<double> t(m);
  py::array_t<double> pos({m, py::ssize_t{3}});
  py::array_t<double> vel({m, py::ssize_t{3}});
  auto tt = t.mutable_unchecked<1>();
  auto pp = pos.mutable_unchecked<2>();
  auto vv = vel.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < m; ++i) {
    const prediction::PathPoint& q = path.points[static_cast<std::size_t>(i)];
    tt(i) = q.t_s;
    for (py::ssize_t k = 0; k < 3; ++k) {
      pp(i, k) = q.p_world[k];
      vv(i, k) = q.v_world[k];
    }
  }
  py::dict out;
  out["t"] = t;
  out["p"] = pos;
  out["v"] = vel;
  const prediction::PathPoint& end = path.final();
  py::dict final_state;
  final_state["t"] = end.t_s;
  final_state["p"] = Eigen::Vector3d(end.p_world);
  final_state["v"] = Eigen::Vector3d(end.v_world);
  if (covariance) {
    py::array_t<double> cov({m, py::ssize_t{6}, py::ssize_t{6}});
    auto cc = cov.mutable_unchecked<3>();
    for (py::ssize_t i = 0; i < m; ++i) {
      const auto& c = path.covariance[static_cast<std::size_t>(i)];
      for (py::ssize_t r = 0; r < 6; ++r) {
        for (py::ssize_t k = 0; k < 6; ++k) cc(i, r, k) = c(r, k);
      }
    }
    out["covariance"] = cov;
    final_state["covariance"] = path.final_covariance;
  }
  out["final"] = final_state;
  out["steps"] = path.steps;
  out["stop"] = prediction::to_string(path.stop_reason);
  return out;
}

// ---------------------------------------------------------------------------
// Tracks

py::dict track_to_dict(const estimation::Track& track) {
  const auto n = static_cast<Eigen::Index>(track.size());
  Eigen::VectorXd t(n);
  RowMatrixX3d p(n, 3);
  RowMatrixX3d sigma(n, 3);
  bool has_sigma = true;
  for (Eigen::Index i = 0; i < n; ++i) {
    const estimation::TrackSample& s = track.samples[static_cast<std::size_t>(i)];
    t[i] = s.t_s;
    p.row(i) = s.p_world.transpose();
    if (s.sigma_m) {
      sigma.row(i) = s.sigma_m->transpose();
    } else {
      has_sigma = false;
    }
  }
  py::dict d;
  d["t"] = t;
  d["p"] = p;
  d["sigma"] = has_sigma && n > 0 ? py::cast(sigma) : py::object(py::none());
  d["source"] = track.source;
  return d;
}

py::dict read_track(const std::string& path, const std::string& up, double time_scale,
                    bool skip_bad_rows) {
  estimation::ReadOptions options;
  options.up = estimation::parse_up_axis(up);
  options.time_scale = time_scale;
  options.skip_bad_rows = skip_bad_rows;
  estimation::Track track;
  {
    py::gil_scoped_release release;
    track = estimation::read_track(path, options);
  }
  return track_to_dict(track);
}

/// The free-flight segments of (t, p) as [begin, end) sample index pairs.
std::vector<std::pair<std::size_t, std::size_t>> segment(const Eigen::Ref<const Eigen::VectorXd>& t,
                                                         const Eigen::Ref<const RowMatrixX3d>& p,
                                                         std::optional<double> max_gap) {
  if (p.rows() != t.size()) {
    throw Error("segment: p must have shape (N, 3) with N = len(t) = " + std::to_string(t.size()));
  }
  estimation::Track track;
  track.source = "segment(t, p)";
  track.samples.resize(static_cast<std::size_t>(t.size()));
  for (Eigen::Index i = 0; i < t.size(); ++i) {
    track.samples[static_cast<std::size_t>(i)].t_s = t[i];
    track.samples[static_cast<std::size_t>(i)].p_world = p.row(i).transpose();
  }
  estimation::SegmentationOptions options;
  if (max_gap) options.max_gap_s = *max_gap;
  std::vector<estimation::FlightSegment> segments;
  {
    py::gil_scoped_release release;
    segments = estimation::segment_free_flights(track, options);
  }
  std::vector<std::pair<std::size_t, std::size_t>> out;
  for (const auto& s : segments) out.emplace_back(s.begin, s.end);
  return out;
}

// ---------------------------------------------------------------------------
// Detection

/// detect(points): an (N,6) or organised (H,W,6) array of x, y, z [m, camera frame]
/// and r, g, b (0-255) -> the record of `detect --json` (without "file").
py::dict detect(const DoubleArray& points, const std::optional<std::string>& config) {
  std::size_t width = 0;
  std::size_t height = 1;
  if (points.ndim() == 2 && points.shape(1) == 6) {
    width = static_cast<std::size_t>(points.shape(0));
  } else if (points.ndim() == 3 && points.shape(2) == 6) {
    height = static_cast<std::size_t>(points.shape(0));
    width = static_cast<std::size_t>(points.shape(1));
  } else {
    throw Error("detect: points must have shape (N, 6) or (H, W, 6): x, y, z, r, g, b");
  }
  detection::ColoredCloud cloud;
  cloud.resize(width, height);
  const double* data = points.data();
  for (std::size_t i = 0; i < width * height; ++i) {
    const double* row = data + 6 * i;
    for (int c = 3; c < 6; ++c) {
      if (!(row[c] >= 0.0 && row[c] <= 255.0)) {
        throw Error("detect: colour values must lie in [0, 255] (point " + std::to_string(i) + ")");
      }
    }
    detection::ColoredPoint& q = cloud.points[i];
    q.x = static_cast<float>(row[0]);
    q.y = static_cast<float>(row[1]);
    q.z = static_cast<float>(row[2]);
    q.r = static_cast<std::uint8_t>(std::lround(row[3]));
    q.g = static_cast<std::uint8_t>(std::lround(row[4]));
    q.b = static_cast<std::uint8_t>(std::lround(row[5]));
  }
  const detection::DetectorOptions options =
      config ? detection::read_detector_config(*config) : detection::DetectorOptions{};
  std::string text;
  {
    py::gil_scoped_release release;
    detection::Detector detector(options);
    text = cli::detection_to_json(detector.detect(cloud)).dump();
  }
  return py::module_::import("json").attr("loads")(text);
}

}  // namespace
}  // namespace intercept::python

PYBIND11_MODULE(_core, m) {
  using namespace intercept::python;  // NOLINT: one translation unit, not a header
  namespace est = intercept::estimation;
  m.doc() = "intercept's C++ library and command line (the API is the intercept package)";

  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const intercept::Error& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  m.def("run_cli", &run_cli, py::arg("args"),
        "Runs `intercept ARGS...`; returns (exit code, stdout text, the error line)");
  m.def("estimator_names", &est::estimator_names);

  py::class_<PyEstimator>(m, "Estimator")
      .def(py::init<const std::string&, const py::kwargs&>(), py::arg("name"))
      .def("update", &PyEstimator::update, py::arg("t"), py::arg("p"), py::arg("R") = py::none(),
           "One measurement (t [s], p (3,) [m, world ENU], R (3,3) [m^2] or None: the "
           "library's default, 1 mm per axis); returns the status name")
      .def("update_many", &PyEstimator::update_many, py::arg("t"), py::arg("P"),
           py::arg("R") = py::none(),
           "N measurements: t (N,), P (N,3), R (N,3,3) or None; returns the N status names")
      .def("estimate", &PyEstimator::estimate,
           "None while initialising, else a dict: t, p, v, covariance, drag_k and spin where "
           "estimated, track_start")
      .def("reset", &PyEstimator::reset)
      .def_property_readonly("name", &PyEstimator::name)
      .def("__repr__",
           [](const PyEstimator& e) { return "<intercept estimator " + e.name() + ">"; });

  m.def("predict", &predict, py::arg("p"), py::arg("v"), py::arg("spin"), py::arg("drag_k"),
        py::arg("t"), py::arg("integrator"), py::arg("dt"), py::arg("drag"), py::arg("until"),
        py::arg("covariance"));
  m.def("read_track", &read_track, py::arg("path"), py::arg("up"), py::arg("time_scale"),
        py::arg("skip_bad_rows"));
  m.def("segment", &segment, py::arg("t"), py::arg("p"), py::arg("max_gap"));
  m.def("detect", &detect, py::arg("points"), py::arg("config"));
}
