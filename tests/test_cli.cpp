// ConfigBinder (TOML config + CLI11 flag overrides), parse_id_list, the config path of a real
// tool (dvl_simulate), and the data folder of the shipped files (data_dir.hpp).
#include <CLI/CLI.hpp>
#include <catch2/catch.hpp>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/core/data_dir.hpp"
#include "dvlinit/core/errors.hpp"
#include "test_helpers.hpp"

using namespace dvlinit;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

// Options of a typical tool, bound to keys.
struct Opts {
  int window_s = 25;
  double lr = 1e-3;
  std::string name = "default";
  bool verbose = false;
  std::vector<int> ids{1, 2};
  std::vector<double> euler_range{-7.0, 7.0};
  std::vector<std::string> tags;
};

struct Cli {
  CLI::App app{"test"};
  ConfigBinder binder{app};
  Opts o;
  Cli() {
    binder.bind("window_s", o.window_s, "window [s]");
    binder.bind("lr", o.lr, "learning rate");
    binder.bind("name", o.name, "a name");
    binder.bind("verbose", o.verbose, "verbose");
    binder.bind("ids", o.ids, "ids");
    binder.bind("etc_ranges.euler_deg", o.euler_range, "Euler range [deg]");
    binder.bind("tags", o.tags, "tags");
  }
  // Parses args (without the program name) and applies the config.
  void parse(std::vector<std::string> args) {
    args.insert(args.begin(), "prog");
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    app.parse(static_cast<int>(argv.size()), argv.data());
    binder.apply();
  }
};

fs::path write_toml(const test::TempDir& dir, const std::string& text) {
  const fs::path p = dir.path / "config.toml";
  std::ofstream(p) << text;
  return p;
}

std::string config_error(Cli& cli, const std::vector<std::string>& args) {
  try {
    cli.parse(args);
  } catch (const ConfigError& e) {
    return e.what();
  }
  FAIL("expected a ConfigError");
  return {};
}

}  // namespace

TEST_CASE("without a config the in-class defaults hold", "[cli]") {
  Cli cli;
  cli.parse({});
  CHECK(cli.o.window_s == 25);
  CHECK(cli.o.name == "default");
  CHECK(cli.binder.config_file().empty());
  const auto j = cli.binder.resolved();
  CHECK(j.at("window_s") == 25);
  CHECK(j.at("etc_ranges.euler_deg") == nlohmann::json({-7.0, 7.0}));
}

TEST_CASE("config values apply, and a flag overrides the config", "[cli]") {
  test::TempDir dir;
  const auto cfg = write_toml(dir, R"(
window_s = 30
lr = 2          # an integer is accepted for a number
name = "from_config"
verbose = true
ids = [3, 4, 5]
tags = ["a", "b"]
[etc_ranges]
euler_deg = [-5.0, 5.5]
)");
  SECTION("config only") {
    Cli cli;
    cli.parse({"--config", cfg.string()});
    CHECK(cli.binder.config_file() == cfg.string());
    CHECK(cli.o.window_s == 30);
    CHECK(cli.o.lr == 2.0);
    CHECK(cli.o.name == "from_config");
    CHECK(cli.o.verbose);
    CHECK(cli.o.ids == std::vector<int>{3, 4, 5});
    CHECK(cli.o.tags == std::vector<std::string>{"a", "b"});
    CHECK(cli.o.euler_range == std::vector<double>{-5.0, 5.5});
    CHECK(cli.binder.resolved().at("name") == "from_config");
  }
  SECTION("flags win over the config") {
    Cli cli;
    cli.parse({"--config", cfg.string(), "--window-s", "40", "--name", "from_flag", "--ids", "7,8",
               "--etc-ranges-euler-deg=-2,3"});
    CHECK(cli.o.window_s == 40);
    CHECK(cli.o.name == "from_flag");
    CHECK(cli.o.ids == std::vector<int>{7, 8});
    CHECK(cli.o.euler_range == std::vector<double>{-2.0, 3.0});
    CHECK(cli.o.lr == 2.0);  // not overridden: from the config
    CHECK(cli.binder.resolved().at("window_s") == 40);
  }
  SECTION("flag order does not matter") {
    Cli cli;
    cli.parse({"--lr", "0.5", "--config", cfg.string()});
    CHECK(cli.o.lr == 0.5);
    CHECK(cli.o.window_s == 30);
  }
}

TEST_CASE("nested table keys map to dashed flags", "[cli]") {
  CHECK(ConfigBinder::flag_of("etc_ranges.euler_deg") == "--etc-ranges-euler-deg");
  CHECK(ConfigBinder::flag_of("window_s") == "--window-s");
  Cli cli;
  cli.parse({"--etc-ranges-euler-deg", "1.5,2.5"});
  CHECK(cli.o.euler_range == std::vector<double>{1.5, 2.5});
}

TEST_CASE("unknown and mistyped config keys are ConfigErrors naming file and key", "[cli]") {
  test::TempDir dir;
  SECTION("unknown top-level key") {
    const auto cfg = write_toml(dir, "window_s = 30\nwindwo_s = 31\n");
    Cli cli;
    const std::string msg = config_error(cli, {"--config", cfg.string()});
    CHECK_THAT(msg, Contains(cfg.string()) && Contains("windwo_s") && Contains("unknown key") &&
                        Contains("window_s"));
  }
  SECTION("unknown nested key") {
    const auto cfg = write_toml(dir, "[etc_ranges]\nscale_pct = [-1.0, 1.0]\n");
    Cli cli;
    CHECK_THAT(
        config_error(cli, {"--config", cfg.string()}),
        Contains(cfg.string()) && Contains("etc_ranges.scale_pct") && Contains("unknown key"));
  }
  SECTION("wrong scalar type") {
    const auto cfg = write_toml(dir, "window_s = \"thirty\"\n");
    Cli cli;
    CHECK_THAT(config_error(cli, {"--config", cfg.string()}),
               Contains(cfg.string()) && Contains("window_s") && Contains("expected an integer"));
  }
  SECTION("an integer that an int cannot hold is refused, not wrapped (fuzz_etc)") {
    const auto cfg = write_toml(dir, "window_s = 10000000000\n");
    Cli cli;
    CHECK_THAT(config_error(cli, {"--config", cfg.string()}),
               Contains(cfg.string()) && Contains("window_s") && Contains("10000000000") &&
                   Contains("expected an integer in"));
  }
  SECTION("a fraction for an integer") {
    const auto cfg = write_toml(dir, "window_s = 2.5\n");
    Cli cli;
    CHECK_THAT(config_error(cli, {"--config", cfg.string()}),
               Contains("window_s") && Contains("expected an integer"));
  }
  SECTION("wrong element type in an array") {
    const auto cfg = write_toml(dir, "[etc_ranges]\neuler_deg = [-7.0, \"seven\"]\n");
    Cli cli;
    CHECK_THAT(config_error(cli, {"--config", cfg.string()}), Contains("etc_ranges.euler_deg") &&
                                                                  Contains("[1]") &&
                                                                  Contains("expected a number"));
  }
  SECTION("scalar for an array") {
    const auto cfg = write_toml(dir, "ids = 3\n");
    Cli cli;
    CHECK_THAT(config_error(cli, {"--config", cfg.string()}),
               Contains("ids") && Contains("expected an array"));
  }
  SECTION("boolean given as a string") {
    const auto cfg = write_toml(dir, "verbose = \"yes\"\n");
    Cli cli;
    CHECK_THAT(config_error(cli, {"--config", cfg.string()}),
               Contains("verbose") && Contains("expected a boolean"));
  }
  SECTION("a TOML syntax error names the file and line") {
    const auto cfg = write_toml(dir, "window_s = 30\nlr = = 2\n");
    Cli cli;
    CHECK_THAT(config_error(cli, {"--config", cfg.string()}), Contains(cfg.string() + ":2:"));
  }
  SECTION("a config file that does not exist is a usage error") {
    Cli cli;
    CHECK_THROWS_AS(cli.parse({"--config", (dir.path / "none.toml").string()}),
                    CLI::ValidationError);
  }
}

TEST_CASE("parse_id_list", "[cli]") {
  CHECK(parse_id_list("2,8,9,10", "--eval") == std::vector<int>{2, 8, 9, 10});
  CHECK(parse_id_list("1-5", "--train") == std::vector<int>{1, 2, 3, 4, 5});
  CHECK(parse_id_list("1,3-5,7", "--train") == std::vector<int>{1, 3, 4, 5, 7});
  CHECK(parse_id_list("7", "--calib") == std::vector<int>{7});
  // Ranges up to INT_MAX neither overflow the loop nor build billions of ids (fuzz_etc).
  CHECK(parse_id_list("2147483646-2147483647", "--eval") ==
        std::vector<int>{2147483646, 2147483647});
  for (const std::string huge : {"1-2147483647", "1-5,3-999999999"})
    CHECK_THROWS_WITH(parse_id_list(huge, "--train"),
                      Contains("--train") && Contains("at most 100000") && Contains(huge));
  for (const std::string bad :
       {"", "a", "1,,2", "1,", ",1", "5-1", "2x", "1-", "-", "1-5x", "1-2-3", "x-3", "-3", "0"}) {
    CAPTURE(bad);
    try {
      parse_id_list(bad, "--eval");
      FAIL("expected a ConfigError for '" + bad + "'");
    } catch (const ConfigError& e) {
      CHECK_THAT(e.what(), Contains("--eval") && Contains("'" + bad + "'"));
    }
  }
}

TEST_CASE("dvl_simulate takes its options from a config, flags overriding", "[cli]") {
  if (!fs::exists(test::tool("dvl_simulate")))
    DVLINIT_SKIP("dvl_simulate is not built (a build without LibTorch)");
  test::TempDir dir;
  const auto cfg = write_toml(dir, R"(
scenario = "long_turn"
id = 4
duration_s = 60.0
lever_arm_m = [1.9, 0.0, 0.3]
dvl_time_offset_s = 1.4
seed = 12
)");
  std::string out;
  const int rc = test::run(test::tool("dvl_simulate") + " --config '" + cfg.string() + "' --out '" +
                               (dir.path / "data").string() + "' --duration-s 30",
                           &out);
  INFO(out);
  REQUIRE(rc == 0);
  const fs::path meta = dir.path / "data" / "Trajectory4" / "SIM_trajectory4.json";
  REQUIRE(fs::exists(meta));
  std::ifstream in(meta);
  const nlohmann::json j = nlohmann::json::parse(in);
  CHECK(j.at("scenario") == "long_turn");
  CHECK(j.at("duration_s") == 30.0);
  CHECK(j.at("samples") == 30);
  CHECK(j.at("seed") == 12);
  CHECK(j.at("dvl_time_offset_s") == 1.4);
  CHECK(j.at("lever_arm_m") == nlohmann::json({1.9, 0.0, 0.3}));
  CHECK(fs::exists(dir.path / "data" / "Trajectory4" / "DVL_trajectory4.csv"));
  // An unknown key fails with exit code 1 and names it.
  const auto bad = dir.path / "bad.toml";
  std::ofstream(bad) << "scenaro = \"straight\"\n";
  CHECK(test::run(test::tool("dvl_simulate") + " --config '" + bad.string() + "' --out '" +
                      dir.path.string() + "'",
                  &out) == 1);
  CHECK_THAT(out, Contains("scenaro") && Contains("unknown key"));
  // A lever arm of the wrong size is rejected.
  CHECK(
      test::run(test::tool("dvl_simulate") + " --lever-arm-m 1,2 --out '" + dir.path.string() + "'",
                &out) == 1);
  CHECK_THAT(out, Contains("lever_arm_m"));
}

TEST_CASE("an empty config table is a ConfigError listing its keys", "[cli]") {
  test::TempDir dir;
  const auto cfg = write_toml(dir, "window_s = 30\n[etc_ranges]\n# euler_deg = [-7.0, 7.0]\n");
  Cli cli;
  CHECK_THAT(config_error(cli, {"--config", cfg.string()}),
             Contains(cfg.string() + ": table [etc_ranges] (line 2): empty") &&
                 Contains("etc_ranges.euler_deg"));
}

TEST_CASE("ConfigBinder::where and error name the config line or the flag of a bad value",
          "[cli]") {
  test::TempDir dir;
  const auto cfg = write_toml(dir, "window_s = 30\nlr = -1.0\n");
  SECTION("from the config file") {
    Cli cli;
    cli.parse({"--config", cfg.string()});
    CHECK(cli.binder.where("lr") == cfg.string() + ": key 'lr' (line 2)");
    CHECK(std::string(cli.binder.error({"lr", "expected a positive learning rate"}).what()) ==
          cfg.string() + ": key 'lr' (line 2): expected a positive learning rate");
    CHECK(std::string(cli.binder.error({"window_s", "expected more"}).what()) ==
          cfg.string() + ": key 'window_s' (line 1): expected more");
  }
  SECTION("a flag wins and is named") {
    Cli cli;
    cli.parse({"--config", cfg.string(), "--lr=-2"});
    CHECK(std::string(cli.binder.error({"lr", "expected > 0"}).what()) ==
          "flag --lr: expected > 0");
  }
  SECTION("a key set nowhere") {
    Cli cli;
    cli.parse({"--config", cfg.string()});
    CHECK(cli.binder.where("name") == cfg.string() + ": key 'name' not set (nor --name)");
    CHECK(std::string(cli.binder.error({"name", "expected a name"}).what()) ==
          cfg.string() + ": key 'name' not set (nor --name): expected a name");
    Cli bare;
    bare.parse({});
    CHECK(bare.binder.where("name") == "key 'name' not set (nor --name)");
  }
  SECTION("a key no option is bound to is named as it is") {
    Cli cli;
    cli.parse({"--config", cfg.string()});
    CHECK(std::string(cli.binder.error({"lr_min", "expected <= lr"}).what()) ==
          "key 'lr_min': expected <= lr");
  }
}

TEST_CASE("ConfigBinder::given tells a value given, even an empty one, from the default", "[cli]") {
  test::TempDir dir;
  const auto cfg = write_toml(dir, "lr = 0.5\n");
  Cli cli;
  cli.parse({"--config", cfg.string(), "--name", ""});
  CHECK(cli.binder.given("lr"));
  CHECK(cli.binder.given("name"));
  CHECK(cli.o.name.empty());
  CHECK_FALSE(cli.binder.given("window_s"));
  CHECK_THROWS_AS(cli.binder.given("no_such_key"), std::logic_error);
}

namespace {

/// Sets DVLINIT_DATA_DIR for a scope (unset when value is null), then puts the previous back.
struct DataDirEnv {
  std::optional<std::string> old;
  explicit DataDirEnv(const char* value) {
    if (const char* o = std::getenv(kDataDirEnv)) old = o;
    if (value)
      setenv(kDataDirEnv, value, 1);
    else
      unsetenv(kDataDirEnv);
  }
  ~DataDirEnv() {
    if (old)
      setenv(kDataDirEnv, old->c_str(), 1);
    else
      unsetenv(kDataDirEnv);
  }
};

}  // namespace

TEST_CASE("the data folder: DVLINIT_DATA_DIR, the install layout, then the build tree", "[cli]") {
  SECTION("a build tree's binary finds the source tree through the file beside it") {
    DataDirEnv env(nullptr);
    const DataDirSearch s = find_data_dir();
    REQUIRE(s.found);
    CHECK(fs::equivalent(*s.found, DVLINIT_SOURCE_DIR));
    REQUIRE(s.tried.size() == 2);
    CHECK_THAT(s.tried[0], Contains("share/dvlinit (installed beside "));
    CHECK_THAT(s.tried[1], Contains("dvlinit-data-dir"));
    CHECK(fs::exists(shipped_path(kSensorProfiles, "--sensor")));
    CHECK(fs::exists(shipped_path(kPaperEtcs, "--etcs")));
    CHECK(shipped_default(kPretrainedModels) == (*s.found / kPretrainedModels).string());
  }
  SECTION("DVLINIT_DATA_DIR overrides the search") {
    test::TempDir dir;
    DataDirEnv env(dir.path.c_str());
    CHECK(data_dir("--sensor") == dir.path);
    CHECK(shipped_path(kSensorProfiles, "--sensor") == dir.path / "configs/sensors");
  }
  SECTION("a DVLINIT_DATA_DIR that is no folder is an error naming it and the flag, no fallback") {
    DataDirEnv env("/nonexistent/dvlinit-data");
    CHECK_FALSE(find_data_dir().found);
    CHECK(shipped_default(kSensorProfiles).empty());
    try {
      shipped_path(kSensorProfiles, "--sensor");
      FAIL("expected a ConfigError");
    } catch (const ConfigError& e) {
      CHECK_THAT(e.what(), Contains("--sensor: not given"));
      CHECK_THAT(e.what(), Contains("DVLINIT_DATA_DIR=/nonexistent/dvlinit-data (not a folder)"));
      CHECK_THAT(e.what(), Contains("Pass --sensor, or set DVLINIT_DATA_DIR"));
    }
  }
}

TEST_CASE("dvl_priors measures a sensor profile on any log: an MCAP mission with the ROS flags",
          "[cli][priors]") {
  // log_bench's mission (logs/tools/log_bench.cpp): odometry at 50 Hz and the DVL twist at 4 Hz,
  // the DVL the body's velocity in FRD plus 0.01 m/s noise: no rotation, no scale. 0.05 h =
  // 180 s of a nearly straight run.
  test::TempDir dir;
  const auto mcap = dir.path / "mission.mcap";
  REQUIRE(test::run(test::tool("log_bench") + " write-mcap " + mcap.string() + " 0.05") == 0);
  const auto out = dir.path / "mine.toml";
  std::string log;
  const std::string cmd = test::tool("dvl_priors") + " --trajectories " + mcap.string() +
                          " --ref-topic /odom --dvl-frame frd --sensor simulated --out " +
                          out.string();
  REQUIRE(test::run(cmd, &log) == 0);
  const std::string toml = test::read_file(out);
  CHECK_THAT(toml, Contains("name = \"mine\"") && Contains("recordings = 1"));
  // The profile's systematic terms: the source names the base and the log, and the measured
  // means are those of a DVL with no own terms (the noise over a few windows: well under
  // 0.2 deg and 0.2 %).
  CHECK_THAT(toml, Contains("source = \"dvl_priors --sensor simulated") &&
                       Contains("--trajectories " + mcap.string() + "\""));
  auto values = [&](const std::string& key) {
    const auto at = toml.find(key + " = [");
    REQUIRE(at != std::string::npos);
    std::stringstream s(toml.substr(at + key.size() + 4));
    std::vector<double> v(3);
    char sep;
    s >> v[0] >> sep >> v[1] >> sep >> v[2];
    return v;
  };
  for (const double r : values("rotation_mean_deg")) CHECK(std::abs(r) < 0.2);
  for (const double k : values("scale_mean_pct")) CHECK(std::abs(k) < 0.2);
  // A missing topic is an error naming it and the log's topics.
  CHECK(test::run(test::tool("dvl_priors") + " --trajectories " + mcap.string() +
                      " --ref-topic /nav/odom --out " + (dir.path / "x.toml").string(),
                  &log) != 0);
  CHECK_THAT(log, Contains("/nav/odom") && Contains("/odom"));
  CHECK_FALSE(std::filesystem::exists(dir.path / "x.toml"));
}
