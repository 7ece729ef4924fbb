// The shipped models: they match their checksums and reproduce the committed reports'
// averages. These are regression pins (the reports come from the same code); correctness
// against known truth is checked with stand-in models elsewhere.
#include <catch2/catch.hpp>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_helpers.hpp"

using Catch::Matchers::Contains;

namespace {
const std::filesystem::path kSource(DVLINIT_SOURCE_DIR);
const std::filesystem::path kPretrained = kSource / "models" / "pretrained";
const std::filesystem::path kReport = kSource / "docs" / "results" / "public_split" / "report.json";
const std::filesystem::path kInstallDir = kSource / "docs" / "results" / "install";

nlohmann::json read_json(const std::filesystem::path& file) {
  nlohmann::json j;
  std::ifstream(file) >> j;
  return j;
}
}  // namespace

TEST_CASE("shipped models match SHA256SUMS", "[pretrained]") {
  REQUIRE(std::filesystem::exists(kPretrained / "SHA256SUMS"));
  std::string out;
  // sha256sum -c prints "<file>: OK" per file and fails on any mismatch.
  REQUIRE(dvlinit::test::run("cd '" + kPretrained.string() + "' && sha256sum -c SHA256SUMS", &out) == 0);
  CHECK_THAT(out, Contains("resalignnet.pt: OK"));
  CHECK_THAT(out, Contains("dcnet.pt: OK"));
  // The models trained with the installation terms removed (the +install rows).
  REQUIRE(dvlinit::test::run("cd '" + (kPretrained / "install").string() + "' && sha256sum -c SHA256SUMS", &out) == 0);
  CHECK_THAT(out, Contains("resalignnet.pt: OK"));
  CHECK_THAT(out, Contains("dcnet.pt: OK"));
}

TEST_CASE("shipped models reproduce the committed report's full average", "[pretrained][akit]") {
  DVLINIT_REQUIRE_AKIT();
  REQUIRE(std::filesystem::exists(kReport));
  nlohmann::json committed;
  std::ifstream(kReport) >> committed;
  dvlinit::test::TempDir dir;
  std::string out;
  REQUIRE(dvlinit::test::run(dvlinit::test::tool("dvl_benchmark") + " --data '" + dvlinit::test::akit_dir().string() +
                                 "' --models '" + kPretrained.string() + "' --methods full,oracle --threads 1 --quiet --out " +
                                 (dir.path / "r").string(), &out) == 0);
  nlohmann::json now;
  std::ifstream(dir.path / "r" / "report.json") >> now;
  CHECK(now["average"]["full"]["vrmse_mean"].get<double>() ==
        Approx(committed["average"]["full"]["vrmse_mean"].get<double>()).margin(1e-6));
  CHECK(now["average"]["oracle"]["vrmse_mean"].get<double>() ==
        Approx(committed["average"]["oracle"]["vrmse_mean"].get<double>()).margin(1e-9));
  CHECK(now["models"]["resalignnet"]["sha256"] == committed["models"]["resalignnet"]["sha256"]);
}

TEST_CASE("shipped install models reproduce the committed +install report's averages", "[pretrained][akit]") {
  DVLINIT_REQUIRE_AKIT();
  const auto committed = read_json(kInstallDir / "report.json");
  dvlinit::test::TempDir dir;
  std::string out;
  REQUIRE(dvlinit::test::run(dvlinit::test::tool("dvl_benchmark") + " --data '" + dvlinit::test::akit_dir().string() +
                                 "' --install '" + (kInstallDir / "install.json").string() + "' --models '" +
                                 kPretrained.string() + "' --install-models '" + (kPretrained / "install").string() +
                                 "' --threads 1 --quiet --out " + (dir.path / "r").string(),
                             &out) == 0);
  const auto now = read_json(dir.path / "r" / "report.json");
  for (const char* row : {"full+install", "baseline+install", "oracle+install", "full"}) {
    INFO(row);
    REQUIRE(now["average"].contains(row));
    CHECK(now["average"][row]["vrmse_mean"].get<double>() ==
          Approx(committed["average"][row]["vrmse_mean"].get<double>()).margin(1e-6));
  }
  CHECK(now["install_models"]["dcnet"]["sha256"] == committed["install_models"]["dcnet"]["sha256"]);
}
