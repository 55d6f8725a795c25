// Track files: reading, writing, delimiters, column names, y-up rotation and
// every malformed case (intercept::Error naming the file and line).

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "intercept/estimation/track_io.hpp"
#include "intercept/prediction/error.hpp"
#include "intercept/testing/matchers.hpp"

namespace intercept::estimation {
namespace {

Track read_text(const std::string& text, const ReadOptions& options = {},
                ReadStats* stats = nullptr) {
  std::istringstream in(text);
  return read_track(in, "mem.csv", options, stats);
}

// The message of the intercept::Error that reading `text` throws ("" if none).
std::string read_error(const std::string& text, const ReadOptions& options = {}) {
  try {
    read_text(text, options);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

Track sample_track(bool with_sigma) {
  Track track;
  track.source = "sample";
  for (int i = 0; i < 5; ++i) {
    TrackSample s;
    s.t_s = 0.1 * i + 1.0 / 3.0;
    s.p_world = {std::sqrt(2.0) * i, -1e-7 * i, 1.25 + std::exp(-i)};
    if (with_sigma) s.sigma_m = Eigen::Vector3d(0.001, 0.002 + i * 1e-4, 0.0035);
    track.samples.push_back(s);
  }
  return track;
}

TEST(TrackIo, WriteThenReadReproducesEveryValueExactly) {
  for (bool with_sigma : {false, true}) {
    // GIVEN a track with awkward numbers, with and without sigma
    const Track track = sample_track(with_sigma);
    // WHEN it is written and read back
    std::ostringstream out;
    write_track(out, track);
    const Track back = read_text(out.str());
    // THEN every value is bit-identical
    ASSERT_EQ(back.size(), track.size());
    EXPECT_EQ(back.has_sigma(), with_sigma);
    for (std::size_t i = 0; i < track.size(); ++i) {
      EXPECT_EQ(back.samples[i].t_s, track.samples[i].t_s);
      EXPECT_EQ(back.samples[i].p_world, track.samples[i].p_world);
      if (with_sigma) {
        EXPECT_EQ(*back.samples[i].sigma_m, *track.samples[i].sigma_m);
      }
    }
  }
}

TEST(TrackIo, WriteToFileAndReadFromFile) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "intercept_test_track_io_roundtrip.csv";
  const Track track = sample_track(true);
  write_track(path.string(), track);
  const Track back = read_track(path.string());
  std::filesystem::remove(path);
  EXPECT_EQ(back.source, path.string());
  ASSERT_EQ(back.size(), track.size());
  EXPECT_EQ(back.samples.back().p_world, track.samples.back().p_world);
}

TEST(TrackIo, EveryDelimiterIsDetected) {
  const char* texts[] = {
      "t,x,y,z\n0,1,2,3\n0.5,4,5,6\n",
      "t;x;y;z\n0;1;2;3\n0.5;4;5;6\n",
      "t\tx\ty\tz\n0\t1\t2\t3\n0.5\t4\t5\t6\n",
      "t x y z\n0 1 2 3\n0.5   4  5 6\n",
      "  t   x y z  \n  0 1\t2 3\n0.5 4 5 6  \n",
      "t , x , y , z\r\n0 , 1 , 2 , 3\r\n0.5,4,5,6\r\n\n\n",
  };
  for (const char* text : texts) {
    SCOPED_TRACE(text);
    const Track track = read_text(text);
    ASSERT_EQ(track.size(), 2u);
    EXPECT_EQ(track.samples[0].t_s, 0.0);
    EXPECT_VEC_NEAR(track.samples[0].p_world, Eigen::Vector3d(1, 2, 3), 0.0);
    EXPECT_EQ(track.samples[1].t_s, 0.5);
    EXPECT_VEC_NEAR(track.samples[1].p_world, Eigen::Vector3d(4, 5, 6), 0.0);
  }
}

TEST(TrackIo, TimeColumnAliasesAnyCaseAndColumnOrder) {
  for (const char* header : {"t,x,y,z", "time,x,y,z", "timestamp,x,y,z", "TIME,X,Y,Z",
                             "TimeStamp,x,Y,z", "\xEF\xBB\xBFt,x,y,z"}) {
    SCOPED_TRACE(header);
    const Track track = read_text(std::string(header) + "\n1.5,1,2,3\n");
    ASSERT_EQ(track.size(), 1u);
    EXPECT_EQ(track.samples[0].t_s, 1.5);
  }
  // Columns in another order, plus an ignored extra column.
  const Track track = read_text("frame,z,y,x,T\n7,3,2,1,0.25\n");
  ASSERT_EQ(track.size(), 1u);
  EXPECT_EQ(track.samples[0].t_s, 0.25);
  EXPECT_VEC_NEAR(track.samples[0].p_world, Eigen::Vector3d(1, 2, 3), 0.0);
}

TEST(TrackIo, SigmaColumnsBecomeTheMeasurementCovariance) {
  const Track track =
      read_text("t,x,y,z,SX,sy,sz\n0,1,2,3,0.001,0.002,0.003\n0.1,1,2,3,1e-3,2e-3,4e-3\n");
  ASSERT_TRUE(track.has_sigma());
  EXPECT_VEC_NEAR(*track.samples[1].sigma_m, Eigen::Vector3d(0.001, 0.002, 0.004), 1e-15);
  const Measurement m = track.measurement(1, 0.5);
  EXPECT_VEC_NEAR(m.R.diagonal(), Eigen::Vector3d(1e-6, 4e-6, 16e-6), 1e-18);
  EXPECT_EQ(m.R(0, 1), 0.0);
  // Without sigma the default applies.
  const Track plain = read_text("t,x,y,z\n0,1,2,3\n");
  EXPECT_FALSE(plain.has_sigma());
  EXPECT_VEC_NEAR(plain.measurement(0, 0.002).R.diagonal(), Eigen::Vector3d::Constant(4e-6), 1e-18);
}

TEST(TrackIo, YUpFilesAreRotatedIntoEnuZUp) {
  // GIVEN a y-up file: the ball 1.5 m up (y), 2 m towards the viewer (z), falling in y
  ReadOptions options;
  options.up = UpAxis::kY;
  const Track track = read_text("t,x,y,z,sx,sy,sz\n0,0.5,1.5,2.0,0.001,0.002,0.003\n", options);
  // THEN up is z and the viewer direction is -y: (x, y, z) -> (x, -z, y)
  EXPECT_VEC_NEAR(track.samples[0].p_world, Eigen::Vector3d(0.5, -2.0, 1.5), 0.0);
  EXPECT_VEC_NEAR(*track.samples[0].sigma_m, Eigen::Vector3d(0.001, 0.003, 0.002), 0.0);
  // AND the mapping is a proper rotation (orthonormal, det +1)
  Eigen::Matrix3d R;
  for (int c = 0; c < 3; ++c) R.col(c) = to_enu(Eigen::Vector3d::Unit(c), UpAxis::kY);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-15);
  EXPECT_VEC_NEAR(R * R.transpose(), Eigen::Matrix3d::Identity(), 1e-15);
  EXPECT_VEC_NEAR(R * Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ(), 0.0);
  EXPECT_EQ(parse_up_axis("Y"), UpAxis::kY);
  EXPECT_THROW(parse_up_axis("x"), Error);
}

TEST(TrackIo, StreamingReaderYieldsOneSampleAtATime) {
  std::istringstream in("t,x,y,z\n0,1,2,3\n0.1,1,2,3\n0.2,1,2,3\n");
  TrackReader reader(in, "stream");
  EXPECT_FALSE(reader.has_sigma());
  int count = 0;
  while (std::optional<TrackSample> s = reader.next()) {
    EXPECT_NEAR(s->t_s, 0.1 * count, 1e-15);
    ++count;
  }
  EXPECT_EQ(count, 3);
  EXPECT_EQ(reader.stats().rows_read, 3u);
}

struct Malformed {
  const char* name;
  const char* text;
  const char* where;  // "mem.csv:LINE:" expected in the message
  const char* what;   // another fragment expected in the message
};

std::string malformed_name(const ::testing::TestParamInfo<Malformed>& param_info) {
  return param_info.param.name;
}

class MalformedTrack : public ::testing::TestWithParam<Malformed> {};

TEST_P(MalformedTrack, ThrowsAnErrorNamingTheFileAndLine) {
  const Malformed& c = GetParam();
  const std::string message = read_error(c.text);
  ASSERT_FALSE(message.empty()) << c.name << " did not throw";
  EXPECT_NE(message.find(c.where), std::string::npos) << message;
  EXPECT_NE(message.find(c.what), std::string::npos) << message;
}

INSTANTIATE_TEST_SUITE_P(
    TrackIo, MalformedTrack,
    ::testing::Values(
        Malformed{"empty", "", "mem.csv:1:", "empty"},
        Malformed{"blank_lines_only", "\n  \n\n", "mem.csv:", "empty"},
        Malformed{"header_only", "t,x,y,z\n", "mem.csv:1:", "no data rows"},
        Malformed{"missing_column", "t,x,y\n0,1,2\n", "mem.csv:1:", "missing column 'z'"},
        Malformed{"missing_time", "x,y,z\n1,2,3\n", "mem.csv:1:", "missing column 't'"},
        Malformed{"partial_sigma", "t,x,y,z,sx,sy\n0,1,2,3,1,1\n", "mem.csv:1:", "'sz'"},
        Malformed{"duplicate_column", "t,x,y,z,x\n0,1,2,3,4\n", "mem.csv:1:", "duplicate"},
        Malformed{"text_in_number", "t,x,y,z\n0,1,2,3\n0.1,1,abc,3\n",
                  "mem.csv:3:", "column 'y': expected a number, got 'abc'"},
        Malformed{"number_with_suffix", "t,x,y,z\n0,1,2,3m\n", "mem.csv:2:", "column 'z'"},
        Malformed{"empty_field", "t,x,y,z\n0,,2,3\n", "mem.csv:2:", "column 'x'"},
        Malformed{"nan", "t,x,y,z\n0,1,2,3\n0.1,nan,2,3\n", "mem.csv:3:", "finite"},
        Malformed{"inf", "t,x,y,z\n0,1,2,3\n0.1,1,2,-inf\n", "mem.csv:3:", "finite"},
        Malformed{"nan_time", "t,x,y,z\nNaN,1,2,3\n", "mem.csv:2:", "column 't'"},
        Malformed{"too_few_fields", "t,x,y,z\n0,1,2\n", "mem.csv:2:", "got 3"},
        Malformed{"too_many_fields", "t,x,y,z\n0,1,2,3,4\n", "mem.csv:2:", "got 5"},
        Malformed{"time_decreasing", "t,x,y,z\n0,1,2,3\n0.2,1,2,3\n0.1,1,2,3\n",
                  "mem.csv:4:", "strictly increasing"},
        Malformed{"time_duplicate", "t,x,y,z\n0,1,2,3\n\n0,1,2,3\n", "mem.csv:4:", "repeats"},
        Malformed{"sigma_zero", "t,x,y,z,sx,sy,sz\n0,1,2,3,0,1,1\n", "mem.csv:2:", "'sx'"},
        // Wrong or mixed delimiters: named, never a silent misparse.
        Malformed{"rows_not_the_header_delimiter", "t;x;y;z\n0,1,2,3\n",
                  "mem.csv:2:", "holds ',' but the header's delimiter is ';'"},
        Malformed{"row_with_another_delimiter", "t,x,y,z\n0,1,2,3\n0.1;1;2;3\n",
                  "mem.csv:3:", "holds ';' but the header's delimiter is ','"},
        Malformed{"header_mixing_delimiters", "t,x;y,z\n0,1,2,3\n",
                  "mem.csv:1:", "column 'x;y' holds ';'"},
        Malformed{"header_tab_inside_comma", "t,x\ty,z\n0,1,2,3\n", "mem.csv:1:", "holds tab"},
        Malformed{"unknown_delimiter_pipe", "t|x|y|z\n0|1|2|3\n",
                  "mem.csv:1:", "one single column 't|x|y|z': the delimiter is not one of"},
        Malformed{"unknown_delimiter_colon", "t:x:y:z\n0:1:2:3\n",
                  "mem.csv:1:", "delimiter is not one of"},
        Malformed{"pipe_in_comma_header", "t,x,y,z|w\n0,1,2,3\n", "mem.csv:1:", "holds '|'"},
        Malformed{"decimal_comma", "t;x;y;z\n0;1,5;2;3\n",
                  "mem.csv:2:", "column 'x': expected a number, got '1,5' (this holds ','"},
        Malformed{"commas_in_a_space_file", "t x y z\n0 1 2 3\n0.1, 1, 2, 3\n",
                  "mem.csv:3:", "delimiter is spaces"},
        Malformed{"semicolons_in_a_tab_file", "t\tx\ty\tz\n0\t1\t2\t3\n0.1;1;2;3\n",
                  "mem.csv:3:", "delimiter is tab"}),
    malformed_name);

TEST(TrackIo, TabsPaddingCommaFieldsAreNotAMixedDelimiter) {
  // Padding is not a delimiter: tabs and spaces around ',' or ';' fields are trimmed.
  const Track track = read_text("t ,\tx, y ,z\n0,\t1, 2 ,3\n0.1\t,1,2,3\n");
  ASSERT_EQ(track.size(), 2u);
  EXPECT_EQ(track.samples[0].p_world, Eigen::Vector3d(1, 2, 3));
  // AND a wrongly delimited row is skipped and counted like any bad row
  ReadOptions skip;
  skip.skip_bad_rows = true;
  ReadStats stats;
  const Track kept = read_text("t,x,y,z\n0,1,2,3\n0.1;1;2;3\n0.2,1,2,3\n", skip, &stats);
  EXPECT_EQ(kept.size(), 2u);
  EXPECT_EQ(stats.rows_skipped, 1u);
  EXPECT_NE(stats.first_skipped.find("mem.csv:3:"), std::string::npos) << stats.first_skipped;
}

TEST(TrackIo, MissingFileIsAnErrorNamingIt) {
  try {
    read_track("/nonexistent/dir/track.csv");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/track.csv"), std::string::npos);
  }
}

TEST(TrackIo, SkipBadRowsSkipsAndCountsThem) {
  // GIVEN a file with three bad rows among four good ones
  const std::string text =
      "t,x,y,z\n"
      "0,1,2,3\n"
      "0.1,1,oops,3\n"  // line 3: text
      "0.2,1,2,3\n"
      "0.2,1,2,3\n"    // line 5: duplicate time
      "0.3,inf,2,3\n"  // line 6: not finite
      "0.4,1,2,3\n"
      "0.5,1,2,3\n";
  ReadOptions options;
  options.skip_bad_rows = true;
  ReadStats stats;
  // WHEN read with skip_bad_rows
  const Track track = read_text(text, options, &stats);
  // THEN the good rows remain and the bad ones are counted, the first named
  ASSERT_EQ(track.size(), 4u);
  EXPECT_EQ(track.samples[2].t_s, 0.4);
  EXPECT_EQ(stats.rows_read, 4u);
  EXPECT_EQ(stats.rows_skipped, 3u);
  EXPECT_NE(stats.first_skipped.find("mem.csv:3:"), std::string::npos) << stats.first_skipped;
  // AND without the option the first bad row is an error
  EXPECT_NE(read_error(text).find("mem.csv:3:"), std::string::npos);
  // AND header problems or no good row at all stay errors
  EXPECT_NE(read_error("t,x,y\n0,1,2\n", options).find("mem.csv:1:"), std::string::npos);
  EXPECT_NE(read_error("t,x,y,z\n0,a,2,3\n0,b,2,3\n", options).find("all 2 skipped"),
            std::string::npos);
}

TEST(TrackIo, WriteRefusesAnInvalidTrack) {
  Track track = sample_track(false);
  track.samples[3].t_s = track.samples[2].t_s;
  std::ostringstream out;
  EXPECT_THROW(write_track(out, track), Error);
  Track mixed = sample_track(false);
  mixed.samples[1].sigma_m = Eigen::Vector3d::Constant(0.001);
  EXPECT_THROW(write_track(out, mixed), Error);
}

TEST(TrackIo, MedianPeriod) {
  Track track;
  for (double t : {0.0, 0.01, 0.02, 0.05, 0.06})
    track.samples.push_back({t, Eigen::Vector3d::Zero(), std::nullopt});
  EXPECT_NEAR(track.median_period_s(), 0.01, 1e-12);
  track.samples.pop_back();
  EXPECT_NEAR(track.median_period_s(), 0.01, 1e-12);
}

}  // namespace
}  // namespace intercept::estimation
