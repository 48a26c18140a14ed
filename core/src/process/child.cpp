#include "process/child.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <system_error>

namespace vantage::core {
namespace {

void limitSelf(const ChildLimits& limits) {
  rlimit no_core{0, 0};
  ::setrlimit(RLIMIT_CORE, &no_core);
  if (limits.cpu_seconds > 0) {
    const auto cpu = static_cast<rlim_t>(std::max(1.0, limits.cpu_seconds + 0.999));
    rlimit r{cpu, cpu + 1};
    ::setrlimit(RLIMIT_CPU, &r);
  }
  if (limits.memory_bytes > 0) {
    // The budget counts from what the host (copied into this child) already maps: sanitizer
    // builds map terabytes of shadow memory up front.
    const std::uint64_t mapped = mappedBytes();
    if (mapped > 0) {
      const auto most = static_cast<rlim_t>(mapped + limits.memory_bytes);
      rlimit as{most, most};
      ::setrlimit(RLIMIT_AS, &as);
    }
  }
}

}  // namespace

std::uint64_t mappedBytes() {
  std::ifstream statm("/proc/self/statm");
  std::uint64_t pages = 0;
  statm >> pages;
  return pages * static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
}

bool readExactly(int fd, void* data, std::size_t size) {
  char* p = static_cast<char*>(data);
  while (size > 0) {
    const ssize_t n = ::read(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

bool writeAll(int fd, const void* data, std::size_t size) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

Child::Child(const std::function<void(int fd)>& work, const ChildLimits& limits) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw std::system_error(errno, std::generic_category(), "pipe");
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw std::system_error(err, std::generic_category(), "fork");
  }
  if (pid == 0) {
    ::close(fds[0]);
    // The host's standard output carries facts: nothing of the child's may reach it.
    if (const int null = ::open("/dev/null", O_WRONLY); null >= 0) {
      ::dup2(null, STDOUT_FILENO);
      if (!limits.keep_stderr) ::dup2(null, STDERR_FILENO);
    }
    // The host's handlers of fatal signals (a test framework's, a crash reporter's) are the
    // host's: here a crash simply ends the child, and the host reports how it ended.
    for (int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT, SIGTRAP, SIGSYS}) ::signal(sig, SIG_DFL);
    limitSelf(limits);
    int code = 0;
    try {
      work(fds[1]);
    } catch (...) {
      code = 70;
    }
    ::_exit(code);
  }
  ::close(fds[1]);
  pid_ = pid;
  fd_ = fds[0];
}

Child::~Child() {
  if (!reaped_) finish(true);
}

Child::Read Child::readSome(std::string& into, Clock::time_point deadline) {
  if (fd_ < 0) return Read::Closed;
  char buffer[1 << 16];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) return Read::Late;
    pollfd p{fd_, POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::min<long long>(left, 1000)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) continue;
    const ssize_t n = ready < 0 ? -1 : ::read(fd_, buffer, sizeof(buffer));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ::close(fd_);
      fd_ = -1;
      return Read::Closed;
    }
    into.append(buffer, static_cast<std::size_t>(n));
    return Read::Data;
  }
}

Child::Read Child::readAll(std::string& into, Clock::time_point deadline, std::size_t most) {
  for (;;) {
    const Read r = readSome(into, deadline);
    if (r != Read::Data || into.size() > most) return r;
  }
}

bool Child::running() {
  if (reaped_) return false;
  if (::waitpid(pid_, &status_, WNOHANG) != pid_) return true;
  reaped_ = true;
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  return false;
}

double Child::cpuSeconds() const {
  if (reaped_) return -1;
  std::ifstream stat("/proc/" + std::to_string(pid_) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return -1;
  // Fields after the command name (which may hold spaces and parentheses): state is the
  // 3rd field, utime and stime the 14th and 15th.
  const auto name_end = line.rfind(')');
  if (name_end == std::string::npos) return -1;
  std::istringstream fields(line.substr(name_end + 1));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && fields >> field; ++i) {
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  if (!fields) return -1;
  return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

int Child::finish(bool kill) {
  if (reaped_) return status_;
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (kill) ::kill(pid_, SIGKILL);
  while (::waitpid(pid_, &status_, 0) < 0 && errno == EINTR) {
  }
  reaped_ = true;
  return status_;
}

std::string Child::describe(int status) {
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    return std::string("it crashed (signal ") + std::to_string(sig) + ": " + ::strsignal(sig) + ")";
  }
  if (WIFEXITED(status)) return "it exited with status " + std::to_string(WEXITSTATUS(status));
  return "it ended";
}

bool Child::ranOutOfCpu(int status) { return WIFSIGNALED(status) && WTERMSIG(status) == SIGXCPU; }

}  // namespace vantage::core
