#pragma once
// Central finite differences: the independent check every analytic derivative is tested against.

#include <Eigen/Core>

namespace doggy::test {

/// ∂f/∂x by central differences with step h (per coordinate).
template <typename Function, typename Vector>
Eigen::MatrixXd centralJacobian(const Function& f, const Vector& x, double h = 1e-6) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd jac(f0.size(), x.size());
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    Vector xp = x, xm = x;
    xp(i) += h;
    xm(i) -= h;
    jac.col(i) = (Eigen::VectorXd(f(xp)) - Eigen::VectorXd(f(xm))) / (2.0 * h);
  }
  return jac;
}

/// Largest absolute entry difference relative to max(1, largest entry of the reference).
inline double relativeError(const Eigen::MatrixXd& value, const Eigen::MatrixXd& reference) {
  const double scale = std::max(1.0, reference.cwiseAbs().maxCoeff());
  return (value - reference).cwiseAbs().maxCoeff() / scale;
}

}  // namespace doggy::test
