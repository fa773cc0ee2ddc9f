#pragma once
// PNG plots drawn by gnuplot (Debian package gnuplot-nox, pngcairo terminal).
//
// A plot is two files the user keeps: <name>.dat (the numbers, whitespace-separated, with a '#'
// header line naming the columns and their units) and <name>.gp (the gnuplot script). doggy
// runs `gnuplot <name>.gp` in the output folder to make <name>.png; to restyle a plot, edit the
// .gp file and run the same command there. The script writes `output_file` if it is defined
// (doggy sets it to a temporary name and renames the finished PNG into place), else <name>.png.

#include <filesystem>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "output_directory.hpp"

namespace doggy::experiments {

/// gnuplot is missing or failed. The message is one line (for a missing gnuplot it names the
/// Debian package gnuplot-nox).
class PlotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The numbers of one plot: named columns, one row per sample.
class PlotData {
 public:
  explicit PlotData(std::vector<std::string> columns);
  /// Appends a row; throws std::logic_error unless it has one value per column.
  void addRow(std::initializer_list<double> values);
  /// The same for a row whose width is known only at run time (a column per solver).
  void addRow(const std::vector<double>& values);

  const std::vector<std::string>& columns() const { return columns_; }
  std::size_t rows() const { return values_.size() / columns_.size(); }
  /// The .dat file text: "# name1 name2 …" then the rows, values as %.9g.
  std::string format() const;

 private:
  std::vector<std::string> columns_;
  std::vector<double> values_;  // row-major
};

struct PngPlot {
  std::string name;  ///< file stem: <name>.dat, <name>.gp, <name>.png
  int width_px = 1500;
  int height_px = 800;
  /// gnuplot commands drawing the plot; they refer to the data file as the variable
  /// `data_file`. The preamble (terminal, size, output, encoding) is added by renderPlot.
  std::string commands;
};

/// gnuplot on PATH, or an empty path if there is none.
std::filesystem::path findGnuplot();

/// gnuplot on PATH; throws PlotError naming the Debian package gnuplot-nox if there is none.
/// Subcommands call it while validating, so a missing gnuplot stops them before they write.
std::filesystem::path requireGnuplot();

/// The whole .gp script of `plot` (preamble plus commands).
std::string gnuplotScript(const PngPlot& plot);

/// Writes <name>.dat and <name>.gp into `dir`, runs gnuplot there and renames the result to
/// <name>.png. Returns what gnuplot printed on stderr (warnings; usually empty). Throws
/// PlotError if gnuplot is missing or fails (no PNG is left behind then), OutputError if a file
/// cannot be written.
std::string renderPlot(const OutputDirectory& dir, const PngPlot& plot, const PlotData& data);

/// `text` as a gnuplot double-quoted string literal, with quotes and backslashes escaped.
std::string gnuplotString(std::string_view text);

}  // namespace doggy::experiments
