#include "intercept/detection/pcl_reference_pipeline.hpp"

#include <pcl/common/centroid.h>
#include <pcl/filters/conditional_removal.h>

#include "intercept/detection/pcl_cloud.hpp"

namespace intercept::detection {

using PointT = pcl::PointXYZRGB;
using CloudT = pcl::PointCloud<PointT>;

struct PclReferencePipeline::Impl {
  DetectorOptions options;
  CloudT::Ptr input = std::make_shared<CloudT>();
  CloudT::Ptr colored = std::make_shared<CloudT>();
  CloudT kept;
  pcl::ConditionAnd<PointT>::Ptr color_condition = std::make_shared<pcl::ConditionAnd<PointT>>();
};

PclReferencePipeline::PclReferencePipeline(const DetectorOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.validate();
  impl_->options = options;
  static const char* const kChannel[3] = {"r", "g", "b"};
  for (int k = 0; k < 3; ++k) {
    impl_->color_condition->addComparison(std::make_shared<pcl::PackedRGBComparison<PointT>>(
        kChannel[k], pcl::ComparisonOps::GE, options.rgb.min[k]));
    impl_->color_condition->addComparison(std::make_shared<pcl::PackedRGBComparison<PointT>>(
        kChannel[k], pcl::ComparisonOps::LE, options.rgb.max[k]));
  }
}

PclReferencePipeline::~PclReferencePipeline() = default;
PclReferencePipeline::PclReferencePipeline(PclReferencePipeline&&) noexcept = default;
PclReferencePipeline& PclReferencePipeline::operator=(PclReferencePipeline&&) noexcept = default;

void PclReferencePipeline::set_input(const ColoredCloud& cloud) { *impl_->input = to_pcl(cloud); }

ReferenceDetection PclReferencePipeline::run() {
  Impl& impl = *impl_;
  ReferenceDetection result;

  pcl::ConditionalRemoval<PointT> color_filter;
  color_filter.setCondition(impl.color_condition);
  color_filter.setInputCloud(impl.input);
  color_filter.filter(*impl.colored);
  result.color_points = impl.colored->size();
  if (impl.colored->empty() || impl.colored->size() < impl.options.min_points) return result;

  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  Eigen::Vector4d mean = Eigen::Vector4d::Zero();
  const unsigned n = pcl::computeMeanAndCovarianceMatrix(*impl.colored, covariance, mean);
  const CloudT* kept = impl.colored.get();
  if (impl.options.fringe_filter && n > 1) {
    const double variance = covariance.trace() * n / (n - 1.0);
    const double limit = impl.options.fringe_sigma * std::sqrt(variance);
    // |p - m|^2 - limit^2 <= 0, as p'Ap + 2v'p + c with A = I, v = -m, c = |m|^2 - limit^2.
    const Eigen::Vector3f m = mean.head<3>().cast<float>();
    auto fringe = std::make_shared<pcl::ConditionAnd<PointT>>();
    fringe->addComparison(std::make_shared<pcl::TfQuadraticXYZComparison<PointT>>(
        pcl::ComparisonOps::LE, Eigen::Matrix3f::Identity(), Eigen::Vector3f(-m),
        static_cast<float>(mean.head<3>().squaredNorm() - limit * limit)));
    pcl::ConditionalRemoval<PointT> fringe_filter;
    fringe_filter.setCondition(fringe);
    fringe_filter.setInputCloud(impl.colored);
    fringe_filter.filter(impl.kept);
    kept = &impl.kept;
  }
  result.points = kept->size();
  if (kept->empty()) return result;
  Eigen::Vector4d centroid = Eigen::Vector4d::Zero();
  pcl::compute3DCentroid(*kept, centroid);
  result.centroid_camera = centroid.head<3>();
  result.found = true;
  return result;
}

}  // namespace intercept::detection
