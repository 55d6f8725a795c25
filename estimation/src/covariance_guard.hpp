#pragma once
// Private: the definiteness guard every estimator applies to a covariance
// before it accepts an update (the filters, the smoother, the window fits).

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace intercept::estimation::detail {

/// True when the symmetric P has a positive diagonal, its Cholesky factor
/// P = L L^T exists, and the correlation matrix C = D^-1/2 P D^-1/2 (D = diag P)
/// has every pivot L_C,ii^2 (a variable's variance left unexplained by the ones
/// before it, as a fraction of its own) above 1e-10: positive definite with a
/// margin over rounding, in a sense that does not depend on the units or the
/// spread of the variances. C's factor is D^-1/2 L (lower triangular with a
/// positive diagonal, so by uniqueness the one), hence L_C,ii = L_ii / sqrt(P_ii)
/// and one factorisation serves both tests. P itself must factor, as its users
/// (the predictor, NEES) will do it: with variances spanning 1e-309 to 1e298 m^2,
/// C factors but P's pivots underflow (found by fuzz_estimator_stream).
template <typename Matrix>
bool is_positive_definite(const Matrix& P) {
  if (!P.allFinite() || !(P.diagonal().array() > 0.0).all()) return false;
  const Eigen::LLT<Matrix> llt(P);
  if (llt.info() != Eigen::Success) return false;
  constexpr double kMinPivotSqrt = 1e-5;  // sqrt(1e-10)
  const auto correlation_pivots =
      (llt.matrixLLT().diagonal().array() / P.diagonal().array().sqrt()).eval();
  return (correlation_pivots > kMinPivotSqrt).all();
}

/// (P + P^T) / 2 without overflow: halves first (P near 1e308 is reachable
/// from absurd but finite input; found by fuzz_estimator_stream).
template <typename Matrix>
Matrix symmetrised(const Matrix& P) {
  return 0.5 * P + 0.5 * P.transpose();
}

}  // namespace intercept::estimation::detail
