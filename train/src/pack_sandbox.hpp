#pragma once
/// A first read of a pack without a digest in a child process with memory and time limits, so
/// that damage which crashes libhdf5 or makes it allocate without bound ends the child, not the
/// tool (PROTOCOL section 6). Private to the pack library.
#include <functional>
#include <string>

namespace dvlinit::train::detail {

/// The limits of the child: its address space may grow by memory_bytes over the parent's at the
/// fork; it gets cpu_seconds of CPU and wall_seconds of real time.
struct SandboxLimits {
  unsigned long long memory_bytes = 2ULL << 30;
  unsigned cpu_seconds = 120;
  unsigned wall_seconds = 300;
};

/// Runs read() in a forked child (fork without exec: the child calls only libhdf5 and our
/// reading code, then _exit; it never logs, flushes stdio or touches torch) and returns the bytes
/// it returned, through a pipe: the parent never runs read() itself, so libhdf5 never reads the
/// file in the parent (a damaged file's silent over-read stays in the child too). A DataError or
/// std::runtime_error in the child is rethrown here as a DataError with its message; a child
/// killed by a signal (a crash), or past a limit, is a DataError naming `file` and what happened.
std::string run_sandboxed(const std::string& file, const std::function<std::string()>& read,
                          const SandboxLimits& limits = {});

}  // namespace dvlinit::train::detail
