#pragma once
// Reading a YAML file against a fixed schema, shared by the robot parameter loader
// (robot/src/parameters.cpp) and the batting config loader (problems/src/batting_problem.cpp).
//
// Every value is read through a `Field`, which knows the file and the key path it came from, so
// each check names its key ("parts[1].mass_kg") without the path being spelt out per key. Maps
// are read through `Keys`, which also rejects keys nobody asked for: a misspelt key must fail
// loudly instead of leaving its parameter at zero.
//
// Every failure is a `SchemaError` whose message is one line, "<file>: <key path>: <problem>",
// because callers print it as one log line. Each loader turns it into its own exception type at
// its public entry points with `rethrowAs`, so the shared reader needs no error parameter.
//
// yaml-cpp is an implementation detail (robot/src/yaml_schema.cpp): no YAML type appears here,
// so users of this header need neither its headers nor its link.

#include <array>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace doggy::robot::yaml {

/// Thrown by everything here; `what()` is "<file>: <location>: <problem>" on one line, or
/// "<file>: <problem>" for problems of the whole file.
class SchemaError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Runs `read()` and rethrows a SchemaError as the caller's own `Error` with the same message.
template <typename Error, typename Read>
auto rethrowAs(Read&& read) -> decltype(std::forward<Read>(read)()) {
  try {
    return std::forward<Read>(read)();
  } catch (const SchemaError& error) {
    throw Error(error.what());
  }
}

/// Sign constraints for `Field::number` and `Field::vector`.
enum class Range { kAnyFinite, kPositive, kNonNegative };

/// A closed interval [lower, upper], or (lower, upper] with lower_open.
struct Interval {
  double lower = 0.0;
  double upper = 0.0;
  bool lower_open = false;
};

/// The YAML names of an enum's values, in the order they are listed in messages.
template <typename Enum, std::size_t Count>
using NameTable = std::array<std::pair<Enum, std::string_view>, Count>;

class Field;
class Keys;

/// How a loader names its files in whole-file messages.
struct FileKind {
  std::string_view file;      ///< "parameter file": "cannot open parameter file", "empty …"
  std::string_view document;  ///< "YAML document": "expected one YAML document, got 2"
};

/// Parses `yaml_text` as exactly one document and calls `read_root` with its root (key path "").
/// A syntax error becomes "<source>: line <l>, column <c>: invalid YAML: <parser message>"; any
/// other std::exception out of `read_root` becomes "<source>: <what()>".
void readDocumentRoot(const std::string& yaml_text, std::string_view source_name,
                      const FileKind& kind, const std::function<void(const Field&)>& read_root);

/// One node of a YAML file and where it is: the source name and its key path. All reads and all
/// errors go through here, so the path is built once, by `Keys` and `element`. A Field refers to
/// the source name it was made with; that string must outlive it.
class Field {
 public:
  std::string_view sourceName() const { return source_name_; }
  const std::string& keyPath() const { return key_path_; }

  /// Throws SchemaError "<file>: <key path>: <problem>".
  [[noreturn]] void fail(std::string_view problem) const;

  /// Item `index` of a sequence, with the path "<key path>[<index>]".
  Field element(std::size_t index) const;

  /// A finite number (quoted strings are rejected), optionally positive or non-negative.
  double number(Range range = Range::kAnyFinite) const;

  /// A finite number in [lower, upper]; `lower_open` excludes the lower bound.
  double number(double lower, double upper = std::numeric_limits<double>::infinity(),
                bool lower_open = false) const;

  /// An integer in 1..INT_MAX.
  int positiveInteger() const;
  /// An integer in [lower, upper].
  int integer(int lower, int upper) const;

  /// Any scalar, as written.
  std::string text() const;

  /// The items of a sequence, each with its own path ("parts[2]"); `what` names the expected
  /// sequence in the message if the node is not one.
  std::vector<Field> elements(std::string_view what) const;

  double number(const Interval& interval) const { return number(interval.lower, interval.upper, interval.lower_open); }

  /// A sequence of exactly `Size` numbers, each in `range`.
  template <int Size>
  Eigen::Matrix<double, Size, 1> vector(Range range) const {
    return toVector<Size>(numbers(static_cast<std::size_t>(Size), range));
  }
  /// A sequence of exactly `Size` numbers, each in `interval`.
  template <int Size>
  Eigen::Matrix<double, Size, 1> vector(const Interval& interval) const {
    return toVector<Size>(numbers(static_cast<std::size_t>(Size), interval));
  }

 private:
  template <int Size>
  static Eigen::Matrix<double, Size, 1> toVector(const std::vector<double>& values) {
    Eigen::Matrix<double, Size, 1> result;
    for (Eigen::Index index = 0; index < Size; ++index) {
      result[index] = values[static_cast<std::size_t>(index)];
    }
    return result;
  }

 public:
  /// One of the named values, e.g. input_hold: torque | pwm.
  template <typename Enum, std::size_t Count>
  Enum choice(const NameTable<Enum, Count>& names) const {
    std::array<std::string_view, Count> spellings;
    for (std::size_t index = 0; index < Count; ++index) spellings[index] = names[index].second;
    return names[choiceIndex(spellings)].first;
  }

  /// Reads a mapping with `read_keys(Keys&)` and then rejects every key it did not ask for.
  template <typename ReadKeys>
  auto mapping(ReadKeys&& read_keys) const;

 private:
  struct Node;  // the yaml-cpp node, defined in yaml_schema.cpp

  Field(std::shared_ptr<const Node> node, std::string_view source_name, std::string key_path);

  std::vector<double> numbers(std::size_t count, Range range) const;
  std::vector<double> numbers(std::size_t count, const Interval& interval) const;
  std::size_t choiceIndex(std::span<const std::string_view> spellings) const;
  std::string_view scalarText(std::string_view what) const;
  std::string_view numericText(std::string_view what) const;
  long long integerValue() const;
  double finiteNumber() const;

  friend class Keys;
  friend void readDocumentRoot(const std::string& yaml_text, std::string_view source_name,
                               const FileKind& kind,
                               const std::function<void(const Field&)>& read_root);

  std::shared_ptr<const Node> node_;
  std::string_view source_name_;
  std::string key_path_;
};

/// The keys of one mapping. Every key read is required; `rejectUnknown` then fails on the keys
/// that were not read (misspelt or obsolete) and on duplicates, which YAML parsers keep silently.
class Keys {
 public:
  /// Fails unless `mapping` is a mapping; `mapping` must outlive the Keys.
  explicit Keys(const Field& mapping);

  /// The value of a required key; fails with "missing key" if it is absent.
  Field operator[](const std::string& key);

  /// The value of an optional key, or nothing when it is absent; a known key either way.
  std::optional<Field> optional(const std::string& key);

  /// Fails on a non-scalar key, a duplicate key, or a key `operator[]` was not asked for.
  void rejectUnknown() const;

 private:
  std::string childPath(const std::string& key) const;
  std::string knownKeys() const;

  const Field& mapping_;
  std::vector<std::string> read_keys_;
};

template <typename ReadKeys>
auto Field::mapping(ReadKeys&& read_keys) const {
  Keys keys(*this);
  auto result = std::forward<ReadKeys>(read_keys)(keys);
  keys.rejectUnknown();
  return result;
}

/// The contents of `file`. Fails with "<file>: cannot open <kind.file>" (a directory too) or
/// "<file>: cannot read <kind.file>[: <reason>]".
std::string readFile(const std::filesystem::path& file, const FileKind& kind);

/// `readDocumentRoot` returning what `read_root(const Field&)` returns.
template <typename ReadRoot>
auto readDocument(const std::string& yaml_text, std::string_view source_name, const FileKind& kind,
                  ReadRoot&& read_root) {
  std::optional<std::invoke_result_t<ReadRoot&, const Field&>> result;
  readDocumentRoot(yaml_text, source_name, kind,
                   [&result, &read_root](const Field& root) { result.emplace(read_root(root)); });
  return std::move(*result);
}

// --- writing ------------------------------------------------------------------------------------

/// Shortest text that reads back to the same double; non-finite values get their YAML spelling,
/// so the written file stays valid YAML and reading it back names the bad key.
std::string formatNumber(double value);

/// A flow sequence of numbers, "[1, 2.5, -3]".
template <typename Derived>
std::string formatVector(const Eigen::MatrixBase<Derived>& values) {
  std::string text = "[";
  for (Eigen::Index index = 0; index < values.size(); ++index) {
    text += (index == 0 ? "" : ", ") + formatNumber(values[index]);
  }
  return text + "]";
}

/// A text value: plain when that is unambiguous, quoted otherwise (a name "null" or "a: b").
std::string formatText(const std::string& text);

/// The name of `value` in `names`; `fallback` (not readable back, so a corrupted value cannot
/// pass silently) for a value that has none.
template <typename Enum, std::size_t Count>
std::string_view nameOf(Enum value, const NameTable<Enum, Count>& names,
                        std::string_view fallback = "invalid") {
  for (const auto& [known, name] : names) {
    if (known == value) return name;
  }
  return fallback;
}

}  // namespace doggy::robot::yaml
