#pragma once
// Detector configuration files (JSON). Every key is optional (the default
// stays); an unknown key, a wrong type or an invalid value throws
// intercept::Error naming the file and the field, e.g.
//   "cfg.json: field 'rgb.min': expected 3 integers in 0..255, got [300,0,0]".
//
//   {
//     "color_space": "rgb",                      // or "hsv"
//     "rgb": {"min": [190, 60, 0], "max": [255, 190, 110]},
//     "hsv": {"hue_min_deg": 10, "hue_max_deg": 45, "saturation_min": 0.6,
//             "saturation_max": 1, "value_min": 0.65, "value_max": 1},
//     "outliers": "robust",                      // or "paper"
//     "fringe_filter": true, "fringe_sigma": 1.0, "gate_sigma": 4.0,
//     "ball_radius_m": 0.02,
//     "depth_noise": {"baseline_m": 0.05, "subpixel_px": 0.08, "focal_px": 554.2563},
//     "center": "auto",                          // or "ray-shift", "sphere-fit"
//     "pixel_dropout": 0.01, "min_points": 5
//   }
// Meanings and units: DetectorOptions (detector.hpp).

#include <string>

#include "intercept/detection/detector.hpp"

namespace intercept::detection {

/// Reads and validates a JSON config file.
DetectorOptions read_detector_config(const std::string& path);
/// The same from text; `source` names it in error messages.
DetectorOptions parse_detector_config(const std::string& json_text,
                                      const std::string& source = "<config>");
/// The options as a complete config document (parse_detector_config reads it back).
std::string detector_config_json(const DetectorOptions& options);

}  // namespace intercept::detection
