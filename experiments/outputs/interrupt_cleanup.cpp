#include "interrupt_cleanup.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <limits.h>
#include <pthread.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <system_error>
#include <utility>

namespace doggy::experiments {
namespace {

constexpr std::array<int, 3> kStopSignals = {SIGINT, SIGTERM, SIGHUP};
constexpr int kSlots = 32;

// A slot goes free → filling (its path being copied) → active → free; the handler takes an
// active one to cleaning while it removes the path, then frees it.
enum SlotState : int { kFree, kFilling, kActive, kCleaning };
static_assert(std::atomic<int>::is_always_lock_free && std::atomic<pid_t>::is_always_lock_free &&
              std::atomic<bool>::is_always_lock_free);

struct Slot {
  std::atomic<int> state{kFree};
  InterruptCleanup::Kind kind = InterruptCleanup::Kind::kFile;
  char path[PATH_MAX] = {};
};

std::array<Slot, kSlots> g_slots;
std::array<struct sigaction, kStopSignals.size()> g_previous_actions{};
std::array<std::atomic<bool>, kStopSignals.size()> g_installed{};
std::atomic<int> g_deferring{0};
std::atomic<int> g_pending_signal{0};
std::atomic<pid_t> g_child{0};
// Guards the registration count and the installing and restoring; never taken by the handler.
std::mutex g_mutex;
int g_registered = 0;

sigset_t stopSignalSet() {
  sigset_t set;
  sigemptyset(&set);
  for (const int signal : kStopSignals) sigaddset(&set, signal);
  return set;
}

std::size_t signalIndex(int signal) {
  for (std::size_t i = 0; i < kStopSignals.size(); ++i) {
    if (kStopSignals[i] == signal) return i;
  }
  return 0;
}

bool isDotOrDotDot(const char* name) {
  return name[0] == '.' && (name[1] == '\0' || (name[1] == '.' && name[2] == '\0'));
}

void killRunningChild() {
  const pid_t child = g_child.exchange(0);
  if (child <= 0) return;
  ::kill(child, SIGKILL);
  int status = 0;
  while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
  }
}

void removeEverythingRegistered() {
  killRunningChild();
  for (Slot& slot : g_slots) {
    int expected = kActive;
    if (!slot.state.compare_exchange_strong(expected, kCleaning)) continue;
    if (slot.kind == InterruptCleanup::Kind::kFile) {
      ::unlink(slot.path);
    } else {
      removeFolderOfFiles(slot.path);
    }
    slot.state.store(kFree);
  }
}

extern "C" void onStopSignal(int signal) {
  const int saved_errno = errno;
  if (g_deferring.load() > 0) {
    g_pending_signal.store(signal);  // DeferredInterrupts raises it once the set is published
    errno = saved_errno;
    return;
  }
  removeEverythingRegistered();
  const std::size_t index = signalIndex(signal);
  if (g_installed[index].exchange(false)) {
    ::sigaction(signal, &g_previous_actions[index], nullptr);
  } else {
    ::signal(signal, SIG_DFL);
  }
  // Blocked while this handler runs: it acts, with the previous action, once the handler returns.
  ::raise(signal);
  errno = saved_errno;
}

/// Under g_mutex.
void installHandlers() {
  for (std::size_t i = 0; i < kStopSignals.size(); ++i) {
    if (g_installed[i].load()) continue;
    struct sigaction current {};
    if (::sigaction(kStopSignals[i], nullptr, &current) != 0) continue;
    if ((current.sa_flags & SA_SIGINFO) == 0 && current.sa_handler == SIG_IGN) continue;  // stays ignored
    struct sigaction ours {};
    ours.sa_handler = onStopSignal;
    ours.sa_mask = stopSignalSet();  // a second signal waits until the first has cleaned up
    ours.sa_flags = SA_RESTART;      // a deferred signal must not fail another thread's read
    g_previous_actions[i] = current;
    if (::sigaction(kStopSignals[i], &ours, nullptr) == 0) g_installed[i].store(true);
  }
}

/// Under g_mutex.
void restoreHandlers() {
  for (std::size_t i = 0; i < kStopSignals.size(); ++i) {
    if (g_installed[i].exchange(false)) ::sigaction(kStopSignals[i], &g_previous_actions[i], nullptr);
  }
}

}  // namespace

bool removeFolderOfFiles(const char* folder) noexcept {
  // Entries removed while the folder is read may hide others from this pass: read it again.
  for (int pass = 0; pass < 16; ++pass) {
    const int descriptor = ::open(folder, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (descriptor < 0) return errno == ENOENT;
    alignas(struct dirent64) char buffer[4096];
    for (;;) {
      const ssize_t count = ::getdents64(descriptor, buffer, sizeof buffer);
      if (count <= 0) break;
      // Records are 8-byte aligned in the buffer (d_reclen is a multiple of 8).
      for (ssize_t offset = 0; offset < count;) {
        const auto* entry = reinterpret_cast<const struct dirent64*>(buffer + offset);
        if (entry->d_reclen == 0) break;
        offset += entry->d_reclen;
        if (!isDotOrDotDot(entry->d_name)) ::unlinkat(descriptor, entry->d_name, 0);
      }
    }
    ::close(descriptor);
    if (::rmdir(folder) == 0 || errno == ENOENT) return true;
    if (errno != ENOTEMPTY && errno != EEXIST) return false;
  }
  return false;
}

InterruptCleanup::InterruptCleanup(const std::filesystem::path& path, Kind kind) {
  std::error_code error;
  const std::string absolute = std::filesystem::absolute(path, error).string();
  if (error || absolute.size() >= PATH_MAX) return;
  const std::lock_guard lock(g_mutex);
  for (int i = 0; i < kSlots; ++i) {
    Slot& slot = g_slots[static_cast<std::size_t>(i)];
    int expected = kFree;
    if (!slot.state.compare_exchange_strong(expected, kFilling)) continue;
    std::memcpy(slot.path, absolute.c_str(), absolute.size() + 1);
    slot.kind = kind;
    slot.state.store(kActive);
    slot_ = i;
    ++g_registered;
    installHandlers();
    return;
  }
}

InterruptCleanup::InterruptCleanup(InterruptCleanup&& other) noexcept : slot_(std::exchange(other.slot_, -1)) {}

InterruptCleanup::~InterruptCleanup() {
  if (slot_ < 0) return;
  Slot& slot = g_slots[static_cast<std::size_t>(slot_)];
  for (;;) {
    int expected = kActive;
    if (slot.state.compare_exchange_strong(expected, kFree) || expected != kCleaning) break;
    ::sched_yield();  // the handler is removing it in another thread; the process is about to end
  }
  const std::lock_guard lock(g_mutex);
  if (--g_registered == 0) restoreHandlers();
}

DeferredInterrupts::DeferredInterrupts() {
  const sigset_t stop = stopSignalSet();
  ::pthread_sigmask(SIG_BLOCK, &stop, &previous_mask_);
  g_deferring.fetch_add(1);
}

DeferredInterrupts::~DeferredInterrupts() {
  const bool last = g_deferring.fetch_sub(1) == 1;
  ::pthread_sigmask(SIG_SETMASK, &previous_mask_, nullptr);  // one pending for this thread acts now
  if (!last) return;
  if (const int signal = g_pending_signal.exchange(0); signal != 0) ::raise(signal);
}

RunningChild::RunningChild(pid_t pid) { g_child.store(pid); }

RunningChild::~RunningChild() { g_child.store(0); }

}  // namespace doggy::experiments
