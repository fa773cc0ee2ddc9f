#include "csv_writer.hpp"

#include <iterator>
#include <stdexcept>

#include <fmt/format.h>

namespace doggy::experiments {

CsvWriter::CsvWriter(AtomicFile& file, std::vector<std::string> columns)
    : file_(&file), columns_(std::move(columns)) {
  if (columns_.empty()) throw std::logic_error("CsvWriter: no columns");
  std::string header;
  for (const std::string& column : columns_) {
    if (column.find_first_of(",\r\n") != std::string::npos) {
      throw std::logic_error("CsvWriter: column name with a separator: " + column);
    }
    if (!header.empty()) header += ',';
    header += column;
  }
  header += '\n';
  file_->write(header);
}

void CsvWriter::separate() {
  if (values_in_row_ > 0) line_ += ',';
  ++values_in_row_;
}

CsvWriter& CsvWriter::add(double value) {
  separate();
  fmt::format_to(std::back_inserter(line_), "{:.9g}", value);
  return *this;
}

CsvWriter& CsvWriter::add(std::int64_t value) {
  separate();
  fmt::format_to(std::back_inserter(line_), "{}", value);
  return *this;
}

CsvWriter& CsvWriter::addText(std::string_view text) {
  if (text.find_first_of(",\"\r\n") != std::string_view::npos) {
    throw std::logic_error(fmt::format("CsvWriter: text value with a separator or quote: {}", text));
  }
  separate();
  line_ += text;
  return *this;
}

void CsvWriter::endRow() {
  if (values_in_row_ != columns_.size()) {
    throw std::logic_error(fmt::format("CsvWriter: row {} has {} values for {} columns", rows_ + 1,
                                       values_in_row_, columns_.size()));
  }
  line_ += '\n';
  file_->write(line_);
  line_.clear();
  values_in_row_ = 0;
  ++rows_;
}

}  // namespace doggy::experiments
