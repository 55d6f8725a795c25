#pragma once
// Statistics helpers for consistency tests (NEES, chi-square bands).

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <vector>

namespace intercept::testing {

/// Normalised estimation error squared e^T P^-1 e (solved, not inverted).
inline double nees(const Eigen::VectorXd& error, const Eigen::MatrixXd& covariance) {
  return error.dot(covariance.ldlt().solve(error));
}

/// Two-sided (1 - alpha) band of the average of `runs` independent chi-square
/// variables with `dof` degrees of freedom: runs * mean ~ chi2(runs * dof).
/// Wilson-Hilferty approximation; alpha = 0.05 gives the 95% band.
struct ChiSquareBand {
  double lower = 0.0;
  double upper = 0.0;
};
ChiSquareBand average_chi_square_band(int dof, int runs, double alpha = 0.05);

double mean(const std::vector<double>& values);
double standard_deviation(const std::vector<double>& values);
double median(std::vector<double> values);

}  // namespace intercept::testing
