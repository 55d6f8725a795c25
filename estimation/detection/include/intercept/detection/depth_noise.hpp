#pragma once
// Depth noise of an active-stereo camera (Intel RealSense D435 class).
//
//   sigma_z(z) = z^2 * subpixel / (f_px * baseline)              [m]
//
// z: depth along the optical axis [m]; f_px: focal length [px]; baseline [m];
// subpixel: disparity noise [px]. About 4 mm at 1 m, 15 mm at 2 m, 34 mm at
// 3 m for 848 px over 85 deg (NOTES.md). The noise is on the depth, i.e.
// along the pixel's ray, not on the Euclidean range. Note the square of the
// range, not of the RMS (one public Gazebo plugin squares the RMS by mistake).

namespace intercept::detection {

struct DepthNoiseModel {
  double baseline_m = 0.05;
  double subpixel_px = 0.08;
  double focal_px =
      554.3827128226441;  ///< 320 / tan(1.047 / 2): 640 px over 1.047 rad (the paper's camera)

  double sigma_z(double depth_m) const {
    return depth_m * depth_m * subpixel_px / (focal_px * baseline_m);
  }
  /// Throws intercept::Error unless all three are finite and > 0 (subpixel >= 0).
  void validate() const;
};

}  // namespace intercept::detection
