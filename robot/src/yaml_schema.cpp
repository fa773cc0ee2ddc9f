// The YAML schema reader of doggy/robot/yaml_schema.hpp: the one place that touches yaml-cpp.

#include "doggy/robot/yaml_schema.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <exception>
#include <fstream>
#include <sstream>
#include <system_error>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace doggy::robot::yaml {

struct Field::Node {
  YAML::Node node;
};

namespace {

// A file may hold a key or value with a line break; the message must stay one line regardless,
// because callers print it as one log line.
std::string oneLine(std::string_view text) {
  std::string result;
  result.reserve(text.size());
  for (const char character : text) {
    if (character == '\n') {
      result += "\\n";
    } else if (character == '\r') {
      result += "\\r";
    } else {
      result += character;
    }
  }
  return result;
}

/// Throws "<file>: <location>: <problem>"; problems of the whole file have no location.
[[noreturn]] void throwError(std::string_view source_name, std::string_view location,
                             std::string_view problem) {
  if (location.empty()) throw SchemaError(oneLine(fmt::format("{}: {}", source_name, problem)));
  throw SchemaError(oneLine(fmt::format("{}: {}: {}", source_name, location, problem)));
}

/// How a node looks, for "expected …, got …" messages.
std::string describeNode(const YAML::Node& node) {
  if (!node.IsDefined()) return "nothing";
  switch (node.Type()) {
    case YAML::NodeType::Scalar:
      return fmt::format("'{}'", node.Scalar());
    case YAML::NodeType::Sequence:
      return "a sequence";
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined:
      break;
  }
  return "an empty value";
}

// A quoted scalar is a string in YAML even if it looks like a number; accepting "32" would hide
// a file written by a tool that stringifies everything.
bool isQuoted(const YAML::Node& node) {
  return node.Tag() == "!" || node.Tag() == "tag:yaml.org,2002:str";
}

/// YAML 1.2 allows a leading '+', std::from_chars does not.
std::string_view withoutPlusSign(std::string_view text) {
  if (text.size() > 1 && text.front() == '+' && text[1] != '-' && text[1] != '+') {
    text.remove_prefix(1);
  }
  return text;
}

/// The YAML spellings of infinity and not-a-number; std::from_chars knows only "inf" and "nan".
bool parseYamlSpecialNumber(std::string_view text, double& value) {
  constexpr std::array<std::string_view, 6> kInfinity{".inf",  ".Inf",  ".INF",
                                                      "+.inf", "+.Inf", "+.INF"};
  constexpr std::array<std::string_view, 3> kNegativeInfinity{"-.inf", "-.Inf", "-.INF"};
  constexpr std::array<std::string_view, 3> kNotANumber{".nan", ".NaN", ".NAN"};
  const auto isOneOf = [text](const auto& spellings) {
    return std::find(spellings.begin(), spellings.end(), text) != spellings.end();
  };
  if (isOneOf(kInfinity)) {
    value = std::numeric_limits<double>::infinity();
  } else if (isOneOf(kNegativeInfinity)) {
    value = -std::numeric_limits<double>::infinity();
  } else if (isOneOf(kNotANumber)) {
    value = std::numeric_limits<double>::quiet_NaN();
  } else {
    return false;
  }
  return true;
}

}  // namespace

// --- Field --------------------------------------------------------------------------------------

Field::Field(std::shared_ptr<const Node> node, std::string_view source_name, std::string key_path)
    : node_(std::move(node)), source_name_(source_name), key_path_(std::move(key_path)) {}

void Field::fail(std::string_view problem) const { throwError(source_name_, key_path_, problem); }

Field Field::element(std::size_t index) const {
  return Field(std::make_shared<const Node>(Node{node_->node[index]}), source_name_,
               fmt::format("{}[{}]", key_path_, index));
}

double Field::number(Range range) const {
  const double value = finiteNumber();
  if (range == Range::kPositive && !(value > 0.0)) {
    fail(fmt::format("must be positive, got {}", value));
  }
  if (range == Range::kNonNegative && !(value >= 0.0)) {
    fail(fmt::format("must be non-negative, got {}", value));
  }
  return value;
}

double Field::number(double lower, double upper, bool lower_open) const {
  const double value = finiteNumber();
  const bool below = lower_open ? !(value > lower) : !(value >= lower);
  if (below && lower == 0.0) fail(fmt::format("must be {}, got {}", lower_open ? "positive" : "non-negative", value));
  if (below || !(value <= upper)) {
    if (std::isinf(upper)) {
      fail(fmt::format("must be {} {}, got {}", lower_open ? "greater than" : "at least", lower,
                       value));
    }
    fail(fmt::format("must be in {}{}, {}], got {}", lower_open ? "(" : "[", lower, upper, value));
  }
  return value;
}

int Field::positiveInteger() const {
  const long long value = integerValue();
  if (value < 1 || value > std::numeric_limits<int>::max()) {
    fail(fmt::format("must be an integer of at least 1, got {}", value));
  }
  return static_cast<int>(value);
}

int Field::integer(int lower, int upper) const {
  const long long value = integerValue();
  if (value < lower && lower == 1) fail(fmt::format("must be an integer of at least 1, got {}", value));
  if (value < lower || value > upper) fail(fmt::format("must be an integer in [{}, {}], got {}", lower, upper, value));
  return static_cast<int>(value);
}

long long Field::integerValue() const {
  const std::string_view text = numericText("an integer");
  long long value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc{} || end != text.data() + text.size()) {
    fail(fmt::format("expected an integer, got {}", describeNode(node_->node)));
  }
  return value;
}

std::string Field::text() const { return std::string(scalarText("a text")); }

std::vector<Field> Field::elements(std::string_view what) const {
  const YAML::Node& node = node_->node;
  if (!node.IsSequence()) fail(fmt::format("expected {}, got {}", what, describeNode(node)));
  std::vector<Field> items;
  items.reserve(node.size());
  for (std::size_t index = 0; index < node.size(); ++index) items.push_back(element(index));
  return items;
}

std::vector<double> Field::numbers(std::size_t count, Range range) const {
  const std::string what = fmt::format("a sequence of {} numbers", count);
  const std::vector<Field> items = elements(what);
  if (items.size() != count) fail(fmt::format("expected {}, got {}", what, items.size()));
  std::vector<double> values;
  values.reserve(count);
  for (const Field& item : items) values.push_back(item.number(range));
  return values;
}

std::vector<double> Field::numbers(std::size_t count, const Interval& interval) const {
  const std::string what = fmt::format("a sequence of {} numbers", count);
  const std::vector<Field> items = elements(what);
  if (items.size() != count) fail(fmt::format("expected {}, got {}", what, items.size()));
  std::vector<double> values;
  values.reserve(count);
  for (const Field& item : items) values.push_back(item.number(interval));
  return values;
}

std::size_t Field::choiceIndex(std::span<const std::string_view> spellings) const {
  const std::string_view text = scalarText("a name");
  std::string list;
  for (std::size_t index = 0; index < spellings.size(); ++index) {
    if (text == spellings[index]) return index;
    list += (list.empty() ? "" : ", ") + std::string(spellings[index]);
  }
  fail(fmt::format("must be one of {}, got '{}'", list, text));
}

std::string_view Field::scalarText(std::string_view what) const {
  const YAML::Node& node = node_->node;
  if (!node.IsScalar()) fail(fmt::format("expected {}, got {}", what, describeNode(node)));
  return node.Scalar();
}

std::string_view Field::numericText(std::string_view what) const {
  const YAML::Node& node = node_->node;
  if (node.IsScalar() && isQuoted(node)) {
    fail(fmt::format("expected {}, got the string \"{}\"", what, node.Scalar()));
  }
  return withoutPlusSign(scalarText(what));
}

double Field::finiteNumber() const {
  const YAML::Node& node = node_->node;
  const std::string_view text = numericText("a number");
  double value = 0.0;
  if (!parseYamlSpecialNumber(text, value)) {
    const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (error == std::errc::result_out_of_range) {
      fail(fmt::format("must be finite, got {}", node.Scalar()));
    }
    if (error != std::errc{} || end != text.data() + text.size()) {
      fail(fmt::format("expected a number, got {}", describeNode(node)));
    }
  }
  if (!std::isfinite(value)) fail(fmt::format("must be finite, got {}", node.Scalar()));
  return value;
}

// --- Keys ---------------------------------------------------------------------------------------

Keys::Keys(const Field& mapping) : mapping_(mapping) {
  const YAML::Node& node = mapping_.node_->node;
  if (!node.IsMap()) {
    mapping_.fail(fmt::format("expected a mapping of keys, got {}", describeNode(node)));
  }
}

Field Keys::operator[](const std::string& key) {
  const YAML::Node& map = mapping_.node_->node;
  YAML::Node value = map[key];
  const bool present = value.IsDefined();
  Field field(std::make_shared<const Field::Node>(Field::Node{std::move(value)}),
              mapping_.sourceName(), childPath(key));
  if (!present) field.fail("missing key");
  read_keys_.push_back(key);
  return field;
}

std::optional<Field> Keys::optional(const std::string& key) {
  if (!mapping_.node_->node[key].IsDefined()) {
    read_keys_.push_back(key);
    return std::nullopt;
  }
  return (*this)[key];
}

void Keys::rejectUnknown() const {
  std::vector<std::string> seen_keys;
  for (const auto& entry : mapping_.node_->node) {
    if (!entry.first.IsScalar()) mapping_.fail("keys must be plain names");
    const std::string& key = entry.first.Scalar();
    if (std::find(seen_keys.begin(), seen_keys.end(), key) != seen_keys.end()) {
      throwError(mapping_.sourceName(), childPath(key), "duplicate key");
    }
    seen_keys.push_back(key);
    if (std::find(read_keys_.begin(), read_keys_.end(), key) == read_keys_.end()) {
      throwError(mapping_.sourceName(), childPath(key),
                 fmt::format("unknown key (expected one of: {})", knownKeys()));
    }
  }
}

std::string Keys::childPath(const std::string& key) const {
  return mapping_.keyPath().empty() ? key : fmt::format("{}.{}", mapping_.keyPath(), key);
}

std::string Keys::knownKeys() const {
  std::string list;
  for (const std::string& key : read_keys_) list += (list.empty() ? "" : ", ") + key;
  return list;
}

// --- files and documents ------------------------------------------------------------------------

std::string readFile(const std::filesystem::path& file, const FileKind& kind) {
  const std::string source_name = file.string();
  try {
    std::error_code ignored;
    std::ifstream stream(file, std::ios::binary);
    // A directory opens fine on Linux and only fails on reading; report both the same way.
    if (!stream || std::filesystem::is_directory(file, ignored)) {
      throwError(source_name, "", fmt::format("cannot open {}", kind.file));
    }
    std::ostringstream contents;
    contents << stream.rdbuf();
    if (stream.bad()) throwError(source_name, "", fmt::format("cannot read {}", kind.file));
    return std::move(contents).str();
  } catch (const SchemaError&) {
    throw;
  } catch (const std::exception& error) {
    throwError(source_name, "", fmt::format("cannot read {}: {}", kind.file, error.what()));
  }
}

void readDocumentRoot(const std::string& yaml_text, std::string_view source_name,
                      const FileKind& kind, const std::function<void(const Field&)>& read_root) {
  try {
    const std::vector<YAML::Node> documents = YAML::LoadAll(yaml_text);
    if (documents.empty()) throwError(source_name, "", fmt::format("empty {}", kind.file));
    if (documents.size() != 1) {
      throwError(source_name, "",
                 fmt::format("expected one {}, got {}", kind.document, documents.size()));
    }
    read_root(Field(std::make_shared<const Field::Node>(Field::Node{documents.front()}),
                    source_name, ""));
  } catch (const SchemaError&) {
    throw;
  } catch (const YAML::Exception& error) {
    const std::string location =
        error.mark.is_null()
            ? std::string()
            : fmt::format("line {}, column {}", error.mark.line + 1, error.mark.column + 1);
    throwError(source_name, location, fmt::format("invalid YAML: {}", error.msg));
  } catch (const std::exception& error) {
    throwError(source_name, "", error.what());
  }
}

// --- writing ------------------------------------------------------------------------------------

std::string formatNumber(double value) {
  if (std::isnan(value)) return ".nan";
  if (std::isinf(value)) return value > 0.0 ? ".inf" : "-.inf";
  return fmt::format("{}", value);  // shortest text that reads back to the same double
}

std::string formatText(const std::string& text) {
  YAML::Emitter emitter;
  emitter << text;
  return emitter.c_str();
}

}  // namespace doggy::robot::yaml
