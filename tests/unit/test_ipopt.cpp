// The Ipopt solver: the multiple-shooting transcription's derivatives against finite differences
// (gradient, constraint Jacobian and its sparsity, Lagrangian Hessian), and the solver on the
// thesis' Table 5.1 task (convergence, dynamics defects, bounds, hit errors, the TVLQR policy),
// the deadline, an unreachable hit, the cost against TLOC, a waiting task and bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Eigenvalues>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/ipopt.hpp"
#include "doggy/solvers/multiple_shooting_nlp.hpp"
#include "support/finite_difference.hpp"
#include "support/test_parameters.hpp"
#include "support/thesis_task.hpp"

namespace {

using doggy::problems::BattingConfig;
using doggy::problems::BattingProblem;
using doggy::problems::HitTask;
using doggy::problems::Input;
using doggy::problems::State;
using doggy::solvers::IpoptSettings;
using doggy::solvers::IpoptSolver;
using doggy::solvers::MultipleShootingNlp;
using doggy::solvers::ShootingHessian;
using doggy::solvers::SolveStatus;
using doggy::test::relativeError;
using doggy::test::shippedParameters;
using doggy::test::configWithHorizon;
using doggy::test::thesisTask;

// A hit made from joint angles and velocities, so it lies on the head sphere with a tangent
// velocity by construction.
HitTask taskAt(double hit_time_s, const Eigen::Vector3d& q_rad, const Eigen::Vector3d& qd_rad_per_s) {
  const auto chain = doggy::robot::makeRigidChain(shippedParameters());
  HitTask task;
  task.hit_time_s = hit_time_s;
  task.position_m = chain.headPosition(q_rad);
  task.velocity_mps = chain.headJacobian(q_rad) * qd_rad_per_s;
  return task;
}

// --- The transcription's derivatives -------------------------------------------------------------

// A short problem (50 steps, hit at step 25) at a point away from any optimum: link and motor
// angles close together (as the belt keeps them), velocities of either sign, torques inside.
BattingConfig smallConfig(doggy::robot::InputHold hold) {
  BattingConfig config = configWithHorizon(0.2);
  config.input_hold = hold;
  return config;
}

struct SmallNlp {
  explicit SmallNlp(bool hit_as_equality, doggy::robot::InputHold hold = doggy::robot::InputHold::kTorque)
      : problem(shippedParameters(), smallConfig(hold), taskAt(0.1, {0.2, -0.3, 0.15}, {0.5, 1.0, -0.8})),
        nlp(problem, hit_as_equality) {
    std::mt19937_64 generator(7);
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    State x0 = State::Zero();
    x0(3) = 0.2;
    nlp.setInitialState(x0);
    z.resize(nlp.variableCount());
    for (int n = 0; n < nlp.steps(); ++n) {
      for (int i = 0; i < 3; ++i) z(nlp.inputOffset(n) + i) = 5.0 * uniform(generator);
    }
    for (int n = 1; n <= nlp.steps(); ++n) {
      State x;
      for (int i = 0; i < 3; ++i) {
        x(i) = 0.3 * uniform(generator);             // q
        x(3 + i) = uniform(generator);               // q̇
        x(6 + i) = x(i) + 0.01 * uniform(generator); // θ
        x(9 + i) = uniform(generator);               // θ̇
      }
      z.segment<12>(nlp.stateOffset(n)) = x;
    }
    nlp.setPoint(z.data());
  }

  Eigen::MatrixXd denseJacobian() {
    std::vector<int> rows(static_cast<std::size_t>(nlp.jacobianNonZeros())), cols(rows.size());
    std::vector<double> values(rows.size());
    nlp.jacobianStructure(rows.data(), cols.data());
    EXPECT_TRUE(nlp.jacobianValues(values.data()));
    Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(nlp.constraintCount(), nlp.variableCount());
    for (std::size_t k = 0; k < rows.size(); ++k) jacobian(rows[k], cols[k]) += values[k];
    return jacobian;
  }

  Eigen::MatrixXd denseHessian(ShootingHessian mode, double objective_factor, const Eigen::VectorXd& multipliers) {
    std::vector<int> rows(static_cast<std::size_t>(nlp.hessianNonZeros())), cols(rows.size());
    std::vector<double> values(rows.size());
    nlp.hessianStructure(rows.data(), cols.data());
    EXPECT_TRUE(nlp.hessianValues(mode, objective_factor, multipliers.data(), values.data()));
    Eigen::MatrixXd hessian = Eigen::MatrixXd::Zero(nlp.variableCount(), nlp.variableCount());
    for (std::size_t k = 0; k < rows.size(); ++k) {
      EXPECT_GE(rows[k], cols[k]) << "the Hessian structure must be the lower triangle";
      hessian(rows[k], cols[k]) += values[k];
      if (rows[k] != cols[k]) hessian(cols[k], rows[k]) += values[k];
    }
    return hessian;
  }

  // ∇_z (σ f + λᵀ g) at z, from the gradient and the Jacobian (both checked on their own).
  Eigen::VectorXd lagrangianGradient(const Eigen::VectorXd& at, double objective_factor,
                                     const Eigen::VectorXd& multipliers) {
    nlp.setPoint(at.data());
    Eigen::VectorXd gradient(nlp.variableCount());
    EXPECT_TRUE(nlp.objectiveGradient(gradient.data()));
    return objective_factor * gradient + denseJacobian().transpose() * multipliers;
  }

  BattingProblem problem;
  MultipleShootingNlp nlp;
  Eigen::VectorXd z;
};

TEST(MultipleShootingNlp, LayoutAndBounds) {
  SmallNlp small(true);
  const MultipleShootingNlp& nlp = small.nlp;
  EXPECT_EQ(nlp.variableCount(), 50 * 15);
  EXPECT_EQ(nlp.constraintCount(), 50 * 12 + 6);
  EXPECT_EQ(nlp.inputOffset(0), 0);
  EXPECT_EQ(nlp.stateOffset(1), 3);
  EXPECT_EQ(nlp.inputOffset(1), 15);
  EXPECT_EQ(nlp.stateOffset(50) + 12, nlp.variableCount());
  // pack/unpack are inverse; x_0 is the fixed initial state.
  std::vector<State> states;
  std::vector<Input> inputs;
  nlp.unpack(small.z.data(), states, inputs);
  EXPECT_EQ(states[0], nlp.initialState());
  Eigen::VectorXd repacked(nlp.variableCount());
  nlp.pack(states, inputs, repacked.data());
  EXPECT_EQ((repacked - small.z).cwiseAbs().maxCoeff(), 0.0);

  std::vector<double> lower(static_cast<std::size_t>(nlp.variableCount())), upper(lower.size());
  nlp.variableBounds(lower.data(), upper.data(), 1e20);
  const auto limits = small.problem.hardConstraints();
  EXPECT_EQ(lower[1], -limits.torque_limit_Nm);
  EXPECT_EQ(upper[static_cast<std::size_t>(nlp.inputOffset(49) + 2)], limits.torque_limit_Nm);
  EXPECT_EQ(lower[static_cast<std::size_t>(nlp.stateOffset(7) + 1)], limits.joint_lower_rad(1));  // pitch of x_7
  EXPECT_EQ(upper[static_cast<std::size_t>(nlp.stateOffset(50) + 2)], limits.joint_upper_rad(2));
  EXPECT_EQ(upper[static_cast<std::size_t>(nlp.stateOffset(7) + 3)], 1e20);  // velocities are free
}

TEST(MultipleShootingNlp, ObjectiveGradientMatchesFiniteDifferences) {
  for (const bool hit_as_equality : {false, true}) {
    SmallNlp small(hit_as_equality);
    Eigen::VectorXd gradient(small.nlp.variableCount());
    ASSERT_TRUE(small.nlp.objectiveGradient(gradient.data()));
    const auto objective = [&](const Eigen::VectorXd& z) {
      small.nlp.setPoint(z.data());
      return Eigen::Matrix<double, 1, 1>(small.nlp.objective());
    };
    const Eigen::MatrixXd reference = doggy::test::centralJacobian(objective, small.z, 1e-6).transpose();
    const double error = relativeError(gradient, reference);
    std::printf("[ figure ] objective gradient (hit as %s): relative error %.2e\n",
                hit_as_equality ? "equality" : "cost", error);
    EXPECT_LT(error, 1e-6);
  }
}

TEST(MultipleShootingNlp, ConstraintJacobianAndItsSparsityMatchFiniteDifferences) {
  for (const bool hit_as_equality : {false, true}) {
    SmallNlp small(hit_as_equality);
    const Eigen::MatrixXd jacobian = small.denseJacobian();
    const auto constraints = [&](const Eigen::VectorXd& z) {
      small.nlp.setPoint(z.data());
      Eigen::VectorXd g(small.nlp.constraintCount());
      EXPECT_TRUE(small.nlp.constraints(g.data()));
      return g;
    };
    // Dense differences over every variable: an entry outside the declared structure would show
    // up as a difference the sparse Jacobian cannot have.
    const Eigen::MatrixXd reference = doggy::test::centralJacobian(constraints, small.z, 1e-6);
    const double error = relativeError(jacobian, reference);
    std::printf("[ figure ] constraint Jacobian (hit as %s): relative error %.2e\n",
                hit_as_equality ? "equality" : "cost", error);
    EXPECT_LT(error, 1e-6);
  }
}

TEST(MultipleShootingNlp, AdjointGradientOfTheDynamicsMatchesTheirJacobians) {
  // The curvature differences the gradient ∇(λᵀF) = (Aᵀλ, Bᵀλ); with the torque held it comes
  // from the adjoint sweep, which must agree with stepWithJacobians' forward sensitivities to
  // rounding, for any number of substeps (the tape's stage order). (With the pwm held the
  // gradient is stepWithJacobians' own; the Hessian test below covers that hold.)
  std::mt19937_64 generator(11);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (const int substeps : {1, 2, 3, 4}) {
    BattingConfig config = configWithHorizon(0.2);
    config.model_substeps = substeps;
    const BattingProblem problem(shippedParameters(), config, taskAt(0.1, {0.2, -0.3, 0.15}, {0.5, 1.0, -0.8}));
    const MultipleShootingNlp nlp(problem, false);
    double worst = 0.0;
    for (int trial = 0; trial < 5; ++trial) {
      State x, lambda;
      Input u;
      for (int i = 0; i < 3; ++i) {
        x(i) = 0.3 * uniform(generator);
        x(3 + i) = uniform(generator);
        x(6 + i) = x(i) + 0.01 * uniform(generator);
        x(9 + i) = 0.02 * uniform(generator);  // near the friction sigmoid's steep zero crossing
        u(i) = 5.0 * uniform(generator);
      }
      for (int i = 0; i < 12; ++i) lambda(i) = uniform(generator);
      doggy::problems::StateMatrix a;
      doggy::problems::Model::InputMatrix b;
      problem.dynamics().stepWithJacobians(x, u, a, b);
      Eigen::Matrix<double, 15, 1> reference;
      reference << a.transpose() * lambda, b.transpose() * lambda;
      worst = std::max(worst, relativeError(nlp.dynamicsGradientAt(x, u, lambda), reference));
    }
    std::printf("[ figure ] gradient of lambda'F, %d substeps: relative error %.1e against stepWithJacobians\n",
                substeps, worst);
    EXPECT_LT(worst, 1e-12);
  }
}

TEST(MultipleShootingNlp, HessianMatchesFiniteDifferencesOfTheLagrangianGradient) {
  // With the hit as equalities every cost term has its exact Hessian, so the whole Lagrangian
  // Hessian can be checked against differences of its gradient σ∇f + Jᵀλ; with either hold (the
  // curvature's gradients come from the adjoint sweep or from stepWithJacobians).
  for (const auto hold : {doggy::robot::InputHold::kTorque, doggy::robot::InputHold::kPwm}) {
    SmallNlp small(true, hold);
    std::mt19937_64 generator(3);
    std::normal_distribution<double> normal;
    Eigen::VectorXd multipliers(small.nlp.constraintCount());
    for (Eigen::Index i = 0; i < multipliers.size(); ++i) multipliers(i) = normal(generator);
    const double sigma = 0.7;

    const Eigen::MatrixXd hessian = small.denseHessian(ShootingHessian::kFiniteDifference, sigma, multipliers);
    const Eigen::MatrixXd gauss_newton = small.denseHessian(ShootingHessian::kGaussNewton, sigma, multipliers);
    const Eigen::MatrixXd convexified =
        small.denseHessian(ShootingHessian::kConvexifiedFiniteDifference, sigma, multipliers);
    const Eigen::VectorXd z = small.z;
    const Eigen::MatrixXd reference = doggy::test::centralJacobian(
        [&](const Eigen::VectorXd& at) { return small.lagrangianGradient(at, sigma, multipliers); }, z, 1e-6);
    const Eigen::MatrixXd cost_reference = doggy::test::centralJacobian(
        [&](const Eigen::VectorXd& at) { return small.lagrangianGradient(at, sigma, Eigen::VectorXd::Zero(multipliers.size())); },
        z, 1e-6);
    const double error = relativeError(hessian, reference);
    const double cost_error = relativeError(gauss_newton, cost_reference);
    const double neglected = relativeError(gauss_newton, reference);
    std::printf("[ figure ] Lagrangian Hessian (%s held): relative error %.2e (finite-difference), %.2e (Gauss-Newton, curvature "
                "neglected); cost Hessian %.2e (Gauss-Newton)\n",
                hold == doggy::robot::InputHold::kTorque ? "torque" : "pwm", error, neglected, cost_error);
    EXPECT_LT(error, 1e-3);
    EXPECT_LT(cost_error, 1e-6);
    // The constraint curvature is not negligible here (otherwise the check above proves little).
    EXPECT_GT(neglected, 100 * error);

    // Convexified: each stage block is the raw block with its negative eigenvalues clipped, so it
    // is positive semidefinite and differs from the raw one by a positive semidefinite matrix.
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> convex(convexified);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> lift(convexified - hessian);
    const double scale = hessian.cwiseAbs().maxCoeff();
    EXPECT_GT(convex.eigenvalues().minCoeff(), -1e-10 * scale);
    EXPECT_GT(lift.eigenvalues().minCoeff(), -1e-10 * scale);
    const double most_negative = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(hessian).eigenvalues().minCoeff();
    std::printf("[ figure ] most negative eigenvalue of the raw Hessian: %.3g (largest entry %.3g)\n", most_negative, scale);
    EXPECT_LT(most_negative, -1e-3 * scale)
        << "the raw Hessian should be indefinite at this point (else the convexification is untested)";
  }
}

// --- The solver on the thesis' Table 5.1 task ----------------------------------------------------

struct Table51 {
  Table51() : problem(shippedParameters(), configWithHorizon(1.0), thesisTask()) {}
  BattingProblem problem;
};

// Checks shared by both formulations: converged, the answer satisfies F, the bounds, and the
// policy's rollout from x0 reproduces it.
void expectFeasibleTrajectoryAndPolicy(BattingProblem& problem, const IpoptSolver& solver,
                                       const doggy::solvers::SolveResult& result) {
  ASSERT_EQ(result.status, SolveStatus::kConverged) << result.message;
  const auto& report = solver.lastReport();
  EXPECT_EQ(report.ipopt_status_name, "Solve_Succeeded");
  EXPECT_LE(report.max_dynamics_defect, 1e-6);
  ASSERT_EQ(result.states.size(), static_cast<std::size_t>(problem.horizonSteps()) + 1);
  const auto limits = problem.hardConstraints();
  // Ipopt's bound_relax_factor (1e-8) lets a variable sit that far outside its bound.
  EXPECT_LE(result.max_joint_limit_violation_rad, 1e-7);
  EXPECT_LE(result.max_torque_violation_Nm, 1e-7 * limits.torque_limit_Nm);
  EXPECT_GE(result.iterations, 1);
  EXPECT_EQ(result.cost_per_iteration.size(), static_cast<std::size_t>(result.iterations));
  // The reported cost is the full thesis cost of the reported trajectory.
  doggy::problems::ProblemData answer_data = problem.makeData();
  answer_data.setCommandReference(result.inputs);
  EXPECT_NEAR(result.cost, problem.totalCost(result.states, result.inputs, answer_data), 1e-9 * result.cost);
  // The reported states are Ipopt's answer, a trajectory of F to the constraint tolerance...
  double defect = 0.0;
  for (int n = 0; n < problem.horizonSteps(); ++n) {
    const auto i = static_cast<std::size_t>(n);
    defect = std::max(defect, (result.states[i + 1] - problem.dynamics().step(result.states[i], result.inputs[i])).cwiseAbs().maxCoeff());
  }
  EXPECT_LE(defect, 1e-6);
  EXPECT_NEAR(defect, report.max_dynamics_defect, 1e-15);
  // ...and the TVLQR policy rolled out from x0 through F reproduces it.
  ASSERT_TRUE(result.policy.allFinite());
  ASSERT_EQ(result.policy.steps(), problem.horizonSteps());
  State x = result.states[0];
  double deviation = 0.0;
  for (int n = 0; n < problem.horizonSteps(); ++n) {
    x = problem.dynamics().step(x, result.policy.evaluate(n, x));
    deviation = std::max(deviation, (x - result.states[static_cast<std::size_t>(n) + 1]).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(deviation, 1e-6);
}

TEST(Ipopt, HitAsCostConvergesOnTheThesisTask) {
  Table51 task;
  const auto solver = doggy::solvers::makeSolver("ipopt");
  ASSERT_EQ(solver->name(), "ipopt");
  solver->setup(task.problem);
  const auto& result = solver->solve(State::Zero());
  const auto& ipopt = dynamic_cast<const IpoptSolver&>(*solver);
  expectFeasibleTrajectoryAndPolicy(task.problem, ipopt, result);
  const auto& report = ipopt.lastReport();
  std::printf("[ figure ] ipopt on Table 5.1: %d iterations, %.3f s (Ipopt %.3f s), defect %.1e, hit error %.3f mm / %.4f m/s, "
              "smooth objective %.4g, cost %.4g\n",
              result.iterations, result.solve_time_s, report.ipopt_time_s, report.max_dynamics_defect,
              1e3 * report.hit_position_error_m.norm(), report.hit_velocity_error_mps.norm(), report.smooth_objective,
              result.cost);
  EXPECT_EQ(report.warm_start, "tloc-ls");
  // The hit is a cost here: met to the accuracy its weights buy (TLOC's MPC gets 0.3 mm).
  EXPECT_LT(report.hit_position_error_m.norm(), 1e-3);
  EXPECT_LT(report.hit_velocity_error_mps.norm(), 1e-2);
  EXPECT_NEAR(report.smooth_objective, task.problem.totalCost(result.states, result.inputs,
                                                              doggy::problems::CostSelection::smoothTask(true)),
              1e-6 * report.smooth_objective);
}

TEST(Ipopt, HitAsEqualityMeetsTheHitOnTheThesisTask) {
  Table51 task;
  const auto solver = doggy::solvers::makeSolver("ipopt-hit");
  ASSERT_EQ(solver->name(), "ipopt-hit");
  solver->setup(task.problem);
  const auto& result = solver->solve(State::Zero());
  const auto& ipopt = dynamic_cast<const IpoptSolver&>(*solver);
  expectFeasibleTrajectoryAndPolicy(task.problem, ipopt, result);
  const auto& report = ipopt.lastReport();
  std::printf("[ figure ] ipopt-hit on Table 5.1: %d iterations, %.3f s (Ipopt %.3f s), defect %.1e, hit error %.1e m / %.1e m/s, "
              "smooth objective %.4g, cost %.4g\n",
              result.iterations, result.solve_time_s, report.ipopt_time_s, report.max_dynamics_defect,
              report.hit_position_error_m.norm(), report.hit_velocity_error_mps.norm(), report.smooth_objective, result.cost);
  EXPECT_LT(report.hit_position_error_m.cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(report.hit_velocity_error_mps.cwiseAbs().maxCoeff(), 1e-6);
  // The reported (rolled-out) trajectory hits too.
  const auto& chain = task.problem.dynamics().model().chain();
  const State& hit = result.states[static_cast<std::size_t>(task.problem.hitStep())];
  EXPECT_LT((chain.headPosition(hit.head<3>()) - thesisTask().position_m).norm(), 1e-5);
}

TEST(Ipopt, ATinyDeadlineStopsTheSolveWithAUsablePolicy) {
  Table51 task;
  IpoptSettings settings;
  settings.deadline_s = 1e-3;
  IpoptSolver solver(settings);
  solver.setup(task.problem);
  const auto& result = solver.solve(State::Zero());
  ASSERT_EQ(result.status, SolveStatus::kDeadline) << result.message;
  EXPECT_EQ(solver.lastReport().ipopt_status_name, "User_Requested_Stop");
  EXPECT_LE(result.iterations, 1);
  ASSERT_TRUE(result.policy.allFinite());
  ASSERT_EQ(result.states.size(), static_cast<std::size_t>(task.problem.horizonSteps()) + 1);
  EXPECT_NE(result.message.find("dynamics defect"), std::string::npos) << result.message;
  // Stopped early, Ipopt's answer may have defects; the reported prediction is nevertheless a
  // trajectory of F (its policy's rollout where the answer is not feasible).
  for (int n = 0; n < task.problem.horizonSteps(); ++n) {
    const auto i = static_cast<std::size_t>(n);
    ASSERT_LE((result.states[i + 1] - task.problem.dynamics().step(result.states[i], result.inputs[i])).cwiseAbs().maxCoeff(),
              solver.settings().constraint_tolerance);
  }
}

TEST(Ipopt, ADeadlineInTheMiddleOfTheSolveIsKept) {
  // The full solve takes 0.3-0.9 s here; Ipopt must stop between iterations and still hand on a
  // policy. How close to the deadline it stops is a timing, which tests do not assert (it is
  // printed); the behaviour is: the deadline status, fewer iterations than the full solve, and a
  // finite policy.
  Table51 task;
  IpoptSettings settings;
  settings.deadline_s = 0.15;
  IpoptSolver solver(settings);
  solver.setup(task.problem);
  const auto& result = solver.solve(State::Zero());
  std::printf("[ figure ] deadline 0.15 s: %s after %d iterations, %.3f s\n", doggy::solvers::toString(result.status),
              result.iterations, result.solve_time_s);
  ASSERT_EQ(result.status, SolveStatus::kDeadline) << result.message;
  const int stopped_after = result.iterations;
  EXPECT_TRUE(result.policy.allFinite());
  IpoptSolver unlimited{IpoptSettings{}};
  unlimited.setup(task.problem);
  EXPECT_LT(stopped_after, unlimited.solve(State::Zero()).iterations);
}

TEST(Ipopt, AnUnreachableHitIsAFailureStatusNotAPolicy) {
  // 0.5 rad of pitch in 40 ms from rest: through the belt and under τ_lim the link cannot get
  // there (eq. (5.7)); with the hit as equalities the NLP is infeasible.
  const HitTask unreachable = taskAt(0.04, {0.0, 0.5, 0.0}, Eigen::Vector3d::Zero());
  BattingProblem problem(shippedParameters(), configWithHorizon(0.2), unreachable);
  const auto solver = doggy::solvers::makeSolver("ipopt-hit");
  solver->setup(problem);
  const auto& result = solver->solve(State::Zero());
  std::printf("[ figure ] unreachable hit: %s, %s, %d iterations\n", doggy::solvers::toString(result.status),
              result.message.c_str(), result.iterations);
  EXPECT_FALSE(doggy::solvers::hasPolicy(result.status));
  EXPECT_TRUE(result.status == SolveStatus::kInfeasible || result.status == SolveStatus::kNumericalFailure);
  EXPECT_FALSE(result.message.empty());
  EXPECT_EQ(result.policy.steps(), 0);

  // The hit as a cost on the same task: the best the limits allow misses by centimetres, which
  // is what makes the equality version infeasible.
  const auto soft = doggy::solvers::makeSolver("ipopt");
  soft->setup(problem);
  const auto& best = soft->solve(State::Zero());
  ASSERT_TRUE(doggy::solvers::hasPolicy(best.status)) << best.message;
  const auto& chain = problem.dynamics().model().chain();
  EXPECT_GT((chain.headPosition(best.states[static_cast<std::size_t>(problem.hitStep())].head<3>()) - unreachable.position_m).norm(),
            0.02);
}

TEST(Ipopt, ReachesAtLeastTlocsCostOnAGentleTask) {
  // A gentle hit (no limit comes near) over 0.8 s: the same smooth costs, so Ipopt's local optimum
  // from TLOC's answer can only be as good or better. TLOC minimises the full cost, whose
  // barriers and (at convergence) damping are negligible here.
  BattingConfig config = configWithHorizon(0.8);
  config.weights.command_damping_per_Nm2 = 0.0;
  BattingProblem problem(shippedParameters(), config, taskAt(0.5, {0.1, 0.15, -0.1}, {0.0, 0.6, 0.3}));
  const auto tloc = doggy::solvers::makeSolver("tloc-ls");
  tloc->setup(problem);
  const auto& tloc_result = tloc->solve(State::Zero());
  ASSERT_TRUE(doggy::solvers::hasPolicy(tloc_result.status)) << tloc_result.message;
  const auto smooth = doggy::problems::CostSelection::smoothTask(true);
  const double tloc_objective = problem.totalCost(tloc_result.states, tloc_result.inputs, smooth);
  const doggy::solvers::AffinePolicy tloc_policy = tloc_result.policy;

  const auto ipopt = doggy::solvers::makeSolver("ipopt");
  ipopt->setup(problem);
  doggy::solvers::WarmStart warm_start;
  warm_start.policy = &tloc_policy;
  const auto& result = ipopt->solve(State::Zero(), warm_start);
  ASSERT_EQ(result.status, SolveStatus::kConverged) << result.message;
  EXPECT_EQ(dynamic_cast<const IpoptSolver&>(*ipopt).lastReport().warm_start, "policy");
  EXPECT_EQ(result.max_torque_violation_Nm, 0.0);
  const double ipopt_objective = problem.totalCost(result.states, result.inputs, smooth);
  std::printf("[ figure ] gentle task, smooth objective: tloc-ls %.6g (%s, %d iterations), ipopt %.6g (%d iterations)\n",
              tloc_objective, doggy::solvers::toString(tloc_result.status), tloc_result.iterations, ipopt_objective,
              result.iterations);
  EXPECT_LE(ipopt_objective, tloc_objective * (1.0 + 1e-6));
}

TEST(Ipopt, WaitingTaskReturnsToRestWithEitherName) {
  // No hit: "ipopt-hit" has no hit rows and both names solve the same return problem.
  BattingProblem problem(shippedParameters(), configWithHorizon(0.4), std::nullopt);
  State x0 = State::Zero();
  x0.segment<3>(0) << 0.2, -0.1, 0.1;  // q
  x0.segment<3>(6) = x0.segment<3>(0);  // θ = q: no belt tension
  double objective[2] = {0.0, 0.0};
  for (int i = 0; i < 2; ++i) {
    const auto solver = doggy::solvers::makeSolver(i == 0 ? "ipopt" : "ipopt-hit");
    solver->setup(problem);
    const auto& result = solver->solve(x0);
    ASSERT_EQ(result.status, SolveStatus::kConverged) << result.message;
    EXPECT_LT(result.states.back().head<3>().norm(), 0.05);
    objective[i] = dynamic_cast<const IpoptSolver&>(*solver).lastReport().smooth_objective;
  }
  EXPECT_NEAR(objective[0], objective[1], 1e-6 * objective[0]);
}

TEST(Ipopt, BadInputIsAStatusOrAClearError) {
  BattingProblem problem(shippedParameters(), configWithHorizon(0.2), std::nullopt);
  IpoptSolver solver;
  EXPECT_THROW(solver.solve(State::Zero()), std::logic_error);
  solver.setup(problem);
  State bad = State::Zero();
  bad(2) = std::numeric_limits<double>::quiet_NaN();
  const auto& result = solver.solve(bad);
  EXPECT_EQ(result.status, SolveStatus::kInvalidInput);
  EXPECT_EQ(result.policy.steps(), 0);

  IpoptSettings settings;
  settings.max_iterations = 0;
  EXPECT_THROW(IpoptSolver{settings}, std::invalid_argument);
  settings = {};
  settings.deadline_s = -1.0;
  EXPECT_THROW(IpoptSolver{settings}, std::invalid_argument);
  settings = {};
  settings.warm_start.solver = "ipopt";
  EXPECT_THROW(IpoptSolver{settings}, std::invalid_argument);
  settings = {};
  settings.warm_start.solver = "no-such-solver";
  EXPECT_THROW(IpoptSolver{settings}, std::invalid_argument);
  settings = {};
  settings.ipopt_options = "no_such_option 3";
  IpoptSolver rejecting(settings);
  EXPECT_THROW(rejecting.setup(problem), std::invalid_argument);

  const auto names = doggy::solvers::registeredSolverNames();
  EXPECT_NE(std::find(names.begin(), names.end(), "ipopt"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "ipopt-hit"), names.end());
}

}  // namespace
