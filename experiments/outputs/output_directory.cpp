#include "output_directory.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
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

/// Throws OutputError when `target` must not be replaced by a result file.
void requireReplaceable(const std::filesystem::path& target) {
  if (const std::string kind = nonRegularKind(target); !kind.empty()) {
    throw OutputError(fmt::format("{}: is {}, not a regular file; doggy replaces regular files only "
                                  "(remove it or write elsewhere)",
                                  target.string(), kind));
  }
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

AtomicFile::AtomicFile(std::filesystem::path target) : target_(std::move(target)) {
  requireReplaceable(target_);
  for (unsigned attempt = 0; attempt < 100; ++attempt) {
    temporary_ = temporaryPath(target_, attempt);
    descriptor_ = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (descriptor_ >= 0) break;
    if (errno != EEXIST) {
      throw OutputError(
          fmt::format("{}: cannot create file: {}", target_.string(), errnoText(errno)));
    }
  }
  if (descriptor_ < 0) {
    throw OutputError(
        fmt::format("{}: cannot create a temporary file beside it", target_.string()));
  }
  buffer_.reserve(kBufferBytes);
}

AtomicFile::AtomicFile(AtomicFile&& other) noexcept
    : target_(std::move(other.target_)),
      temporary_(std::move(other.temporary_)),
      descriptor_(std::exchange(other.descriptor_, -1)),
      buffer_(std::move(other.buffer_)),
      committed_(std::exchange(other.committed_, true)) {}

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
      throw OutputError(fmt::format("{}: cannot write: {}", target_.string(), errnoText(errno)));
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
    throw OutputError(fmt::format("{}: cannot sync: {}", target_.string(), errnoText(errno)));
  }
  const int descriptor = std::exchange(descriptor_, -1);
  if (::close(descriptor) != 0) {
    throw OutputError(fmt::format("{}: cannot close: {}", target_.string(), errnoText(errno)));
  }
  // Again just before the rename: something may have been put there while the file was written.
  // (An uncommitted AtomicFile removes its temporary file when destroyed.)
  requireReplaceable(target_);
  std::error_code error;
  std::filesystem::rename(temporary_, target_, error);
  if (error) {
    throw OutputError(fmt::format("{}: cannot rename the finished file into place: {}",
                                  target_.string(), error.message()));
  }
  committed_ = true;
}

std::string OutputDirectory::problemWith(const std::filesystem::path& dir) {
  if (dir.empty()) return "--out: the output folder must not be empty";
  const std::string kind = nonRegularKind(dir);
  if (kind == "a folder") return {};
  // A link, even to a folder, is refused: the files would be replaced wherever it points.
  if (kind.rfind("a symbolic link", 0) == 0) {
    return fmt::format("--out {}: is {}; name a real folder, not a link", dir.string(), kind);
  }
  if (!kind.empty()) return fmt::format("--out {}: exists and is not a folder (it is {})", dir.string(), kind);
  std::error_code error;
  if (std::filesystem::is_regular_file(std::filesystem::symlink_status(withoutTrailingSeparators(dir), error))) {
    return fmt::format("--out {}: exists and is not a folder (it is a regular file)", dir.string());
  }
  return {};
}

OutputDirectory OutputDirectory::create(const std::filesystem::path& dir) {
  if (std::string problem = problemWith(dir); !problem.empty()) throw OutputError(problem);
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) {
    throw OutputError(
        fmt::format("{}: cannot create the output folder: {}", dir.string(), error.message()));
  }
  return OutputDirectory(dir);
}

void OutputDirectory::writeFile(std::string_view name, std::string_view content) const {
  AtomicFile file = open(name);
  file.write(content);
  file.commit();
}

}  // namespace doggy::experiments
