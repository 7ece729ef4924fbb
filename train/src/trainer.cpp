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
#include <optional>
#include <random>
#include <set>
#include <sstream>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/progress.hpp"
#include "dvlinit/core/seed.hpp"
#include "dvlinit/models/import.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/train/distributed.hpp"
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

/// The columns after the validation figures; world_size and allreduce_share were appended.
constexpr const char* kTailColumns = ",seconds,train_samples_per_s";
constexpr const char* kNewColumns = ",world_size,allreduce_share";

/// metrics.csv of a run resumed from a checkpoint older than the new columns: the columns
/// appended, its rows (one process) filled with world_size 1 and allreduce_share 0.
std::string upgrade_metrics(const std::string& csv) {
  const auto eol = csv.find('\n');
  if (csv.empty() || csv.substr(0, eol).find(kNewColumns) != std::string::npos) return csv;
  std::istringstream in(csv);
  std::string line, out;
  for (bool header = true; std::getline(in, line); header = false)
    out += line + (header ? kNewColumns : ",1,0") + "\n";
  return out;
}

/// The resume key: the settings, the architecture (the weights of one model would load into
/// another where the shapes agree, prealign or short_conv, and silently mean another model),
/// the world size (it sets the global batch) and the intra-op thread count in use (it sets the
/// order of the floating-point sums, so another count would not resume bit for bit).
nlohmann::json run_key(const TrainConfig& cfg, torch::nn::Module& module, int world_size) {
  nlohmann::json key = resume_key(cfg);
  std::ostringstream m;
  module.pretty_print(m);
  key["model"] = m.str();
  key["world_size"] = world_size;
  key["threads"] = torch::get_num_threads();
  return key;
}

/// What a checkpoint holds besides the weights and the optimizer.
struct RunState {
  int epochs_done = 0;
  double best_val = std::numeric_limits<double>::infinity();
  int best_epoch = -1;
  int bad_epochs = 0;
  std::string metrics_csv;
  /// Inside an epoch (SIGINT/SIGTERM): the steps done of the next epoch (0: at its start),
  /// their loss sum and windows (all ranks), torch's CPU generator (dropout) at that step.
  int64_t step = 0;
  double loss_sum = 0.0;
  int64_t seen = 0;
  torch::Tensor generator;
};

/// One run: the task, its data and settings, and what every step uses.
struct Run {
  Run(Task& t, const TensorSet& tr, const TensorSet& va, const TrainConfig& c, Distributed& d)
      : task(t),
        train_set(tr),
        val_set(va),
        cfg(c),
        dist(d),
        dir(c.resume.empty() ? c.out : c.resume),
        optimizer(t.module->parameters(),
                  torch::optim::AdamOptions(c.lr).weight_decay(c.weight_decay)),
        key(run_key(c, *t.module, d.size())) {}
  Task& task;
  const TensorSet& train_set;
  const TensorSet& val_set;
  const TrainConfig& cfg;
  Distributed& dist;
  std::filesystem::path dir;
  FusedAdam optimizer;
  nlohmann::json key;                                  ///< what a resume must match
  int64_t per_epoch = 0, global_batch = 0, steps = 0;  ///< windows, windows per step, steps
  std::vector<std::string> val_names;
  int64_t weight_checks = 0;  ///< dist.check_every: checks passed
};

/// One epoch's training pass (windows and loss summed over ranks).
struct EpochStats {
  std::chrono::steady_clock::time_point started;
  double loss_sum = 0.0;
  int64_t seen = 0, seen_before = 0;  ///< windows done after / before this process's part
  int64_t step = 0;                   ///< the step it stopped at (steps when complete)
  double train_secs = 0.0, wait_secs = 0.0;
  bool interrupted = false;
};

/// The validation loss and the task's figures, averaged over the validation windows.
struct Validation {
  double loss = 0.0;
  std::vector<double> extra;
};

/// Writes checkpoint.pt (rank 0 alone): everything needed to continue after st.epochs_done
/// epochs plus st.step steps of the next.
void save_checkpoint(Run& r, const RunState& st) {
  if (!r.dist.is_root()) return;
  torch::serialize::OutputArchive archive, model_archive, opt_archive;
  r.task.module->save(model_archive);
  r.optimizer.save(opt_archive);
  archive.write("model", model_archive);
  archive.write("optimizer", opt_archive);
  archive.write("epoch", torch::tensor(static_cast<int64_t>(st.epochs_done)));
  archive.write("step", torch::tensor(st.step));
  archive.write("loss_sum", torch::tensor(st.loss_sum, torch::kFloat64));
  archive.write("seen", torch::tensor(st.seen));
  {
    auto gen = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(gen.mutex());
    archive.write("generator", gen.get_state());
  }
  archive.write("best_val", torch::tensor(st.best_val, torch::kFloat64));
  archive.write("best_epoch", torch::tensor(static_cast<int64_t>(st.best_epoch)));
  archive.write("bad_epochs", torch::tensor(static_cast<int64_t>(st.bad_epochs)));
  archive.write("metrics_csv", string_tensor(st.metrics_csv));
  archive.write("config", string_tensor(r.key.dump()));
  PendingFile checkpoint(r.dir / kCheckpoint);
  archive.save_to(checkpoint.write_path().string());
  checkpoint.commit();
}

/// The bytes of checkpoint.pt as rank 0 reads them, on every rank.
std::string checkpoint_bytes(Run& r) {
  const auto ck = r.dir / kCheckpoint;
  std::string bytes;
  r.dist.agree([&] {
    if (!r.dist.is_root()) return;
    if (!std::filesystem::exists(ck))
      throw std::runtime_error(ck.string() + ": expected a checkpoint to resume from, none exists");
    std::ifstream in(ck, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (!in.good() && !in.eof()) throw std::runtime_error(ck.string() + ": could not be read");
  });
  return r.dist.broadcast_bytes(std::move(bytes));
}

/// Restores the weights, the optimizer and the run state from checkpoint.pt: every rank from
/// the same bytes (rank 0's file). Throws ConfigError when the settings differ from the run's.
RunState load_checkpoint(Run& r) {
  const auto ck = r.dir / kCheckpoint;
  const std::string bytes = checkpoint_bytes(r);
  torch::serialize::InputArchive archive;
  archive.load_from(bytes.data(), bytes.size());
  // A fresh tensor per key: read() into a defined tensor keeps its dtype.
  auto read = [&](const char* name) {
    torch::Tensor t;
    archive.read(name, t);
    return t;
  };
  const auto saved = nlohmann::json::parse(tensor_string(read("config")));
  std::string diff;
  for (const auto& [k, v] : r.key.items())
    // Keys newer than the checkpoint (the model, threads, init_from, world_size) pass when they
    // hold what older runs had: checkpoints written before them resume as before.
    if (!saved.contains(k) && (k == "model" || k == "threads" || (k == "init_from" && v == "") ||
                               (k == "world_size" && v == 1)))
      continue;
    else if (saved.value(k, nlohmann::json()) != v)
      diff += " " + k + " (checkpoint " + saved[k].dump() + ", now " + v.dump() + ")" +
              (k == "threads"
                   ? ": another thread count sums in another order and would not resume bit for "
                     "bit; pass --threads " +
                         saved[k].dump()
                   : "");
  if (!diff.empty())
    throw ConfigError(ck.string() +
                      ": resume needs the settings of the interrupted run; differs:" + diff);
  torch::serialize::InputArchive model_archive, opt_archive;
  archive.read("model", model_archive);
  archive.read("optimizer", opt_archive);
  r.task.module->load(model_archive);
  r.optimizer.load(opt_archive);
  RunState st;
  st.epochs_done = static_cast<int>(read("epoch").item<int64_t>());
  st.best_val = read("best_val").item<double>();
  st.best_epoch = static_cast<int>(read("best_epoch").item<int64_t>());
  st.bad_epochs = static_cast<int>(read("bad_epochs").item<int64_t>());
  st.metrics_csv = upgrade_metrics(tensor_string(read("metrics_csv")));
  torch::Tensor step;
  if (archive.try_read("step", step) && step.item<int64_t>() > 0) {
    // Saved by SIGINT/SIGTERM inside an epoch: continue at that step.
    st.step = step.item<int64_t>();
    st.loss_sum = read("loss_sum").item<double>();
    st.seen = read("seen").item<int64_t>();
    st.generator = read("generator");
  }
  spdlog::info("resumed {} at epoch {}{} (best validation loss {:.6g} at epoch {})", r.dir.string(),
               st.epochs_done + 1, st.step ? fmt::format(", step {}", st.step + 1) : "",
               st.best_val, st.best_epoch);
  return st;
}

[[noreturn]] void diverged(const Run& r, const std::string& value, int epoch, int64_t s) {
  throw std::runtime_error("training diverged: the loss is " + value + " at epoch " +
                           std::to_string(epoch + 1) + ", step " + std::to_string(s + 1) +
                           "; lower --lr or check the pack file " + r.cfg.data);
}

/// Forward pass and loss of some training windows.
std::pair<torch::Tensor, double> batch_loss(Run& r, const torch::Tensor& index) {
  const TensorSet batch = r.train_set.select(index);
  const auto out = r.task.forward(batch.inputs);
  const auto loss = r.task.loss(out, batch);
  return {loss, loss.item<double>()};
}

void apply_gradients(Run& r) {
  if (r.cfg.clip_norm > 0)
    torch::nn::utils::clip_grad_norm_(r.task.module->parameters(), r.cfg.clip_norm);
  r.optimizer.step();
}

/// One step's loss sum and windows over all ranks, and whether any rank was asked to stop.
struct StepResult {
  double loss_sum = 0.0;
  int64_t seen = 0;
  bool stop = false;
};

/// One optimizer step of a single process on windows [b0, b1) of the epoch's order.
StepResult local_step(Run& r, const torch::Tensor& perm, int epoch, int64_t s) {
  const int64_t b0 = s * r.global_batch, b1 = std::min(r.per_epoch, b0 + r.global_batch);
  const auto [loss, lv] = batch_loss(r, perm.slice(0, b0, b1));
  if (!std::isfinite(lv)) diverged(r, std::to_string(lv), epoch, s);
  drop_gradients(r.optimizer);
  loss.backward();
  apply_gradients(r);
  return {lv * (b1 - b0), b1 - b0, false};
}

/// One data-parallel step: the global batch's windows split into one contiguous part per rank
/// (as even as possible), each rank's gradient weighted by its part, so that the all-reduced
/// sum is the gradient of the global batch's mean loss, as one process with the global batch.
/// The loss, the windows and the stop and divergence flags travel with the gradients.
StepResult distributed_step(Run& r, const torch::Tensor& perm, int epoch, int64_t s,
                            GradientReducer& reducer) {
  const int64_t world = r.dist.size(), rank = r.dist.rank();
  const int64_t g0 = s * r.global_batch, n = std::min(r.per_epoch, g0 + r.global_batch) - g0;
  const int64_t b0 = g0 + rank * (n / world) + std::min(rank, n % world);
  const int64_t b1 = b0 + n / world + (rank < n % world ? 1 : 0);
  torch::manual_seed(step_seed(r.cfg.seed, epoch, s, r.dist.rank()) & 0x7FFFFFFFFFFFull);
  double lv = 0.0;
  drop_gradients(r.optimizer);
  reducer.begin_step(static_cast<double>(b1 - b0) / n);
  if (b1 > b0) {
    auto [loss, value] = batch_loss(r, perm.slice(0, b0, b1));
    lv = value;
    if (std::isfinite(lv)) loss.backward();
  }
  const bool stop = stop_requested().load();
  const auto sums = reducer.finish_step(
      torch::tensor({lv * (b1 - b0), static_cast<double>(b1 - b0), std::isfinite(lv) ? 0.0 : 1.0,
                     stop ? 1.0 : 0.0, static_cast<double>(stop_signal())},
                    torch::kFloat64));
  const double* c = sums.data_ptr<double>();
  if (c[2] > 0)
    diverged(r,
             std::isfinite(lv)
                 ? "not finite on " + std::to_string(static_cast<int>(c[2])) + " other rank(s)"
                 : std::to_string(lv) + " on rank " + std::to_string(rank),
             epoch, s);
  apply_gradients(r);
  const int64_t done = epoch * r.steps + s + 1;
  if (r.cfg.dist.check_every > 0 && done % r.cfg.dist.check_every == 0) {
    if (!r.dist.identical_on_all_ranks(r.task.module->parameters()))
      throw DistributedError("the weights differ across ranks after epoch " +
                             std::to_string(epoch + 1) + ", step " + std::to_string(s + 1));
    ++r.weight_checks;
  }
  // A rank asked to stop stops every rank after this step; the others exit as signalled.
  if (c[3] > 0 && g_stop_signal.load() == 0) g_stop_signal.store(static_cast<int>(c[4] / c[3]));
  return {c[0], static_cast<int64_t>(std::llround(c[1])), c[3] > 0};
}

/// The training pass of one epoch, from st's step when resuming inside it. The shuffle is
/// seeded from (seed, epoch), the same order on every rank; torch's generator (dropout) from
/// (seed, epoch) in a single process, and from (seed, epoch, step, rank) with several.
EpochStats run_epoch(Run& r, int epoch, RunState& st, GradientReducer& reducer) {
  EpochStats e;
  e.started = std::chrono::steady_clock::now();
  const double lr = learning_rate(r.cfg, epoch);
  for (auto& group : r.optimizer.param_groups())
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
  std::vector<int64_t> order(static_cast<std::size_t>(r.train_set.size()));
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(epoch_seed(r.cfg.seed, epoch));
  std::shuffle(order.begin(), order.end(), rng);
  torch::manual_seed(epoch_seed(r.cfg.seed, epoch) & 0x7FFFFFFFFFFFull);
  const auto perm = torch::from_blob(order.data(), {r.per_epoch}, torch::kLong).clone();
  r.task.module->train();
  if (r.task.freeze_batchnorm) models::freeze_batchnorm(*r.task.module);
  int64_t first_step = 0;
  if (st.step > 0) {
    first_step = st.step;
    e.loss_sum = st.loss_sum;
    e.seen = e.seen_before = st.seen;
    if (r.dist.size() == 1) {
      auto gen = at::detail::getDefaultCPUGenerator();
      std::lock_guard<std::mutex> lock(gen.mutex());
      gen.set_state(st.generator);
    }
    st.step = 0;
  }
  std::optional<Progress> bar;
  if (r.dist.is_root()) {
    bar.emplace("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(r.cfg.epochs),
                static_cast<std::size_t>(r.per_epoch), "samples");
    if (e.seen > 0) bar->tick(static_cast<std::size_t>(e.seen));
  }
  bool stop = false;
  int64_t s = first_step;
  for (; s < r.steps; ++s) {
    if (r.dist.size() == 1 ? stop_requested().load() : stop) break;
    const StepResult step = r.dist.size() == 1 ? local_step(r, perm, epoch, s)
                                               : distributed_step(r, perm, epoch, s, reducer);
    e.loss_sum += step.loss_sum;
    e.seen += step.seen;
    stop = step.stop;
    if (bar) {
      char extra[64];
      std::snprintf(extra, sizeof extra, "loss %.4g", e.loss_sum / e.seen);
      bar->tick(static_cast<std::size_t>(step.seen), extra);
    }
  }
  e.step = s;
  e.interrupted = s < r.steps && (r.dist.size() == 1 ? stop_requested().load() : stop);
  if (bar && !e.interrupted) bar->finish();
  e.train_secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - e.started).count();
  e.wait_secs = reducer.take_wait_seconds();
  return e;
}

/// Loss and figures on the validation set in eval mode, in batches of 1024. With several ranks
/// batch k is evaluated by rank k mod N and the sums are all-reduced (then broadcast from rank
/// 0, so that every rank takes the same early-stopping decision); BatchNorm's running
/// statistics are rank 0's, broadcast first, as DDP's default (broadcast_buffers) makes them.
Validation validate(Run& r) {
  r.dist.broadcast(r.task.module->buffers());
  r.task.module->eval();
  torch::NoGradGuard no_grad;
  const int64_t n = r.val_set.size(), world = r.dist.size();
  double val_sum = 0.0;
  std::vector<double> extra_sum;
  auto add_batch = [&](int64_t b0, int64_t b1, double weight) {
    const TensorSet batch = r.val_set.select(torch::arange(b0, b1, torch::kLong));
    const auto out = r.task.forward(batch.inputs);
    val_sum += weight * r.task.loss(out, batch).item<double>() * (b1 - b0);
    if (!r.task.val_metrics) return;
    const auto m = r.task.val_metrics(out, batch);
    if (extra_sum.empty()) {
      extra_sum.assign(m.size(), 0.0);
      r.val_names.clear();
      for (const auto& [name, _] : m) r.val_names.push_back(name);
    }
    for (std::size_t i = 0; i < m.size(); ++i) extra_sum[i] += weight * m[i].second * (b1 - b0);
  };
  for (int64_t b0 = 0, k = 0; b0 < n; b0 += 1024, ++k)
    if (k % world == r.dist.rank()) add_batch(b0, std::min(n, b0 + 1024), 1.0);
  if (world > 1) {
    // A rank without a batch takes the figures' names from one window, weighted 0.
    if (r.task.val_metrics && extra_sum.empty()) add_batch(0, 1, 0.0);
    extra_sum.insert(extra_sum.begin(), val_sum);
    auto sums = torch::tensor(extra_sum, torch::kFloat64);
    r.dist.allreduce_sum(sums);
    r.dist.broadcast({sums});
    extra_sum.assign(sums.data_ptr<double>(), sums.data_ptr<double>() + sums.numel());
    val_sum = extra_sum.front();
    extra_sum.erase(extra_sum.begin());
  }
  Validation v{val_sum / n, {}};
  for (double x : extra_sum) v.extra.push_back(x / n);
  return v;
}

/// Appends the epoch's row to the metrics and logs it.
void record_epoch(Run& r, RunState& st, int epoch, const EpochStats& e, const Validation& v) {
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - e.started).count();
  const double lr = learning_rate(r.cfg, epoch), rate = (e.seen - e.seen_before) / e.train_secs;
  const double train_loss = e.loss_sum / std::max<int64_t>(e.seen, 1);
  if (st.metrics_csv.empty()) {
    st.metrics_csv = "epoch,lr,train_loss,val_loss";
    for (const auto& n : r.val_names) st.metrics_csv += "," + n;
    st.metrics_csv += std::string(kTailColumns) + kNewColumns + "\n";
  }
  std::ostringstream row;
  row.precision(8);
  row << epoch + 1 << ',' << lr << ',' << train_loss << ',' << v.loss;
  for (double x : v.extra) row << ',' << x;
  row << ',' << secs << ',' << rate << ',' << r.dist.size() << ',' << e.wait_secs / e.train_secs
      << '\n';
  st.metrics_csv += row.str();
  std::string extra_log;
  for (std::size_t i = 0; i < v.extra.size(); ++i)
    extra_log += fmt::format(" {} {:.4g}", r.val_names[i], v.extra[i]);
  spdlog::info(
      "epoch {}/{}: lr {:.3g}, train loss {:.5g}, validation loss {:.5g}{} ({:.1f} s, {:.0f} "
      "training samples/s{})",
      epoch + 1, r.cfg.epochs, lr, train_loss, v.loss, extra_log, secs, rate,
      r.dist.size() > 1 ? fmt::format(" over {} ranks, {:.1f} % of it waiting for the all-reduce",
                                      r.dist.size(), 100 * e.wait_secs / e.train_secs)
                        : "");
}

/// Early stopping: keeps the best epoch (best.pt, written by rank 0) and counts the epochs
/// without improvement. True when the patience has run out. Every rank decides on the same
/// (all-reduced, broadcast) validation loss.
bool early_stop(Run& r, RunState& st, int epoch, double val_loss) {
  if (!std::isfinite(val_loss))
    throw std::runtime_error("validation loss is not finite at epoch " + std::to_string(epoch + 1));
  if (val_loss < st.best_val) {
    st.best_val = val_loss;
    st.best_epoch = epoch + 1;
    st.bad_epochs = 0;
    if (r.dist.is_root()) save_module_atomic(*r.task.module, r.dir / kBest);
    return false;
  }
  if (++st.bad_epochs < r.cfg.patience) return false;
  spdlog::info("early stop: no validation improvement for {} epochs (best {:.5g} at epoch {})",
               r.cfg.patience, st.best_val, st.best_epoch);
  return true;
}

/// The best weights (best.pt), finalized (the sigma calibration) and exported as TorchScript
/// with metadata.json (rank 0 alone).
std::filesystem::path export_best(Run& r, const RunState& st, const nlohmann::json& metadata) {
  auto& module = *r.task.module;
  load_module(module, r.dir / kBest);
  module.eval();
  nlohmann::json meta = metadata;
  if (r.task.finalize) {
    torch::NoGradGuard no_grad;
    meta["calibration"] = r.task.finalize(r.val_set);
  }
  meta["training"]["best_epoch"] = st.best_epoch;
  meta["training"]["best_val_loss"] = st.best_val;
  meta["training"]["config"] = resume_key(r.cfg);
  meta["training"]["world_size"] = r.dist.size();
  const auto file = r.dir / (r.task.kind + ".pt");
  r.task.export_model(meta, file);
  spdlog::info("exported the best model (epoch {}, validation loss {:.5g}) to {}", st.best_epoch,
               st.best_val, file.string());
  return file;
}
}  // namespace

Validity TrainConfig::check() const {
  if (data.empty()) return InvalidValue{"data", "expected a pack file (from dvl_pack)"};
  if (out.empty() && resume.empty()) return InvalidValue{"out", "expected a run folder"};
  if (!out.empty() && !resume.empty()) {
    // Both name the run folder; two different ones leave it unclear where the run goes.
    auto norm = [](const std::string& p) {
      std::string s = std::filesystem::path(p).lexically_normal().string();
      while (s.size() > 1 && s.back() == '/') s.pop_back();
      return s;
    };
    if (norm(out) != norm(resume))
      return InvalidValue{"resume",
                          "expected the run folder of out (" + out + ") or no out, got " + resume};
  }
  if (epochs < 1) return InvalidValue{"epochs", "expected at least 1"};
  if (batch_size < 1) return InvalidValue{"batch_size", "expected at least 1"};
  if (!(lr > 0)) return InvalidValue{"lr", "expected a positive learning rate"};
  if (!(weight_decay >= 0)) return InvalidValue{"weight_decay", "expected >= 0"};
  if (!(clip_norm >= 0)) return InvalidValue{"clip_norm", "expected >= 0 (0 turns clipping off)"};
  if (schedule != "cosine" && schedule != "step" && schedule != "constant")
    return InvalidValue{"schedule", "expected cosine, step or constant, got '" + schedule + "'"};
  if (step_epochs < 1) return InvalidValue{"step_epochs", "expected at least 1"};
  if (!(step_gamma > 0 && step_gamma <= 1))
    return InvalidValue{"step_gamma", "expected a factor in (0, 1]"};
  if (!(lr_min >= 0 && lr_min <= lr)) return InvalidValue{"lr_min", "expected 0 <= lr_min <= lr"};
  if (patience < 1) return InvalidValue{"patience", "expected at least 1"};
  if (val_trajectories.empty())
    return InvalidValue{"val_trajectories", "expected at least one trajectory"};
  if (seed < 0) return InvalidValue{"seed", "expected a non-negative integer"};
  if (threads < 0) return InvalidValue{"threads", "expected >= 0 (0: all cores)"};
  if (!(max_epoch_fraction > 0 && max_epoch_fraction <= 1))
    return InvalidValue{"max_epoch_fraction", "expected (0, 1]"};
  return dist.check();
}

TensorSet TensorSet::select(const torch::Tensor& index) const {
  return {inputs.index_select(0, index), euler_deg.index_select(0, index),
          trajectory.index_select(0, index),
          terms.defined() ? terms.index_select(0, index) : torch::Tensor()};
}

TensorSet to_tensors(const PackData& p) {
  const auto n = static_cast<int64_t>(p.n);
  TensorSet s;
  s.inputs =
      torch::from_blob(const_cast<float*>(p.inputs.data()), {n, 6, p.window}, torch::kFloat32)
          .clone();
  s.euler_deg =
      torch::from_blob(const_cast<float*>(p.euler_deg.data()), {n, 3}, torch::kFloat32).clone();
  s.trajectory =
      torch::from_blob(const_cast<std::int32_t*>(p.trajectory.data()), {n}, torch::kInt32).clone();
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
    const noise::TrueTerms tt = noise::true_terms(etc);
    for (int a = 0; a < 3; ++a) {
      t[i][a] = static_cast<float>(tt.k[a]);
      t[i][3 + a] = static_cast<float>(tt.b[a]);
    }
  }
  return s;
}

std::pair<TensorSet, TensorSet> split_by_trajectory(const TensorSet& all,
                                                    const std::vector<int>& val_ids) {
  auto is_val = torch::zeros({all.size()}, torch::kBool);
  for (int id : val_ids) is_val |= all.trajectory.eq(id);
  const auto val_idx = torch::nonzero(is_val).squeeze(1);
  const auto train_idx = torch::nonzero(is_val.logical_not()).squeeze(1);
  std::string ids;
  for (int id : val_ids) ids += (ids.empty() ? "" : ",") + std::to_string(id);
  if (val_idx.numel() == 0)
    throw ConfigError("val_trajectories: no window of trajectories " + ids + " in the pack");
  if (train_idx.numel() == 0)
    throw ConfigError("val_trajectories: " + ids +
                      " hold every window; nothing is left to train on");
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

TrainResult train(Task& task, const TensorSet& train_set, const TensorSet& val_set,
                  const TrainConfig& cfg, const nlohmann::json& metadata, Distributed* dist) {
  if (const Validity bad = cfg.check()) throw ConfigError(bad->message());
  Distributed single;
  Distributed& group = dist ? *dist : single;
  torch::set_num_threads(cfg.threads > 0 ? cfg.threads : group.default_threads());
  keep_freed_memory();
  auto& module = *task.module;
  Run r(task, train_set, val_set, cfg, group);
  group.agree([&] {
    if (group.is_root()) ensure_writable_dir(r.dir);
  });
  // Every rank starts from rank 0's weights and buffers, as DDP's constructor makes it.
  auto state = module.parameters();
  for (const auto& b : module.buffers()) state.push_back(b);
  group.broadcast(state);
  RunState st;
  TrainResult result;
  if (!cfg.resume.empty()) {
    st = load_checkpoint(r);
    result.stopped_early = st.bad_epochs >= cfg.patience;
  }
  GradientReducer reducer(group, module.parameters());
  const int64_t n_train = train_set.size();
  r.per_epoch =
      std::max<int64_t>(1, static_cast<int64_t>(std::llround(cfg.max_epoch_fraction * n_train)));
  r.global_batch = static_cast<int64_t>(cfg.batch_size) * group.size();
  r.steps = (r.per_epoch + r.global_batch - 1) / r.global_batch;
  for (int epoch = st.epochs_done; epoch < cfg.epochs && !result.stopped_early; ++epoch) {
    const EpochStats e = run_epoch(r, epoch, st, reducer);
    if (e.interrupted) {
      // Stopped between two steps: save where, so that --resume continues at this step
      // exactly as the uninterrupted run would have.
      st.epochs_done = epoch;
      st.step = e.step;
      st.loss_sum = e.loss_sum;
      st.seen = e.seen;
      save_checkpoint(r, st);
      result.interrupted = true;
      result.epochs_run = epoch;
      if (group.is_root())
        spdlog::warn(
            "interrupted at epoch {}, step {} of {}; checkpoint saved in {}; continue with "
            "--resume {}",
            epoch + 1, e.step + 1, r.steps, r.dir.string(), r.dir.string());
      break;
    }
    const Validation v = validate(r);
    record_epoch(r, st, epoch, e, v);
    result.stopped_early = early_stop(r, st, epoch, v.loss);
    st.epochs_done = epoch + 1;
    st.step = 0;
    st.loss_sum = 0.0;
    st.seen = 0;
    save_checkpoint(r, st);
    if (group.is_root()) write_text_atomic(r.dir / kMetrics, st.metrics_csv);
    result.epochs_run = epoch + 1;
  }
  if (r.weight_checks > 0)
    spdlog::info("the weights were bit-identical on all {} ranks at {} checks", group.size(),
                 r.weight_checks);
  result.best_epoch = st.best_epoch;
  result.best_val_loss = st.best_val;
  if (result.interrupted) return result;
  if (result.best_epoch < 0) throw std::runtime_error("no epoch finished; nothing to export");
  result.model_file = group.is_root() ? export_best(r, st, metadata) : r.dir / (task.kind + ".pt");
  return result;
}

}  // namespace dvlinit::train
