#include "output_directory.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <fstream>
#include <iterator>
#include <system_error>
#include <utility>

#include <fmt/format.h>

namespace doggy::experiments {
namespace {

constexpr std::size_t kBufferBytes = std::size_t{1} << 16;

std::string errnoText(int error) { return std::generic_category().message(error); }

std::filesystem::path temporaryPath(const std::filesystem::path& target, unsigned attempt) {
  static std::atomic<unsigned> counter{0};
  const unsigned serial = counter.fetch_add(1) + attempt;
  std::filesystem::path name = target;
  name.replace_filename(fmt::format(".{}.tmp-{}-{}", target.filename().string(),
                                    static_cast<long>(::getpid()), serial));
  return name;
}

/// The path without trailing separators ("out/" → "out"), so that lstat looks at a link itself
/// rather than at the folder it points to.
std::filesystem::path withoutTrailingSeparators(const std::filesystem::path& path) {
  std::string text = path.string();
  while (text.size() > 1 && text.back() == '/') text.pop_back();
  return text;
}

/// Throws OutputError when `target` must not be replaced by a result file; the message names
/// `shown_as`.
void requireReplaceable(const std::filesystem::path& target, const std::filesystem::path& shown_as) {
  if (const std::string kind = nonRegularKind(target); !kind.empty()) {
    throw OutputError(fmt::format("{}: is {}, not a regular file; doggy replaces regular files only "
                                  "(remove it or write elsewhere)",
                                  shown_as.string(), kind));
  }
}

void requireReplaceable(const std::filesystem::path& target) { requireReplaceable(target, target); }

/// The prefix of a staging folder's name; its pid and a serial follow: ".doggy-staging-<pid>-<n>".
constexpr std::string_view kStagingPrefix = ".doggy-staging-";

/// A file name of an output set: not empty, no separator, not hidden (hidden names are doggy's
/// own: temporaries, staging folders, the manifest).
bool isPlainName(std::string_view name) {
  return !name.empty() && name.front() != '.' && name.find('/') == std::string_view::npos &&
         name.find('\0') == std::string_view::npos;
}

/// `dir`, or the nearest folder above it that exists (where create_directories would start).
std::filesystem::path nearestExistingAncestor(const std::filesystem::path& dir) {
  std::filesystem::path candidate = withoutTrailingSeparators(dir);
  struct stat info {};
  while (!candidate.empty() && ::lstat(candidate.c_str(), &info) != 0) {
    const std::filesystem::path parent = candidate.parent_path();
    if (parent == candidate) break;
    candidate = parent;
  }
  return candidate.empty() ? std::filesystem::path(".") : candidate;
}

/// Why no file can be created in `folder` (for --out `dir`), or "".
std::string unwritableFolderProblem(const std::filesystem::path& dir, const std::filesystem::path& folder) {
  // The effective ids decide, as for the writes themselves; a read-only file system gives EROFS.
  if (::faccessat(AT_FDCWD, folder.c_str(), W_OK | X_OK, AT_EACCESS) == 0) return {};
  const std::string reason = errnoText(errno);
  if (folder == dir) return fmt::format("--out {}: the folder is not writable ({})", dir.string(), reason);
  return fmt::format("--out {}: cannot be created: {} is not writable ({})", dir.string(), folder.string(), reason);
}

/// The process that owns the staging folder `name`, or 0 if `name` is not one.
pid_t stagingOwner(std::string_view name) {
  if (name.substr(0, kStagingPrefix.size()) != kStagingPrefix) return 0;
  name.remove_prefix(kStagingPrefix.size());
  long pid = 0;
  for (const char c : name.substr(0, name.find('-'))) {
    if (c < '0' || c > '9' || pid > 1L << 40) return 0;
    pid = 10 * pid + (c - '0');
  }
  return static_cast<pid_t>(pid);
}

/// Staging folders of runs that no longer exist (killed with SIGKILL, a power loss); the
/// process's own are left alone (another output set of this run may be using one).
void removeAbandonedStagingFolders(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> abandoned;
  std::error_code error;
  for (std::filesystem::directory_iterator it(dir, error), end; !error && it != end; it.increment(error)) {
    const pid_t owner = stagingOwner(it->path().filename().string());
    if (owner <= 0 || owner == ::getpid()) continue;
    if (::kill(owner, 0) == 0 || errno != ESRCH) continue;  // running, or not ours to ask
    if (it->symlink_status(error).type() == std::filesystem::file_type::directory) abandoned.push_back(it->path());
  }
  for (const std::filesystem::path& folder : abandoned) removeFolderOfFiles(folder.c_str());
}

/// Removes `file` if it is a regular file (anything else was not written by doggy).
void removeRegularFile(const std::filesystem::path& file) {
  struct stat info {};
  if (::lstat(file.c_str(), &info) != 0 || !S_ISREG(info.st_mode)) return;
  if (::unlink(file.c_str()) != 0 && errno != ENOENT) {
    throw OutputError(fmt::format("{}: cannot remove this file of the earlier output set: {}", file.string(),
                                  errnoText(errno)));
  }
}

/// Makes the renames in `folder` durable (a power loss must not undo them after the command ended).
void syncFolder(const std::filesystem::path& folder) {
  const int descriptor = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (descriptor < 0) return;
  static_cast<void>(::fsync(descriptor));
  ::close(descriptor);
}

}  // namespace

std::string nonRegularKind(const std::filesystem::path& path) {
  const std::filesystem::path bare = withoutTrailingSeparators(path);
  struct stat info {};
  // Missing (or not reachable, which the write reports itself): nothing to protect.
  if (bare.empty() || ::lstat(bare.c_str(), &info) != 0) return {};
  const mode_t mode = info.st_mode;
  if (S_ISREG(mode)) return {};
  if (S_ISLNK(mode)) {
    std::error_code error;
    const std::filesystem::path to = std::filesystem::read_symlink(bare, error);
    return error ? std::string("a symbolic link") : fmt::format("a symbolic link (to {})", to.string());
  }
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISFIFO(mode)) return "a fifo";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  return "not a regular file";
}

AtomicFile::AtomicFile(std::filesystem::path target, std::filesystem::path shown_as)
    : target_(std::move(target)), shown_as_(shown_as.empty() ? target_ : std::move(shown_as)) {
  requireReplaceable(target_, shown_as_);
  for (unsigned attempt = 0; attempt < 100; ++attempt) {
    temporary_ = temporaryPath(target_, attempt);
    const DeferredInterrupts deferred;  // the file and its registration appear together
    InterruptCleanup cleanup(temporary_, InterruptCleanup::Kind::kFile);
    descriptor_ = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (descriptor_ >= 0) {
      temporary_cleanup_.emplace(std::move(cleanup));
      break;
    }
    if (errno != EEXIST) {
      throw OutputError(fmt::format("{}: cannot create file: {}", shown(), errnoText(errno)));
    }
  }
  if (descriptor_ < 0) {
    throw OutputError(fmt::format("{}: cannot create a temporary file beside it", shown()));
  }
  buffer_.reserve(kBufferBytes);
}

AtomicFile::AtomicFile(AtomicFile&& other) noexcept
    : target_(std::move(other.target_)),
      shown_as_(std::move(other.shown_as_)),
      temporary_(std::move(other.temporary_)),
      temporary_cleanup_(std::move(other.temporary_cleanup_)),
      descriptor_(std::exchange(other.descriptor_, -1)),
      buffer_(std::move(other.buffer_)),
      committed_(std::exchange(other.committed_, true)) {
  other.temporary_cleanup_.reset();
}

AtomicFile::~AtomicFile() {
  if (!committed_) discard();
}

void AtomicFile::discard() noexcept {
  if (descriptor_ >= 0) {
    ::close(descriptor_);
    descriptor_ = -1;
  }
  if (!temporary_.empty()) {
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
  }
  temporary_cleanup_.reset();
}

void AtomicFile::write(std::string_view text) {
  if (committed_ || descriptor_ < 0) throw std::logic_error("AtomicFile::write after commit");
  buffer_.append(text);
  if (buffer_.size() >= kBufferBytes) flushBuffer();
}

void AtomicFile::flushBuffer() {
  std::size_t written = 0;
  while (written < buffer_.size()) {
    const ssize_t result = ::write(descriptor_, buffer_.data() + written, buffer_.size() - written);
    if (result < 0) {
      if (errno == EINTR) continue;
      throw OutputError(fmt::format("{}: cannot write: {}", shown(), errnoText(errno)));
    }
    written += static_cast<std::size_t>(result);
  }
  buffer_.clear();
}

void AtomicFile::commit() {
  if (committed_) throw std::logic_error("AtomicFile::commit called twice");
  flushBuffer();
  // Sync before the rename: otherwise a power loss can persist the rename but not the data.
  if (::fsync(descriptor_) != 0) {
    throw OutputError(fmt::format("{}: cannot sync: {}", shown(), errnoText(errno)));
  }
  const int descriptor = std::exchange(descriptor_, -1);
  if (::close(descriptor) != 0) {
    throw OutputError(fmt::format("{}: cannot close: {}", shown(), errnoText(errno)));
  }
  // Again just before the rename: something may have been put there while the file was written.
  // (An uncommitted AtomicFile removes its temporary file when destroyed.)
  requireReplaceable(target_, shown_as_);
  std::error_code error;
  std::filesystem::rename(temporary_, target_, error);
  if (error) {
    throw OutputError(fmt::format("{}: cannot rename the finished file into place: {}", shown(),
                                  error.message()));
  }
  committed_ = true;
  temporary_cleanup_.reset();
}

std::vector<std::string> plotFileNames(std::string_view name) {
  return {fmt::format("{}.png", name), fmt::format("{}.dat", name), fmt::format("{}.gp", name)};
}

std::string OutputDirectory::problemWith(const std::filesystem::path& dir) {
  if (dir.empty()) return "--out: the output folder must not be empty";
  const std::string kind = nonRegularKind(dir);
  if (kind == "a folder") return unwritableFolderProblem(dir, dir);
  // A link, even to a folder, is refused: the files would be replaced wherever it points.
  if (kind.rfind("a symbolic link", 0) == 0) {
    return fmt::format("--out {}: is {}; name a real folder, not a link", dir.string(), kind);
  }
  if (!kind.empty()) return fmt::format("--out {}: exists and is not a folder (it is {})", dir.string(), kind);
  std::error_code error;
  if (std::filesystem::is_regular_file(std::filesystem::symlink_status(withoutTrailingSeparators(dir), error))) {
    return fmt::format("--out {}: exists and is not a folder (it is a regular file)", dir.string());
  }
  const std::filesystem::path ancestor = nearestExistingAncestor(dir);
  if (!std::filesystem::is_directory(ancestor, error)) {
    return fmt::format("--out {}: cannot be created: {} is not a folder", dir.string(), ancestor.string());
  }
  return unwritableFolderProblem(dir, ancestor);
}

OutputDirectory OutputDirectory::create(const std::filesystem::path& dir, std::vector<std::string> command_outputs) {
  if (std::string problem = problemWith(dir); !problem.empty()) throw OutputError(problem);
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) {
    throw OutputError(
        fmt::format("{}: cannot create the output folder: {}", dir.string(), error.message()));
  }
  removeAbandonedStagingFolders(dir);
  OutputDirectory out(dir, std::move(command_outputs));
  out.startStaging();
  return out;
}

OutputDirectory::OutputDirectory(std::filesystem::path path, std::vector<std::string> command_outputs)
    : path_(std::move(path)), command_outputs_(std::move(command_outputs)) {}

void OutputDirectory::startStaging() {
  static std::atomic<unsigned> serial{0};
  for (unsigned attempt = 0; attempt < 100; ++attempt) {
    staging_ = path_ / fmt::format("{}{}-{}", kStagingPrefix, static_cast<long>(::getpid()), serial.fetch_add(1));
    const DeferredInterrupts deferred;  // the folder and its registration appear together
    InterruptCleanup cleanup(staging_, InterruptCleanup::Kind::kFolderOfFiles);
    if (::mkdir(staging_.c_str(), 0777) == 0) {
      staging_cleanup_.emplace(std::move(cleanup));
      return;
    }
    if (errno != EEXIST) {
      throw OutputError(fmt::format("{}: cannot create the staging folder for the outputs: {}", path_.string(),
                                    errnoText(errno)));
    }
  }
  throw OutputError(fmt::format("{}: cannot create a staging folder for the outputs", path_.string()));
}

OutputDirectory::OutputDirectory(OutputDirectory&& other) noexcept
    : path_(std::move(other.path_)),
      staging_(std::move(other.staging_)),
      command_outputs_(std::move(other.command_outputs_)),
      staging_cleanup_(std::move(other.staging_cleanup_)),
      committed_(std::exchange(other.committed_, true)) {
  other.staging_cleanup_.reset();
}

OutputDirectory::~OutputDirectory() {
  if (!committed_) discardStaging();
}

void OutputDirectory::discardStaging() noexcept {
  if (!staging_cleanup_) return;
  std::error_code ignored;
  std::filesystem::remove_all(staging_, ignored);
  staging_cleanup_.reset();
}

std::filesystem::path OutputDirectory::stage(std::string_view name) const {
  if (!isPlainName(name)) throw std::logic_error(fmt::format("OutputDirectory: '{}' is not a plain file name", name));
  if (committed_) throw std::logic_error("OutputDirectory: a file staged after commit");
  requireReplaceable(path_ / name);
  return staging_ / name;
}

AtomicFile OutputDirectory::open(std::string_view name) const { return AtomicFile(stage(name), path_ / name); }

void OutputDirectory::writeFile(std::string_view name, std::string_view content) const {
  AtomicFile file = open(name);
  file.write(content);
  file.commit();
}

std::vector<std::string> OutputDirectory::stagedNames() const {
  std::vector<std::string> names;
  for (const std::filesystem::directory_entry& entry : std::filesystem::directory_iterator(staging_)) {
    const std::string name = entry.path().filename().string();
    // Hidden names are temporaries of files never finished (gnuplot's, an AtomicFile's).
    if (isPlainName(name) && entry.is_regular_file() && !entry.is_symlink()) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<std::string> OutputDirectory::earlierSet() const {
  std::vector<std::string> names;
  const std::filesystem::path manifest = path_ / kManifestName;
  std::error_code error;
  if (std::filesystem::is_regular_file(std::filesystem::symlink_status(manifest, error))) {
    std::ifstream stream(manifest);
    for (std::string line; std::getline(stream, line);) {
      // A comment, or a line that is not a plain file name (a path, a hidden name), removes nothing.
      if (isPlainName(line) && line.front() != '#') names.push_back(line);
    }
  } else {
    names = command_outputs_;
  }
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  return names;
}

void OutputDirectory::writeManifest(const std::vector<std::string>& names) const {
  std::string text =
      "# doggy: the files of the last doggy run in this folder, one output set (docs/file-formats.md).\n"
      "# The next doggy run writing here removes those of them it does not write; other files stay.\n";
  for (const std::string& name : names) text += name + '\n';
  AtomicFile file(path_ / kManifestName);
  file.write(text);
  file.commit();
}

void OutputDirectory::moveIntoPlace(const std::vector<std::string>& staged) const {
  for (const std::string& name : staged) {
    std::error_code error;
    std::filesystem::rename(staging_ / name, path_ / name, error);
    if (error) {
      throw OutputError(fmt::format("{}: cannot move the finished file into place: {}", (path_ / name).string(),
                                    error.message()));
    }
  }
}

void OutputDirectory::commit() {
  if (committed_) throw std::logic_error("OutputDirectory::commit called twice");
  const std::vector<std::string> staged = stagedNames();
  const DeferredInterrupts deferred;
  // Every target is checked before anything changes: a refusal leaves the earlier set whole.
  for (const std::string& name : staged) requireReplaceable(path_ / name);
  requireReplaceable(path_ / kManifestName);
  const std::vector<std::string> earlier = earlierSet();
  std::vector<std::string> both;
  std::set_union(earlier.begin(), earlier.end(), staged.begin(), staged.end(), std::back_inserter(both));
  // Listed before anything moves, so that even a commit cut short leaves every file named.
  writeManifest(both);
  std::vector<std::string> stale;
  std::set_difference(earlier.begin(), earlier.end(), staged.begin(), staged.end(), std::back_inserter(stale));
  for (const std::string& name : stale) removeRegularFile(path_ / name);
  moveIntoPlace(staged);
  if (both != staged) writeManifest(staged);
  syncFolder(path_);
  committed_ = true;
  discardStaging();
}

}  // namespace doggy::experiments
