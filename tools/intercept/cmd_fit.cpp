// intercept fit: split recorded tracks into free flights and fit each with
// the batch trajectory fit (gravity + drag, optionally + Magnus). A fit that
// does not converge is still printed (Ceres' last iterate), marked
// "(not converged)" in the table and with a note on stderr. Each segment is
// judged by estimation::check_flight_plausibility ("ballistic"; a segment
// that is not a free flight is still printed, with its "reason", a note on
// stderr, and exit 0). --prior-out pools the converged ballistic fits of every
// file into a FlightPrior (flight_prior.hpp).

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <span>

#include "cli_common.hpp"
#include "intercept/estimation/flight_plausibility.hpp"
#include "intercept/estimation/flight_prior.hpp"
#include "intercept/estimation/segmentation.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/estimation/trajectory_fit.hpp"
#include "intercept/prediction/error.hpp"

namespace intercept::cli {
namespace {

struct FitArgs : TrackInputArgs {
  std::vector<std::string> tracks;
  std::string model = "drag";
  std::string prior_out;
  bool json = false;
};

// The first pass over one file: every row is read (bad input is an error
// before any output) and the first streaming block goes through the time
// column check the streaming segmentation runs (segmentation.hpp), so a file
// in the wrong time unit fails here too.
estimation::ReadStats check_file(const std::string& path,
                                 const estimation::ReadOptions& read_options,
                                 const estimation::SegmentationOptions& segmentation) {
  std::error_code status_error;
  if (std::filesystem::exists(path, status_error) &&
      !std::filesystem::is_regular_file(path, status_error)) {
    throw Error(path +
                ": fit needs a regular file (it reads it twice: checked, then streamed); save a "
                "pipe's output to a file first");
  }
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the track file");
  estimation::TrackReader reader(in, path, read_options);
  estimation::Track first_block;
  first_block.source = path;
  const std::size_t cap = estimation::SegmentStreamOptions{}.max_block_samples;
  while (std::optional<estimation::TrackSample> sample = reader.next()) {
    if (first_block.size() < cap) first_block.samples.push_back(*sample);
  }
  reader.require_rows();
  estimation::check_time_column(first_block, segmentation);
  return reader.stats();
}

// Streams one file (the second pass) through the segmentation block by block
// (stream_free_flights) and prints each segment's fit as it comes, so memory
// stays bounded however long the file (segmentation.hpp, "Streaming"). The
// converged ballistic fits are added to `prior_samples`.
void fit_file(const FitArgs& args, const std::string& path, const estimation::ReadStats& stats,
              const estimation::ReadOptions& read_options,
              const estimation::SegmentationOptions& segmentation,
              const estimation::TrajectoryFitOptions& fit_options, const std::string& indent,
              std::vector<estimation::PriorSample>& prior_samples, std::ostream& os) {
  estimation::PlausibilityOptions plausibility;
  plausibility.model = fit_options.model;
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the track file");
  estimation::TrackReader reader(in, path, read_options);
  if (args.json) {
    os << indent << "{\n"
       << indent << "  \"track\": " << nlohmann::json(path).dump() << ",\n"
       << indent << "  \"segments\": [";
  } else {
    std::printf("track %s: %zu samples, model %s\n", path.c_str(), stats.rows_read,
                args.model.c_str());
    std::printf("%3s %9s %9s %7s %8s %8s %7s %24s %24s\n", "#", "t_start", "t_end", "samples",
                "rms_mm", "max_mm", "k[1/m]", "v0 [m/s]", "spin [rad/s]");
  }
  std::size_t s = 0;
  std::size_t not_converged = 0;
  std::size_t not_ballistic = 0;
  const auto fit_block = [&](const estimation::Track& block,
                             std::span<const estimation::FlightSegment> segments) {
    for (const estimation::FlightSegment& segment : segments) {
      const std::vector<estimation::Measurement> measurements =
          estimation::segment_measurements(block, segment, args.sigma);
      const estimation::TrajectoryFitResult fit =
          estimation::fit_trajectory(measurements, segment.t_start_s, fit_options);
      const estimation::FlightPlausibility plausible =
          estimation::check_flight_plausibility(fit, measurements, plausibility);
      if (!fit.converged) {
        ++not_converged;
        std::cerr << "note: " << path << ": segment " << s << " (t " << segment.t_start_s << " to "
                  << segment.t_end_s << " s): the fit did not converge (" << fit.message << ")\n";
      }
      if (!plausible.ballistic) {
        ++not_ballistic;
        std::cerr << "note: " << path << ": segment " << s << " (t " << segment.t_start_s << " to "
                  << segment.t_end_s
                  << " s) is not a free flight (ballistic false): " << plausible.reason << "\n";
      } else if (fit.converged) {
        prior_samples.push_back(fit.to_prior_sample());
      }
      if (segment.end_reason == estimation::SegmentEnd::kSampleCap) {
        std::cerr << "note: " << path << ": segment " << s << " (t " << segment.t_start_s << " to "
                  << segment.t_end_s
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
        entry["ballistic"] = plausible.ballistic;
        if (!plausible.ballistic) entry["reason"] = plausible.reason;
        os << (s == 0 ? "\n    " : ",\n    ") << indent << entry.dump();
      } else {
        char v0[64];
        char spin[64] = "-";
        std::snprintf(v0, sizeof v0, "(%.2f, %.2f, %.2f)", fit.v_world.x(), fit.v_world.y(),
                      fit.v_world.z());
        if (fit_options.fit_spin) {
          std::snprintf(spin, sizeof spin, "(%.0f, %.0f, %.0f)", fit.spin_world.x(),
                        fit.spin_world.y(), fit.spin_world.z());
        }
        std::printf("%3zu %9.4f %9.4f %7zu %8.2f %8.2f %7.3f %24s %24s%s%s\n", s, segment.t_start_s,
                    segment.t_end_s, measurements.size(), 1e3 * fit.rms_m, 1e3 * fit.max_residual_m,
                    fit.drag_k, v0, spin, fit.converged ? "" : "  (not converged)",
                    plausible.ballistic ? "" : "  (not ballistic)");
      }
      ++s;
    }
  };
  estimation::stream_free_flights(reader, segmentation, {}, fit_block);
  if (args.json) {
    os << (s == 0 ? "]\n" : "\n" + indent + "  ]\n") << indent << "}";
  } else {
    std::string extra;
    if (not_converged > 0) extra += ", " + std::to_string(not_converged) + " fit(s) not converged";
    if (not_ballistic > 0) extra += ", " + std::to_string(not_ballistic) + " not ballistic";
    std::printf("%zu free-flight segments%s\n", s, extra.c_str());
  }
}

int run_fit(const FitArgs& args, std::ostream& os) {
  validate_track_input(args);
  const estimation::ReadOptions read_options = make_read_options(args);
  estimation::SegmentationOptions segmentation;
  segmentation.max_gap_s = args.max_gap;
  estimation::TrajectoryFitOptions fit_options;
  fit_options.fit_spin = args.model == "drag-magnus";

  // Pass 1, every file before any output.
  std::vector<estimation::ReadStats> stats;
  for (const std::string& path : args.tracks) {
    stats.push_back(check_file(path, read_options, segmentation));
    if (stats.back().rows_skipped > 0) {
      std::cerr << "note: " << path << ": skipped " << stats.back().rows_skipped
                << " bad row(s); first: " << stats.back().first_skipped << "\n";
    }
  }

  // Pass 2: one file prints one object; several print {"files": [object, ...]}.
  std::vector<estimation::PriorSample> prior_samples;
  const bool several = args.tracks.size() > 1;
  if (args.json && several) os << "{\n  \"files\": [\n";
  for (std::size_t f = 0; f < args.tracks.size(); ++f) {
    if (!args.json && f > 0) std::printf("\n");
    fit_file(args, args.tracks[f], stats[f], read_options, segmentation, fit_options,
             several ? "    " : "", prior_samples, os);
    if (args.json) os << (several && f + 1 < args.tracks.size() ? ",\n" : "\n");
  }
  if (args.json && several) os << "  ]\n}\n";
  os.flush();

  if (!args.prior_out.empty()) {
    if (prior_samples.size() < 2) {
      throw Error("--prior-out: a prior needs at least 2 converged ballistic segments, the " +
                  std::to_string(args.tracks.size()) + " file(s) gave " +
                  std::to_string(prior_samples.size()));
    }
    estimation::FlightPrior prior = estimation::fit_flight_prior(prior_samples, args.model);
    prior.files = args.tracks.size();
    prior.sources = args.tracks;
    estimation::write_flight_prior(args.prior_out, prior);
    std::cerr << "note: wrote the " << args.model << " prior of " << prior.segments
              << " converged ballistic segment(s) from " << prior.files << " file(s) to "
              << args.prior_out << "\n";
  }
  return 0;
}

}  // namespace

Command add_fit_command(CLI::App& root) {
  auto args = std::make_shared<FitArgs>();
  CLI::App* app = root.add_subcommand(
      "fit",
      "Split recorded tracks into free-flight segments (at impacts and gaps) and fit each with "
      "gravity + drag (k free) or gravity + drag + Magnus (k and spin free); ENU, z up, SI units. "
      "Several files print {\"files\": [one object per file]}. Every segment says whether it is "
      "a free flight (\"ballistic\"; when false a \"reason\" and a note on stderr: still exit 0)");
  app->add_option("tracks", args->tracks, "Track files (CSV: t,x,y,z[,sx,sy,sz])")
      ->required()
      ->type_name("TRACK.csv...");
  app->add_option("--model", args->model, "drag or drag-magnus")
      ->check(CLI::IsMember({"drag", "drag-magnus"}))
      ->capture_default_str();
  app->add_option("--prior-out", args->prior_out,
                  "Write a prior over k and spin (velocity frame) pooled from the converged "
                  "ballistic segments of all files (JSON, flight_prior.hpp)")
      ->type_name("PRIOR.json");
  add_track_input_options(app, *args);
  app->add_flag("--json", args->json, "One JSON document on stdout");
  return {app, [args](std::ostream& os) { return run_fit(*args, os); }};
}

}  // namespace intercept::cli
