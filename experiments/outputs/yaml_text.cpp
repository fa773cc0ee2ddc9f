#include "yaml_text.hpp"

#include <system_error>

#include <fmt/format.h>

namespace doggy::experiments {

std::string yamlString(std::string_view text) {
  std::string quoted = "\"";
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      quoted += '\\';
      quoted += c;
    } else if (byte < 0x20) {
      quoted += fmt::format("\\x{:02x}", byte);
    } else {
      quoted += c;
    }
  }
  quoted += '"';
  return quoted;
}

std::string indentLines(std::string_view text, std::string_view prefix) {
  std::string indented;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(start, end - start);
    if (!line.empty()) indented.append(prefix).append(line);
    indented += '\n';
    start = end + 1;
  }
  return indented;
}

std::filesystem::path absoluteOrAsGiven(const std::filesystem::path& path) {
  std::error_code error;
  std::filesystem::path absolute = std::filesystem::absolute(path, error);
  return error ? path : absolute.lexically_normal();
}

}  // namespace doggy::experiments
