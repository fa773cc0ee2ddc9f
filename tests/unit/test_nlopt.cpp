// The NLopt solver (single shooting over piecewise-linear torque knots): the settings checks, the
// knot interpolation and fit, the exact gradients of the objective and of every constraint form
// against central differences, the Table 5.1 solve (limits, hit, policy, cost), the hit as
// equalities, joint limits that bind, the deadline, the evaluation budget and the warm starts.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/kinematics.hpp"
#include "doggy/solvers/nlopt.hpp"
#include "support/finite_difference.hpp"
#include "support/test_parameters.hpp"
#include "support/thesis_task.hpp"

namespace {

using doggy::problems::BattingConfig;
using doggy::problems::BattingProblem;
using doggy::problems::HitTask;
using doggy::problems::Input;
using doggy::problems::State;
using doggy::solvers::JointLimitConstraints;
using doggy::solvers::NloptSettings;
using doggy::solvers::NloptSolver;
using doggy::solvers::WarmStartSettings;
using doggy::solvers::SolveStatus;
using doggy::test::shippedParameters;
using doggy::test::thesisTask;
using doggy::test::configWithHorizon;

// 250 steps, as the thesis' Table 5.1 runs; shorter keeps the derivative checks fast (the hit at
// 0.6 s stays inside).
BattingConfig thesisConfig() { return configWithHorizon(1.0); }
BattingConfig shortConfig() { return configWithHorizon(0.8); }

// p_d 50° from the vertical, 70° round from +x: the roll alone would need 46° (limit 35°), so the
// answer must turn the yaw and runs the roll into its limit (the TLOC test's redundancy task).
HitTask redundantTask() {
  const auto& p = shippedParameters();
  HitTask task;
  task.hit_time_s = 0.6;
  const double angle = 50.0 * std::numbers::pi / 180.0, azimuth = 70.0 * std::numbers::pi / 180.0;
  task.position_m = doggy::robot::pitchRollPivot(p.geometry) +
                    p.geometry.roll_to_head_m * Eigen::Vector3d(std::sin(angle) * std::cos(azimuth),
                                                                std::sin(angle) * std::sin(azimuth), std::cos(angle));
  task.velocity_mps.setZero();
  return task;
}

Eigen::VectorXd randomKnots(int knots, double magnitude_Nm, unsigned seed) {
  std::mt19937_64 generator(seed);
  std::uniform_real_distribution<double> d(-magnitude_Nm, magnitude_Nm);
  return Eigen::VectorXd::NullaryExpr(3 * knots, [&] { return d(generator); });
}

double maxAbsInput(const std::vector<Input>& inputs) {
  double m = 0.0;
  for (const Input& u : inputs) m = std::max(m, u.cwiseAbs().maxCoeff());
  return m;
}

/// Closed-loop rollout of the model under the policy from x0: the largest distance to `states`.
double policyReplayError(const BattingProblem& problem, const doggy::solvers::SolveResult& result) {
  State x = result.states.front();
  double error = 0.0;
  for (int n = 0; n < problem.horizonSteps(); ++n) {
    error = std::max(error, (x - result.states[static_cast<std::size_t>(n)]).norm());
    x = problem.dynamics().step(x, result.policy.evaluate(n, x));
  }
  return std::max(error, (x - result.states.back()).norm());
}

void printFigures(const char* what, const NloptSolver& solver, const doggy::solvers::SolveResult& r) {
  const auto& rep = solver.report();
  std::printf("[ figure ] %s: %s (%s), %d evaluations (%d with gradient), %.2f s (warm start %s %.3f s); "
              "objective %.6g -> %.6g; full cost %.6g -> %.6g; hit error (%.4f, %.4f, %.4f) mm, "
              "(%.5f, %.5f, %.5f) m/s; max joint violation %.3g rad, max torque violation %.3g N m\n",
              what, doggy::solvers::toString(r.status), rep.nlopt_result.c_str(), rep.evaluations,
              rep.gradient_evaluations, r.solve_time_s, rep.warm_start.c_str(), rep.warm_start_time_s,
              rep.start_objective, rep.final_objective, rep.start_cost, r.cost, 1e3 * rep.hit_position_error_m(0),
              1e3 * rep.hit_position_error_m(1), 1e3 * rep.hit_position_error_m(2), rep.hit_velocity_error_mps(0),
              rep.hit_velocity_error_mps(1), rep.hit_velocity_error_mps(2), r.max_joint_limit_violation_rad,
              r.max_torque_violation_Nm);
}

TEST(NloptSettings, BadSettingsAreRejectedNamingTheField) {
  const auto rejects = [](const NloptSettings& s, const std::string& field) {
    try {
      NloptSolver solver(s);
      ADD_FAILURE() << "accepted a bad " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  NloptSettings s;
  s.knot_spacing_s = 0.0;
  rejects(s, "knot_spacing_s");
  s.knot_spacing_s = std::numeric_limits<double>::quiet_NaN();
  rejects(s, "knot_spacing_s");
  s = {};
  s.max_evaluations = 0;
  rejects(s, "max_evaluations");
  s = {};
  s.deadline_s = -1.0;
  rejects(s, "deadline_s");
  s = {};
  s.relative_tolerance = -1e-3;
  rejects(s, "relative_tolerance");
  s = {};
  s.smooth_max_sharpness = 0.0;
  rejects(s, "smooth_max_sharpness");
  s = {};
  s.joint_limit_tolerance_rad = -1.0;
  rejects(s, "joint_limit_tolerance_rad");
  s = {};
  s.hit_position_tolerance_m = 0.0;
  rejects(s, "hit_position_tolerance_m");
  s = {};
  s.hit_as_equality = true;
  s.algorithm = doggy::solvers::NloptAlgorithm::kMma;
  rejects(s, "hit_as_equality");

  // Knots closer than the samples would leave some without effect: setup() says so.
  BattingProblem problem(shippedParameters(), shortConfig(), thesisTask());
  s = {};
  s.knot_spacing_s = 0.002;
  NloptSolver solver(s);
  try {
    solver.setup(problem);
    ADD_FAILURE() << "a knot spacing below T_s was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("knot_spacing_s"), std::string::npos) << e.what();
  }
}

TEST(NloptSettings, RegistryBuildsBothFormulations) {
  const auto names = doggy::solvers::registeredSolverNames();
  EXPECT_NE(std::find(names.begin(), names.end(), "nlopt"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "nlopt-hit"), names.end());
  EXPECT_EQ(doggy::solvers::makeSolver("nlopt")->name(), "nlopt");
  const auto hit = doggy::solvers::makeSolver("nlopt-hit");
  EXPECT_EQ(hit->name(), "nlopt-hit");
  EXPECT_TRUE(dynamic_cast<const NloptSolver&>(*hit).settings().hit_as_equality);  // throws if not NLopt's
}

TEST(NloptKnots, InterpolationRespectsTheKnotBoundsAndFitsBackExactly) {
  BattingProblem problem(shippedParameters(), thesisConfig(), thesisTask());
  const double limit = problem.hardConstraints().torque_limit_Nm;
  for (const double spacing : {0.02, 0.018, 0.004}) {
    NloptSettings s;
    s.knot_spacing_s = spacing;
    s.warm_start = WarmStartSettings::zeroTorque();
    NloptSolver solver(s);
    solver.setup(problem);
    // The fewest knots that cover u_{N−1} at t = 0.996 s.
    EXPECT_EQ(solver.knotCount(), static_cast<int>(std::ceil(0.996 / spacing - 1e-9)) + 1) << spacing;
    // Knots at the bounds ±τ_lim (the worst case): every interpolated input is inside.
    Eigen::VectorXd knots = randomKnots(solver.knotCount(), limit, 3);
    knots = knots.unaryExpr([&](double v) { return v > 0 ? limit : -limit; });
    const std::vector<Input> inputs = solver.interpolate(knots);
    ASSERT_EQ(inputs.size(), 250u);
    EXPECT_LE(maxAbsInput(inputs), limit * (1 + 1e-15));
    // On a knot's sample the input is the knot.
    EXPECT_LT((inputs[0] - knots.head<3>()).norm(), 1e-12);
    const double back = (solver.fitKnots(inputs) - knots).cwiseAbs().maxCoeff();
    EXPECT_LT(back, 1e-9 * limit) << spacing;
  }
  NloptSolver solver;
  solver.setup(problem);
  EXPECT_EQ(solver.knotCount(), 51);  // one per 20 ms camera period
  EXPECT_EQ(solver.jointConstraintCount(), 150);
}

TEST(NloptGradients, ObjectiveGradientMatchesCentralDifferences) {
  BattingProblem problem(shippedParameters(), shortConfig(), thesisTask());
  for (const bool hit_as_equality : {false, true}) {
    NloptSettings s;
    s.hit_as_equality = hit_as_equality;  // the objective with and without the hit terms
    s.knot_spacing_s = 0.018;             // interpolation weights that are not multiples of 1/5
    s.warm_start = WarmStartSettings::zeroTorque();
    NloptSolver solver(s);
    solver.setup(problem);
    State x0 = State::Zero();
    x0(1) = 0.1;
    x0(4) = -0.3;
    const Eigen::VectorXd knots = randomKnots(solver.knotCount(), 6.0, 11);
    Eigen::VectorXd gradient;
    const double value = solver.objective(x0, knots, &gradient);
    ASSERT_TRUE(std::isfinite(value));
    const auto f = [&](const Eigen::VectorXd& z) { return Eigen::VectorXd::Constant(1, solver.objective(x0, z, nullptr)); };
    const Eigen::MatrixXd numeric = doggy::test::centralJacobian(f, knots, 1e-5);
    const double error = doggy::test::relativeError(gradient.transpose(), numeric);
    std::printf("[ figure ] objective gradient (%s): relative error %.2e against central differences, |g| = %.3g\n",
                hit_as_equality ? "hit as equality" : "hit as cost", error, gradient.norm());
    EXPECT_LT(error, 1e-6);
    EXPECT_GT(gradient.norm(), 1.0);  // a check of a vanishing gradient would prove nothing
  }
}

TEST(NloptGradients, JointLimitJacobiansMatchCentralDifferences) {
  BattingProblem problem(shippedParameters(), shortConfig(), thesisTask());
  for (const auto mode : {JointLimitConstraints::kIntervalSmoothMax, JointLimitConstraints::kEverySample,
                          JointLimitConstraints::kAtKnots}) {
    NloptSettings s;
    s.joint_limits = mode;
    s.smooth_max_sharpness = 20.0;  // soft enough that several samples share the weight
    s.warm_start = WarmStartSettings::zeroTorque();
    NloptSolver solver(s);
    solver.setup(problem);
    // Large torques swing the joints well into their ranges (and beyond: values of either sign).
    const Eigen::VectorXd knots = randomKnots(solver.knotCount(), 15.0, 5);
    Eigen::MatrixXd jacobian;
    const Eigen::VectorXd values = solver.jointLimitConstraints(State::Zero(), knots, &jacobian);
    ASSERT_TRUE(values.allFinite());
    ASSERT_EQ(jacobian.rows(), solver.jointConstraintCount());
    const auto f = [&](const Eigen::VectorXd& z) { return solver.jointLimitConstraints(State::Zero(), z, nullptr); };
    const Eigen::MatrixXd numeric = doggy::test::centralJacobian(f, knots, 1e-5);
    const double error = doggy::test::relativeError(jacobian, numeric);
    std::printf("[ figure ] joint-limit Jacobian (%d constraints, max value %.3f): relative error %.2e\n",
                solver.jointConstraintCount(), values.maxCoeff(), error);
    EXPECT_LT(error, 1e-6);
    EXPECT_GT(jacobian.cwiseAbs().maxCoeff(), 1e-3);
  }
}

TEST(NloptGradients, HitEqualityJacobianMatchesCentralDifferences) {
  BattingProblem problem(shippedParameters(), shortConfig(), thesisTask());
  NloptSettings s;
  s.hit_as_equality = true;
  s.warm_start = WarmStartSettings::zeroTorque();
  NloptSolver solver(s);
  solver.setup(problem);
  ASSERT_EQ(solver.hitConstraintCount(), 4);
  const Eigen::VectorXd knots = randomKnots(solver.knotCount(), 8.0, 7);
  Eigen::MatrixXd jacobian;
  const Eigen::VectorXd values = solver.hitConstraints(State::Zero(), knots, &jacobian);
  ASSERT_EQ(values.size(), 4);
  const auto f = [&](const Eigen::VectorXd& z) { return solver.hitConstraints(State::Zero(), z, nullptr); };
  const Eigen::MatrixXd numeric = doggy::test::centralJacobian(f, knots, 1e-5);
  const double error = doggy::test::relativeError(jacobian, numeric);
  std::printf("[ figure ] hit-equality Jacobian: relative error %.2e\n", error);
  EXPECT_LT(error, 1e-6);
  // The four tangential rows are independent (the reason for not using all six).
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(jacobian);
  EXPECT_GT(svd.singularValues()(3), 1e-6 * svd.singularValues()(0));
}

TEST(Nlopt, SolvesTheTable51TaskInsideEveryLimit) {
  BattingProblem problem(shippedParameters(), thesisConfig(), thesisTask());
  NloptSolver solver;
  solver.setup(problem);
  const auto& r = solver.solve(State::Zero());
  printFigures("nlopt, Table 5.1", solver, r);
  ASSERT_EQ(r.status, SolveStatus::kConverged) << r.message;
  ASSERT_EQ(r.states.size(), 251u);
  ASSERT_EQ(r.inputs.size(), 250u);
  EXPECT_LE(maxAbsInput(r.inputs), problem.hardConstraints().torque_limit_Nm);
  EXPECT_EQ(r.max_torque_violation_Nm, 0.0);
  EXPECT_LE(r.max_joint_limit_violation_rad, solver.settings().joint_limit_tolerance_rad);
  // The hit as a cost with w_p = 1e7: TLOC reaches 0.25 mm on this task.
  EXPECT_LT(solver.report().hit_position_error_m.norm(), 2e-4);
  EXPECT_LT(solver.report().hit_velocity_error_mps.norm(), 2e-3);
  // Never worse than where it started, in its own objective and here also in the full cost.
  EXPECT_LE(solver.report().final_objective, solver.report().start_objective);
  EXPECT_LT(r.cost, solver.report().start_cost);
  EXPECT_EQ(r.iterations, solver.report().evaluations);
  EXPECT_EQ(r.cost_per_iteration.size(), static_cast<std::size_t>(r.iterations));
  // The TVLQR policy is finite and, replayed on the model, gives back the trajectory.
  ASSERT_TRUE(r.policy.allFinite());
  ASSERT_EQ(r.policy.steps(), problem.horizonSteps());
  EXPECT_LT(policyReplayError(problem, r), 1e-9);
}

TEST(Nlopt, HitAsEqualityMeetsItsTolerances) {
  BattingProblem problem(shippedParameters(), thesisConfig(), thesisTask());
  const auto solver_ptr = doggy::solvers::makeSolver("nlopt-hit");
  auto& solver = dynamic_cast<NloptSolver&>(*solver_ptr);
  solver.setup(problem);
  const auto& r = solver.solve(State::Zero());
  printFigures("nlopt-hit, Table 5.1", solver, r);
  ASSERT_EQ(r.status, SolveStatus::kConverged) << r.message;
  // p_d lies exactly on the head sphere here, so the tangential equalities give the full hit.
  EXPECT_LT(solver.report().hit_position_error_m.cwiseAbs().maxCoeff(), 2 * solver.settings().hit_position_tolerance_m);
  EXPECT_LT(solver.report().hit_velocity_error_mps.cwiseAbs().maxCoeff(), 2 * solver.settings().hit_velocity_tolerance_mps);
  // The warm start (tloc-ls, the hit as a cost) misses the hit by a little, so meeting the
  // equalities may cost a little objective: it must not cost more than 1 %.
  EXPECT_LE(solver.report().final_objective, 1.01 * solver.report().start_objective);
  EXPECT_EQ(r.max_torque_violation_Nm, 0.0);
  EXPECT_LE(r.max_joint_limit_violation_rad, solver.settings().joint_limit_tolerance_rad);
  ASSERT_TRUE(r.policy.allFinite());
  EXPECT_LT(policyReplayError(problem, r), 1e-9);
}

TEST(Nlopt, BindingJointLimitsHoldAtEverySample) {
  BattingProblem problem(shippedParameters(), thesisConfig(), redundantTask());
  const double roll_limit = problem.hardConstraints().joint_upper_rad(2);
  NloptSolver solver;
  solver.setup(problem);
  const auto& r = solver.solve(State::Zero());
  printFigures("nlopt, roll limit binding", solver, r);
  ASSERT_EQ(r.status, SolveStatus::kConverged) << r.message;
  double roll = 0.0;
  for (const State& x : r.states) roll = std::max(roll, std::abs(x(2)));
  std::printf("[ figure ] max |roll| %.5f rad, limit %.5f rad\n", roll, roll_limit);
  EXPECT_GT(roll, roll_limit - 0.01);  // the limit binds...
  EXPECT_LE(r.max_joint_limit_violation_rad, solver.settings().joint_limit_tolerance_rad);  // ...and holds
  EXPECT_LE(solver.report().final_objective, solver.report().start_objective);
  EXPECT_LT(solver.report().hit_position_error_m.norm(), 1e-3);

  // Constrained at the knot samples only, the same solve exceeds the limit between them: the
  // check over every sample catches it and says so.
  NloptSettings s;
  s.joint_limits = JointLimitConstraints::kAtKnots;
  NloptSolver at_knots(s);
  at_knots.setup(problem);
  const auto& k = at_knots.solve(State::Zero());
  printFigures("nlopt, constrained at the knots only", at_knots, k);
  EXPECT_GT(k.max_joint_limit_violation_rad, s.joint_limit_tolerance_rad);
  EXPECT_EQ(k.status, SolveStatus::kInfeasible);
  EXPECT_NE(k.message.find("joint limits"), std::string::npos) << k.message;
  EXPECT_EQ(k.policy.steps(), 0);
}

TEST(Nlopt, DeadlineEndsTheSolveWithAUsableAnswer) {
  BattingProblem problem(shippedParameters(), thesisConfig(), thesisTask());
  // Spent by the warm start already: its answer is returned with a policy.
  NloptSettings s;
  s.deadline_s = 1e-6;
  NloptSolver early(s);
  early.setup(problem);
  const auto& a = early.solve(State::Zero());
  EXPECT_EQ(a.status, SolveStatus::kDeadline) << a.message;
  EXPECT_EQ(a.iterations, 0);
  EXPECT_TRUE(a.policy.allFinite());

  // From zero knots, NLopt's own maxtime ends it.
  s.deadline_s = 0.05;
  s.warm_start = WarmStartSettings::zeroTorque();
  NloptSolver solver(s);
  solver.setup(problem);
  const auto& r = solver.solve(State::Zero());
  std::printf("[ figure ] deadline 0.05 s: %s after %d evaluations, %.3f s\n", doggy::solvers::toString(r.status),
              r.iterations, r.solve_time_s);
  EXPECT_EQ(r.status, SolveStatus::kDeadline) << r.message;
  EXPECT_GT(r.iterations, 0);
  EXPECT_LT(r.solve_time_s, 0.05 + 0.2);  // the deadline plus one evaluation and the TVLQR step
  EXPECT_TRUE(r.policy.allFinite());
  EXPECT_LE(solver.report().final_objective, solver.report().start_objective);
}

TEST(Nlopt, EvaluationBudgetAndInvalidInputAreStatuses) {
  BattingProblem problem(shippedParameters(), shortConfig(), thesisTask());
  NloptSettings s;
  s.max_evaluations = 5;
  s.warm_start = WarmStartSettings::zeroTorque();
  NloptSolver solver(s);
  EXPECT_THROW(solver.solve(State::Zero()), std::logic_error);  // before setup
  solver.setup(problem);
  const auto& r = solver.solve(State::Zero());
  EXPECT_EQ(r.status, SolveStatus::kMaxIterations) << r.message;
  EXPECT_EQ(r.iterations, 5);
  EXPECT_TRUE(r.policy.allFinite());
  State bad = State::Zero();
  bad(3) = std::numeric_limits<double>::quiet_NaN();
  const auto& b = solver.solve(bad);
  EXPECT_EQ(b.status, SolveStatus::kInvalidInput);
  EXPECT_EQ(b.policy.steps(), 0);
}

TEST(Nlopt, WarmStartsFromAGivenPolicy) {
  BattingProblem problem(shippedParameters(), shortConfig(), thesisTask());
  const auto tloc = doggy::solvers::makeSolver("tloc-ls");
  tloc->setup(problem);
  const doggy::solvers::AffinePolicy policy = tloc->solve(State::Zero()).policy;
  ASSERT_GT(policy.steps(), 0);
  NloptSettings s;
  s.warm_start = WarmStartSettings::zeroTorque();  // the policy must win over this
  NloptSolver solver(s);
  solver.setup(problem);
  doggy::solvers::WarmStart warm;
  warm.policy = &policy;
  const auto& r = solver.solve(State::Zero(), warm);
  printFigures("nlopt from a tloc-ls policy, 0.8 s horizon", solver, r);
  EXPECT_EQ(solver.report().warm_start, "the warm-start policy");
  ASSERT_EQ(r.status, SolveStatus::kConverged) << r.message;
  // The start is the knot fit of the policy's inputs, so its objective is that of the fitted knots.
  const Eigen::VectorXd fitted = solver.fitKnots(policy.u_ff);
  EXPECT_NEAR(solver.report().start_objective, solver.objective(State::Zero(), fitted, nullptr),
              1e-9 * solver.report().start_objective);
  EXPECT_LE(solver.report().final_objective, solver.report().start_objective);
}

TEST(Nlopt, MmaIsSelectableAndKeepsTheBounds) {
  BattingProblem problem(shippedParameters(), shortConfig(), thesisTask());
  NloptSettings s;
  s.algorithm = doggy::solvers::NloptAlgorithm::kMma;
  s.max_evaluations = 60;
  NloptSolver solver(s);
  EXPECT_EQ(solver.name(), "nlopt-mma");
  solver.setup(problem);
  const auto& r = solver.solve(State::Zero());
  printFigures("nlopt-mma, 60 evaluations, 0.8 s horizon", solver, r);
  ASSERT_TRUE(doggy::solvers::hasPolicy(r.status)) << r.message;
  EXPECT_EQ(r.max_torque_violation_Nm, 0.0);
  EXPECT_LE(r.max_joint_limit_violation_rad, s.joint_limit_tolerance_rad);
  EXPECT_LT(solver.report().final_objective, solver.report().start_objective);
}

TEST(Nlopt, WaitingTaskReturnsToRestWithoutHitConstraints) {
  BattingProblem problem(shippedParameters(), shortConfig(), std::nullopt);
  NloptSettings s;
  s.hit_as_equality = true;  // nothing to hit: no equalities, and no crash for the missing task
  s.warm_start = WarmStartSettings::zeroTorque();
  NloptSolver solver(s);
  solver.setup(problem);
  EXPECT_EQ(solver.hitConstraintCount(), 0);
  State x0 = State::Zero();
  x0(1) = 0.3;  // pitch and its motor held off centre
  x0(7) = 0.3;
  const auto& r = solver.solve(x0);
  ASSERT_EQ(r.status, SolveStatus::kConverged) << r.message;
  EXPECT_LT(std::abs(r.states.back()(1)), 0.05);
  EXPECT_LE(solver.report().final_objective, solver.report().start_objective);
}

}  // namespace
