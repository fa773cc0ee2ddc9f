#pragma once
// CSV result files: one header line of column names (each naming its unit), then one line per
// row. Doubles are printed with 9 significant digits (%.9g), integers exactly, text as it is
// (never quoted, so it may not hold a separator); the separator is a comma and the line ending
// "\n". Rows are streamed, so long runs do not pile up in memory.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "output_directory.hpp"

namespace doggy::experiments {

class CsvWriter {
 public:
  /// Writes the header into `file`. Column names must not contain commas or line breaks.
  CsvWriter(AtomicFile& file, std::vector<std::string> columns);

  /// Adds one value to the current row.
  CsvWriter& add(double value);
  CsvWriter& add(std::int64_t value);
  /// Adds a text value as it is (names, statuses); throws std::logic_error if it contains a
  /// comma, a double quote or a line break, which would need CSV quoting.
  CsvWriter& addText(std::string_view text);
  /// Adds the three entries of a vector (x, y, z or joints 1, 2, 3).
  CsvWriter& add(const Eigen::Vector3d& values) {
    for (Eigen::Index i = 0; i < 3; ++i) add(values[i]);
    return *this;
  }
  /// Ends the row; throws std::logic_error if it does not have one value per column.
  void endRow();

  std::size_t columns() const { return columns_.size(); }
  std::size_t rows() const { return rows_; }

 private:
  void separate();

  AtomicFile* file_;
  std::vector<std::string> columns_;
  std::string line_;
  std::size_t values_in_row_ = 0;
  std::size_t rows_ = 0;
};

}  // namespace doggy::experiments
