#pragma once
// A child process forked from this one to run code the host must survive (an importer, a
// plugin's constructors, a relation's evaluations). It inherits the host's memory as it is
// at the fork, answers over a pipe and ends with _exit: whatever the code does (crash, abort,
// exit, loop, allocate without end) ends the child, and the host reads how it ended.
// A fork, not a helper executable: the core is a library embedded in programs that ship no
// helper, and the child has the same build (sanitizers included) as its parent.

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>

namespace vantage::core {

/// What a child may use.
struct ChildLimits {
  double cpu_seconds = 0;          ///< CPU time (SIGXCPU past it); 0: unlimited
  std::uint64_t memory_bytes = 0;  ///< address space beyond what the host maps at the fork; 0: unlimited
  bool keep_stderr = false;        ///< its standard error stays the host's (else /dev/null); stdout never does
};

class Child {
 public:
  using Clock = std::chrono::steady_clock;

  /// Forks a child that runs @p work with the write end of the pipe, then _exit(0) (no
  /// atexit handlers, no flushing of the host's buffers). An exception out of @p work ends
  /// the child with exit status 70. Throws std::system_error when no child can be started.
  Child(const std::function<void(int fd)>& work, const ChildLimits& limits);
  /// A child still running is killed and reaped.
  ~Child();
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  enum class Read { Data, Closed, Late };
  /// Appends what the child has written to @p into, waiting until @p deadline for something:
  /// Data when bytes came, Closed when the child closed its end (it ended, or is ending),
  /// Late when the deadline passed first.
  Read readSome(std::string& into, Clock::time_point deadline);
  /// Reads until the child closes its end, @p deadline passes (Late) or more than @p most
  /// bytes came (returns Data with the bytes read so far).
  Read readAll(std::string& into, Clock::time_point deadline, std::size_t most);

  /// Whether the child has not ended yet (one that has is reaped: finish() returns its status).
  bool running();

  /// The CPU time the child has used so far (user and system, from /proc), in seconds; a
  /// negative value when it cannot be read. A child that waits on a lock uses none.
  double cpuSeconds() const;

  /// Ends the child: killed first (SIGKILL) when @p kill, then reaped. Returns its wait
  /// status; a second call returns the same.
  int finish(bool kill);

  /// How a wait status ended a process: "it crashed (signal 11: Segmentation fault)",
  /// "it exited with status 0".
  static std::string describe(int status);
  /// Whether the status is the CPU limit's signal.
  static bool ranOutOfCpu(int status);

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  bool reaped_ = false;
  int status_ = 0;
};

/// Bytes of address space this process maps now, from /proc/self/statm (0 if unknown).
std::uint64_t mappedBytes();

/// Reads exactly @p size bytes from @p fd into @p data (retrying short reads and EINTR);
/// false on an error or when the other end closes first.
bool readExactly(int fd, void* data, std::size_t size);

/// Writes all of @p data to @p fd (retrying short writes and EINTR); false on an error.
bool writeAll(int fd, const void* data, std::size_t size);

}  // namespace vantage::core
