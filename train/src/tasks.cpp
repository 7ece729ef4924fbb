#include "dvlinit/train/tasks.hpp"

#include <spdlog/spdlog.h>

#include <functional>

#include "dvlinit/core/cli_config.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/models/export.hpp"

namespace dvlinit::train {

namespace {

struct Prepared {
  PackData pack;
  TensorSet train_set, val_set;
  std::vector<double> mean, sd;
  nlohmann::json metadata;
};

/// Reads and splits the pack; the normalisation statistics are those of `seen(inputs)`, what the
/// network's first layer sees (the identity when `seen` is empty).
Prepared prepare(const TrainConfig& cfg, const std::string& pack_kind,
                 const std::function<torch::Tensor(const torch::Tensor&)>& seen = {}) {
  std::string why;
  if (!cfg.is_valid(&why)) throw ConfigError(why);  // before the pack: an empty data names no file
  Prepared p;
  p.pack = read_pack(cfg.data, PackExpect{pack_kind, 0});
  auto [tr, va] = split_by_trajectory(to_tensors(p.pack), cfg.val_trajectories);
  p.train_set = std::move(tr);
  p.val_set = std::move(va);
  if (cfg.normalize) {
    torch::NoGradGuard no_grad;
    std::tie(p.mean, p.sd) = channel_stats(seen ? seen(p.train_set.inputs) : p.train_set.inputs);
  } else {
    p.mean.assign(6, 0.0);
    p.sd.assign(6, 1.0);
  }
  spdlog::info("pack {}: {} windows of {} samples at {:.4f} Hz; {} for training, {} for validation (trajectories {})",
               cfg.data, p.pack.n, p.pack.window, p.pack.rate_hz, p.train_set.size(), p.val_set.size(),
               nlohmann::json(cfg.val_trajectories).dump());
  p.metadata["rate_hz"] = p.pack.rate_hz;
  p.metadata["training_data"] = {{"pack", cfg.data},     {"source", p.pack.source}, {"seed", p.pack.seed},
                                 {"windows", p.pack.n}, {"train_windows", p.train_set.size()},
                                 {"val_windows", p.val_set.size()}, {"val_trajectories", cfg.val_trajectories}};
  torch::manual_seed(static_cast<uint64_t>(cfg.seed));  // the initial weights
  return p;
}

}  // namespace

void bind_arch_config(ConfigBinder& b, ArchConfig& a, const std::string& kind) {
  if (kind == "resalignnet") {
    b.bind("arch.base_channels", a.base_channels, "ResAlignNet: channels of the stem and first stage");
    b.bind("arch.prealign", a.prealign,
           "ResAlignNet: rotate the DVL by the window's mean-direction rotation first; the network gives the rest");
  } else {
    b.bind("arch.dropout", a.dropout, "DCNet: dropout after each hidden FC layer");
    b.bind("arch.k_scale", a.k_scale, "DCNet: factor on the raw scale outputs");
    b.bind("arch.b_scale", a.b_scale, "DCNet: factor on the raw bias outputs [m/s]");
  }
}

TrainResult run_resalign_training(const TrainConfig& cfg, const ArchConfig& arch) {
  // With prealign the normalisation describes what the stem sees: the pre-aligned windows.
  std::function<torch::Tensor(const torch::Tensor&)> seen;
  if (arch.prealign) seen = [](const torch::Tensor& x) {
    auto m = models::prealign_module();
    return models::prealign_inputs(m, x).first;
  };
  Prepared p = prepare(cfg, "resalign", seen);
  models::ResAlignNet net(models::ResAlignNetOptions(p.pack.window)
                              .base_channels(arch.base_channels)
                              .prealign(arch.prealign)
                              .input_mean(p.mean)
                              .input_std(p.sd));
  spdlog::info("ResAlignNet: {} parameters", [&] {
    int64_t n = 0;
    for (const auto& t : net->parameters()) n += t.numel();
    return n;
  }());
  Task task;
  task.kind = "resalignnet";
  task.module = net.ptr();
  task.forward = [net](const torch::Tensor& x) mutable { return net->forward(x); };
  task.loss = [](const torch::Tensor& out, const TensorSet& b) { return torch::mse_loss(out, b.euler_deg); };
  task.val_metrics = [](const torch::Tensor& out, const TensorSet& b) {
    const auto mae = (out - b.euler_deg).abs().mean(0);
    return std::vector<std::pair<std::string, double>>{{"mae_roll_deg", mae[0].item<double>()},
                                                       {"mae_pitch_deg", mae[1].item<double>()},
                                                       {"mae_yaw_deg", mae[2].item<double>()}};
  };
  task.export_model = [net](const nlohmann::json& meta, const std::filesystem::path& f) {
    models::export_torchscript(net, meta, f);
  };
  return train(task, p.train_set, p.val_set, cfg, p.metadata);
}

TrainResult run_dcnet_training(const TrainConfig& cfg, const ArchConfig& arch) {
  Prepared p = prepare(cfg, "dcnet");
  // Head 1 sees u - v_b_ref: normalise it by its own per-axis spread.
  const auto diff = p.train_set.inputs.slice(1, 3, 6) - p.train_set.inputs.slice(1, 0, 3);
  const auto dsd = diff.to(torch::kFloat64).std(std::vector<int64_t>{0, 2}, /*unbiased=*/true).clamp_min(1e-6).contiguous();
  std::vector<double> diff_std(dsd.data_ptr<double>(), dsd.data_ptr<double>() + 3);
  if (!cfg.normalize) diff_std.assign(3, 1.0);
  models::DCNet net(models::DCNetOptions(p.pack.window)
                        .dropout(arch.dropout)
                        .k_scale(arch.k_scale)
                        .b_scale(arch.b_scale)
                        .input_mean(p.mean)
                        .input_std(p.sd)
                        .diff_std(diff_std));
  Task task;
  task.kind = "dcnet";
  task.module = net.ptr();
  task.forward = [net](const torch::Tensor& x) mutable { return net->forward(x); };
  task.loss = [](const torch::Tensor& out, const TensorSet& b) { return models::dcnet_loss(out, b.inputs); };
  task.val_metrics = [](const torch::Tensor& out, const TensorSet& b) {
    // The loss of no correction (k = b = 0), to read the gain.
    const auto none = models::dcnet_loss(torch::zeros_like(out), b.inputs).item<double>();
    return std::vector<std::pair<std::string, double>>{
        {"rmse_mps", std::sqrt(models::dcnet_loss(out, b.inputs).item<double>())},
        {"rmse_uncorrected_mps", std::sqrt(none)}};
  };
  task.export_model = [net](const nlohmann::json& meta, const std::filesystem::path& f) {
    models::export_torchscript(net, meta, f);
  };
  return train(task, p.train_set, p.val_set, cfg, p.metadata);
}

}  // namespace dvlinit::train
