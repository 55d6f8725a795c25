// libFuzzer target: the detector's JSON config reader (detection/detection_config.hpp).
//
// Invariants:
//   - parse_detector_config either throws intercept::Error (never a JSON
//     library exception or anything else) or returns options that validate();
//   - a Detector builds from them (no throw) and the options round-trip:
//     detector_config_json(parse(detector_config_json(o))) is the same document;
//   - the Detector with those options on a small ball cloud, an empty cloud and an
//     all-NaN organized cloud gives detections that pass check_detection
//     (finite found positions, SPD-ish covariance, zeros when not found).

#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "fuzz_detection_support.hpp"
#include "intercept/detection/detection_config.hpp"
#include "intercept/prediction/error.hpp"

namespace {

using intercept::fuzz::check;
namespace det = intercept::detection;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const det::ColoredCloud ball = intercept::fuzz::small_ball_cloud();
  const std::string text(reinterpret_cast<const char*>(data), size);

  det::DetectorOptions options;
  try {
    options = det::parse_detector_config(text, "fuzz.json");
  } catch (const intercept::Error&) {
    return 0;
  } catch (const std::exception& e) {
    check(false, "parse_detector_config threw something other than intercept::Error", e.what());
  }

  try {
    options.validate();
  } catch (const intercept::Error& e) {
    check(false, "accepted config does not validate", e.what());
  }

  const std::string doc = det::detector_config_json(options);
  det::DetectorOptions again;
  try {
    again = det::parse_detector_config(doc, "roundtrip.json");
  } catch (const std::exception& e) {
    check(false, "detector_config_json output does not parse back", e.what() + ("\n" + doc));
  }
  check(det::detector_config_json(again) == doc, "config does not round-trip", doc);

  try {
    det::Detector detector(options);
    intercept::fuzz::check_detection(detector.detect(ball), options);
    intercept::fuzz::check_detection(detector.detect(det::ColoredCloud{}), options);
    det::ColoredCloud holes;
    holes.resize(4, 3);  // organized, every point NaN
    intercept::fuzz::check_detection(detector.detect(holes), options);
    // The same detector again on the ball: the workspace is reused.
    intercept::fuzz::check_detection(detector.detect(ball), options);
  } catch (const std::exception& e) {
    check(false, "Detector threw on accepted options", e.what());
  }
  return 0;
}
