#pragma once
// The small text pieces every CSV reader of the project shares (pwm profiles, task sets, later
// logs): field splitting, trimming, comment lines, and a printable excerpt of user text for an
// error message. Header-only; no allocation beyond the returned containers.

#include <charconv>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace doggy::csv {

/// `text` without leading and trailing spaces and tabs.
inline std::string_view trim(std::string_view text) {
  const auto is_space = [](char c) { return c == ' ' || c == '\t'; };
  while (!text.empty() && is_space(text.front())) text.remove_prefix(1);
  while (!text.empty() && is_space(text.back())) text.remove_suffix(1);
  return text;
}

/// The comma-separated fields of `line`, each trimmed (no quoting: our files have none).
inline std::vector<std::string_view> splitFields(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields.push_back(trim(line.substr(start)));
      return fields;
    }
    fields.push_back(trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

/// A line that is blank or whose first non-space character is '#'.
inline bool isCommentOrBlank(std::string_view line) {
  const std::string_view content = trim(line);
  return content.empty() || content.front() == '#';
}

/// A short, printable excerpt of user text for an error message (control bytes as '?', at
/// most 60 characters and "...").
inline std::string excerpt(std::string_view text) {
  constexpr std::size_t kMaxLength = 60;
  std::string shown;
  for (const char c : text.substr(0, kMaxLength)) {
    const auto byte = static_cast<unsigned char>(c);
    shown += (byte < 0x20 || byte == 0x7f) ? '?' : c;
  }
  if (text.size() > kMaxLength) shown += "...";
  return shown;
}

/// The content lines of a CSV text, one at a time: a UTF-8 byte-order mark at the start is
/// dropped, a '\r' before each '\n' too, comment and blank lines are skipped, and number()
/// counts every line from 1 for messages:
///
///   ContentLines lines(text);
///   for (std::string_view line; lines.next(line);) { … "file:" << lines.number() … }
///
/// After next() has returned false, number() is the count of all lines.
class ContentLines {
 public:
  explicit ContentLines(std::string_view text) : text_(text) {
    constexpr std::string_view kByteOrderMark = "\xEF\xBB\xBF";
    if (text_.substr(0, kByteOrderMark.size()) == kByteOrderMark) text_.remove_prefix(kByteOrderMark.size());
  }
  bool next(std::string_view& line) {
    while (start_ < text_.size()) {
      std::size_t end = text_.find('\n', start_);
      if (end == std::string_view::npos) end = text_.size();
      line = text_.substr(start_, end - start_);
      start_ = end + 1;
      ++number_;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      if (!isCommentOrBlank(line)) return true;
    }
    return false;
  }
  std::size_t number() const { return number_; }

 private:
  std::string_view text_;
  std::size_t start_ = 0;
  std::size_t number_ = 0;
};

/// Reads one finite number spelled by the whole of `field` into `value` (a leading '+', which
/// spreadsheets write and std::from_chars refuses, is accepted). Returns why not, or nothing:
/// "missing value", "not a number: '…'", "number out of range: '…'", "must be finite, got '…'".
inline std::optional<std::string> parseFiniteNumber(std::string_view field, double& value) {
  if (field.empty()) return std::string("missing value");
  std::string_view digits = field;
  if (digits.size() > 1 && digits.front() == '+' && digits[1] != '-' && digits[1] != '+') digits.remove_prefix(1);
  const char* const end = digits.data() + digits.size();
  const auto [stop, code] = std::from_chars(digits.data(), end, value);
  if (code == std::errc::result_out_of_range && stop == end) return "number out of range: '" + excerpt(field) + "'";
  if (code != std::errc() || stop != end) return "not a number: '" + excerpt(field) + "'";
  if (!std::isfinite(value)) return "must be finite, got '" + excerpt(field) + "'";
  return std::nullopt;
}

/// Reads one integer spelled by the whole of `field` (decimal, optional sign) into `value`.
/// Returns why not, or nothing.
inline std::optional<std::string> parseInteger(std::string_view field, std::int64_t& value) {
  if (field.empty()) return std::string("missing value");
  std::string_view digits = field;
  if (digits.size() > 1 && digits.front() == '+' && digits[1] != '-' && digits[1] != '+') digits.remove_prefix(1);
  const char* const end = digits.data() + digits.size();
  const auto [stop, code] = std::from_chars(digits.data(), end, value);
  if (code == std::errc::result_out_of_range && stop == end) return "integer out of range: '" + excerpt(field) + "'";
  if (code != std::errc() || stop != end) return "not an integer: '" + excerpt(field) + "'";
  return std::nullopt;
}

}  // namespace doggy::csv
