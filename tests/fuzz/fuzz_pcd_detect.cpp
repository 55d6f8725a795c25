// libFuzzer target: the PCD path of `intercept detect`: the bytes as a .pcd
// file through read_pcd (PCL's reader), the default Detector, and the CLI
// command itself (intercept::cli::run "detect FILE --json").
//
// Invariants:
//   - read_pcd either throws intercept::Error (nothing else) or returns a
//     cloud whose point count is width x height;
//   - the detection passes check_detection (finite found positions, symmetric
//     PSD covariance, ordered counts, zeros when not found);
//   - `intercept detect FILE --json` exits 0 when read_pcd accepted the file
//     and 2 when it rejected it, with the CLI's stderr contract.

#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "cli_common.hpp"
#include "fuzz_detection_support.hpp"
#include "intercept/detection/pcd_io.hpp"
#include "intercept/prediction/error.hpp"

namespace {

using intercept::fuzz::check;
namespace det = intercept::detection;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  intercept::fuzz::silence_stdout();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const intercept::fuzz::ScratchFile file("cloud.pcd");
  static det::Detector detector;
  file.write(std::string_view(reinterpret_cast<const char*>(data), size));

  bool read_ok = false;
  try {
    const det::ColoredCloud cloud = det::read_pcd(file.path());
    read_ok = true;
    check(cloud.points.size() == cloud.width * cloud.height, "cloud size is not width x height",
          std::to_string(cloud.points.size()) + " points, " + std::to_string(cloud.width) + " x " +
              std::to_string(cloud.height));
    intercept::fuzz::check_detection(detector.detect(cloud), detector.options());
  } catch (const intercept::Error&) {
    read_ok = false;
  } catch (const std::exception& e) {
    check(false, "read_pcd/detect threw something other than intercept::Error", e.what());
  }

  const char* argv[] = {"intercept", "detect", file.path().c_str(), "--json"};
  int code = 0;
  std::string err;
  {
    intercept::fuzz::CerrCapture capture;
    code = intercept::cli::run(4, argv);
    err = capture.text();
  }
  intercept::fuzz::check_cli_contract(code, err, "detect FILE --json");
  check(code == (read_ok ? 0 : 2), "detect's exit code disagrees with read_pcd",
        "exit " + std::to_string(code) + ", read_pcd " + (read_ok ? "accepted" : "rejected"));
  return 0;
}
