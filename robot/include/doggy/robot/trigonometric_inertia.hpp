#pragma once
// The link inertia M(q) of the rigid three-joint robot as an exact trigonometric polynomial.
//
// Why this is exact: every entry of M = Σ m J_vᵀJ_v + J_ωᵀ R I Rᵀ J_ω is a sum of products of two
// factors, each linear in (cos q_j, sin q_j) of every joint j (a rotation matrix is linear in
// them), so M is of degree ≤ 2 in each joint: a combination of 1, cos q_j, sin q_j, cos 2q_j,
// sin 2q_j. And M does not depend on q_0 at all: turning the whole robot about the fixed yaw axis
// changes no kinetic energy. Hence
//     M_rs(q) = b(q_1)ᵀ C_rs b(q_2),   b(φ) = (1, cos φ, sin φ, cos 2φ, sin 2φ),
// with 25 coefficients per entry, found once from the serial chain on the 5 × 5 grid of angles
// 2πk/5 (trigonometric interpolation of degree 2 on five nodes is exact). The constructor checks
// the form against the chain at random configurations and throws if it does not hold.
//
// What it buys: M(q) in at most 150 multiply-adds (only the non-zero coefficients are visited)
// and two sincos instead of the chain's poses and Jacobians, the cost that dominated the
// controller's rollouts (docs/benchmarks.md, "The parts").

#include <array>
#include <cmath>

#include <Eigen/Core>

#include "doggy/robot/serial_chain.hpp"

namespace doggy::robot {

class TrigonometricInertia {
 public:
  static constexpr int kBasis = 5;                    // per joint
  static constexpr int kTerms = kBasis * kBasis;      // per entry
  static constexpr int kEntries = 6;                  // upper triangle of the symmetric 3 × 3 M

  /// Throws std::logic_error if the chain's M(q) is not of the form above (to 1e-10 relative).
  explicit TrigonometricInertia(const SerialChain<3>& chain);

  Eigen::Matrix3d massMatrix(const Eigen::Vector3d& q) const {
    const Basis b1 = basis(q(1)), b2 = basis(q(2));
    Entries m = Entries::Zero();
    for (std::size_t t = 0; t < term_count_; ++t) {
      const Term& term = terms_[t];
      m(term.entry) += term.coefficient * b1.value(term.first) * b2.value(term.second);
    }
    return unpack(m);
  }

  /// M(q) and ∂M/∂q_k (∂M/∂q_0 = 0).
  void massMatrixAndDerivatives(const Eigen::Vector3d& q, Eigen::Matrix3d& m,
                                std::array<Eigen::Matrix3d, 3>& dm_dq) const {
    const Basis b1 = basis(q(1)), b2 = basis(q(2));
    Entries value = Entries::Zero(), d1 = Entries::Zero(), d2 = Entries::Zero();
    for (std::size_t t = 0; t < term_count_; ++t) {
      const Term& term = terms_[t];
      value(term.entry) += term.coefficient * b1.value(term.first) * b2.value(term.second);
      d1(term.entry) += term.coefficient * b1.derivative(term.first) * b2.value(term.second);
      d2(term.entry) += term.coefficient * b1.value(term.first) * b2.derivative(term.second);
    }
    m = unpack(value);
    dm_dq[0].setZero();
    dm_dq[1] = unpack(d1);
    dm_dq[2] = unpack(d2);
  }

  /// How many coefficients C_rs(i, j) are non-zero (the evaluation visits only those).
  int nonZeroTerms() const { return static_cast<int>(term_count_); }


 private:
  using BasisVector = Eigen::Matrix<double, kBasis, 1>;
  struct Basis {
    BasisVector value, derivative;
  };
  static Basis basis(double angle_rad) {
    double s = 0.0, c = 0.0;
    ::sincos(angle_rad, &s, &c);  // glibc: one call for both
    const double c2 = c * c - s * s, s2 = 2.0 * s * c;
    Basis b;
    b.value << 1.0, c, s, c2, s2;
    b.derivative << 0.0, -s, c, -2.0 * s2, 2.0 * c2;
    return b;
  }
  using Entries = Eigen::Matrix<double, kEntries, 1>;
  // A real robot's bodies are nearly symmetric about their joint axes, so most coefficients
  // vanish (the shipped estimate has 9 of 150): the evaluation runs over the non-zero ones only.
  struct Term {
    int entry = 0, first = 0, second = 0;
    double coefficient = 0.0;
  };
  static Eigen::Matrix3d unpack(const Entries& e) {
    Eigen::Matrix3d m;
    m << e(0), e(1), e(2), e(1), e(3), e(4), e(2), e(4), e(5);
    return m;
  }
  std::array<Term, kEntries * kTerms> terms_{};
  std::size_t term_count_ = 0;
};

}  // namespace doggy::robot
