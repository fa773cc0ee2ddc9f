#pragma once
// What doggy leaves behind when SIGINT, SIGTERM or SIGHUP stops it: nothing it created.
//
// Every temporary file and every staging folder of an output set (output_directory.hpp) is
// registered here while it exists. The first of these signals runs a handler that kills a running
// gnuplot (and reaps it, so it writes nothing more), removes every registered temporary file and
// staging folder, and raises the signal again with the action it had before doggy: by default the
// process ends and its exit status names the signal (130 for SIGINT, 143 for SIGTERM in a shell).
// The handler calls only async-signal-safe functions (kill, waitpid, open, getdents64, unlinkat,
// rmdir, sigaction, raise) on paths kept in fixed buffers.
//
// While an output set is being published (OutputDirectory::commit: a few renames), the signals
// wait (DeferredInterrupts): the folder then holds the whole new set, and the signal acts right
// after. The handler is installed while something is registered and the previous action is put
// back once nothing is; a signal that was ignored when doggy started (nohup, `cmd &` in a script)
// stays ignored.

#include <sys/types.h>

#include <csignal>
#include <filesystem>

namespace doggy::experiments {

/// Registers `path` for removal on a stopping signal, for as long as this object lives.
class InterruptCleanup {
 public:
  enum class Kind { kFile, kFolderOfFiles };

  /// Registers the path (made absolute: the handler must not depend on the working folder). If
  /// every slot is taken (more than 32 at once) or the path is too long, nothing is registered:
  /// the path is then left by a signal as it would be without this class.
  InterruptCleanup(const std::filesystem::path& path, Kind kind);
  ~InterruptCleanup();
  InterruptCleanup(InterruptCleanup&& other) noexcept;
  InterruptCleanup& operator=(InterruptCleanup&&) = delete;
  InterruptCleanup(const InterruptCleanup&) = delete;
  InterruptCleanup& operator=(const InterruptCleanup&) = delete;

 private:
  int slot_ = -1;
};

/// While one exists, the stopping signals wait: blocked in this thread, and noted (to be raised
/// when the last one is destroyed) by the handler if another thread receives one.
class DeferredInterrupts {
 public:
  DeferredInterrupts();
  ~DeferredInterrupts();
  DeferredInterrupts(const DeferredInterrupts&) = delete;
  DeferredInterrupts& operator=(const DeferredInterrupts&) = delete;

 private:
  sigset_t previous_mask_{};
};

/// The pid of a child writing into a staging folder (gnuplot), for the handler to kill and reap
/// before it removes the folder.
class RunningChild {
 public:
  explicit RunningChild(pid_t pid);
  ~RunningChild();
  RunningChild(const RunningChild&) = delete;
  RunningChild& operator=(const RunningChild&) = delete;
};

/// Removes the files in `folder` and then the folder, using only async-signal-safe calls (what
/// the handler does for a staging folder). Subfolders are not entered. Returns whether the folder
/// is gone.
bool removeFolderOfFiles(const char* folder) noexcept;

}  // namespace doggy::experiments
