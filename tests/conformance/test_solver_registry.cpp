// The table of registered solvers (solvers/include/doggy/solvers/solver_registry.hpp): the names,
// the factories and their error messages, the help text and the Markdown table all come from the
// rows, so that a new solver is one row (the "adding a solver" checklist of docs/architecture.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "doggy/solvers/ipopt.hpp"
#include "doggy/solvers/nlopt.hpp"
#include "doggy/solvers/solver_registry.hpp"
#include "doggy/solvers/tloc.hpp"
#include "support/test_parameters.hpp"
#include "support/thesis_task.hpp"

namespace {

using doggy::solvers::SolverEntry;
using doggy::solvers::SolverOverrides;
using doggy::solvers::SolverRegistry;
using doggy::solvers::solverRegistry;

std::string errorOf(const std::function<void()>& call) {
  try {
    call();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(SolverRegistry, TheRegisteredNamesInTheirOrder) {
  EXPECT_EQ(doggy::solvers::registeredSolverNames(),
            (std::vector<std::string>{"tloc", "tloc-ls", "ipopt", "ipopt-hit", "nlopt", "nlopt-hit"}));
  for (const std::string& name : doggy::solvers::registeredSolverNames()) {
    const SolverEntry* row = doggy::solvers::findSolver(name);
    ASSERT_NE(row, nullptr) << name;
    EXPECT_EQ(doggy::solvers::makeSolver(name)->name(), name);
    EXPECT_FALSE(row->description.empty()) << name;
  }
  EXPECT_EQ(doggy::solvers::findSolver("fast"), nullptr);
}

TEST(SolverRegistry, TraitsOfTheRegisteredSolvers) {
  const auto traits = [](const char* name) { return doggy::solvers::findSolver(name)->traits; };
  // Ipopt's MUMPS is not thread-safe: its runs take turns (experiments' bench scheduler).
  EXPECT_FALSE(traits("ipopt").reentrant);
  EXPECT_FALSE(traits("ipopt-hit").reentrant);
  EXPECT_TRUE(traits("tloc").reentrant && traits("tloc-ls").reentrant && traits("nlopt").reentrant);
  EXPECT_TRUE(traits("ipopt-hit").hit_as_equality && traits("nlopt-hit").hit_as_equality);
  EXPECT_FALSE(traits("ipopt").hit_as_equality || traits("nlopt").hit_as_equality);
  EXPECT_FALSE(traits("nlopt").has_iteration_count || traits("nlopt-hit").has_iteration_count);
  EXPECT_TRUE(traits("nlopt").knot_parameterised && !traits("ipopt").knot_parameterised);
  EXPECT_TRUE(traits("tloc").real_time && !traits("tloc-ls").real_time);
  EXPECT_FALSE(traits("tloc").hard_limits || traits("tloc-ls").hard_limits);
  EXPECT_TRUE(traits("ipopt").hard_limits && traits("nlopt").hard_limits);
  EXPECT_TRUE(traits("ipopt").has_deadline && traits("ipopt-hit").has_deadline && traits("nlopt").has_deadline &&
              traits("nlopt-hit").has_deadline);
  EXPECT_FALSE(traits("tloc").has_deadline || traits("tloc-ls").has_deadline);
}

// A deadline reaches the solvers that have one and is refused by the others.
TEST(SolverRegistry, DeadlineOverride) {
  SolverOverrides budget, negative;
  budget.deadline_s = 0.02;
  negative.deadline_s = -1.0;
  EXPECT_EQ(errorOf([&] { (void)doggy::solvers::makeSolver("tloc", budget); }), "solver 'tloc' has no deadline to set");
  EXPECT_EQ(errorOf([&] { (void)doggy::solvers::makeSolver("ipopt", negative); }),
            "solver 'ipopt': the deadline must be positive and finite");
  const auto ipopt = doggy::solvers::makeSolver("ipopt", budget);
  EXPECT_EQ(dynamic_cast<const doggy::solvers::IpoptSolver&>(*ipopt).settings().deadline_s, 0.02);
  const auto nlopt = doggy::solvers::makeSolver("nlopt-hit", budget);
  EXPECT_EQ(dynamic_cast<const doggy::solvers::NloptSolver&>(*nlopt).settings().deadline_s, 0.02);
}

TEST(SolverRegistry, ErrorMessages) {
  SolverOverrides zero, three;
  zero.iterations = 0;
  three.iterations = 3;
  EXPECT_EQ(errorOf([] { (void)doggy::solvers::makeSolver("fast"); }),
            "unknown solver 'fast' (known: tloc, tloc-ls, ipopt, ipopt-hit, nlopt, nlopt-hit)");
  EXPECT_EQ(errorOf([&] { (void)doggy::solvers::makeSolver("tloc", zero); }),
            "solver 'tloc': the iteration count must be positive, got 0");
  EXPECT_EQ(errorOf([&] { (void)doggy::solvers::makeSolver("nlopt", three); }),
            "solver 'nlopt' has no iteration count to set (it counts objective evaluations)");
  EXPECT_EQ(errorOf([&] { (void)doggy::solvers::makeSolver("tloc-ls", three); }), "(no error)");
  const auto tloc = doggy::solvers::makeSolver("tloc", three);
  EXPECT_EQ(dynamic_cast<const doggy::solvers::TlocSolver&>(*tloc).settings().iterations, 3);
}

TEST(SolverRegistry, HelpTextAndMarkdownTable) {
  EXPECT_EQ(doggy::solvers::solverHelpText(),
            "tloc (the thesis' TLOC, 4 full iterations per solve (Pseudo Code 2)), tloc-ls (TLOC with exact "
            "Jacobians, regularisation, line search and a convergence test, up to 20 iterations), ipopt (Ipopt, "
            "direct multiple shooting, hard limits, the hit as the task cost), ipopt-hit (Ipopt, direct multiple "
            "shooting, hard limits, the hit as equality constraints), nlopt (NLopt SLSQP, single shooting over "
            "torque knots, hard limits, the hit as the task cost), nlopt-hit (NLopt SLSQP over torque knots, hard "
            "limits, the hit's tangential components as equalities); real time in MPC (a solve within the 20 ms "
            "camera period): tloc");
  const std::string table = doggy::solvers::solverMarkdownTable();
  EXPECT_EQ(table.substr(0, table.find('\n')),
            "| name | what | hard limits | hit as equality | knot inputs | reentrant | iteration count | deadline | "
            "real time |");
  EXPECT_NE(table.find("| `ipopt` | Ipopt, direct multiple shooting, hard limits, the hit as the task cost | yes | no | "
                       "no | no | yes | yes | no |\n"),
            std::string::npos)
      << table;
}

// docs/solvers.md embeds the table between its markers; regenerate it with
// `build/<preset>/tests/test_solver_registry --gtest_filter=*Docs*` (it prints the table).
TEST(SolverRegistry, DocsEmbedTheTable) {
  std::ifstream file(std::string(DOGGY_SOURCE_DIR) + "/docs/solvers.md");
  ASSERT_TRUE(file) << "docs/solvers.md is missing";
  std::stringstream text;
  text << file.rdbuf();
  const std::string doc = text.str();
  const std::string begin = "<!-- solver-table:begin -->\n", end = "<!-- solver-table:end -->";
  const std::size_t from = doc.find(begin), to = doc.find(end);
  ASSERT_TRUE(from != std::string::npos && to != std::string::npos && from < to) << "docs/solvers.md: no solver-table markers";
  const std::string embedded = doc.substr(from + begin.size(), to - from - begin.size());
  EXPECT_EQ(embedded, doggy::solvers::solverMarkdownTable())
      << "docs/solvers.md's solver table is not the registry's; between the markers put:\n"
      << doggy::solvers::solverMarkdownTable();
}

// Adding a solver is one row: a registry of the registered rows plus one shows it everywhere.
TEST(SolverRegistry, OneMoreRowIsAllANewSolverNeeds) {
  std::vector<SolverEntry> rows = solverRegistry().rows();
  doggy::solvers::SolverTraits traits;  // soft limits, reentrant, with an iteration count
  rows.push_back({"tloc-8", "TLOC with 8 full iterations", traits,
                  [](const SolverOverrides& overrides) {
                    doggy::solvers::TlocSettings settings;
                    settings.iterations = overrides.iterations.value_or(8);
                    return std::make_unique<doggy::solvers::TlocSolver>(settings);
                  },
                  {}});
  const SolverRegistry extended(rows);

  const std::vector<std::string> names = extended.names();
  EXPECT_EQ(names.back(), "tloc-8");
  EXPECT_EQ(names.size(), solverRegistry().names().size() + 1);
  ASSERT_NE(extended.find("tloc-8"), nullptr);
  EXPECT_NE(extended.helpText().find("tloc-8 (TLOC with 8 full iterations)"), std::string::npos);
  EXPECT_NE(extended.markdownTable().find("| `tloc-8` | TLOC with 8 full iterations | no | no | no | yes | yes | no |"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { (void)extended.make("fast"); }).find("nlopt-hit, tloc-8)"), std::string::npos);

  const auto solver = extended.make("tloc-8");
  const doggy::problems::BattingProblem problem(doggy::test::shippedParameters(), doggy::test::configWithHorizon(1.0),
                                                doggy::test::thesisTask());
  solver->setup(problem);
  EXPECT_EQ(solver->solve(doggy::problems::State::Zero()).iterations, 8);
  SolverOverrides two;
  two.iterations = 2;
  const auto shorter = extended.make("tloc-8", two);
  shorter->setup(problem);
  EXPECT_EQ(shorter->solve(doggy::problems::State::Zero()).iterations, 2);
  // The registered table is untouched.
  EXPECT_EQ(doggy::solvers::findSolver("tloc-8"), nullptr);
}

TEST(SolverRegistry, RejectsDuplicateAndIncompleteRows) {
  std::vector<SolverEntry> rows = solverRegistry().rows();
  rows.push_back(rows.front());
  EXPECT_EQ(errorOf([&] { const SolverRegistry duplicate(rows); }), "SolverRegistry: solver 'tloc' twice");
  SolverEntry no_factory{"empty", "nothing", {}, {}, {}};
  EXPECT_EQ(errorOf([&] { const SolverRegistry incomplete({no_factory}); }), "SolverRegistry: solver 'empty' has no factory");
}

}  // namespace
