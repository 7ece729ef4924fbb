// The Catch2 runner of every test executable: a run in which cases skipped (DVLINIT_SKIP)
// and none failed exits with kSkipReturnCode, so that CTest shows it as Skipped, not Passed.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include "test_skip.hpp"

int main(int argc, char* argv[]) {
  const int rc = Catch::Session().run(argc, argv);
  return rc == 0 && dvlinit::test::any_skipped() ? dvlinit::test::kSkipReturnCode : rc;
}
