#pragma once
// The --out folder of a run, and crash-safe file writing into it.
//
// Every result file is written to a hidden temporary name beside its target
// (".simulation.csv.tmp-<pid>-<n>") and renamed over the target only once it is complete and
// flushed to disk, so a crash or a full disk never leaves a half-written file under the real
// name (at worst a stray temporary file).
//
// Only regular files are ever replaced: a symbolic link (even to a regular file), folder, device,
// fifo or socket where a result file should go is refused (checked before writing and again just
// before the rename), and so is an output folder that is a symbolic link or not a folder. Nothing
// outside the output folder is ever replaced through it.

#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

namespace doggy::experiments {

/// A file-system failure while creating the output folder or writing a result file. The message
/// is one line naming the path.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What sits at `path` when it is something a result file must never replace: "a symbolic link
/// (to T)", "a folder", "a fifo", "a socket", "a character device", "a block device" (the path
/// itself, links not followed). "" when nothing is there or it is a regular file.
std::string nonRegularKind(const std::filesystem::path& path);

/// One file written atomically. Text passed to write() is buffered and goes to the temporary
/// file; commit() flushes, syncs and renames it over the target. Destroying an uncommitted
/// AtomicFile removes the temporary file and leaves any previous target untouched.
class AtomicFile {
 public:
  /// Creates the temporary file beside `target`. Throws OutputError, also when `target` exists
  /// and is not a regular file (see nonRegularKind).
  explicit AtomicFile(std::filesystem::path target);
  ~AtomicFile();
  AtomicFile(AtomicFile&& other) noexcept;
  AtomicFile& operator=(AtomicFile&&) = delete;
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(std::string_view text);
  /// Makes the file appear under its target name. Throws OutputError, also when something other
  /// than a regular file now sits at the target (which is then left as it is, and the temporary
  /// file removed on destruction); calling it twice is a programming error (std::logic_error).
  void commit();

  const std::filesystem::path& target() const { return target_; }

 private:
  void flushBuffer();
  void discard() noexcept;

  std::filesystem::path target_;
  std::filesystem::path temporary_;
  int descriptor_ = -1;
  std::string buffer_;
  bool committed_ = false;
};

/// The output folder of one run.
class OutputDirectory {
 public:
  /// Why `dir` cannot be an output folder (it is empty, or something other than a folder sits
  /// there: a file, fifo, device, or a symbolic link even to a folder), or "" if it can. Creates
  /// nothing: subcommands call it while validating, before they write anything, and report the
  /// reason as a usage error.
  static std::string problemWith(const std::filesystem::path& dir);

  /// Creates the folder and its parents if missing. Throws OutputError.
  static OutputDirectory create(const std::filesystem::path& dir);

  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path file(std::string_view name) const { return path_ / name; }

  /// Starts writing the file `name` in this folder (see AtomicFile).
  AtomicFile open(std::string_view name) const { return AtomicFile(file(name)); }
  /// Writes a whole file atomically.
  void writeFile(std::string_view name, std::string_view content) const;

 private:
  explicit OutputDirectory(std::filesystem::path path) : path_(std::move(path)) {}
  std::filesystem::path path_;
};

}  // namespace doggy::experiments
