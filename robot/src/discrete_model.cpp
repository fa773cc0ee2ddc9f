#include "doggy/robot/discrete_model.hpp"

#include <stdexcept>

#include "doggy/robot/rk4.hpp"

namespace doggy::robot {

template <int NL>
DiscreteModel<NL>::DiscreteModel(Model model, double sample_time_s, int substeps, InputHold hold)
    : model_(std::move(model)),
      sample_time_s_(sample_time_s),
      substeps_(substeps),
      hold_(hold),
      back_emf_Nm_s_per_rad_(hold == InputHold::kPwm ? model_.parameters().k_mi() : 0.0) {
  if (!(sample_time_s > 0.0)) throw std::invalid_argument("DiscreteModel: sample time must be positive");
  if (substeps < 1) throw std::invalid_argument("DiscreteModel: need at least one substep");
}

template <int NL>
typename DiscreteModel<NL>::Input DiscreteModel<NL>::stageTorque_Nm(const Input& u, const Eigen::Vector3d& thetad_at_sample,
                                                                    const State& stage_argument) const {
  // Held pwm: the back EMF moves the torque away from u as θ̇ changes within the sample.
  return u + back_emf_Nm_s_per_rad_ * (thetad_at_sample - stage_argument.template segment<3>(Model::kThetad));
}

template <int NL>
typename DiscreteModel<NL>::State DiscreteModel<NL>::step(const State& x, const Input& u) const {
  const Eigen::Vector3d thetad_at_sample = x.template segment<3>(Model::kThetad);
  const auto stage_derivative = [&](const State& argument, State& k) {
    k = model_.derivative(argument, stageTorque_Nm(u, thetad_at_sample, argument));
  };
  return rk4::step(x, sample_time_s_ / substeps_, substeps_, stage_derivative);
}

template <int NL>
typename DiscreteModel<NL>::State DiscreteModel<NL>::stepWithJacobians(const State& x, const Input& u,
                                                                       StateMatrix& a,
                                                                       InputMatrix& b) const {
  // Total derivatives with respect to the sample's (x, u) are carried through every stage
  // (rk4::step): the stage argument depends on x through y and the previous stage, and (held
  // pwm) the torque depends on x directly through θ̇ at the sample instant.
  const double k_mi = back_emf_Nm_s_per_rad_;
  const Eigen::Vector3d thetad_at_sample = x.template segment<3>(Model::kThetad);
  const auto stage_derivative = [&](const State& argument, const StateMatrix& argument_dx,
                                    const InputMatrix& argument_du, State& k, StateMatrix& k_dx,
                                    InputMatrix& k_du) {
    StateMatrix fa;
    InputMatrix fb;
    model_.derivativeAndJacobians(argument, stageTorque_Nm(u, thetad_at_sample, argument), k, fa, fb);
    if (k_mi != 0.0) {
      // ∂torque/∂argument = −k_mi on θ̇ of the stage argument; ∂torque/∂x = +k_mi on θ̇ of x.
      fa.template middleCols<3>(Model::kThetad) -= k_mi * fb;
    }
    // fa · S by fa's structure (it keeps it: fb is non-zero only on the motor rows' own θ̇).
    k_dx = Model::jacobianProduct(fa, 1.0, argument_dx);
    if (k_mi != 0.0) k_dx.template middleCols<3>(Model::kThetad) += k_mi * fb;
    k_du = Model::jacobianProduct(fa, 1.0, argument_du);
    k_du += fb;
  };
  a.setIdentity();  // the seeds ∂x/∂x = I and ∂x/∂u = 0, which rk4::step turns into ∂F/∂x, ∂F/∂u
  b.setZero();
  return rk4::step(x, sample_time_s_ / substeps_, substeps_, stage_derivative, a, b);
}

namespace {
// (Φ, Γ) of one substep composed with itself: x ↦ Φ x + Γ u applied twice is (Φ², Φ Γ + Γ).
template <typename StateMatrix, typename InputMatrix>
void composeWith(const StateMatrix& phi_first, const InputMatrix& gamma_first, StateMatrix& phi, InputMatrix& gamma) {
  // (lazyProduct does not guard against aliasing, hence the temporaries.)
  const InputMatrix gamma_next = phi.lazyProduct(gamma_first) + gamma;
  const StateMatrix phi_next = phi.lazyProduct(phi_first);
  phi = phi_next;
  gamma = gamma_next;
}
}  // namespace

template <int NL>
void DiscreteModel<NL>::linearisedDiscretisation(const State& x, const Input& u, StateMatrix& a,
                                                 InputMatrix& b) const {
  State f;
  StateMatrix ac;
  InputMatrix bc;
  model_.derivativeAndJacobians(x, u, f, ac, bc);
  if (back_emf_Nm_s_per_rad_ != 0.0) {
    // Held pwm: within the sample the torque is u + k_mi θ̇_n − k_mi θ̇: the −k_mi θ̇ part is
    // dynamics, the held k_mi θ̇_n part an input (added to A after the discretisation).
    ac.template middleCols<3>(Model::kThetad) -= back_emf_Nm_s_per_rad_ * bc;
  }
  const double h = sample_time_s_ / substeps_;

  // hA_c · P by the structure of the flexible-joint A_c (FlexibleJointModel::jacobianProduct).
  const auto times_ha = [&](const StateMatrix& p) { return Model::jacobianProduct(ac, h, p); };

  // One substep by the 4th-order Taylor polynomial (which is what RK4 does to a linear system):
  // Horner, P3 = I + hA/4, P2 = I + hA P3/3, P1 = I + hA P2/2; Φ_h = I + hA P1, Γ_h = h P1 B_c.
  const StateMatrix identity = StateMatrix::Identity();
  StateMatrix p = identity + 0.25 * h * ac;
  p = identity + times_ha(p) / 3.0;
  p = identity + times_ha(p) / 2.0;
  StateMatrix phi = identity + times_ha(p);
  InputMatrix gamma = h * p.lazyProduct(bc);

  // The equal substeps composed by repeated squaring of (Φ_h, Γ_h): log2(substeps) products for
  // a power of two (4 substeps: two), one more per set bit otherwise.
  int remaining = substeps_;
  StateMatrix phi_power = phi;
  InputMatrix gamma_power = gamma;
  bool first = true;
  while (true) {
    if ((remaining & 1) != 0) {
      if (first) {
        a = phi_power;
        b = gamma_power;
        first = false;
      } else {
        composeWith(phi_power, gamma_power, a, b);
      }
    }
    remaining >>= 1;
    if (remaining == 0) break;
    composeWith(StateMatrix(phi_power), InputMatrix(gamma_power), phi_power, gamma_power);
  }
  if (back_emf_Nm_s_per_rad_ != 0.0) {
    // The held part k_mi θ̇_n enters like an input: ∂x_{n+1}/∂θ̇_n gains k_mi Γ.
    a.template middleCols<3>(Model::kThetad) += back_emf_Nm_s_per_rad_ * b;
  }
}

template class DiscreteModel<3>;
template class DiscreteModel<5>;

}  // namespace doggy::robot
