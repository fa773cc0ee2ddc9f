#include "plot.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <iterator>
#include <system_error>
#include <utility>

#include <fmt/format.h>

#include "interrupt_cleanup.hpp"

extern char** environ;

namespace doggy::experiments {
namespace {

std::string errnoText(int error) { return std::generic_category().message(error); }

/// The last non-empty line of gnuplot's stderr: gnuplot echoes the offending script line and a
/// caret first and puts the actual message ("file" line N: problem) last.
std::string lastLine(std::string_view text) {
  std::string_view line;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view candidate = text.substr(start, end - start);
    while (!candidate.empty() && (candidate.back() == '\r' || candidate.back() == ' ')) {
      candidate.remove_suffix(1);
    }
    if (!candidate.empty()) line = candidate;
    start = end + 1;
  }
  return std::string(line);
}

/// RAII for the spawn attributes and the pipe, so every early return cleans up.
struct SpawnResources {
  posix_spawn_file_actions_t actions{};
  bool actions_ready = false;
  int pipe_read = -1;
  int pipe_write = -1;
  ~SpawnResources() {
    if (actions_ready) posix_spawn_file_actions_destroy(&actions);
    if (pipe_read >= 0) ::close(pipe_read);
    if (pipe_write >= 0) ::close(pipe_write);
  }
};

struct GnuplotRun {
  int exit_status = 0;  // -1: killed by a signal
  std::string stderr_text;
};

/// Runs `gnuplot -e "output_file='…'" <script>` in `dir`, collecting its stderr.
GnuplotRun runGnuplot(const std::filesystem::path& gnuplot, const std::filesystem::path& dir,
                      const std::string& script_name, const std::string& output_name) {
  SpawnResources resources;
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    throw PlotError(fmt::format("cannot run gnuplot: {}", errnoText(errno)));
  }
  resources.pipe_read = fds[0];
  resources.pipe_write = fds[1];
  if (posix_spawn_file_actions_init(&resources.actions) != 0) {
    throw PlotError("cannot run gnuplot: posix_spawn_file_actions_init failed");
  }
  resources.actions_ready = true;
  posix_spawn_file_actions_t* actions = &resources.actions;
  int result = posix_spawn_file_actions_addopen(actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  if (result == 0) {
    result = posix_spawn_file_actions_addopen(actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  }
  if (result == 0) result = posix_spawn_file_actions_adddup2(actions, fds[1], STDERR_FILENO);
  if (result == 0) result = posix_spawn_file_actions_addchdir_np(actions, dir.c_str());
  if (result != 0) throw PlotError(fmt::format("cannot run gnuplot: {}", errnoText(result)));

  const std::string program = gnuplot.string();
  const std::string set_output = fmt::format("output_file={}", gnuplotString(output_name));
  std::string arg0 = "gnuplot";
  std::string arg1 = "-e";
  std::string arg2 = set_output;
  std::string arg3 = script_name;
  char* argv[] = {arg0.data(), arg1.data(), arg2.data(), arg3.data(), nullptr};
  pid_t pid = 0;
  result = posix_spawn(&pid, program.c_str(), actions, nullptr, argv, environ);
  if (result != 0) {
    throw PlotError(fmt::format("cannot run {}: {} (install the Debian package gnuplot-nox)",
                                program, errnoText(result)));
  }
  ::close(std::exchange(resources.pipe_write, -1));

  GnuplotRun run;
  int status = 0;
  {
    const RunningChild running(pid);  // a stopping signal kills it before removing its folder
    char buffer[4096];
    for (;;) {
      const ssize_t count = ::read(resources.pipe_read, buffer, sizeof buffer);
      if (count > 0) {
        run.stderr_text.append(buffer, static_cast<std::size_t>(count));
      } else if (count == 0 || errno != EINTR) {
        break;
      }
    }
    while (::waitpid(pid, &status, 0) < 0) {
      if (errno != EINTR) throw PlotError(fmt::format("waiting for gnuplot: {}", errnoText(errno)));
    }
  }
  run.exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

void syncFile(const std::filesystem::path& file) {
  const int descriptor = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (descriptor < 0) return;
  static_cast<void>(::fsync(descriptor));
  ::close(descriptor);
}

}  // namespace

PlotData::PlotData(std::vector<std::string> columns) : columns_(std::move(columns)) {
  if (columns_.empty()) throw std::logic_error("PlotData: no columns");
}

void PlotData::addRow(std::initializer_list<double> values) {
  if (values.size() != columns_.size()) {
    throw std::logic_error(
        fmt::format("PlotData: row of {} values for {} columns", values.size(), columns_.size()));
  }
  values_.insert(values_.end(), values.begin(), values.end());
}

void PlotData::addRow(const std::vector<double>& values) {
  if (values.size() != columns_.size()) {
    throw std::logic_error(
        fmt::format("PlotData: row of {} values for {} columns", values.size(), columns_.size()));
  }
  values_.insert(values_.end(), values.begin(), values.end());
}

std::string PlotData::format() const {
  std::string text = "#";
  for (const std::string& column : columns_) {
    text += ' ';
    text += column;
  }
  text += '\n';
  auto out = std::back_inserter(text);
  const std::size_t width = columns_.size();
  for (std::size_t i = 0; i < values_.size(); ++i) {
    fmt::format_to(out, "{:.9g}{}", values_[i], (i + 1) % width == 0 ? '\n' : ' ');
  }
  return text;
}

std::filesystem::path findGnuplot() {
  const char* path_variable = std::getenv("PATH");
  if (path_variable == nullptr) return {};
  std::string_view path = path_variable;
  std::size_t start = 0;
  while (start <= path.size()) {
    std::size_t end = path.find(':', start);
    if (end == std::string_view::npos) end = path.size();
    const std::string_view directory = path.substr(start, end - start);
    // An empty entry would mean the working directory; never run a program from there.
    if (!directory.empty()) {
      std::filesystem::path candidate = std::filesystem::path(directory) / "gnuplot";
      std::error_code error;
      if (std::filesystem::is_regular_file(candidate, error) &&
          ::access(candidate.c_str(), X_OK) == 0) {
        return candidate;
      }
    }
    start = end + 1;
  }
  return {};
}

std::filesystem::path requireGnuplot() {
  std::filesystem::path gnuplot = findGnuplot();
  if (gnuplot.empty()) {
    throw PlotError(
        "gnuplot not found on PATH; the plots need it: install the Debian package gnuplot-nox");
  }
  return gnuplot;
}

std::string gnuplotString(std::string_view text) {
  std::string quoted = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') quoted += '\\';
    if (c == '\n' || c == '\r') {
      quoted += ' ';
      continue;
    }
    quoted += c;
  }
  quoted += '"';
  return quoted;
}

std::string gnuplotScript(const PngPlot& plot) {
  std::string script = fmt::format(
      "# {0}.gp: draws {0}.png from {0}.dat (written by doggy).\n"
      "# Restyle freely, then run it again in this folder:  gnuplot {0}.gp\n"
      "if (!exists(\"output_file\")) output_file = {1}\n"
      "data_file = {2}\n"
      "set encoding utf8\n"
      "set terminal pngcairo size {3},{4} enhanced font \"sans,10\"\n"
      "set output output_file\n"
      "\n",
      plot.name, gnuplotString(plot.name + ".png"), gnuplotString(plot.name + ".dat"),
      plot.width_px, plot.height_px);
  script += plot.commands;
  if (!script.empty() && script.back() != '\n') script += '\n';
  script += "unset output\n";
  return script;
}

std::string renderPlot(const OutputDirectory& dir, const PngPlot& plot, const PlotData& data) {
  const std::filesystem::path gnuplot = requireGnuplot();
  const std::string script_name = plot.name + ".gp";
  const std::filesystem::path png = dir.stage(plot.name + ".png");
  dir.writeFile(plot.name + ".dat", data.format());
  dir.writeFile(script_name, gnuplotScript(plot));

  // gnuplot draws in the staging folder, so a signal's cleanup takes its half-drawn file too.
  const std::string temporary_name = fmt::format(".{}.tmp-{}", png.filename().string(), static_cast<long>(::getpid()));
  const std::filesystem::path temporary = dir.stagingPath() / temporary_name;
  const GnuplotRun run = runGnuplot(gnuplot, dir.stagingPath(), script_name, temporary_name);
  std::error_code error;
  if (run.exit_status != 0 || !std::filesystem::is_regular_file(temporary, error)) {
    std::filesystem::remove(temporary, error);
    const std::string detail = lastLine(run.stderr_text);
    const std::string status =
        run.exit_status > 0 ? fmt::format(" (exit status {})", run.exit_status) : std::string();
    throw PlotError(fmt::format("gnuplot failed on {}{}{}", (dir.path() / script_name).string(), status,
                                detail.empty() ? std::string() : ": " + detail));
  }
  syncFile(temporary);
  std::filesystem::rename(temporary, png, error);
  if (error) {
    const std::string reason = error.message();
    std::filesystem::remove(temporary, error);
    throw OutputError(fmt::format("{}: cannot rename the finished plot into place: {}",
                                  (dir.path() / png.filename()).string(), reason));
  }
  return run.stderr_text;
}

}  // namespace doggy::experiments
