#pragma once
// The controller every solver returns: a time-varying affine policy
//   u_n(x) = u_ff[n] + K[n] (x − x_ref[n]),  n = 0..N−1, held over T_s (zero-order hold).
// This delta form is what the firmware runs in float32; the thesis' homogeneous gain
// K̄_n [x; 1] (eq. (5.5)) converts exactly to and from it — here, in double, and nowhere else.

#include <vector>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include "doggy/problems/cost_terms.hpp"

namespace doggy::solvers {

using problems::Input;
using problems::State;
using Gain = Eigen::Matrix<double, problems::Model::kInputs, problems::Model::kStates>;
using HomogeneousGain = Eigen::Matrix<double, problems::Model::kInputs, problems::Model::kStates + 1>;

struct AffinePolicy {
  double sample_time_s = 0.0;
  std::vector<Input> u_ff;
  std::vector<Gain> gain;
  std::vector<State> x_ref;

  int steps() const { return static_cast<int>(u_ff.size()); }
  /// u_n(x); n must be in [0, steps()).
  Input evaluate(int n, const State& x) const { return u_ff[static_cast<std::size_t>(n)] + gain[static_cast<std::size_t>(n)] * (x - x_ref[static_cast<std::size_t>(n)]); }
  /// True when every entry of every u_ff, K and x_ref is finite and the sizes agree.
  bool allFinite() const;
  void resize(int steps);

  /// From the thesis' homogeneous gains: K̄ x̄ = K x + k, so with any reference x_ref
  /// (the predicted trajectory, for the best float32 conditioning) u_ff = K x_ref + k.
  static AffinePolicy fromHomogeneous(const std::vector<HomogeneousGain>& gains, const std::vector<State>& x_ref,
                                      double sample_time_s);
  /// K̄_n = [K_n, u_ff[n] − K_n x_ref[n]].
  HomogeneousGain homogeneous(int n) const;
};

}  // namespace doggy::solvers
