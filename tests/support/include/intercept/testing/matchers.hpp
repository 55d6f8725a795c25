#pragma once
// Test helpers shared by every suite (GoogleTest).

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <sstream>

namespace intercept::testing {

/// Max-norm closeness of two Eigen objects with a readable failure message.
template <typename A, typename B>
::testing::AssertionResult matrices_near(const char* a_expr, const char* b_expr,
                                         const char* /*tol_expr*/, const A& a, const B& b,
                                         double tolerance) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    return ::testing::AssertionFailure() << a_expr << " and " << b_expr << " differ in size";
  }
  const double error = (a - b).cwiseAbs().maxCoeff();
  if (error <= tolerance) return ::testing::AssertionSuccess();
  std::ostringstream out;
  out << a_expr << " = [" << a.transpose() << "]\n"
      << b_expr << " = [" << b.transpose() << "]\nmax |difference| " << error << " > " << tolerance;
  return ::testing::AssertionFailure() << out.str();
}

}  // namespace intercept::testing

#define EXPECT_VEC_NEAR(a, b, tol) \
  EXPECT_PRED_FORMAT3(::intercept::testing::matrices_near, a, b, tol)
#define ASSERT_VEC_NEAR(a, b, tol) \
  ASSERT_PRED_FORMAT3(::intercept::testing::matrices_near, a, b, tol)
