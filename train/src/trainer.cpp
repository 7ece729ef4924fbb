#include "dvlinit/train/trainer.hpp"

#include <malloc.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <fstream>
#include <numeric>
#include <random>
#include <set>
#include <sstream>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/cli_config.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/progress.hpp"
#include "dvlinit/core/seed.hpp"
#include "dvlinit/core/tool.hpp"
#include "dvlinit/models/import.hpp"
#include "dvlinit/pipeline/metrics.hpp"
#include "dvlinit/train/fused_adam.hpp"

namespace dvlinit::train {

namespace {

/// Keeps freed memory in the process between training steps. With glibc's defaults every
/// step's large temporaries (activations, gradients, the optimizer's buffers: 0.1-3 MB each)
/// are mmapped and unmapped, or trimmed off the heap, so each step page-faults its memory
/// back in from the kernel, zero-filled: measured 40 % of a ResAlignNet step at batch 256.
/// Serving them from the heap and never trimming it: 1270 -> 1980 samples/s (1 thread).
void keep_freed_memory() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum; larger blocks (the packs) still mmap
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
}

constexpr const char* kCheckpoint = "checkpoint.pt";
constexpr const char* kBest = "best.pt";
constexpr const char* kMetrics = "metrics.csv";

std::uint64_t epoch_seed(int seed, int epoch) {
  // seed * gamma + epoch + 1 before the finalizer (splitmix64 adds gamma itself).
  return splitmix64(static_cast<std::uint64_t>(seed) * kSplitMixGamma + static_cast<std::uint64_t>(epoch) + 1 -
                    kSplitMixGamma);
}

torch::Tensor string_tensor(const std::string& s) {
  auto t = torch::empty({static_cast<int64_t>(s.size())}, torch::kUInt8);
  std::memcpy(t.data_ptr(), s.data(), s.size());
  return t;
}

std::string tensor_string(const torch::Tensor& t) {
  const auto c = t.contiguous();
  return std::string(static_cast<const char*>(c.data_ptr()), static_cast<std::size_t>(c.numel()));
}

void save_module_atomic(torch::nn::Module& module, const std::filesystem::path& file) {
  torch::serialize::OutputArchive archive;
  module.save(archive);
  PendingFile out(file);
  archive.save_to(out.write_path().string());
  out.commit();
}

void load_module(torch::nn::Module& module, const std::filesystem::path& file) {
  torch::serialize::InputArchive archive;
  archive.load_from(file.string());
  module.load(archive);
}

/// The config fields that must match for a resume (threads and resume may change).
nlohmann::json resume_key(const TrainConfig& c) {
  return {{"data", c.data},
          {"epochs", c.epochs},
          {"batch_size", c.batch_size},
          {"lr", c.lr},
          {"weight_decay", c.weight_decay},
          {"clip_norm", c.clip_norm},
          {"schedule", c.schedule},
          {"step_epochs", c.step_epochs},
          {"step_gamma", c.step_gamma},
          {"lr_min", c.lr_min},
          {"patience", c.patience},
          {"val_trajectories", c.val_trajectories},
          {"seed", c.seed},
          {"normalize", c.normalize},
          {"max_epoch_fraction", c.max_epoch_fraction},
          {"init_from", c.init_from}};
}

std::atomic<int> g_stop_signal{0};

void on_signal(int sig) {
  g_stop_signal.store(sig);
  stop_requested().store(true);
}

}  // namespace

bool TrainConfig::is_valid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (data.empty()) return fail("data: expected a pack file (from dvl_pack)");
  if (out.empty() && resume.empty()) return fail("out: expected a run folder");
  if (!out.empty() && !resume.empty()) {
    // Both name the run folder; two different ones leave it unclear where the run goes.
    auto norm = [](const std::string& p) {
      std::string s = std::filesystem::path(p).lexically_normal().string();
      while (s.size() > 1 && s.back() == '/') s.pop_back();
      return s;
    };
    if (norm(out) != norm(resume))
      return fail("resume: expected the run folder of out (" + out + ") or no out, got " + resume);
  }
  if (epochs < 1) return fail("epochs: expected at least 1");
  if (batch_size < 1) return fail("batch_size: expected at least 1");
  if (!(lr > 0)) return fail("lr: expected a positive learning rate");
  if (!(weight_decay >= 0)) return fail("weight_decay: expected >= 0");
  if (!(clip_norm >= 0)) return fail("clip_norm: expected >= 0 (0 turns clipping off)");
  if (schedule != "cosine" && schedule != "step" && schedule != "constant")
    return fail("schedule: expected cosine, step or constant, got '" + schedule + "'");
  if (step_epochs < 1) return fail("step_epochs: expected at least 1");
  if (!(step_gamma > 0 && step_gamma <= 1)) return fail("step_gamma: expected a factor in (0, 1]");
  if (!(lr_min >= 0 && lr_min <= lr)) return fail("lr_min: expected 0 <= lr_min <= lr");
  if (patience < 1) return fail("patience: expected at least 1");
  if (val_trajectories.empty()) return fail("val_trajectories: expected at least one trajectory");
  if (seed < 0) return fail("seed: expected a non-negative integer");
  if (threads < 0) return fail("threads: expected >= 0 (0: all cores)");
  if (!(max_epoch_fraction > 0 && max_epoch_fraction <= 1)) return fail("max_epoch_fraction: expected (0, 1]");
  return true;
}

void bind_train_config(ConfigBinder& b, TrainConfig& c) {
  b.bind("data", c.data, "pack file (HDF5) from dvl_pack");
  b.bind("out", c.out, "run folder (checkpoint.pt, metrics.csv, best.pt, the exported model)");
  b.bind("epochs", c.epochs, "maximum number of epochs");
  b.bind("batch_size", c.batch_size, "windows per optimizer step");
  b.bind("lr", c.lr, "Adam learning rate at epoch 0");
  b.bind("weight_decay", c.weight_decay, "Adam weight decay (L2)");
  b.bind("clip_norm", c.clip_norm, "gradient clipping: maximum global L2 norm (0: off)");
  b.bind("schedule", c.schedule, "learning-rate schedule: cosine | step | constant");
  b.bind("step_epochs", c.step_epochs, "step schedule: epochs between decays");
  b.bind("step_gamma", c.step_gamma, "step schedule: factor per decay");
  b.bind("lr_min", c.lr_min, "cosine schedule: final learning rate");
  b.bind("patience", c.patience, "early stopping: epochs without validation improvement");
  b.bind("val_trajectories", c.val_trajectories, "trajectories held out for validation (split by trajectory)");
  b.bind("seed", c.seed, "run seed (shuffles, initial weights, dropout)");
  b.bind("threads", c.threads, "intra-op threads (0: all cores)");
  b.bind("normalize", c.normalize, "store per-channel input mean/std from the training split in the model");
  b.bind("resume", c.resume, "resume the run in this folder from its checkpoint (same settings)");
  b.bind("max_epoch_fraction", c.max_epoch_fraction, "fraction of the training windows used per epoch");
  b.bind("init_from", c.init_from,
         "fine-tune: start from this exported model (its architecture and normalisation; BatchNorm "
         "frozen)");
}

TensorSet TensorSet::select(const torch::Tensor& index) const {
  return {inputs.index_select(0, index), euler_deg.index_select(0, index),
          trajectory.index_select(0, index),
          terms.defined() ? terms.index_select(0, index) : torch::Tensor()};
}

TensorSet to_tensors(const PackData& p) {
  const auto n = static_cast<int64_t>(p.n);
  TensorSet s;
  s.inputs = torch::from_blob(const_cast<float*>(p.inputs.data()), {n, 6, p.window}, torch::kFloat32).clone();
  s.euler_deg = torch::from_blob(const_cast<float*>(p.euler_deg.data()), {n, 3}, torch::kFloat32).clone();
  s.trajectory = torch::from_blob(const_cast<std::int32_t*>(p.trajectory.data()), {n}, torch::kInt32).clone();
  s.terms = torch::empty({n, 6}, torch::kFloat32);
  auto t = s.terms.accessor<float, 2>();
  for (int64_t i = 0; i < n; ++i) {
    noise::Etc etc;
    etc.name = "window";
    for (int a = 0; a < 3; ++a) {
      etc.euler_deg[a] = p.euler_deg[3 * i + a];
      etc.scale_pct[a] = 100.0 * p.scale[3 * i + a];
    }
    for (int a = 0; a < 4; ++a) etc.bias_beam[a] = p.bias_beam[4 * i + a];
    const pipeline::TrueTerms tt = pipeline::true_terms(etc);
    for (int a = 0; a < 3; ++a) {
      t[i][a] = static_cast<float>(tt.k[a]);
      t[i][3 + a] = static_cast<float>(tt.b[a]);
    }
  }
  return s;
}

std::pair<TensorSet, TensorSet> split_by_trajectory(const TensorSet& all, const std::vector<int>& val_ids) {
  auto is_val = torch::zeros({all.size()}, torch::kBool);
  for (int id : val_ids) is_val |= all.trajectory.eq(id);
  const auto val_idx = torch::nonzero(is_val).squeeze(1);
  const auto train_idx = torch::nonzero(is_val.logical_not()).squeeze(1);
  std::string ids;
  for (int id : val_ids) ids += (ids.empty() ? "" : ",") + std::to_string(id);
  if (val_idx.numel() == 0)
    throw ConfigError("val_trajectories: no window of trajectories " + ids + " in the pack");
  if (train_idx.numel() == 0)
    throw ConfigError("val_trajectories: " + ids + " hold every window; nothing is left to train on");
  return {all.select(train_idx), all.select(val_idx)};
}

std::pair<std::vector<double>, std::vector<double>> channel_stats(const torch::Tensor& inputs) {
  const auto x = inputs.to(torch::kFloat64);
  const auto mean = x.mean(std::vector<int64_t>{0, 2});
  const auto sd = x.std(std::vector<int64_t>{0, 2}, /*unbiased=*/true).clamp_min(1e-6).contiguous();
  std::vector<double> m(mean.data_ptr<double>(), mean.data_ptr<double>() + mean.numel());
  std::vector<double> s(sd.data_ptr<double>(), sd.data_ptr<double>() + sd.numel());
  return {m, s};
}

std::atomic<bool>& stop_requested() {
  static std::atomic<bool> flag{false};
  return flag;
}

int stop_signal() { return g_stop_signal.load(); }

void install_stop_handlers() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

double learning_rate(const TrainConfig& c, int epoch) {
  if (c.schedule == "constant") return c.lr;
  if (c.schedule == "step") return c.lr * std::pow(c.step_gamma, epoch / c.step_epochs);
  const double t = static_cast<double>(epoch) / c.epochs;  // epoch 0 at lr, never quite lr_min
  return c.lr_min + 0.5 * (c.lr - c.lr_min) * (1.0 + std::cos(3.14159265358979323846 * t));
}

TrainResult train(Task& task, const TensorSet& train_set, const TensorSet& val_set, const TrainConfig& cfg,
                  const nlohmann::json& metadata) {
  std::string why;
  if (!cfg.is_valid(&why)) throw ConfigError(why);
  torch::set_num_threads(cfg.threads > 0 ? cfg.threads : default_threads());
  keep_freed_memory();
  const std::filesystem::path dir = cfg.resume.empty() ? cfg.out : cfg.resume;
  ensure_writable_dir(dir);
  auto& module = *task.module;
  FusedAdam optimizer(module.parameters(), torch::optim::AdamOptions(cfg.lr).weight_decay(cfg.weight_decay));

  TrainResult result;
  int start_epoch = 0, bad_epochs = 0;
  double best_val = std::numeric_limits<double>::infinity();
  std::string metrics_csv;
  // The architecture (the module's description) is part of the key: the weights of one would
  // load into the other where the shapes agree (prealign, short_conv) and silently mean another model.
  nlohmann::json key_json = resume_key(cfg);
  key_json["model"] = [&] {
    std::ostringstream m;
    module.pretty_print(m);
    return m.str();
  }();
  const std::string key = key_json.dump();
  struct {
    int64_t step = 0;  ///< steps done in the epoch being resumed (0: resume at an epoch boundary)
    double loss_sum = 0.0;
    int64_t seen = 0;
    torch::Tensor generator;  ///< torch's CPU generator (dropout) at that step
  } resume_at;
  // Everything needed to continue after `epochs_done` epochs plus `step` steps of the next.
  auto save_checkpoint = [&](int epochs_done, int64_t step, double loss_sum, int64_t seen) {
    torch::serialize::OutputArchive archive, model_archive, opt_archive;
    module.save(model_archive);
    optimizer.save(opt_archive);
    archive.write("model", model_archive);
    archive.write("optimizer", opt_archive);
    archive.write("epoch", torch::tensor(static_cast<int64_t>(epochs_done)));
    archive.write("step", torch::tensor(step));
    archive.write("loss_sum", torch::tensor(loss_sum, torch::kFloat64));
    archive.write("seen", torch::tensor(seen));
    {
      auto gen = at::detail::getDefaultCPUGenerator();
      std::lock_guard<std::mutex> lock(gen.mutex());
      archive.write("generator", gen.get_state());
    }
    archive.write("best_val", torch::tensor(best_val, torch::kFloat64));
    archive.write("best_epoch", torch::tensor(static_cast<int64_t>(result.best_epoch)));
    archive.write("bad_epochs", torch::tensor(static_cast<int64_t>(bad_epochs)));
    archive.write("metrics_csv", string_tensor(metrics_csv));
    archive.write("config", string_tensor(key));
    PendingFile checkpoint(dir / kCheckpoint);
    archive.save_to(checkpoint.write_path().string());
    checkpoint.commit();
  };
  if (!cfg.resume.empty()) {
    const auto ck = dir / kCheckpoint;
    if (!std::filesystem::exists(ck))
      throw std::runtime_error(ck.string() + ": expected a checkpoint to resume from, none exists");
    torch::serialize::InputArchive archive;
    archive.load_from(ck.string());
    // A fresh tensor per key: read() into a defined tensor keeps its dtype.
    auto read = [&](const char* name) {
      torch::Tensor t;
      archive.read(name, t);
      return t;
    };
    const auto saved = nlohmann::json::parse(tensor_string(read("config")));
    std::string diff;
    for (const auto& [k, v] : key_json.items())
      // Checkpoints written before the model was part of the key resume as before.
      // Keys newer than the checkpoint (the model, init_from) pass when they hold what older runs
      // had.
      if (!saved.contains(k) && (k == "model" || (k == "init_from" && v == "")))
        continue;
      else if (saved.value(k, nlohmann::json()) != v)
        diff += " " + k + " (checkpoint " + saved[k].dump() + ", now " + v.dump() + ")";
    if (!diff.empty())
      throw ConfigError(ck.string() + ": resume needs the settings of the interrupted run; differs:" + diff);
    torch::serialize::InputArchive model_archive, opt_archive;
    archive.read("model", model_archive);
    archive.read("optimizer", opt_archive);
    module.load(model_archive);
    optimizer.load(opt_archive);
    start_epoch = static_cast<int>(read("epoch").item<int64_t>());
    best_val = read("best_val").item<double>();
    result.best_epoch = static_cast<int>(read("best_epoch").item<int64_t>());
    bad_epochs = static_cast<int>(read("bad_epochs").item<int64_t>());
    metrics_csv = tensor_string(read("metrics_csv"));
    torch::Tensor step;
    if (archive.try_read("step", step) && step.item<int64_t>() > 0) {
      // Saved by SIGINT/SIGTERM inside an epoch: continue at that step.
      resume_at = {step.item<int64_t>(), read("loss_sum").item<double>(), read("seen").item<int64_t>(),
                   read("generator")};
    }
    spdlog::info("resumed {} at epoch {}{} (best validation loss {:.6g} at epoch {})", dir.string(), start_epoch + 1,
                 resume_at.step ? fmt::format(", step {}", resume_at.step + 1) : "", best_val, result.best_epoch);
    if (bad_epochs >= cfg.patience) result.stopped_early = true;
  }

  const int64_t n_train = train_set.size();
  const int64_t per_epoch = std::max<int64_t>(1, static_cast<int64_t>(std::llround(cfg.max_epoch_fraction * n_train)));
  const int64_t steps = (per_epoch + cfg.batch_size - 1) / cfg.batch_size;
  std::vector<std::string> val_names;
  for (int epoch = start_epoch; epoch < cfg.epochs && !result.stopped_early; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    const double lr = learning_rate(cfg, epoch);
    for (auto& group : optimizer.param_groups())
      static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    // Shuffle and dropout seeded from (seed, epoch): a resumed run repeats them exactly.
    std::vector<int64_t> order(static_cast<std::size_t>(n_train));
    std::iota(order.begin(), order.end(), 0);
    std::mt19937_64 rng(epoch_seed(cfg.seed, epoch));
    std::shuffle(order.begin(), order.end(), rng);
    torch::manual_seed(epoch_seed(cfg.seed, epoch) & 0x7FFFFFFFFFFFull);
    const auto perm = torch::from_blob(order.data(), {per_epoch}, torch::kLong).clone();

    module.train();
    if (task.freeze_batchnorm) models::freeze_batchnorm(module);
    double loss_sum = 0.0;
    int64_t seen = 0, first_step = 0, seen_before = 0;
    if (resume_at.step > 0) {
      first_step = resume_at.step;
      loss_sum = resume_at.loss_sum;
      seen = seen_before = resume_at.seen;
      auto gen = at::detail::getDefaultCPUGenerator();
      std::lock_guard<std::mutex> lock(gen.mutex());
      gen.set_state(resume_at.generator);
      resume_at.step = 0;
    }
    Progress bar("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(cfg.epochs), static_cast<std::size_t>(per_epoch), "samples");
    if (seen > 0) bar.tick(static_cast<std::size_t>(seen));
    int64_t s = first_step;
    for (; s < steps; ++s) {
      if (stop_requested().load()) break;
      const int64_t b0 = s * cfg.batch_size, b1 = std::min(per_epoch, b0 + cfg.batch_size);
      const TensorSet batch = train_set.select(perm.slice(0, b0, b1));
      const auto out = task.forward(batch.inputs);
      const auto loss = task.loss(out, batch);
      const double lv = loss.item<double>();
      if (!std::isfinite(lv))
        throw std::runtime_error("training diverged: the loss is " + std::to_string(lv) + " at epoch " +
                                 std::to_string(epoch + 1) + ", step " + std::to_string(s + 1) +
                                 "; lower --lr or check the pack file " + cfg.data);
      drop_gradients(optimizer);
      loss.backward();
      if (cfg.clip_norm > 0) torch::nn::utils::clip_grad_norm_(module.parameters(), cfg.clip_norm);
      optimizer.step();
      loss_sum += lv * (b1 - b0);
      seen += b1 - b0;
      char extra[64];
      std::snprintf(extra, sizeof extra, "loss %.4g", loss_sum / seen);
      bar.tick(static_cast<std::size_t>(b1 - b0), extra);
    }
    if (stop_requested().load() && s < steps) {
      // Stopped between two steps: save where, so that --resume continues at
      // this step exactly as the uninterrupted run would have.
      save_checkpoint(epoch, s, loss_sum, seen);
      result.interrupted = true;
      result.epochs_run = epoch;
      spdlog::warn("interrupted at epoch {}, step {} of {}; checkpoint saved in {}; continue with --resume {}",
                   epoch + 1, s + 1, steps, dir.string(), dir.string());
      break;
    }
    bar.finish();
    const double train_secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    // Validation in eval mode, in batches.
    module.eval();
    torch::NoGradGuard no_grad;
    double val_sum = 0.0;
    std::vector<double> extra_sum;
    for (int64_t b0 = 0; b0 < val_set.size(); b0 += 1024) {
      const int64_t b1 = std::min(val_set.size(), b0 + 1024);
      const auto idx = torch::arange(b0, b1, torch::kLong);
      const TensorSet batch = val_set.select(idx);
      const auto out = task.forward(batch.inputs);
      val_sum += task.loss(out, batch).item<double>() * (b1 - b0);
      if (task.val_metrics) {
        const auto m = task.val_metrics(out, batch);
        if (extra_sum.empty()) {
          extra_sum.assign(m.size(), 0.0);
          val_names.clear();
          for (const auto& [name, _] : m) val_names.push_back(name);
        }
        for (std::size_t i = 0; i < m.size(); ++i) extra_sum[i] += m[i].second * (b1 - b0);
      }
    }
    const double val_loss = val_sum / val_set.size();
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (metrics_csv.empty()) {
      metrics_csv = "epoch,lr,train_loss,val_loss";
      for (const auto& n : val_names) metrics_csv += "," + n;
      metrics_csv += ",seconds,train_samples_per_s\n";
    }
    std::ostringstream row;
    row.precision(8);
    row << epoch + 1 << ',' << lr << ',' << loss_sum / std::max<int64_t>(seen, 1) << ',' << val_loss;
    for (double v : extra_sum) row << ',' << v / val_set.size();
    row << ',' << secs << ',' << (seen - seen_before) / train_secs << '\n';
    metrics_csv += row.str();
    std::string extra_log;
    for (std::size_t i = 0; i < extra_sum.size(); ++i)
      extra_log += fmt::format(" {} {:.4g}", val_names[i], extra_sum[i] / val_set.size());
    spdlog::info("epoch {}/{}: lr {:.3g}, train loss {:.5g}, validation loss {:.5g}{} ({:.1f} s, {:.0f} training samples/s)",
                 epoch + 1, cfg.epochs, lr, loss_sum / std::max<int64_t>(seen, 1), val_loss, extra_log, secs,
                 (seen - seen_before) / train_secs);
    if (!std::isfinite(val_loss))
      throw std::runtime_error("validation loss is not finite at epoch " + std::to_string(epoch + 1));
    if (val_loss < best_val) {
      best_val = val_loss;
      result.best_epoch = epoch + 1;
      bad_epochs = 0;
      save_module_atomic(module, dir / kBest);
    } else if (++bad_epochs >= cfg.patience) {
      result.stopped_early = true;
      spdlog::info("early stop: no validation improvement for {} epochs (best {:.5g} at epoch {})", cfg.patience,
                   best_val, result.best_epoch);
    }
    save_checkpoint(epoch + 1, 0, 0.0, 0);
    write_text_atomic(dir / kMetrics, metrics_csv);
    result.epochs_run = epoch + 1;
  }
  result.best_val_loss = best_val;
  if (result.interrupted) return result;
  if (result.best_epoch < 0) throw std::runtime_error("no epoch finished; nothing to export");
  load_module(module, dir / kBest);
  module.eval();
  nlohmann::json meta = metadata;
  if (task.finalize) {
    torch::NoGradGuard no_grad;
    meta["calibration"] = task.finalize(val_set);
  }
  meta["training"]["best_epoch"] = result.best_epoch;
  meta["training"]["best_val_loss"] = best_val;
  meta["training"]["config"] = resume_key(cfg);
  result.model_file = dir / (task.kind + ".pt");
  task.export_model(meta, result.model_file);
  spdlog::info("exported the best model (epoch {}, validation loss {:.5g}) to {}", result.best_epoch, best_val,
               result.model_file.string());
  return result;
}

}  // namespace dvlinit::train
