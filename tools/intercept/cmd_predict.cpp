// intercept predict: integrate a ball state forward to a stop rule.

#include <iomanip>
#include <iostream>

#include "cli_common.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/prediction/predictor.hpp"

namespace intercept::cli {
namespace {

prediction::StopRule parse_until(const std::string& text) {
  if (text == "ground") return prediction::StopRule::ground(0.0);
  if (text.rfind("plane:", 0) == 0) {
    const std::vector<double> v = parse_numbers(text.substr(6), 4, "--until plane");
    return prediction::StopRule::plane({v[0], v[1], v[2]}, v[3]);
  }
  if (text.rfind("horizon:", 0) == 0) {
    const double seconds = parse_numbers(text.substr(8), 1, "--until horizon")[0];
    require_positive(seconds, "--until horizon");
    return prediction::StopRule::horizon(seconds);
  }
  throw Error("--until: expected ground, plane:NX,NY,NZ,D or horizon:S, got '" + text + "'");
}

}  // namespace

// Each flag's value checked and named before the library sees it.
prediction::Predictor make_predictor(const PredictArgs& a) {
  prediction::FlightModel::Options model;
  require_positive(a.mass, "--mass");
  require_positive(a.diameter, "--diameter");
  require_positive(a.viscosity, "--viscosity");
  if (!(std::isfinite(a.air_density) && a.air_density >= 0.0)) {
    throw Error("--air-density: must be finite and >= 0, got " + std::to_string(a.air_density));
  }
  if (!std::isfinite(a.gravity)) throw Error("--gravity: must be finite");
  if (!std::isfinite(a.magnus)) throw Error("--magnus: must be finite");
  model.ball.mass_kg = a.mass;
  model.ball.diameter_m = a.diameter;
  model.air.density_kg_m3 = a.air_density;
  model.air.kinematic_viscosity_m2_s = a.viscosity;
  model.air.gravity_m_s2 = a.gravity;
  model.magnus_lift_coefficient = a.magnus;
  try {
    model.drag = prediction::DragModel::parse(a.drag);
  } catch (const Error& e) {
    throw Error(std::string("--drag: ") + e.what());
  }
  prediction::PredictorOptions options;
  try {
    options.integrator = prediction::parse_integrator(a.integrator);
  } catch (const Error& e) {
    throw Error(std::string("--integrator: ") + e.what());
  }
  require_positive(a.dt, "--dt");
  require_positive(a.tolerance, "--tolerance");
  require_positive(a.max_horizon, "--max-horizon");
  options.dt_s = a.dt;
  options.rk45_tolerance = a.tolerance;
  options.max_horizon_s = a.max_horizon;
  options.stop = parse_until(a.until);
  try {
    options.stop.validate();
  } catch (const Error& e) {
    throw Error(std::string("--until: ") + e.what());
  }
  // An explicit horizon longer than the default limit is what the user asked for.
  if (options.stop.kind == prediction::StopRule::Kind::kHorizon && !a.max_horizon_given) {
    options.max_horizon_s = std::max(options.max_horizon_s, options.stop.horizon_s);
  }
  try {
    options.validate();
  } catch (const Error& e) {
    throw Error(std::string("--dt/--max-horizon: ") + e.what());
  }
  try {
    return prediction::Predictor(prediction::FlightModel(model), options);
  } catch (const Error& e) {
    throw Error(std::string("--mass/--diameter/--air-density/--viscosity: ") + e.what());
  }
}

Command add_predict_command(CLI::App& root) {
  auto args = std::make_shared<PredictArgs>();
  CLI::App* app = root.add_subcommand(
      "predict",
      "Predict a ball's flight (ENU world frame, z up, SI units) until the ground, a plane or "
      "a horizon");
  app->add_option("--position", args->position, "Initial position X,Y,Z [m]")
      ->capture_default_str();
  app->add_option("--velocity", args->velocity, "Initial velocity VX,VY,VZ [m/s]")
      ->capture_default_str();
  app->add_option("--spin", args->spin, "Spin WX,WY,WZ [rad/s], Magnus a = c_M (w x v)")
      ->capture_default_str();
  app->add_option("--integrator", args->integrator, "paper-euler, rk4 or rk45")
      ->capture_default_str();
  app->add_option("--dt", args->dt, "Step [s] (first trial step for rk45)")->capture_default_str();
  app->add_option("--drag", args->drag, "morrison, cd=V (constant Cd) or k=V (k [1/m])")
      ->capture_default_str();
  app->add_option("--until", args->until,
                  "ground (z = 0), plane:NX,NY,NZ,D (n.p = D) or horizon:S [s]")
      ->capture_default_str();
  app->add_option("--mass", args->mass, "Ball mass [kg]")->capture_default_str();
  app->add_option("--diameter", args->diameter, "Ball diameter [m]")->capture_default_str();
  app->add_option("--air-density", args->air_density, "Air density [kg/m^3]")
      ->capture_default_str();
  app->add_option("--viscosity", args->viscosity, "Air kinematic viscosity [m^2/s]")
      ->capture_default_str();
  app->add_option("--gravity", args->gravity, "Gravity [m/s^2], along -z")->capture_default_str();
  app->add_option("--magnus", args->magnus, "Magnus coefficient C_M (c_M = C_M rho A r / 2m)")
      ->capture_default_str();
  app->add_option("--tolerance", args->tolerance, "rk45 error tolerance")->capture_default_str();
  app->add_option("--max-horizon", args->max_horizon,
                  "Longest prediction [s] (default: 10, or the --until horizon)")
      ->capture_default_str()
      ->each([args](const std::string&) { args->max_horizon_given = true; });
  app->add_flag("--path", args->path, "Include the whole path");
  app->add_flag("--json", args->json, "One JSON document on stdout");

  return {
      app, [args](std::ostream& os) {
        const Eigen::Vector3d p = parse_vector3(args->position, "--position");
        const Eigen::Vector3d v = parse_vector3(args->velocity, "--velocity");
        const Eigen::Vector3d w = parse_vector3(args->spin, "--spin");
        const prediction::Predictor predictor = make_predictor(*args);
        prediction::BallState state;
        state.p_world = p;
        state.v_world = v;
        state.spin_world = w;
        prediction::PredictedPath path;
        const prediction::PredictStatus status = predictor.predict(state, path);
        if (status != prediction::PredictStatus::kOk) {
          throw Error(std::string("predict: the integration failed (") +
                      prediction::to_string(status) +
                      "); a smaller --dt or a physical state may help");
        }
        const prediction::PathPoint& end = path.final();
        if (args->json) {
          nlohmann::json out;
          out["final"] = {{"t", end.t_s}, {"p", to_json(end.p_world)}, {"v", to_json(end.v_world)}};
          out["steps"] = path.steps;
          out["stop"] = prediction::to_string(path.stop_reason);
          if (args->path) {
            nlohmann::json points = nlohmann::json::array();
            for (const auto& q : path.points) {
              points.push_back({q.t_s, q.p_world.x(), q.p_world.y(), q.p_world.z()});
            }
            out["path"] = points;
          }
          os << out.dump(args->path ? -1 : 2) << "\n";
          return 0;
        }
        os << std::setprecision(6) << std::fixed;
        if (args->path) {
          os << "t,x,y,z\n";
          for (const auto& q : path.points) {
            os << q.t_s << "," << q.p_world.x() << "," << q.p_world.y() << "," << q.p_world.z()
               << "\n";
          }
        }
        const char* what =
            path.stop_reason == prediction::StopReason::kCrossing
                ? (predictor.options().stop.kind == prediction::StopRule::Kind::kGround
                       ? "landing"
                       : "plane crossing")
                : "end of horizon";
        os << what << ": t = " << end.t_s << " s, p = (" << end.p_world.x() << ", "
           << end.p_world.y() << ", " << end.p_world.z() << ") m, v = (" << end.v_world.x() << ", "
           << end.v_world.y() << ", " << end.v_world.z() << ") m/s, " << path.steps << " steps ("
           << prediction::to_string(predictor.options().integrator) << ")\n";
        return 0;
      }};
}

}  // namespace intercept::cli
