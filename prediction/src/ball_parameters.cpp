#include "intercept/prediction/ball_parameters.hpp"

#include <cmath>
#include <sstream>

#include "intercept/prediction/error.hpp"

namespace intercept::prediction {
namespace {

void require(bool ok, const char* field, double value, const char* rule) {
  if (!ok) {
    std::ostringstream msg;
    msg << field << " must be " << rule << ", got " << value;
    throw Error(msg.str());
  }
}

}  // namespace

void BallParameters::validate() const {
  require(std::isfinite(mass_kg) && mass_kg > 0.0, "ball mass_kg", mass_kg, "finite and > 0");
  require(std::isfinite(diameter_m) && diameter_m > 0.0, "ball diameter_m", diameter_m,
          "finite and > 0");
}

void AirParameters::validate() const {
  require(std::isfinite(density_kg_m3) && density_kg_m3 >= 0.0, "air density_kg_m3", density_kg_m3,
          "finite and >= 0");
  require(std::isfinite(kinematic_viscosity_m2_s) && kinematic_viscosity_m2_s > 0.0,
          "air kinematic_viscosity_m2_s", kinematic_viscosity_m2_s, "finite and > 0");
  require(std::isfinite(gravity_m_s2), "gravity_m_s2", gravity_m_s2, "finite");
}

}  // namespace intercept::prediction
