/// Fuzz target: the ETC table loader (noise::parse_etc_table) and the TOML
/// config binder of the tools (ConfigBinder) with the keys of a packing and a
/// training config (configs/pack_*.toml, configs/train_*.toml).
///
/// Input: TOML text. It is loaded as an ETC table; a table that loads must be
/// valid and round-trip through format_etc_table. The same text is then written
/// to a scratch file and given as --config to a CLI11 app with those keys bound
/// (every type the binder supports, nested [etc_ranges] and [arch] tables), then
/// the trajectory list is parsed and the ranges checked as dvl_pack does.
///
/// Contract: every failure is a ConfigError naming the file (or the key of the
/// trajectory list); nothing else escapes.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/noise/etc.hpp"
#include "fuzz_common.hpp"

using namespace dvlinit;

namespace {

void check_table(const std::vector<noise::Etc>& etcs) {
  if (etcs.empty()) fuzz::finding("parse_etc_table accepted an empty table");
  for (const auto& e : etcs) {
    std::string why;
    if (!e.is_valid(&why)) fuzz::finding("parse_etc_table accepted an invalid ETC: " + why);
  }
  const std::string again = noise::format_etc_table(etcs);
  std::vector<noise::Etc> back;
  try {
    back = noise::parse_etc_table(again, "fuzz/round_trip.toml");
  } catch (const ConfigError& e) {
    fuzz::finding(std::string("format_etc_table wrote a table that does not load: ") + e.what());
  }
  if (back.size() != etcs.size()) fuzz::finding("ETC round trip changed the number of entries");
  for (std::size_t i = 0; i < etcs.size(); ++i) {
    const auto &a = etcs[i], &b = back[i];
    if (a.name != b.name || a.euler_deg != b.euler_deg || a.scale_pct != b.scale_pct ||
        a.bias_beam != b.bias_beam || a.dvl_std != b.dvl_std || a.gnss_std != b.gnss_std)
      fuzz::finding("ETC round trip changed entry " + std::to_string(i + 1));
  }
}

/// The keys of the packing and training configs, with their types.
struct ToolConfig {
  // dvl_pack
  std::vector<std::string> data;
  std::string trajectories = "1,3,4,5,6", kind = "resalign", base = "dvl", install, exclude_etcs,
              align_model;
  double window_s = 25.0, stride_s = 1.0, align_perturb_deg = 0.5;
  int draws_per_trajectory = 40, seed = 1;
  bool debias_recorded_dvl = false;
  std::vector<int> forbid_ids{2, 7, 8, 9, 10};
  noise::EtcRanges ranges;
  // train_resalign / train_dcnet
  std::string out, schedule = "cosine", resume;
  int epochs = 30, batch_size = 64, step_epochs = 10, patience = 8, threads = 0;
  double lr = 1e-3, weight_decay = 1e-4, clip_norm = 5.0, step_gamma = 0.3, lr_min = 1e-5,
         max_epoch_fraction = 1.0;
  std::vector<int> val_trajectories{6};
  bool normalize = true;
  int arch_base_channels = 64;
  double arch_dropout = 0.1, arch_k_scale = 0.01, arch_b_scale = 0.01;

  void bind(ConfigBinder& b) {
    b.bind("data", data, "");
    b.bind("trajectories", trajectories, "");
    b.bind("kind", kind, "");
    b.bind("base", base, "");
    b.bind("install", install, "");
    b.bind("exclude_etcs", exclude_etcs, "");
    b.bind("align_model", align_model, "");
    b.bind("window_s", window_s, "");
    b.bind("stride_s", stride_s, "");
    b.bind("align_perturb_deg", align_perturb_deg, "");
    b.bind("draws_per_trajectory", draws_per_trajectory, "");
    b.bind("seed", seed, "");
    b.bind("debias_recorded_dvl", debias_recorded_dvl, "");
    b.bind("forbid_ids", forbid_ids, "");
    bind_etc_ranges(b, ranges);
    b.bind("out", out, "");
    b.bind("schedule", schedule, "");
    b.bind("resume", resume, "");
    b.bind("epochs", epochs, "");
    b.bind("batch_size", batch_size, "");
    b.bind("step_epochs", step_epochs, "");
    b.bind("patience", patience, "");
    b.bind("threads", threads, "");
    b.bind("lr", lr, "");
    b.bind("weight_decay", weight_decay, "");
    b.bind("clip_norm", clip_norm, "");
    b.bind("step_gamma", step_gamma, "");
    b.bind("lr_min", lr_min, "");
    b.bind("max_epoch_fraction", max_epoch_fraction, "");
    b.bind("val_trajectories", val_trajectories, "");
    b.bind("normalize", normalize, "");
    b.bind("arch.base_channels", arch_base_channels, "");
    b.bind("arch.dropout", arch_dropout, "");
    b.bind("arch.k_scale", arch_k_scale, "");
    b.bind("arch.b_scale", arch_b_scale, "");
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string name = "fuzz/etc.toml";
  try {
    check_table(noise::parse_etc_table(text, name));
  } catch (const ConfigError& e) {
    fuzz::expect_clear(e, name);
  }

  const std::string file = (fuzz::scratch_dir("etc") / "config.toml").string();
  fuzz::write_bytes(file, text.data(), text.size());
  CLI::App app{"fuzz_etc"};
  ConfigBinder binder(app);
  ToolConfig cfg;
  cfg.bind(binder);
  const char* argv[] = {"fuzz_etc", "--config", file.c_str()};
  app.parse(3, argv);
  try {
    binder.apply();
  } catch (const ConfigError& e) {
    fuzz::expect_clear(e, file);
    return 0;
  }
  try {
    (void)parse_id_list(cfg.trajectories, "trajectories");
  } catch (const ConfigError& e) {
    fuzz::expect_clear(e, "trajectories");
  }
  if (const Validity bad = cfg.ranges.check())
    if (bad->key.rfind("etc_ranges.", 0) != 0)
      fuzz::finding("EtcRanges::check named a key outside etc_ranges: " + bad->key);
  (void)binder.resolved().dump();
  return 0;
}
