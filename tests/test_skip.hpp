#pragma once
/// Skips that CTest shows as Skipped: a test case that cannot run records it, and the test
/// executable (catch_main.cpp) then exits with kSkipReturnCode when nothing failed, which
/// every CTest of tests/CMakeLists.txt declares as its SKIP_RETURN_CODE.
#include <cstdlib>
#include <string>

namespace dvlinit::test {

inline constexpr int kSkipReturnCode = 77;

/// Set by DVLINIT_SKIP: at least one case of this run did not run.
inline bool& any_skipped() {
  static bool skipped = false;
  return skipped;
}

/// True under CI (CI=true or CI=1): there a test that needs the A-KIT data or a dependency
/// that scripts/setup.sh installs fails instead of skipping.
inline bool in_ci() {
  const char* ci = std::getenv("CI");
  return ci && (std::string(ci) == "true" || std::string(ci) == "1");
}

}  // namespace dvlinit::test

/// Ends the test case as skipped, with the reason in the output.
#define DVLINIT_SKIP(reason)             \
  do {                                   \
    WARN("SKIPPED: " << reason);         \
    dvlinit::test::any_skipped() = true; \
    return;                              \
  } while (0)

/// A case that needs data or a dependency: skipped when `ok` is false, failed under CI.
#define DVLINIT_NEEDS(ok, reason)                                               \
  do {                                                                          \
    if (!(ok)) {                                                                \
      if (dvlinit::test::in_ci()) FAIL("cannot run under CI=true: " << reason); \
      DVLINIT_SKIP(reason);                                                     \
    }                                                                           \
  } while (0)
