#include "intercept/prediction/flight_model.hpp"

#include <unsupported/Eigen/AutoDiff>

#include <limits>
#include <sstream>

#include "intercept/prediction/error.hpp"

namespace intercept::prediction {

void FlightModel::Options::validate() const {
  ball.validate();
  air.validate();
  drag.validate();
  if (!std::isfinite(magnus_lift_coefficient)) {
    std::ostringstream msg;
    msg << "magnus_lift_coefficient must be finite, got " << magnus_lift_coefficient;
    throw Error(msg.str());
  }
}

FlightModel::FlightModel() : FlightModel(Options{}) {}

FlightModel::FlightModel(const Options& options) : options_(options) {
  options_.validate();
  const BallParameters& ball = options_.ball;
  const AirParameters& air = options_.air;
  drag_area_factor_ = air.density_kg_m3 * ball.area_m2() / (2.0 * ball.mass_kg);
  reynolds_per_speed_ = ball.diameter_m / air.kinematic_viscosity_m2_s;
  stokes_factor_ = drag_area_factor_ * 24.0 * air.kinematic_viscosity_m2_s / ball.diameter_m;
  switch (options_.drag.kind) {
    case DragModel::Kind::kMorrison: {
      constant_k_ = 0.0;
      using Dual = Eigen::AutoDiffScalar<Eigen::Matrix<double, 1, 1>>;
      const int knots = kTableOctaves * kTableIntervalsPerOctave + 1;
      auto table = std::make_shared<std::vector<double>>(2 * static_cast<std::size_t>(knots));
      for (int i = 0; i < knots; ++i) {
        const int octave = i / kTableIntervalsPerOctave;
        const int j = i % kTableIntervalsPerOctave;
        const double u =
            std::ldexp(1.0 + static_cast<double>(j) / kTableIntervalsPerOctave, octave);
        const Dual speed_squared(u, 1, 0);
        using std::sqrt;
        const Dual m = morrison_cd_times_re(Dual(reynolds_per_speed_ * sqrt(speed_squared)));
        (*table)[2 * static_cast<std::size_t>(i)] = m.value();
        (*table)[2 * static_cast<std::size_t>(i) + 1] = m.derivatives()[0];
      }
      morrison_table_ = std::move(table);
      break;
    }
    case DragModel::Kind::kConstantCd:
      constant_k_ = drag_area_factor_ * options_.drag.cd;
      break;
    case DragModel::Kind::kDirectK:
      constant_k_ = options_.drag.k_per_m;
      break;
  }
  magnus_coefficient_ = options_.magnus_lift_coefficient * air.density_kg_m3 * ball.area_m2() *
                        ball.radius_m() / (2.0 * ball.mass_kg);
  // Finite inputs can still overflow or underflow into unusable coefficients
  // (a 1e200 m ball, a 1e-320 kg one): refuse them here, not in the stepping loop.
  for (const auto& [name, value] :
       {std::pair{"drag area factor rho A / 2m", drag_area_factor_},
        std::pair{"Reynolds factor D / nu", reynolds_per_speed_},
        std::pair{"Stokes factor", stokes_factor_}, std::pair{"drag k", constant_k_},
        std::pair{"Magnus coefficient", magnus_coefficient_}}) {
    if (!std::isfinite(value)) {
      std::ostringstream msg;
      msg << "flight model: " << name << " is not finite (" << value << ") for mass "
          << ball.mass_kg << " kg, diameter " << ball.diameter_m << " m, density "
          << air.density_kg_m3 << ", viscosity " << air.kinematic_viscosity_m2_s;
      throw Error(msg.str());
    }
  }
}

double FlightModel::drag_parameter(double speed_m_s) const {
  if (options_.drag.kind != DragModel::Kind::kMorrison) {
    return constant_k_;
  }
  if (!(speed_m_s > 0.0)) {
    return std::numeric_limits<double>::infinity();  // Stokes drag: k |v| stays finite
  }
  return drag_area_factor_ * morrison_cd(reynolds_per_speed_ * speed_m_s);
}

}  // namespace intercept::prediction
