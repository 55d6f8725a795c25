#include "intercept/sim/ball.hpp"

#include <cmath>

#include "intercept/prediction/error.hpp"

namespace intercept::sim {

prediction::FlightModel::Options BallTruthOptions::real_ball_model() {
  prediction::FlightModel::Options model;
  model.drag = prediction::DragModel::constant_cd(0.50);
  return model;
}

void BallTruthOptions::validate() const {
  model.validate();
  if (integrator == prediction::IntegratorKind::kRk45) {
    throw Error("ball truth: integrator must be paper-euler or rk4 (fixed steps), got rk45");
  }
}

BallTruth::BallTruth(const BallTruthOptions& options)
    : options_((options.validate(), options)), model_(options.model) {}

Eigen::Vector3d BallTruth::acceleration(const Eigen::Vector3d& v) const {
  // The same choice Predictor makes: the spin term only when there is spin.
  return spinning_ ? model_.acceleration(v, spin_) : model_.acceleration(v);
}

void BallTruth::launch(const BallLaunch& launch) {
  t0_s_ = launch.t_s;
  elapsed_s_ = 0.0;
  steps_ = 0;
  p_ = launch.p_world;
  v_ = launch.v_world;
  spin_ = launch.spin_world;
  spinning_ = !spin_.isZero(0.0) && model_.magnus_coefficient() != 0.0;
  a_ = acceleration(v_);
}

void BallTruth::step(double dt_s) {
  // Steps land on the grid n dt exactly, as in Predictor (no accumulated rounding).
  const double next_elapsed = static_cast<double>(steps_ + 1) * dt_s;
  const double h = next_elapsed - elapsed_s_;
  const auto accel = [this](const Eigen::Vector3d& vel) -> Eigen::Vector3d {
    return acceleration(vel);
  };
  if (options_.integrator == prediction::IntegratorKind::kRk4) {
    prediction::rk4_step_from(p_, v_, a_, h, accel);
  } else {
    prediction::paper_euler_step_from(p_, v_, a_, h);
  }
  a_ = acceleration(v_);
  elapsed_s_ = next_elapsed;
  ++steps_;
}

}  // namespace intercept::sim
