#pragma once
// The --out folder of a run: its files are one set, published whole or not at all.
//
// A run writes its files into a hidden staging folder inside --out (".doggy-staging-<pid>-<n>"),
// each through an AtomicFile (written, flushed and synced under a temporary name, then renamed).
// Only commit(), at the end of the command, publishes them: with SIGINT, SIGTERM and SIGHUP held,
// the files of the earlier set that the new one lacks are removed, each staged file is renamed
// over its target, and the manifest ".doggy-outputs" (the new set's names) is written. So the
// folder holds either the earlier set or the whole new one:
//  - a run that ends in an exception (an output or plot error: exit 1) or is stopped by a signal
//    (interrupt_cleanup.hpp) never commits: its staging folder is removed and the earlier set
//    stays exactly as it was;
//  - a run that fails in a way its command documents (exit 1, summary.json's status names the
//    failure) commits the set it has, and nothing of the earlier set remains beside it: no earlier
//    policy.frames beside an export that found no policy, no earlier parameters.yaml beside a
//    calibration that did not converge.
// The earlier set is what its manifest names; a file doggy did not write (not in the manifest) is
// never touched. In a folder without a manifest (written by a doggy before output sets), the
// names the command can write (create's `command_outputs`) stand for the earlier set.
//
// Why staging inside --out rather than a second folder swapped for the first: the output folder
// is the user's (it may hold their own files, be a mount point or a shell's working folder), and
// renames inside one folder are atomic, copy nothing and cannot cross file systems. A staging
// folder is also one path for the signal handler to remove, whatever was half-written in it.
//
// Not guaranteed: a SIGKILL or power loss during the renames (milliseconds) can leave a mix. The
// manifest is written before the renames too, naming both sets' files, so the next run removes
// whatever of them it does not write; create() also removes staging folders that runs which no
// longer exist left behind.
//
// Only regular files are ever replaced or removed: a symbolic link (even to a regular file),
// folder, device, fifo or socket where a result file goes is refused (when the file is staged
// and again just before the renames), and so is an output folder that is a symbolic link or not a
// folder. Nothing outside the output folder is ever replaced or removed through it.

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "interrupt_cleanup.hpp"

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
/// AtomicFile removes the temporary file and leaves any previous target untouched; so does a
/// stopping signal (the temporary is registered with InterruptCleanup).
class AtomicFile {
 public:
  /// Creates the temporary file beside `target`. Messages name `shown_as` (default `target`): an
  /// output set's file is written in the staging folder but named where it will appear. Throws
  /// OutputError, also when `target` exists and is not a regular file (see nonRegularKind).
  explicit AtomicFile(std::filesystem::path target, std::filesystem::path shown_as = {});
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
  std::string shown() const { return shown_as_.string(); }

  std::filesystem::path target_;
  std::filesystem::path shown_as_;
  std::filesystem::path temporary_;
  std::optional<InterruptCleanup> temporary_cleanup_;
  int descriptor_ = -1;
  std::string buffer_;
  bool committed_ = false;
};

/// The names of a plot's three files: <name>.png, <name>.dat, <name>.gp.
std::vector<std::string> plotFileNames(std::string_view name);

/// The output folder of one run, written as one set (see the top of this file).
class OutputDirectory {
 public:
  /// The manifest: the names of the set the last committed run left in the folder.
  static constexpr std::string_view kManifestName = ".doggy-outputs";

  /// Why `dir` cannot be an output folder, or "" if it can: it is empty; something other than a
  /// folder sits there (a file, fifo, device, or a symbolic link even to a folder); or the folder,
  /// or the nearest existing folder above it where it would be created, does not take new files
  /// (no write permission, a read-only file system). Creates nothing: subcommands call it while
  /// validating, before they run or write anything, and report the reason as a usage error.
  static std::string problemWith(const std::filesystem::path& dir);

  /// Creates the folder and its parents if missing, removes the staging folders that runs which
  /// no longer exist left in it (SIGKILL, a power loss), and starts a new staging folder.
  /// `command_outputs`: every name the command can write; in a folder without a manifest (one
  /// written before output sets, or by hand) those of them the new set lacks are taken as an
  /// earlier set's and removed on commit. Throws OutputError.
  static OutputDirectory create(const std::filesystem::path& dir, std::vector<std::string> command_outputs = {});

  /// Without commit(): removes the staging folder; the folder keeps its earlier set untouched.
  ~OutputDirectory();
  OutputDirectory(OutputDirectory&& other) noexcept;
  OutputDirectory& operator=(OutputDirectory&&) = delete;
  OutputDirectory(const OutputDirectory&) = delete;
  OutputDirectory& operator=(const OutputDirectory&) = delete;

  /// The output folder (where the set appears on commit; for messages).
  const std::filesystem::path& path() const { return path_; }
  /// The hidden folder inside path() where the set is written until commit().
  const std::filesystem::path& stagingPath() const { return staging_; }

  /// Where to write the file `name` of the set: its path in the staging folder. Throws
  /// OutputError if something other than a regular file sits at `name` in the output folder (it
  /// would not be replaced on commit), so the run stops before it writes more.
  std::filesystem::path stage(std::string_view name) const;
  /// Starts writing the file `name` of the set (see AtomicFile and stage()).
  AtomicFile open(std::string_view name) const;
  /// Writes a whole file of the set.
  void writeFile(std::string_view name, std::string_view content) const;

  /// Publishes the set, with SIGINT, SIGTERM and SIGHUP held until it is done: checks that every
  /// target is a regular file or free (else throws OutputError and changes nothing), removes the
  /// earlier set's files that the new set lacks, renames each staged file over its target, writes
  /// the manifest and removes the staging folder. Calling it twice is a programming error.
  void commit();

 private:
  OutputDirectory(std::filesystem::path path, std::vector<std::string> command_outputs);
  void startStaging();
  std::vector<std::string> stagedNames() const;
  std::vector<std::string> earlierSet() const;
  void writeManifest(const std::vector<std::string>& names) const;
  void moveIntoPlace(const std::vector<std::string>& staged) const;
  void discardStaging() noexcept;

  std::filesystem::path path_;
  std::filesystem::path staging_;
  std::vector<std::string> command_outputs_;
  std::optional<InterruptCleanup> staging_cleanup_;
  bool committed_ = false;
};

}  // namespace doggy::experiments
