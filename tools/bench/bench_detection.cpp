// Detection benchmarks on one organized 640 x 480 cloud (307,200 points) rendered by the
// sim's DepthCamera: the paper's orange ball (about 300 pixels, 1.13 m away) on a grey floor.
//   BM_ScanCloud/640x480         a loop that only reads every point's packed rgb word once:
//                                the memory-bandwidth floor of any detector
//   BM_Detect/640x480            Detector::detect, defaults (RGB box, robust cluster, fringe
//                                filter, centroid, bias-corrected centre and covariance)
//   BM_Detect/640x480_paper      the paper's method only (no cluster stage)
//   BM_Detect/640x480_hsv        the HSV threshold instead of the RGB box
//   BM_DetectPclFilters/640x480  the paper's method from PCL's stock filters
//                                (ConditionalRemoval, mean/stddev pass, compute3DCentroid)
// Run on one core: taskset -c 1 build/bin/intercept_bench --benchmark_filter=Detect\|Scan

#include <benchmark/benchmark.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "intercept/detection/detector.hpp"
#include "intercept/detection/pcl_reference_pipeline.hpp"
#include "intercept/sim/depth_camera.hpp"
#include "intercept/sim/random.hpp"
#include "intercept/sim/scene.hpp"

namespace {

using intercept::detection::ColoredCloud;
using intercept::detection::ColoredPoint;
using intercept::detection::Detector;
using intercept::detection::DetectorOptions;

// The camera 0.5 m above the floor, looking at the ball 1.13 m away.
const ColoredCloud& bench_cloud() {
  static const ColoredCloud cloud = [] {
    intercept::sim::DepthCamera camera;
    intercept::sim::Scene scene;
    const double range = 1.13;
    const double height = 0.5;
    const double r = scene.ball.radius_m;
    scene.ball.p_world = {std::sqrt(range * range - (height - r) * (height - r)), 0.0, r};
    const Eigen::Vector3d eye(0.0, 0.0, height);
    const Eigen::Vector3d z = (scene.ball.p_world - eye).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
    T_world_camera.linear() << x, z.cross(x), z;
    T_world_camera.translation() = eye;
    intercept::sim::Rng rng(1);
    ColoredCloud out;
    camera.render(scene, T_world_camera, rng, out);
    return out;
  }();
  return cloud;
}

DetectorOptions bench_options() {
  DetectorOptions options;
  options.depth_noise = intercept::sim::DepthCameraOptions{}.noise;
  return options;
}

void scan_cloud(benchmark::State& bench) {
  const ColoredCloud& cloud = bench_cloud();
  const ColoredPoint* points = cloud.points.data();
  const std::size_t count = cloud.points.size();
  for (auto _ : bench) {
    std::uint32_t acc = 0;
    for (std::size_t i = 0; i < count; ++i) {
      // The packed b, g, r, a word (PCL's rgba), one 32-bit load per point.
      std::uint32_t rgba;
      std::memcpy(&rgba,
                  reinterpret_cast<const unsigned char*>(points + i) + offsetof(ColoredPoint, b),
                  sizeof rgba);
      acc += rgba;
    }
    benchmark::DoNotOptimize(acc);
  }
  bench.SetItemsProcessed(bench.iterations() * static_cast<std::int64_t>(count));
  bench.SetBytesProcessed(bench.iterations() *
                          static_cast<std::int64_t>(count * sizeof(ColoredPoint)));
}
BENCHMARK(scan_cloud)->Name("BM_ScanCloud/640x480")->Unit(benchmark::kMicrosecond);

void detect(benchmark::State& bench, DetectorOptions options) {
  const ColoredCloud& cloud = bench_cloud();
  Detector detector(options);
  std::size_t points = 0;
  for (auto _ : bench) {
    const auto detection = detector.detect(cloud);
    benchmark::DoNotOptimize(detection);
    points = detection.cluster_points;
  }
  bench.counters["ball_points"] = static_cast<double>(points);
  bench.SetItemsProcessed(bench.iterations() * static_cast<std::int64_t>(cloud.points.size()));
}
BENCHMARK_CAPTURE(detect, default, bench_options())
    ->Name("BM_Detect/640x480")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(detect, paper,
                  [] {
                    DetectorOptions o = bench_options();
                    o.outliers = intercept::detection::OutlierRejection::kPaper;
                    return o;
                  }())
    ->Name("BM_Detect/640x480_paper")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(detect, hsv,
                  [] {
                    DetectorOptions o = bench_options();
                    o.color_space = intercept::detection::ColorSpace::kHsv;
                    return o;
                  }())
    ->Name("BM_Detect/640x480_hsv")
    ->Unit(benchmark::kMicrosecond);

void detect_pcl_filters(benchmark::State& bench) {
  intercept::detection::PclReferencePipeline pipeline(bench_options());
  pipeline.set_input(bench_cloud());  // the copy into a pcl::PointCloud is not timed
  std::size_t points = 0;
  for (auto _ : bench) {
    const auto detection = pipeline.run();
    benchmark::DoNotOptimize(detection);
    points = detection.color_points;
  }
  bench.counters["ball_points"] = static_cast<double>(points);
  bench.SetItemsProcessed(bench.iterations() *
                          static_cast<std::int64_t>(bench_cloud().points.size()));
}
BENCHMARK(detect_pcl_filters)->Name("BM_DetectPclFilters/640x480")->Unit(benchmark::kMicrosecond);

}  // namespace
