// The table of registered solvers (solver_registry.hpp): one row per name. A new solver is one
// more row here.
#include "doggy/solvers/solver_registry.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

#include "doggy/solvers/ipopt.hpp"
#include "doggy/solvers/nlopt.hpp"
#include "doggy/solvers/tloc.hpp"

namespace doggy::solvers {
namespace {

// --- the factories of the rows -------------------------------------------------------------------

SolverFactory tlocFactory(TlocSettings settings) {
  return [settings](const SolverOverrides& overrides) {
    TlocSettings s = settings;
    if (overrides.iterations) s.iterations = *overrides.iterations;
    return std::make_unique<TlocSolver>(s);
  };
}

SolverFactory ipoptFactory(IpoptSettings settings) {
  return [settings](const SolverOverrides& overrides) {
    IpoptSettings s = settings;
    if (overrides.iterations) s.max_iterations = *overrides.iterations;
    if (overrides.deadline_s) s.deadline_s = *overrides.deadline_s;
    return std::make_unique<IpoptSolver>(s);
  };
}

SolverFactory nloptFactory(NloptSettings settings) {
  return [settings](const SolverOverrides& overrides) {
    NloptSettings s = settings;
    if (overrides.deadline_s) s.deadline_s = *overrides.deadline_s;
    return std::make_unique<NloptSolver>(s);
  };
}

TlocSettings lineSearchTloc() {
  TlocSettings settings;
  settings.mode = TlocMode::kImproved;
  settings.iterations = 20;
  settings.linearisation = Linearisation::kExact;
  settings.command_damping = false;
  return settings;
}

IpoptSettings ipoptHitAsEquality() {
  IpoptSettings settings;
  settings.hit_as_equality = true;
  return settings;
}

NloptSettings nloptHitAsEquality() {
  NloptSettings settings;
  settings.hit_as_equality = true;
  return settings;
}

// --- the rows ------------------------------------------------------------------------------------

constexpr SolverTraits kSoftLimits{.hard_limits = false, .hit_as_equality = false, .knot_parameterised = false,
                                   .reentrant = true, .has_iteration_count = true, .has_deadline = false,
                                   .real_time = false};
// Ipopt: MUMPS is not thread-safe (ipopt_solver.cpp holds a process-wide lock around it).
constexpr SolverTraits kIpopt{.hard_limits = true, .hit_as_equality = false, .knot_parameterised = false,
                              .reentrant = false, .has_iteration_count = true, .has_deadline = true,
                              .real_time = false};
// NLopt counts objective evaluations, not iterations (nlopt.hpp, "SolveResult").
constexpr SolverTraits kNlopt{.hard_limits = true, .hit_as_equality = false, .knot_parameterised = true,
                              .reentrant = true, .has_iteration_count = false, .has_deadline = true,
                              .real_time = false};

SolverTraits withHitAsEquality(SolverTraits traits) {
  traits.hit_as_equality = true;
  return traits;
}

SolverTraits realTime(SolverTraits traits) {
  traits.real_time = true;  // 2.9 ms per solve on the default tasks (docs/benchmarks.md)
  return traits;
}

std::vector<SolverEntry> registeredRows() {
  const std::string nlopt_counts = "it counts objective evaluations";
  return {
      {"tloc", "the thesis' TLOC, 4 full iterations per solve (Pseudo Code 2)", realTime(kSoftLimits),
       tlocFactory(TlocSettings{}), {}},
      {"tloc-ls", "TLOC with exact Jacobians, regularisation, line search and a convergence test, up to 20 iterations",
       kSoftLimits, tlocFactory(lineSearchTloc()), {}},
      {"ipopt", "Ipopt, direct multiple shooting, hard limits, the hit as the task cost", kIpopt,
       ipoptFactory(IpoptSettings{}), {}},
      {"ipopt-hit", "Ipopt, direct multiple shooting, hard limits, the hit as equality constraints",
       withHitAsEquality(kIpopt), ipoptFactory(ipoptHitAsEquality()), {}},
      {"nlopt", "NLopt SLSQP, single shooting over torque knots, hard limits, the hit as the task cost", kNlopt,
       nloptFactory(NloptSettings{}), nlopt_counts},
      {"nlopt-hit", "NLopt SLSQP over torque knots, hard limits, the hit's tangential components as equalities",
       withHitAsEquality(kNlopt), nloptFactory(nloptHitAsEquality()), nlopt_counts},
  };
}

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& name : names) out += (out.empty() ? "" : ", ") + name;
  return out;
}

const char* yesNo(bool value) { return value ? "yes" : "no"; }

}  // namespace

SolverRegistry::SolverRegistry(std::vector<SolverEntry> rows) : rows_(std::move(rows)) {
  for (std::size_t i = 0; i < rows_.size(); ++i) {
    const SolverEntry& row = rows_[i];
    if (row.name.empty()) throw std::invalid_argument("SolverRegistry: a row without a name");
    if (!row.factory) throw std::invalid_argument("SolverRegistry: solver '" + row.name + "' has no factory");
    for (std::size_t j = 0; j < i; ++j) {
      if (rows_[j].name == row.name) throw std::invalid_argument("SolverRegistry: solver '" + row.name + "' twice");
    }
  }
}

const SolverEntry* SolverRegistry::find(std::string_view name) const {
  for (const SolverEntry& row : rows_) {
    if (row.name == name) return &row;
  }
  return nullptr;
}

std::unique_ptr<Solver> SolverRegistry::make(std::string_view name, const SolverOverrides& overrides) const {
  if (overrides.iterations && *overrides.iterations < 1) {
    throw std::invalid_argument("solver '" + std::string(name) + "': the iteration count must be positive, got " +
                                std::to_string(*overrides.iterations));
  }
  const SolverEntry* row = find(name);
  if (row == nullptr) {
    throw std::invalid_argument("unknown solver '" + std::string(name) + "' (known: " + joined(names()) + ")");
  }
  if (overrides.iterations && !row->traits.has_iteration_count) {
    const std::string why = row->no_iteration_count_reason.empty() ? "" : " (" + row->no_iteration_count_reason + ")";
    throw std::invalid_argument("solver '" + row->name + "' has no iteration count to set" + why);
  }
  if (overrides.deadline_s && !row->traits.has_deadline) {
    throw std::invalid_argument("solver '" + row->name + "' has no deadline to set");
  }
  if (overrides.deadline_s && !(*overrides.deadline_s > 0.0 && std::isfinite(*overrides.deadline_s))) {
    throw std::invalid_argument("solver '" + row->name + "': the deadline must be positive and finite");
  }
  return row->factory(overrides);
}

std::vector<std::string> SolverRegistry::names() const {
  std::vector<std::string> names;
  names.reserve(rows_.size());
  for (const SolverEntry& row : rows_) names.push_back(row.name);
  return names;
}

std::string SolverRegistry::helpText() const {
  std::string text;
  std::vector<std::string> real_time;
  for (const SolverEntry& row : rows_) {
    text += (text.empty() ? "" : ", ") + row.name + " (" + row.description + ")";
    if (row.traits.real_time) real_time.push_back(row.name);
  }
  if (!real_time.empty()) {
    text += "; real time in MPC (a solve within the 20 ms camera period): " + joined(real_time);
  }
  return text;
}

std::string SolverRegistry::markdownTable() const {
  std::string table =
      "| name | what | hard limits | hit as equality | knot inputs | reentrant | iteration count | deadline | real time |\n"
      "|---|---|---|---|---|---|---|---|---|\n";
  for (const SolverEntry& row : rows_) {
    const SolverTraits& t = row.traits;
    table += "| `" + row.name + "` | " + row.description + " | " + yesNo(t.hard_limits) + " | " +
             yesNo(t.hit_as_equality) + " | " + yesNo(t.knot_parameterised) + " | " + yesNo(t.reentrant) + " | " +
             yesNo(t.has_iteration_count) + " | " + yesNo(t.has_deadline) + " | " + yesNo(t.real_time) + " |\n";
  }
  return table;
}

const SolverRegistry& solverRegistry() {
  static const SolverRegistry registry(registeredRows());
  return registry;
}

const SolverEntry* findSolver(std::string_view name) { return solverRegistry().find(name); }

std::unique_ptr<Solver> makeSolver(std::string_view name, const SolverOverrides& overrides) {
  return solverRegistry().make(name, overrides);
}

std::vector<std::string> registeredSolverNames() { return solverRegistry().names(); }

std::string solverHelpText() { return solverRegistry().helpText(); }

std::string solverMarkdownTable() { return solverRegistry().markdownTable(); }

}  // namespace doggy::solvers
