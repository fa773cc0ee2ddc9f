#pragma once
// An independent solution of the LQ problem a batting problem defines about a trajectory: one
// dense KKT system over the whole horizon (no Riccati recursion), shared by the Riccati test and
// the solver conformance suite.
#include <vector>

#include <Eigen/Dense>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/tvlqr.hpp"

namespace doggy::test {

// The LQ subproblem about (xp, up), posed over all of x_1..x_N, u_0..u_{N−1} at once:
// minimise Σ ℓ̂_n(x_n, u_n) + ℓ̂_N(x_N) subject to x_{n+1} = A_n x_n + B_n u_n + c_n, x_0 = xp[0],
// where ℓ̂ is the second-order expansion of each cost about the trajectory (the problem's full
// cost as selected). Returns the optimal inputs.
inline std::vector<problems::Input> solveLqByKkt(const problems::BattingProblem& problem,
                                                const std::vector<problems::State>& xp,
                                                const std::vector<problems::Input>& up,
                                                solvers::Linearisation linearisation) {
  using problems::CostExpansion;
  using problems::Input;
  using problems::State;
  using solvers::Linearisation;
  constexpr int kX = State::RowsAtCompileTime;
  constexpr int kU = Input::RowsAtCompileTime;
  const int n_steps = problem.horizonSteps();
  const int n_vars = n_steps * (kX + kU);
  const int n_cons = n_steps * kX;
  const auto x_index = [&](int n) { return (n - 1) * kX; };  // x_1..x_N
  const auto u_index = [&](int n) { return n_steps * kX + n * kU; };
  Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(n_vars + n_cons, n_vars + n_cons);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n_vars + n_cons);
  CostExpansion e;
  for (int n = 0; n < n_steps; ++n) {
    const auto i = static_cast<std::size_t>(n);
    problem.stageExpansion(n, xp[i], up[i], e);
    // Gradient of ℓ̂ at the variables' origin (absolute coordinates): lx − lxx x_p − luxᵀ u_p.
    const State gx = e.lx - e.lxx * xp[i] - e.lux.transpose() * up[i];
    const Input gu = e.lu - e.luu * up[i] - e.lux * xp[i];
    const int ui = u_index(n);
    kkt.block<kU, kU>(ui, ui) += e.luu;
    rhs.segment<kU>(ui) -= gu;
    if (n == 0) {
      rhs.segment<kU>(ui) -= e.lux * xp[0];  // x_0 is fixed
    } else {
      const int xi = x_index(n);
      kkt.block<kX, kX>(xi, xi) += e.lxx;
      kkt.block<kU, kX>(ui, xi) += e.lux;
      kkt.block<kX, kU>(xi, ui) += e.lux.transpose();
      rhs.segment<kX>(xi) -= gx;
    }
    // Dynamics row n: x_{n+1} − A x_n − B u_n = c_n.
    doggy::problems::StateMatrix a;
    doggy::problems::Model::InputMatrix b;
    State next;
    if (linearisation == Linearisation::kExact) {
      next = problem.dynamics().stepWithJacobians(xp[i], up[i], a, b);
    } else {
      problem.dynamics().linearisedDiscretisation(xp[i], up[i], a, b);
      next = xp[i + 1];
    }
    const State c = next - a * xp[i] - b * up[i];
    const int row = n_vars + n * kX;
    kkt.block<kX, kX>(row, x_index(n + 1)).setIdentity();
    kkt.block<kX, kU>(row, ui) = -b;
    if (n == 0) {
      rhs.segment<kX>(row) = c + a * xp[0];
    } else {
      kkt.block<kX, kX>(row, x_index(n)) = -a;
      rhs.segment<kX>(row) = c;
    }
  }
  problem.terminalExpansion(xp.back(), e);
  const int xn = x_index(n_steps);
  kkt.block<kX, kX>(xn, xn) += e.lxx;
  rhs.segment<kX>(xn) -= e.lx - e.lxx * xp.back();
  // Symmetric KKT: constraint Jacobian below, its transpose to the right.
  kkt.topRightCorner(n_vars, n_cons) = kkt.bottomLeftCorner(n_cons, n_vars).transpose();
  const Eigen::VectorXd w = kkt.partialPivLu().solve(rhs);
  std::vector<Input> u(static_cast<std::size_t>(n_steps));
  for (int n = 0; n < n_steps; ++n) u[static_cast<std::size_t>(n)] = w.segment<kU>(u_index(n));
  return u;
}

}  // namespace doggy::test
