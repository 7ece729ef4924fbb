/// The sandboxed read (pack_sandbox.hpp): fork, setrlimit, a pipe for the child's message.
///
/// Why fork without exec: exec'ing a helper tool would need its path at run time (and its
/// build in every configuration); the child here does what read_pack does anyway. With LibTorch
/// (or any threads) in the parent, only the forking thread exists in the child, so the child
/// must not take locks that another thread may have held: it calls libhdf5 (not thread-safe
/// in Debian's build, so no other thread of ours is inside it: read_pack is not called from two
/// threads at once) and glibc's malloc (made fork-safe by glibc), writes its result to a pipe
/// and leaves by _exit, so no atexit handler, stdio flush or static destructor of the parent's
/// runs twice.
#include "pack_sandbox.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <stdexcept>

#include "dvlinit/core/errors.hpp"

namespace dvlinit::train::detail {

namespace {

constexpr int kChildOk = 0, kChildError = 3, kChildNoMemory = 4, kChildUnknown = 5;

/// The address space in use now [bytes] (/proc/self/statm, first field), 0 if unknown.
unsigned long long address_space_bytes() {
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (!f) return 0;
  unsigned long long pages = 0;
  const int n = std::fscanf(f, "%llu", &pages);
  std::fclose(f);
  return n == 1 ? pages * static_cast<unsigned long long>(::sysconf(_SC_PAGESIZE)) : 0;
}

void write_all(int fd, const std::string& s) {
  std::size_t done = 0;
  while (done < s.size()) {
    const ssize_t n = ::write(fd, s.data() + done, s.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    done += static_cast<std::size_t>(n);
  }
}

/// The child: limits, the read, its outcome as exit code and message. Never returns.
[[noreturn]] void child(int fd, unsigned long long as_limit, const SandboxLimits& limits,
                        const std::function<std::string()>& read) {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a killed tool leaves no reader behind
  // The kernel's default for every signal that ends it: a handler of the parent's (a test
  // framework's crash report, the tools' stop handlers, a sanitizer's) must not run here.
  for (const int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT, SIGTRAP, SIGSYS, SIGALRM, SIGXCPU,
                        SIGTERM, SIGINT, SIGHUP, SIGPIPE})
    ::signal(sig, SIG_DFL);
  const rlimit core{0, 0};
  ::setrlimit(RLIMIT_CORE, &core);  // a crash here is expected, not worth a core file,
  ::prctl(PR_SET_DUMPABLE, 0);      // nor one piped to a core handler (which ignores RLIMIT_CORE)
  if (as_limit > 0) {
    const rlimit as{as_limit, as_limit};
    ::setrlimit(RLIMIT_AS, &as);
  }
  const rlimit cpu{limits.cpu_seconds, limits.cpu_seconds + 5};
  ::setrlimit(RLIMIT_CPU, &cpu);
  ::alarm(limits.wall_seconds);
  int code = kChildOk;
  try {
    write_all(fd, read());  // the result for the parent (a short write: the parent refuses it)
  } catch (const std::bad_alloc&) {
    code = kChildNoMemory;
  } catch (const std::exception& e) {
    write_all(fd, e.what());
    code = kChildError;
  } catch (...) {
    code = kChildUnknown;
  }
  ::_exit(code);
}

std::string signal_text(int sig) {
  const char* name = ::sigabbrev_np(sig);
  return "signal " + std::to_string(sig) + (name ? std::string(", SIG") + name : std::string());
}

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw DataError(file, 0, 0, "pack file: " + what);
}

/// The parent's reading of the child's end: its message, then its status.
void report(const std::string& file, int status, const std::string& message,
            const SandboxLimits& limits) {
  const std::string limit = std::to_string(limits.memory_bytes >> 20) + " MiB";
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    if (sig == SIGXCPU || sig == SIGALRM)
      fail(file, "libhdf5 exceeded the sandbox's time limit reading it (" +
                     std::to_string(sig == SIGXCPU ? limits.cpu_seconds : limits.wall_seconds) +
                     (sig == SIGXCPU ? " s of CPU" : " s of real time") + ", " + signal_text(sig) +
                     "): a damaged (or hostile) HDF5 file; it was not opened in this process");
    fail(file, "libhdf5 crashed reading it in the sandbox (" + signal_text(sig) +
                   "): a damaged (or hostile) HDF5 file; it was not opened in this process");
  }
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code == kChildOk) return;
  if (code == kChildError) {  // the child's own error: its message, already naming the file
    const std::string prefix = file + ": ";
    throw DataError(
        file, 0, 0,
        message.compare(0, prefix.size(), prefix) == 0 ? message.substr(prefix.size()) : message);
  }
  if (code == kChildNoMemory)
    fail(file, "reading it in the sandbox ran out of memory (limit " + limit +
                   " over the tool's own): a damaged HDF5 file asking for a huge allocation?");
  fail(file, "the sandboxed read ended with exit code " + std::to_string(code) +
                 " and no result (a sanitizer report or an abort inside libhdf5?)");
}

}  // namespace

std::string run_sandboxed(const std::string& file, const std::function<std::string()>& read,
                          const SandboxLimits& limits) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    fail(file, std::string("cannot start the sandboxed read (pipe: ") + std::strerror(errno) + ")");
  const unsigned long long used = address_space_bytes();
  const unsigned long long as_limit = used > 0 ? used + limits.memory_bytes : 0;
  std::fflush(nullptr);  // nothing buffered is written twice
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    fail(file, std::string("cannot start the sandboxed read (fork: ") + std::strerror(err) + ")");
  }
  if (pid == 0) {
    ::close(fds[0]);
    child(fds[1], as_limit, limits, read);
  }
  ::close(fds[1]);
  std::string message;
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    message.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR)
      fail(file, std::string("lost the sandboxed read (waitpid: ") + std::strerror(errno) + ")");
  report(file, status, message, limits);
  return message;
}

}  // namespace dvlinit::train::detail
