// intercept fit: split a recorded track into free flights and fit each with
// the batch trajectory fit (gravity + drag, optionally + Magnus). A fit that
// does not converge is still printed (Ceres' last iterate), marked
// "(not converged)" in the table and with a note on stderr.

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <span>

#include "cli_common.hpp"
#include "intercept/estimation/segmentation.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/estimation/trajectory_fit.hpp"
#include "intercept/prediction/error.hpp"

namespace intercept::cli {
namespace {

struct FitArgs : TrackInputArgs {
  std::string track;
  std::string model = "drag";
  bool json = false;
};

// Two passes over the file: the first reads every row (bad input is an error
// before any output), the second streams it through the segmentation block by
// block (stream_free_flights) and prints each segment's fit as it comes, so
// memory stays bounded however long the file (segmentation.hpp, "Streaming").
int run_fit(const FitArgs& args) {
  validate_track_input(args);
  std::error_code status_error;
  if (std::filesystem::exists(args.track, status_error) &&
      !std::filesystem::is_regular_file(args.track, status_error)) {
    throw Error(args.track +
                ": fit needs a regular file (it reads it twice: checked, then streamed); save a "
                "pipe's output to a file first");
  }
  estimation::ReadOptions read_options;
  read_options.up = estimation::parse_up_axis(args.up);
  read_options.skip_bad_rows = args.skip_bad_rows;
  const estimation::ReadStats stats = estimation::scan_track(args.track, read_options);
  if (stats.rows_skipped > 0) {
    std::cerr << "note: " << args.track << ": skipped " << stats.rows_skipped
              << " bad row(s); first: " << stats.first_skipped << "\n";
  }

  estimation::SegmentationOptions segmentation;
  segmentation.max_gap_s = args.max_gap;
  estimation::TrajectoryFitOptions fit_options;
  fit_options.fit_spin = args.model == "drag-magnus";

  std::ifstream in(args.track);
  if (!in) throw Error(args.track + ": cannot open the track file");
  estimation::TrackReader reader(in, args.track, read_options);
  if (args.json) {
    std::cout << "{\n  \"track\": " << nlohmann::json(args.track).dump() << ",\n  \"segments\": [";
  } else {
    std::printf("track %s: %zu samples, model %s\n", args.track.c_str(), stats.rows_read,
                args.model.c_str());
    std::printf("%3s %9s %9s %7s %8s %8s %7s %24s %24s\n", "#", "t_start", "t_end", "samples",
                "rms_mm", "max_mm", "k[1/m]", "v0 [m/s]", "spin [rad/s]");
  }
  std::size_t s = 0;
  std::size_t not_converged = 0;
  const auto fit_block = [&](const estimation::Track& block,
                             std::span<const estimation::FlightSegment> segments) {
    for (const estimation::FlightSegment& segment : segments) {
      const std::vector<estimation::Measurement> measurements =
          estimation::segment_measurements(block, segment, args.sigma);
      const estimation::TrajectoryFitResult fit =
          estimation::fit_trajectory(measurements, segment.t_start_s, fit_options);
      if (!fit.converged) {
        ++not_converged;
        std::cerr << "note: " << args.track << ": segment " << s << " (t " << segment.t_start_s
                  << " to " << segment.t_end_s << " s): the fit did not converge (" << fit.message
                  << ")\n";
      }
      if (segment.end_reason == estimation::SegmentEnd::kSampleCap) {
        std::cerr << "note: " << args.track << ": segment " << s << " (t " << segment.t_start_s
                  << " to " << segment.t_end_s
                  << " s) was still in flight at the end of a streaming block of "
                  << estimation::SegmentStreamOptions{}.max_block_samples
                  << " samples (it started in the block's first half): split there\n";
      }
      if (args.json) {
        nlohmann::json entry;
        entry["t_start"] = segment.t_start_s;
        entry["t_end"] = segment.t_end_s;
        entry["samples"] = measurements.size();
        entry["p0"] = to_json(fit.p_world);
        entry["v0"] = to_json(fit.v_world);
        entry["k"] = fit.drag_k;
        entry["spin"] = fit_options.fit_spin ? to_json(fit.spin_world) : nlohmann::json(nullptr);
        entry["rms_m"] = fit.rms_m;
        entry["max_residual_m"] = fit.max_residual_m;
        entry["reduced_chi2"] = fit.reduced_chi2;
        entry["covariance"] = to_json(fit.covariance);
        std::cout << (s == 0 ? "\n    " : ",\n    ") << entry.dump();
      } else {
        char v0[64];
        char spin[64] = "-";
        std::snprintf(v0, sizeof v0, "(%.2f, %.2f, %.2f)", fit.v_world.x(), fit.v_world.y(),
                      fit.v_world.z());
        if (fit_options.fit_spin) {
          std::snprintf(spin, sizeof spin, "(%.0f, %.0f, %.0f)", fit.spin_world.x(),
                        fit.spin_world.y(), fit.spin_world.z());
        }
        std::printf("%3zu %9.4f %9.4f %7zu %8.2f %8.2f %7.3f %24s %24s%s\n", s, segment.t_start_s,
                    segment.t_end_s, measurements.size(), 1e3 * fit.rms_m, 1e3 * fit.max_residual_m,
                    fit.drag_k, v0, spin, fit.converged ? "" : "  (not converged)");
      }
      ++s;
    }
  };
  estimation::stream_free_flights(reader, segmentation, {}, fit_block);
  if (args.json) {
    std::cout << (s == 0 ? "]\n}\n" : "\n  ]\n}\n");
  } else {
    std::printf("%zu free-flight segments%s\n", s,
                not_converged > 0
                    ? (", " + std::to_string(not_converged) + " fit(s) not converged").c_str()
                    : "");
  }
  std::cout.flush();
  return 0;
}

}  // namespace

Command add_fit_command(CLI::App& root) {
  auto args = std::make_shared<FitArgs>();
  CLI::App* app = root.add_subcommand(
      "fit",
      "Split a recorded track into free-flight segments (at impacts and gaps) and fit each with "
      "gravity + drag (k free) or gravity + drag + Magnus (k and spin free); ENU, z up, SI units");
  app->add_option("track", args->track, "Track file (CSV: t,x,y,z[,sx,sy,sz])")
      ->required()
      ->type_name("TRACK.csv");
  app->add_option("--model", args->model, "drag or drag-magnus")
      ->check(CLI::IsMember({"drag", "drag-magnus"}))
      ->capture_default_str();
  add_track_input_options(app, *args);
  app->add_flag("--json", args->json, "One JSON document on stdout");
  return {app, [args]() { return run_fit(*args); }};
}

}  // namespace intercept::cli
