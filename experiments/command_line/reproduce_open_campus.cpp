#include "reproduce_open_campus.hpp"

#include <algorithm>
#include <thread>

#include <fmt/format.h>

#include "bench_run.hpp"
#include "command_support.hpp"
#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/throws.hpp"
#include "game_outputs.hpp"
#include "game_run.hpp"
#include "json_summary.hpp"
#include "open_campus.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

void renderIfAny(const OutputDirectory& out, const PngPlot& plot, const PlotData& data, spdlog::logger& log) {
  if (data.rows() == 0) return;
  if (const std::string messages = renderPlot(out, plot, data); !messages.empty()) {
    log.warn("reproduce open-campus: gnuplot: {}", distinctLines(messages));
  }
}

}  // namespace

std::vector<std::string> openCampusOutputs() {
  std::vector<std::string> names = {"report.md", "summary.json", "throws.csv"};
  for (const char* plot : {"hit_map", "landing", "prediction_error"}) {
    for (std::string& name : plotFileNames(plot)) names.push_back(std::move(name));
  }
  return names;
}

bool reproduceOpenCampus(const OpenCampusRun& run, const std::filesystem::path& out_dir, spdlog::logger& log) {
  const Clock::time_point started = Clock::now();
  GameModels models{run.parameters, ball::loadBallParameters(run.ball_file), run.config};
  const OpenCampusScenario scenario = openCampusScenario(models.ball, GameSettings{});
  models.ball = scenario.ball;
  const GameThrowRunner runner(models, scenario.game);
  const ball::ThrowGenerator generator(models.ball, models.robot);
  std::vector<ball::Throw> throws;
  for (int i = 0; i < run.throws; ++i) throws.push_back(generator.generate(run.seed, i));
  OutputDirectory out = OutputDirectory::create(out_dir, openCampusOutputs());
  const std::size_t threads =
      std::min<std::size_t>(std::max(1U, std::thread::hardware_concurrency()), static_cast<std::size_t>(run.throws));
  log.info("reproduce open-campus: {} throws on {} threads", run.throws, threads);
  Clock::time_point last_report = started;
  GameHooks hooks;
  hooks.progress = [&](std::size_t done, std::size_t total, int hits) {
    if (secondsSince(last_report) < 10.0 || done == total) return;
    log.info("reproduce open-campus: [{}/{}] {} hits", done, total, hits);
    last_report = Clock::now();
  };
  const std::vector<ThrowOutcome> outcomes =
      playGame(runner, throws, run.seed, threads, runsOneAtATime(scenario.game.loop.solver), hooks);
  AtomicFile throws_file = out.open("throws.csv");
  CsvWriter csv(throws_file, gameThrowColumns());
  for (const ThrowOutcome& outcome : outcomes) writeGameThrowRow(csv, outcome);
  throws_file.commit();
  const std::string title = fmt::format("doggy reproduce open-campus: {} throws, seed {}", run.throws, run.seed);
  renderIfAny(out, hitMapPlot(title), hitMapData(outcomes), log);
  renderIfAny(out, landingPlot(title), landingData(outcomes), log);
  renderIfAny(out, gamePredictionErrorPlot(title), gamePredictionErrorData(outcomes), log);
  const nlohmann::ordered_json figures = gameFigures(outcomes, 1.0 / run.parameters.cameras->frame_rate_Hz);
  const bool ok = figures.at("divergences").get<int>() == 0;
  const double wall_time_s = secondsSince(started);
  out.writeFile("report.md", openCampusReport(scenario, figures, run.seed, wall_time_s));
  Summary summary;
  summary["command"] = "reproduce";
  summary["name"] = run.status_name;
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = ok ? "ok" : "failure";
  summary["seed"] = run.seed;
  for (auto it = figures.begin(); it != figures.end(); ++it) summary[it.key()] = it.value();
  summary["wall_time_s"] = wall_time_s;
  writeSummary(out, summary);
  out.commit();
  log.info("reproduce open-campus: hit rate {:.3f}, {:.3f} of hits within 0.5 m; wrote {} in {}",
           figures.at("hit_rate").get<double>(), figures.at("landing_within_0_5m_rate").get<double>(),
           out.path().string(), durationText(wall_time_s));
  return ok;
}

}  // namespace doggy::experiments
