#include "doggy/solvers/affine_policy.hpp"

#include <stdexcept>

namespace doggy::solvers {

bool AffinePolicy::allFinite() const {
  if (gain.size() != u_ff.size() || x_ref.size() != u_ff.size()) return false;
  if (!(sample_time_s > 0.0) || !std::isfinite(sample_time_s)) return false;
  for (std::size_t n = 0; n < u_ff.size(); ++n) {
    if (!u_ff[n].allFinite() || !gain[n].allFinite() || !x_ref[n].allFinite()) return false;
  }
  return true;
}

void AffinePolicy::resize(int steps) {
  const auto size = static_cast<std::size_t>(steps);
  u_ff.resize(size);
  gain.resize(size);
  x_ref.resize(size);
}

AffinePolicy AffinePolicy::fromHomogeneous(const std::vector<HomogeneousGain>& gains, const std::vector<State>& x_ref,
                                           double sample_time_s) {
  if (x_ref.size() < gains.size()) {
    throw std::invalid_argument("AffinePolicy::fromHomogeneous: need a reference state for every gain");
  }
  AffinePolicy policy;
  policy.sample_time_s = sample_time_s;
  policy.resize(static_cast<int>(gains.size()));
  for (std::size_t n = 0; n < gains.size(); ++n) {
    policy.gain[n] = gains[n].leftCols<problems::Model::kStates>();
    policy.x_ref[n] = x_ref[n];
    policy.u_ff[n] = policy.gain[n] * x_ref[n] + gains[n].col(problems::Model::kStates);
  }
  return policy;
}

HomogeneousGain AffinePolicy::homogeneous(int n) const {
  const auto i = static_cast<std::size_t>(n);
  HomogeneousGain k;
  k.leftCols<problems::Model::kStates>() = gain[i];
  k.col(problems::Model::kStates) = u_ff[i] - gain[i] * x_ref[i];
  return k;
}

}  // namespace doggy::solvers
