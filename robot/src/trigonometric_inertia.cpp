#include "doggy/robot/trigonometric_inertia.hpp"

#include <numbers>
#include <random>
#include <stdexcept>
#include <string>

#include <Eigen/LU>

namespace doggy::robot {

TrigonometricInertia::TrigonometricInertia(const SerialChain<3>& chain) {
  // Interpolate on the grid φ_a = 2πa/5: M_rs(0, φ_a, φ_b) = Σ V(a,i) C_rs(i,j) V(b,j) with
  // V(a, ·) = b(φ_a)ᵀ, so C_rs = V⁻¹ M_rs,grid V⁻ᵀ.
  Eigen::Matrix<double, kBasis, kBasis> v;
  for (int a = 0; a < kBasis; ++a) v.row(a) = basis(2.0 * std::numbers::pi * a / kBasis).value.transpose();
  const Eigen::Matrix<double, kBasis, kBasis> v_inv = v.inverse();
  std::array<Eigen::Matrix<double, kBasis, kBasis>, kEntries> grid;
  for (int a = 0; a < kBasis; ++a) {
    for (int b = 0; b < kBasis; ++b) {
      const Eigen::Matrix3d m =
          chain.massMatrix(Eigen::Vector3d(0.0, 2.0 * std::numbers::pi * a / kBasis, 2.0 * std::numbers::pi * b / kBasis));
      const double entries[kEntries] = {m(0, 0), m(0, 1), m(0, 2), m(1, 1), m(1, 2), m(2, 2)};
      for (int e = 0; e < kEntries; ++e) grid[static_cast<std::size_t>(e)](a, b) = entries[e];
    }
  }
  // Row e: entry 00, 01, 02, 11, 12, 22 of M; column 5i + j: the coefficient of b_i(q_1) b_j(q_2).
  Eigen::Matrix<double, kEntries, kTerms> coefficients;
  for (int e = 0; e < kEntries; ++e) {
    const Eigen::Matrix<double, kBasis, kBasis> c = v_inv * grid[static_cast<std::size_t>(e)] * v_inv.transpose();
    for (int i = 0; i < kBasis; ++i) coefficients.row(e).segment<kBasis>(i * kBasis) = c.row(i);
  }

  // Coefficients below rounding level are interpolation noise of an exact zero.
  const double negligible = 1e-14 * coefficients.cwiseAbs().maxCoeff();
  for (int e = 0; e < kEntries; ++e) {
    for (int k = 0; k < kTerms; ++k) {
      if (std::abs(coefficients(e, k)) > negligible) terms_[term_count_++] = Term{e, k / kBasis, k % kBasis, coefficients(e, k)};
    }
  }

  // The form must reproduce the chain everywhere, q_0 included.
  std::mt19937_64 generator(20161);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
  for (int trial = 0; trial < 16; ++trial) {
    const Eigen::Vector3d q(angle(generator), angle(generator), angle(generator));
    const Eigen::Matrix3d reference = chain.massMatrix(q);
    const double error = (massMatrix(q) - reference).cwiseAbs().maxCoeff();
    if (!(error <= 1e-10 * reference.cwiseAbs().maxCoeff())) {
      throw std::logic_error("TrigonometricInertia: the chain's M(q) is not a degree-2 trigonometric polynomial "
                             "independent of q_0 (error " + std::to_string(error) + ")");
    }
  }
}

}  // namespace doggy::robot
