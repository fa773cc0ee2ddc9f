#pragma once
// Closed forms for the 3 × 3 symmetric positive definite systems of the inner loops (the link
// inertia M(q) in every model evaluation, R + BᵀPB in every Riccati step): a few dozen flops,
// against Eigen's generic LLT loop and its triangular solves for small fixed sizes.

#include <cmath>

#include <Eigen/Core>

namespace doggy::robot {

/// The inverse of a symmetric 3 × 3 matrix from its adjugate, if the matrix is positive definite
/// (Sylvester's criterion: all leading principal minors positive). Returns false, leaving
/// `inverse` unspecified, if it is not (or a value is not finite). Only the upper triangle of
/// `m` is read. Relative accuracy is about cond(m) · ε, ample for these well-scaled matrices.
inline bool invertSymmetricPositiveDefinite3(const Eigen::Matrix3d& m, Eigen::Matrix3d& inverse) {
  const double c00 = m(1, 1) * m(2, 2) - m(1, 2) * m(1, 2);
  const double c01 = m(0, 2) * m(1, 2) - m(0, 1) * m(2, 2);
  const double c02 = m(0, 1) * m(1, 2) - m(0, 2) * m(1, 1);
  const double c11 = m(0, 0) * m(2, 2) - m(0, 2) * m(0, 2);
  const double c12 = m(0, 1) * m(0, 2) - m(0, 0) * m(1, 2);
  const double c22 = m(0, 0) * m(1, 1) - m(0, 1) * m(0, 1);  // second leading minor
  const double det = m(0, 0) * c00 + m(0, 1) * c01 + m(0, 2) * c02;
  // Written so that NaN fails the test.
  if (!(m(0, 0) > 0.0 && c22 > 0.0 && det > 0.0 && std::isfinite(det))) return false;
  const double inv_det = 1.0 / det;
  inverse << c00, c01, c02, c01, c11, c12, c02, c12, c22;
  inverse *= inv_det;
  return true;
}

}  // namespace doggy::robot
