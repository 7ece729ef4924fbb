#pragma once
// The flags of the tools that estimate on a log's window as dvl_infer does (dvl_watch, dvl_plan):
// the method, the sensor profile, the installation mode, the prior's centre, the networks'
// files and the threads, bound once here, and the estimator's options from them (the shipped
// networks where --resalign, --dcnet are not given).
#include <string>

#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/core/data_dir.hpp"
#include "dvlinit/core/protocol.hpp"
#include "dvlinit/core/threads.hpp"
#include "dvlinit/pipeline/initialize.hpp"
#include "dvlinit/pipeline/log_estimator.hpp"

namespace dvlinit {

/// The shipped networks (models/pretrained) where the method uses networks and --resalign,
/// --dcnet are not given (shipped_path's ConfigError naming the flag where they are missing).
inline void resolve_networks(const ConfigBinder& cfg, const std::string& method,
                             std::string& resalign, std::string& dcnet) {
  if (!pipeline::uses_networks(method)) return;
  const std::string models = kPretrainedModels;
  if (!cfg.given("resalign"))
    resalign = shipped_path(models + "/resalignnet.pt", "--resalign").string();
  if (!cfg.given("dcnet")) dcnet = shipped_path(models + "/dcnet.pt", "--dcnet").string();
}

struct EstimatorFlags {
  std::string method = "full",
              resalign = shipped_default(std::string(kPretrainedModels) + "/resalignnet.pt"),
              dcnet = shipped_default(std::string(kPretrainedModels) + "/dcnet.pt"),
              install = "auto", sensor, mounting = "auto";
  int threads = default_threads();

  void bind(ConfigBinder& cfg) {
    cfg.bind("method", method,
             "full (default; the installation posterior with ResAlignNet fused in) | physics | "
             "resalign | baseline, as dvl_infer");
    cfg.bind("install", install, "installation terms: auto (default), none or an install.json");
    cfg.bind("sensor", sensor, "sensor profile (default: the one the log names, else generic)");
    cfg.bind("mounting", mounting, "the prior's centre: auto (what the log states) or profile");
    cfg.bind("resalign", resalign, "ResAlignNet TorchScript file");
    cfg.bind("dcnet", dcnet, "DCNet TorchScript file");
    cfg.bind("threads", threads, "intra-op threads (default: all cores)");
  }

  /// The checked method, the threads set, and the estimator's options (ConfigError naming the
  /// flag).
  pipeline::LogEstimatorOptions options(const ConfigBinder& cfg) {
    method = pipeline::window_method(method, "--method");
    if (threads < 1) throw ConfigError("--threads: expected at least 1");
    pipeline::set_torch_threads(threads);
    resolve_networks(cfg, method, resalign, dcnet);
    pipeline::LogEstimatorOptions e;
    e.method = method, e.sensor = sensor, e.resalign = resalign, e.dcnet = dcnet;
    e.install = install, e.mounting = mounting;
    return e;
  }
};

}  // namespace dvlinit
