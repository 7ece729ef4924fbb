// OutputSet (outputs of one run published together) and check_output_dir.
#include <catch2/catch.hpp>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "dvlinit/core/output_set.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

using dvlinit::test::read_file;

std::size_t entries(const fs::path& dir) {
  std::size_t n = 0;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator();
       ++it)
    ++n;
  return n;
}

}  // namespace

TEST_CASE("OutputSet names every file at commit, and nothing before", "[io]") {
  test::TempDir dir;
  std::ofstream(dir.path / "old.txt") << "previous\n";
  {
    OutputSet set;
    set.add(dir.path / "old.txt", [](std::ostream& o) { o << "new\n"; });
    set.add(dir.path / "T1" / "a.csv", [](std::ostream& o) { o << "a\n"; });
    CHECK(set.contains(dir.path / "T1" / "a.csv"));
    CHECK(read_file(dir.path / "old.txt") == "previous\n");  // not yet
    CHECK(!fs::exists(dir.path / "T1" / "a.csv"));
    set.commit();
  }
  CHECK(read_file(dir.path / "old.txt") == "new\n");
  CHECK(read_file(dir.path / "T1" / "a.csv") == "a\n");
}

TEST_CASE("a set of one folder is swapped in whole: other files kept, no staging left", "[io]") {
  test::TempDir dir;
  const fs::path out = dir.path / "out";
  fs::create_directories(out);
  std::ofstream(out / "estimate.json") << "old\n";
  std::ofstream(out / "notes.txt") << "the user's\n";
  // What a run killed after assembling its set left behind (pid 1 is not ours but alive:
  // kept; a pid that cannot exist: removed).
  fs::create_directories(dir.path / ".out.publishing.999999999");
  fs::create_directories(dir.path / ".out.publishing.1");
  const auto inode_before = fs::status(out).permissions();
  {
    OutputSet set;
    set.add(out / "estimate.json", [](std::ostream& o) { o << "new\n"; });
    set.add(out / "T1_corrected.csv", [](std::ostream& o) { o << "t,v\n"; });
    set.commit();
  }
  CHECK(read_file(out / "estimate.json") == "new\n");
  CHECK(read_file(out / "T1_corrected.csv") == "t,v\n");
  CHECK(read_file(out / "notes.txt") == "the user's\n");
  CHECK(entries(out) == 3);
  CHECK(fs::status(out).permissions() == inode_before);
  CHECK(!fs::exists(dir.path / ".out.publishing.999999999"));
  CHECK(fs::exists(dir.path / ".out.publishing.1"));
  std::size_t siblings = 0;
  for (const auto& e : fs::directory_iterator(dir.path)) siblings += e.path().filename() != "out";
  CHECK(siblings == 1);  // only the live pid's folder
}

TEST_CASE("an OutputSet dropped before commit leaves nothing, not even the folders it made",
          "[io]") {
  test::TempDir dir;
  std::ofstream(dir.path / "old.txt") << "previous\n";
  try {
    OutputSet set;
    set.add(dir.path / "old.txt", [](std::ostream& o) { o << "new\n"; });
    set.add(dir.path / "out" / "T1" / "a.csv", [](std::ostream& o) { o << "a\n"; });
    set.add(dir.path / "out" / "T3" / "b.csv",
            [](std::ostream&) { throw std::runtime_error("bad input found late"); });
    FAIL("expected the writer's exception");
  } catch (const std::runtime_error& e) {
    CHECK_THAT(e.what(), Contains("bad input found late"));
  }
  CHECK(read_file(dir.path / "old.txt") == "previous\n");
  CHECK(entries(dir.path) == 1);  // old.txt only: no out/, no temp file
}

TEST_CASE("check_output_dir creates nothing and names what is wrong", "[io]") {
  test::TempDir dir;
  check_output_dir(dir.path);                  // exists, writable
  check_output_dir(dir.path / "new" / "run");  // can be created
  CHECK(entries(dir.path) == 0);
  std::ofstream(dir.path / "file") << "x";
  CHECK_THROWS_WITH(
      check_output_dir(dir.path / "file"),
      Contains((dir.path / "file").string() + ": expected an output folder, found a file"));
  CHECK_THROWS_WITH(check_output_dir(dir.path / "file" / "out"), Contains("is not a folder"));
}
