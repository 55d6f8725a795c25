#include "intercept/detection/detector.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "detector_core.hpp"
#include "intercept/prediction/error.hpp"

namespace intercept::detection {
namespace {

// Throws "detector: <field> must be <rule>, got <value>" unless ok.
template <typename V>
void require(bool ok, const std::string& field, const std::string& rule, V value) {
  if (!ok) {
    std::ostringstream msg;
    msg << "detector: " << field << " must be " << rule << ", got " << value;
    throw Error(msg.str());
  }
}

bool positive(double x) { return std::isfinite(x) && x > 0.0; }
bool unit_interval(double x) { return std::isfinite(x) && x >= 0.0 && x <= 1.0; }

}  // namespace

bool HsvThreshold::contains(int r, int g, int b) const {
  const int high = std::max({r, g, b});
  const int low = std::min({r, g, b});
  const float value = static_cast<float>(high) * (1.0f / 255.0f);
  if (value < static_cast<float>(value_min) || value > static_cast<float>(value_max)) {
    return false;
  }
  const float delta = static_cast<float>(high - low);
  const float saturation = high > 0 ? delta / static_cast<float>(high) : 0.0f;
  if (saturation < static_cast<float>(saturation_min) ||
      saturation > static_cast<float>(saturation_max) || delta <= 0.0f) {
    return false;
  }
  float hue;
  if (high == r) {
    hue = 60.0f * static_cast<float>(g - b) / delta;
    if (hue < 0.0f) hue += 360.0f;
  } else if (high == g) {
    hue = 60.0f * (static_cast<float>(b - r) / delta + 2.0f);
  } else {
    hue = 60.0f * (static_cast<float>(r - g) / delta + 4.0f);
  }
  const float lo = static_cast<float>(hue_min_deg);
  const float hi = static_cast<float>(hue_max_deg);
  return lo <= hi ? (hue >= lo && hue <= hi) : (hue >= lo || hue <= hi);
}

const char* to_string(ColorSpace value) { return value == ColorSpace::kRgb ? "rgb" : "hsv"; }
const char* to_string(OutlierRejection value) {
  return value == OutlierRejection::kPaper ? "paper" : "robust";
}
const char* to_string(CenterMethod value) {
  switch (value) {
    case CenterMethod::kAuto:
      return "auto";
    case CenterMethod::kRayShift:
      return "ray-shift";
    case CenterMethod::kSphereFit:
      return "sphere-fit";
  }
  return "unknown";
}

void DetectorOptions::validate() const {
  static const char* const kChannel[3] = {"r", "g", "b"};
  for (int k = 0; k < 3; ++k) {
    const std::string channel = kChannel[k];
    require(rgb.min[k] >= 0 && rgb.min[k] <= 255, "rgb.min." + channel, "in 0..255", rgb.min[k]);
    require(rgb.max[k] >= 0 && rgb.max[k] <= 255, "rgb.max." + channel, "in 0..255", rgb.max[k]);
    require(rgb.min[k] <= rgb.max[k], "rgb.min." + channel, "<= rgb.max." + channel, rgb.min[k]);
  }
  require(std::isfinite(hsv.hue_min_deg) && hsv.hue_min_deg >= 0.0 && hsv.hue_min_deg <= 360.0,
          "hsv.hue_min_deg", "in [0, 360]", hsv.hue_min_deg);
  require(std::isfinite(hsv.hue_max_deg) && hsv.hue_max_deg >= 0.0 && hsv.hue_max_deg <= 360.0,
          "hsv.hue_max_deg", "in [0, 360]", hsv.hue_max_deg);
  require(unit_interval(hsv.saturation_min), "hsv.saturation_min", "in [0, 1]", hsv.saturation_min);
  require(unit_interval(hsv.saturation_max) && hsv.saturation_max >= hsv.saturation_min,
          "hsv.saturation_max", "in [saturation_min, 1]", hsv.saturation_max);
  require(unit_interval(hsv.value_min), "hsv.value_min", "in [0, 1]", hsv.value_min);
  require(unit_interval(hsv.value_max) && hsv.value_max >= hsv.value_min, "hsv.value_max",
          "in [value_min, 1]", hsv.value_max);
  require(positive(fringe_sigma), "fringe_sigma", "finite and > 0", fringe_sigma);
  require(positive(gate_sigma), "gate_sigma", "finite and > 0", gate_sigma);
  // Bounded: a huge radius pushes the centre to infinity (found by fuzzing, 1e308).
  require(positive(ball_radius_m) && ball_radius_m <= 1.0, "ball_radius_m", "in (0, 1] m",
          ball_radius_m);
  require(std::isfinite(pixel_dropout) && pixel_dropout >= 0.0 && pixel_dropout < 1.0,
          "pixel_dropout", "in [0, 1)", pixel_dropout);
  require(min_points >= 1, "min_points", ">= 1", min_points);
  depth_noise.validate();
}

Detector::Detector(const DetectorOptions& options)
    : options_(options), workspace_(std::make_unique<Workspace>()) {
  options_.validate();
}

Detector::~Detector() = default;
Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;

Detection Detector::detect(const ColoredCloud& cloud) {
  const bool consistent = cloud.width * cloud.height == cloud.points.size();
  return DetectorCore::detect(*this, cloud.points.data(),
                              consistent ? cloud.width : cloud.points.size(),
                              consistent ? cloud.height : 1);
}

Detection Detector::detect(const ColoredCloudView& view) {
  return DetectorCore::detect(*this, view.points, view.width, view.height);
}

}  // namespace intercept::detection
