#include "intercept/detection/detection_config.hpp"

#include <nlohmann/json.hpp>

#include <fstream>
#include <sstream>

#include "intercept/prediction/error.hpp"

namespace intercept::detection {
namespace {

using Json = nlohmann::json;

// Reads one JSON object into DetectorOptions, naming `source` and the dotted
// field path in every error.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& field, const std::string& what,
                         const Json& value) const {
    throw Error(source_ + ": field '" + field + "': " + what + ", got " + value.dump());
  }

  void require_object(const Json& j, const std::string& field) const {
    if (!j.is_object()) fail(field.empty() ? "(top level)" : field, "expected an object", j);
  }

  /// Throws for any key of `j` not in `known`.
  void check_keys(const Json& j, const std::string& prefix,
                  std::initializer_list<const char*> known) const {
    for (auto it = j.begin(); it != j.end(); ++it) {
      bool ok = false;
      for (const char* k : known) ok = ok || it.key() == k;
      if (!ok) {
        throw Error(source_ + ": unknown field '" + prefix + it.key() + "'");
      }
    }
  }

  void number(const Json& j, const char* key, const std::string& field, double& out) const {
    if (!j.contains(key)) return;
    const Json& v = j.at(key);
    if (!v.is_number()) fail(field, "expected a number", v);
    out = v.get<double>();
  }

  void boolean(const Json& j, const char* key, const std::string& field, bool& out) const {
    if (!j.contains(key)) return;
    const Json& v = j.at(key);
    if (!v.is_boolean()) fail(field, "expected true or false", v);
    out = v.get<bool>();
  }

  void count(const Json& j, const char* key, const std::string& field, std::size_t& out) const {
    if (!j.contains(key)) return;
    const Json& v = j.at(key);
    if (!v.is_number_unsigned()) fail(field, "expected an integer >= 0", v);
    out = v.get<std::size_t>();
  }

  void channels(const Json& j, const char* key, const std::string& field,
                std::array<int, 3>& out) const {
    if (!j.contains(key)) return;
    const Json& v = j.at(key);
    bool ok = v.is_array() && v.size() == 3;
    for (std::size_t k = 0; ok && k < 3; ++k) {
      ok = v[k].is_number_integer() && v[k].get<long long>() >= 0 && v[k].get<long long>() <= 255;
    }
    if (!ok) fail(field, "expected 3 integers in 0..255", v);
    for (std::size_t k = 0; k < 3; ++k) out[k] = v[k].get<int>();
  }

  template <typename E>
  void choice(const Json& j, const char* key, const std::string& field,
              std::initializer_list<E> values, E& out) const {
    if (!j.contains(key)) return;
    const Json& v = j.at(key);
    std::string names;
    for (E e : values) {
      if (v.is_string() && v.get<std::string>() == to_string(e)) {
        out = e;
        return;
      }
      names += (names.empty() ? "" : " or ") + std::string("\"") + to_string(e) + "\"";
    }
    fail(field, "expected " + names, v);
  }

  DetectorOptions read(const Json& root) const {
    DetectorOptions o;
    require_object(root, "");
    check_keys(
        root, "",
        {"color_space", "rgb", "hsv", "outliers", "fringe_filter", "fringe_sigma", "gate_sigma",
         "ball_radius_m", "depth_noise", "center", "pixel_dropout", "min_points"});
    choice(root, "color_space", "color_space", {ColorSpace::kRgb, ColorSpace::kHsv}, o.color_space);
    if (root.contains("rgb")) {
      const Json& rgb = root.at("rgb");
      require_object(rgb, "rgb");
      check_keys(rgb, "rgb.", {"min", "max"});
      channels(rgb, "min", "rgb.min", o.rgb.min);
      channels(rgb, "max", "rgb.max", o.rgb.max);
    }
    if (root.contains("hsv")) {
      const Json& hsv = root.at("hsv");
      require_object(hsv, "hsv");
      check_keys(hsv, "hsv.",
                 {"hue_min_deg", "hue_max_deg", "saturation_min", "saturation_max", "value_min",
                  "value_max"});
      number(hsv, "hue_min_deg", "hsv.hue_min_deg", o.hsv.hue_min_deg);
      number(hsv, "hue_max_deg", "hsv.hue_max_deg", o.hsv.hue_max_deg);
      number(hsv, "saturation_min", "hsv.saturation_min", o.hsv.saturation_min);
      number(hsv, "saturation_max", "hsv.saturation_max", o.hsv.saturation_max);
      number(hsv, "value_min", "hsv.value_min", o.hsv.value_min);
      number(hsv, "value_max", "hsv.value_max", o.hsv.value_max);
    }
    choice(root, "outliers", "outliers", {OutlierRejection::kRobust, OutlierRejection::kPaper},
           o.outliers);
    boolean(root, "fringe_filter", "fringe_filter", o.fringe_filter);
    number(root, "fringe_sigma", "fringe_sigma", o.fringe_sigma);
    number(root, "gate_sigma", "gate_sigma", o.gate_sigma);
    number(root, "ball_radius_m", "ball_radius_m", o.ball_radius_m);
    if (root.contains("depth_noise")) {
      const Json& noise = root.at("depth_noise");
      require_object(noise, "depth_noise");
      check_keys(noise, "depth_noise.", {"baseline_m", "subpixel_px", "focal_px"});
      number(noise, "baseline_m", "depth_noise.baseline_m", o.depth_noise.baseline_m);
      number(noise, "subpixel_px", "depth_noise.subpixel_px", o.depth_noise.subpixel_px);
      number(noise, "focal_px", "depth_noise.focal_px", o.depth_noise.focal_px);
    }
    choice(root, "center", "center",
           {CenterMethod::kAuto, CenterMethod::kRayShift, CenterMethod::kSphereFit}, o.center);
    number(root, "pixel_dropout", "pixel_dropout", o.pixel_dropout);
    count(root, "min_points", "min_points", o.min_points);
    try {
      o.validate();
    } catch (const Error& e) {
      throw Error(source_ + ": " + e.what());
    }
    return o;
  }

 private:
  std::string source_;
};

}  // namespace

DetectorOptions parse_detector_config(const std::string& json_text, const std::string& source) {
  Json root;
  try {
    root = Json::parse(json_text);
  } catch (const Json::exception& e) {  // parse_error, and out_of_range for a number overflow
    throw Error(source + ": not valid JSON: " + e.what());
  }
  return Reader(source).read(root);
}

DetectorOptions read_detector_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open config file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_detector_config(text.str(), path);
}

std::string detector_config_json(const DetectorOptions& o) {
  Json j;
  j["color_space"] = to_string(o.color_space);
  j["rgb"] = {{"min", o.rgb.min}, {"max", o.rgb.max}};
  j["hsv"] = {{"hue_min_deg", o.hsv.hue_min_deg},       {"hue_max_deg", o.hsv.hue_max_deg},
              {"saturation_min", o.hsv.saturation_min}, {"saturation_max", o.hsv.saturation_max},
              {"value_min", o.hsv.value_min},           {"value_max", o.hsv.value_max}};
  j["outliers"] = to_string(o.outliers);
  j["fringe_filter"] = o.fringe_filter;
  j["fringe_sigma"] = o.fringe_sigma;
  j["gate_sigma"] = o.gate_sigma;
  j["ball_radius_m"] = o.ball_radius_m;
  j["depth_noise"] = {{"baseline_m", o.depth_noise.baseline_m},
                      {"subpixel_px", o.depth_noise.subpixel_px},
                      {"focal_px", o.depth_noise.focal_px}};
  j["center"] = to_string(o.center);
  j["pixel_dropout"] = o.pixel_dropout;
  j["min_points"] = o.min_points;
  return j.dump(2) + "\n";
}

}  // namespace intercept::detection
