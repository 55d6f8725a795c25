// libFuzzer target: the track reader (estimation/track_io.hpp) on arbitrary text.
//
// Input: one option byte (bit 0: --up y, bit 1: skip_bad_rows), then the file's bytes.
// Invariants:
//   - read_track either throws intercept::Error (nothing else) or returns a
//     non-empty track that validates (finite, time strictly increasing,
//     sigma > 0), with every sample's sigma present or absent together and
//     ReadStats::rows_read equal to the samples;
//   - without skip_bad_rows nothing is skipped;
//   - the streaming TrackReader yields the same samples;
//   - write_track then read_track gives back exactly the same samples
//     (shortest round-trip formatting), in the z-up frame.

#include <cstddef>
#include <cstdint>
#include <exception>
#include <sstream>
#include <string>

#include "fuzz_support.hpp"
#include "intercept/estimation/track_io.hpp"
#include "intercept/prediction/error.hpp"

namespace {

using intercept::fuzz::check;
namespace est = intercept::estimation;

bool same_sample(const est::TrackSample& a, const est::TrackSample& b) {
  if (a.t_s != b.t_s || a.p_world != b.p_world) return false;
  if (a.sigma_m.has_value() != b.sigma_m.has_value()) return false;
  return !a.sigma_m || *a.sigma_m == *b.sigma_m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  intercept::fuzz::ByteReader bytes(data, size);
  const std::uint8_t flags = bytes.u8();
  est::ReadOptions options;
  options.up = (flags & 1) ? est::UpAxis::kY : est::UpAxis::kZ;
  options.skip_bad_rows = (flags & 2) != 0;
  const std::string text(bytes.rest());

  est::Track track;
  est::ReadStats stats;
  try {
    std::istringstream in(text);
    track = est::read_track(in, "fuzz.csv", options, &stats);
  } catch (const intercept::Error&) {
    return 0;  // a rejected file: the documented outcome
  } catch (const std::exception& e) {
    check(false, "read_track threw something other than intercept::Error", e.what());
  }

  check(!track.empty(), "read_track returned an empty track");
  try {
    track.validate();
  } catch (const intercept::Error& e) {
    check(false, "read_track returned a track that does not validate", e.what());
  }
  check(stats.rows_read == track.size(), "ReadStats::rows_read differs from the samples");
  if (!options.skip_bad_rows) check(stats.rows_skipped == 0, "rows skipped without skip_bad_rows");
  if (stats.rows_skipped > 0) check(!stats.first_skipped.empty(), "skipped rows without a reason");
  const bool sigma = track.samples.front().sigma_m.has_value();
  for (const auto& s : track.samples) {
    check(s.sigma_m.has_value() == sigma, "sigma present on some samples only");
  }
  check(track.has_sigma() == sigma, "Track::has_sigma() disagrees with the samples");

  // The streaming reader sees the same samples.
  {
    std::istringstream in(text);
    est::TrackReader reader(in, "fuzz.csv", options);
    std::size_t i = 0;
    while (auto sample = reader.next()) {
      check(i < track.size() && same_sample(*sample, track.samples[i]),
            "TrackReader and read_track disagree");
      ++i;
    }
    check(i == track.size(), "TrackReader yields fewer samples than read_track");
    check(reader.has_sigma() == sigma, "TrackReader::has_sigma() disagrees");
  }

  // Round trip through the writer (z up, shortest round-trip numbers).
  std::ostringstream out;
  try {
    est::write_track(out, track);
  } catch (const intercept::Error& e) {
    check(false, "write_track rejected a track read_track accepted", e.what());
  }
  est::Track again;
  try {
    std::istringstream in(out.str());
    again = est::read_track(in, "roundtrip.csv");
  } catch (const intercept::Error& e) {
    check(false, "read_track rejected write_track's output", e.what());
  }
  check(again.size() == track.size(), "round trip changed the sample count");
  for (std::size_t i = 0; i < track.size(); ++i) {
    check(same_sample(again.samples[i], track.samples[i]), "round trip changed a sample",
          "row " + std::to_string(i));
  }
  return 0;
}
