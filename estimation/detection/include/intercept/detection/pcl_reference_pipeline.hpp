#pragma once
// PclReferencePipeline: the seed paper's detection (detector.hpp steps 1, 3
// and 4: RGB box, fringe filter, plain centroid) built only from PCL's stock
// filters, as the paper's code would be:
//   pcl::ConditionalRemoval with six PackedRGBComparison (r, g, b >= min, <= max),
//   pcl::computeMeanAndCovarianceMatrix for the mean m and s^2 = trace(C) n / (n - 1),
//   pcl::ConditionalRemoval with a TfQuadraticXYZComparison |p - m|^2 <= (N s)^2,
//   pcl::compute3DCentroid.
// The benchmark's BM_DetectPclFilters and a cross-check of Detector with
// OutlierRejection::kPaper. Not for the per-frame path: PCL's filters allocate.
// No PCL in this header (the PCL cloud lives in the implementation).

#include <Eigen/Core>

#include <cstddef>
#include <memory>

#include "intercept/detection/colored_point.hpp"
#include "intercept/detection/detector.hpp"

namespace intercept::detection {

struct ReferenceDetection {
  bool found = false;                                         ///< color_points >= min_points
  Eigen::Vector3d centroid_camera = Eigen::Vector3d::Zero();  ///< [m], camera optical frame
  std::size_t color_points = 0;
  std::size_t points = 0;  ///< kept by the fringe filter
};

class PclReferencePipeline {
 public:
  /// Uses options.rgb, fringe_filter, fringe_sigma and min_points (RGB only).
  explicit PclReferencePipeline(const DetectorOptions& options = {});
  ~PclReferencePipeline();
  PclReferencePipeline(PclReferencePipeline&&) noexcept;
  PclReferencePipeline& operator=(PclReferencePipeline&&) noexcept;

  /// Copies the cloud into the pipeline's pcl::PointCloud (outside the timed job).
  void set_input(const ColoredCloud& cloud);
  /// Runs the filters on the input.
  ReferenceDetection run();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace intercept::detection
