#include "dvlinit/train/tasks.hpp"

#include <spdlog/spdlog.h>

#include <functional>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/models/dcnet.hpp"
#include "dvlinit/models/export.hpp"
#include "dvlinit/models/import.hpp"
#include "dvlinit/models/metadata.hpp"
#include "dvlinit/models/resalignnet.hpp"
#include "dvlinit/train/distributed.hpp"
#include "dvlinit/train/trainer.hpp"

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
  // Before the pack: an empty data names no file.
  if (const Validity bad = cfg.check()) throw ConfigError(bad->message());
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
  spdlog::info(
      "pack {}: {} windows of {} samples at {:.4f} Hz; {} for training, {} for validation "
      "(trajectories {})",
      cfg.data, p.pack.n, p.pack.window, p.pack.rate_hz, p.train_set.size(), p.val_set.size(),
      nlohmann::json(cfg.val_trajectories).dump());
  p.metadata["rate_hz"] = p.pack.rate_hz;
  p.metadata["training_data"] = {{"pack", cfg.data},
                                 {"source", p.pack.source},
                                 {"seed", p.pack.seed},
                                 {"windows", p.pack.n},
                                 {"train_windows", p.train_set.size()},
                                 {"val_windows", p.val_set.size()},
                                 {"val_trajectories", cfg.val_trajectories}};
  torch::manual_seed(static_cast<uint64_t>(cfg.seed));  // the initial weights
  return p;
}

/// The model to fine-tune (cfg.init_from), checked against the pack: kind, window and rate.
models::LoadedModel model_to_fine_tune(const TrainConfig& cfg, const char* kind,
                                       const Prepared& p) {
  models::LoadedModel m = models::load_torchscript(cfg.init_from, kind, p.pack.window);
  const double rate = m.metadata.value("rate_hz", 0.0);
  if (std::abs(rate - p.pack.rate_hz) > 0.01 * p.pack.rate_hz)
    throw ConfigError("init_from: " + cfg.init_from + " was trained at " + std::to_string(rate) +
                      " Hz, the pack " + cfg.data + " is at " + std::to_string(p.pack.rate_hz) +
                      " Hz");
  spdlog::info(
      "fine-tuning {} (sha256 {}): its architecture and input normalisation are kept; the arch.* "
      "settings of this run are not used",
      cfg.init_from, m.sha256);
  return m;
}

}  // namespace

namespace {

/// Outputs of a module over a whole set, in batches, in eval mode.
torch::Tensor outputs_of(Task& task, const TensorSet& set) {
  std::vector<torch::Tensor> parts;
  for (int64_t b0 = 0; b0 < set.size(); b0 += 1024) {
    const int64_t b1 = std::min(set.size(), b0 + 1024);
    parts.push_back(task.forward(set.inputs.slice(0, b0, b1)));
  }
  return torch::cat(parts, 0);
}

/// Per output: the fraction of errors within 2 sigma, for the validation log.
std::vector<double> coverage_2sigma(const torch::Tensor& out, const torch::Tensor& y) {
  const int64_t n = y.size(1);
  const auto z = ((out.slice(1, 0, n) - y).abs() <= 2.0 * torch::exp(out.slice(1, n, 2 * n)))
                     .to(torch::kFloat64);
  const auto c = z.mean(0).contiguous();
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + n);
}

/// The finalize step of a head with uncertainty: sigma_scale fitted on the validation set
/// (models::sigma_calibration) and written into the module's buffer.
std::function<nlohmann::json(const TensorSet&)> sigma_finalizer(Task& task,
                                                                torch::Tensor sigma_scale,
                                                                torch::Tensor TensorSet::*target,
                                                                int64_t n) {
  return [&task, sigma_scale, target, n](const TensorSet& val) mutable {
    const auto out = outputs_of(task, val);
    const auto y = (val.*target).slice(1, 0, n);
    const auto before = coverage_2sigma(out, y);
    const auto scale = models::sigma_calibration(out, y).to(torch::kFloat32);
    sigma_scale.copy_(scale);
    auto scaled = out.clone();
    scaled.slice(1, n, 2 * n) += torch::log(scale).view({1, -1});
    const auto after = coverage_2sigma(scaled, y);
    const auto sc = scale.to(torch::kFloat64).contiguous();
    nlohmann::json j{
        {"sigma_scale", std::vector<double>(sc.data_ptr<double>(), sc.data_ptr<double>() + n)},
        {"val_windows", val.size()},
        {"val_coverage_2sigma_before", before},
        {"val_coverage_2sigma_after", after}};
    spdlog::info("sigma calibration on {} validation windows: {}", val.size(), j.dump());
    return j;
  };
}

}  // namespace

namespace {

TrainResult resalign_training(const TrainConfig& cfg, const ArchConfig& arch, Distributed* dist) {
  // With prealign the normalisation describes what the stem sees: the pre-aligned windows.
  std::function<torch::Tensor(const torch::Tensor&)> seen;
  if (arch.prealign)
    seen = [](const torch::Tensor& x) {
      auto m = models::prealign_module();
      return models::prealign_inputs(m, x).first;
    };
  Prepared p = prepare(cfg, kPackResAlign, seen);
  models::ResAlignNet net =
      cfg.init_from.empty()
          ? models::ResAlignNet(models::ResAlignNetOptions(p.pack.window)
                                    .base_channels(arch.base_channels)
                                    .prealign(arch.prealign)
                                    .uncertainty(arch.uncertainty)
                                    .input_mean(p.mean)
                                    .input_std(p.sd))
          : models::import_resalignnet(model_to_fine_tune(cfg, models::kKindResAlignNet, p),
                                       cfg.init_from);
  if (!cfg.init_from.empty()) p.metadata["fine_tuned_from"] = cfg.init_from;
  spdlog::info("ResAlignNet: {} parameters", [&] {
    int64_t n = 0;
    for (const auto& t : net->parameters()) n += t.numel();
    return n;
  }());
  Task task;
  task.kind = models::kKindResAlignNet;
  task.module = net.ptr();
  task.freeze_batchnorm = !cfg.init_from.empty();
  task.forward = [net](const torch::Tensor& x) mutable { return net->forward(x); };
  task.loss = [](const torch::Tensor& out, const TensorSet& b) {
    return models::mean_sigma_loss(out, b.euler_deg);
  };
  const bool sigma = net->options.uncertainty();
  task.val_metrics = [sigma](const torch::Tensor& out, const TensorSet& b) {
    const auto mae = (out.slice(1, 0, 3) - b.euler_deg).abs().mean(0);
    std::vector<std::pair<std::string, double>> m{{"mae_roll_deg", mae[0].item<double>()},
                                                  {"mae_pitch_deg", mae[1].item<double>()},
                                                  {"mae_yaw_deg", mae[2].item<double>()}};
    if (sigma) {
      const auto c = coverage_2sigma(out, b.euler_deg);
      const auto s = torch::exp(out.slice(1, 3, 6)).median(0);
      for (int a = 0; a < 3; ++a) {
        const char* name[3] = {"roll", "pitch", "yaw"};
        m.emplace_back(std::string("cover2_") + name[a], c[a]);
        m.emplace_back(std::string("sigma_") + name[a] + "_deg", std::get<0>(s)[a].item<double>());
      }
    }
    return m;
  };
  if (sigma) task.finalize = sigma_finalizer(task, net->sigma_scale, &TensorSet::euler_deg, 3);
  task.export_model = [net](const nlohmann::json& meta, const std::filesystem::path& f) {
    models::export_torchscript(net, meta, f);
  };
  return train(task, p.train_set, p.val_set, cfg, p.metadata, dist);
}

TrainResult dcnet_training(const TrainConfig& cfg, const ArchConfig& arch, Distributed* dist) {
  Prepared p = prepare(cfg, kPackDCNet);
  // Head 1 sees u - v_b_ref: normalise it by its own per-axis spread.
  const auto diff = p.train_set.inputs.slice(1, 3, 6) - p.train_set.inputs.slice(1, 0, 3);
  const auto dsd = diff.to(torch::kFloat64)
                       .std(std::vector<int64_t>{0, 2}, /*unbiased=*/true)
                       .clamp_min(1e-6)
                       .contiguous();
  std::vector<double> diff_std(dsd.data_ptr<double>(), dsd.data_ptr<double>() + 3);
  if (!cfg.normalize) diff_std.assign(3, 1.0);
  if (arch.objective != "terms" && arch.objective != "velocity")
    throw ConfigError("arch.objective: expected terms or velocity, got '" + arch.objective + "'");
  models::DCNet net =
      cfg.init_from.empty()
          ? models::DCNet(models::DCNetOptions(p.pack.window)
                              .dropout(arch.dropout)
                              .k_scale(arch.k_scale)
                              .b_scale(arch.b_scale)
                              .head1_dilation(arch.head1_dilation)
                              .head1_layers(arch.head1_layers)
                              .head2_layers(arch.head2_layers)
                              .uncertainty(arch.uncertainty)
                              .input_mean(p.mean)
                              .input_std(p.sd)
                              .diff_std(diff_std))
          : models::import_dcnet(model_to_fine_tune(cfg, models::kKindDCNet, p), cfg.init_from);
  if (!cfg.init_from.empty()) p.metadata["fine_tuned_from"] = cfg.init_from;
  if (net->options.uncertainty() && arch.objective != "terms")
    throw ConfigError("arch.objective: a DCNet with uncertainty is trained on the terms, got '" +
                      arch.objective + "'");
  Task task;
  task.kind = models::kKindDCNet;
  task.module = net.ptr();
  task.forward = [net](const torch::Tensor& x) mutable { return net->forward(x); };
  const double ks = net->options.k_scale(), bs = net->options.b_scale();
  const auto unit = torch::tensor({ks, ks, ks, bs, bs, bs}, torch::kFloat32);
  if (arch.objective == "terms")
    task.loss = [unit](const torch::Tensor& out, const TensorSet& b) {
      return models::mean_sigma_loss(out, b.terms, unit);
    };
  else
    task.loss = [](const torch::Tensor& out, const TensorSet& b) {
      return models::dcnet_loss(out, b.inputs);
    };
  const bool sigma = net->options.uncertainty();
  task.val_metrics = [sigma](const torch::Tensor& out, const TensorSet& b) {
    // The calibrated-velocity error with the terms and with no correction (k = b = 0), and the
    // terms' own error against the truth (k [%], b [mm/s]).
    const auto terms = out.slice(1, 0, 6);
    const auto none = models::dcnet_loss(torch::zeros_like(terms), b.inputs).item<double>();
    const auto mae = (terms - b.terms).abs().mean(0);
    std::vector<std::pair<std::string, double>> m{
        {"rmse_mps", std::sqrt(models::dcnet_loss(terms, b.inputs).item<double>())},
        {"rmse_uncorrected_mps", std::sqrt(none)}};
    for (int a = 0; a < 3; ++a)
      m.emplace_back("mae_k" + std::string(1, "xyz"[a]) + "_pct", 100 * mae[a].item<double>());
    for (int a = 0; a < 3; ++a)
      m.emplace_back("mae_b" + std::string(1, "xyz"[a]) + "_mmps",
                     1000 * mae[3 + a].item<double>());
    if (sigma) {
      const auto c = coverage_2sigma(out, b.terms);
      for (int a = 0; a < 6; ++a)
        m.emplace_back(std::string("cover2_") + (a < 3 ? "k" : "b") + "xyz"[a % 3], c[a]);
    }
    return m;
  };
  if (sigma) task.finalize = sigma_finalizer(task, net->sigma_scale, &TensorSet::terms, 6);
  task.export_model = [net](const nlohmann::json& meta, const std::filesystem::path& f) {
    models::export_torchscript(net, meta, f);
  };
  return train(task, p.train_set, p.val_set, cfg, p.metadata, dist);
}

}  // namespace

TrainResult run_resalign_training(const TrainConfig& cfg, const ArchConfig& arch,
                                  Distributed* dist) {
  return reporting_failures(dist, [&] { return resalign_training(cfg, arch, dist); });
}

TrainResult run_dcnet_training(const TrainConfig& cfg, const ArchConfig& arch, Distributed* dist) {
  return reporting_failures(dist, [&] { return dcnet_training(cfg, arch, dist); });
}

TrainResult run_training(const TrainConfig& cfg, const ArchConfig& arch, const std::string& kind) {
  // Started by torchrun (or with RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT): data-parallel.
  const auto dist = join_from_environment(cfg.dist);
  return kind == models::kKindResAlignNet ? run_resalign_training(cfg, arch, dist.get())
                                          : run_dcnet_training(cfg, arch, dist.get());
}

}  // namespace dvlinit::train
