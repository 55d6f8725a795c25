#include "intercept/detection/depth_noise.hpp"

#include <cmath>
#include <sstream>

#include "intercept/prediction/error.hpp"

namespace intercept::detection {

void DepthNoiseModel::validate() const {
  auto require = [](const char* field, double value, bool allow_zero) {
    if (!std::isfinite(value) || value < 0.0 || (!allow_zero && value == 0.0)) {
      std::ostringstream message;
      message << "depth noise: " << field << " must be finite and " << (allow_zero ? ">= 0" : "> 0")
              << ", got " << value;
      throw Error(message.str());
    }
  };
  require("baseline_m", baseline_m, false);
  require("subpixel_px", subpixel_px, true);
  require("focal_px", focal_px, false);
}

}  // namespace intercept::detection
