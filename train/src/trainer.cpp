/// The training loop: per epoch, a seeded shuffle, the steps (one process, or data-parallel
/// with the gradients all-reduced), validation, the metrics row, early stopping and a
/// checkpoint; a stop request ends the run between two steps with a checkpoint of that step.
#include "dvlinit/train/trainer.hpp"

#include <malloc.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <numeric>
#include <optional>
#include <random>
#include <sstream>

#include "checkpoint.hpp"
#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/progress.hpp"
#include "dvlinit/core/seed.hpp"
#include "dvlinit/models/import.hpp"
#include "dvlinit/train/distributed.hpp"
#include "dvlinit/train/fused_adam.hpp"
#include "early_stopping.hpp"
#include "metrics_csv.hpp"
#include "run.hpp"

namespace dvlinit::train {

namespace detail {

namespace {

/// cfg.optimizer over the module's parameters at cfg.lr: FusedAdam (torch::optim::Adam's update),
/// or plain SGD (no momentum), both with cfg.weight_decay.
std::unique_ptr<torch::optim::Optimizer> make_optimizer(const TrainConfig& c,
                                                        std::vector<torch::Tensor> params) {
  if (c.optimizer == "sgd")
    return std::make_unique<torch::optim::SGD>(
        std::move(params), torch::optim::SGDOptions(c.lr).weight_decay(c.weight_decay));
  return std::make_unique<FusedAdam>(std::move(params),
                                     torch::optim::AdamOptions(c.lr).weight_decay(c.weight_decay));
}

}  // namespace

Run::Run(Task& t, const TensorSet& tr, const TensorSet& va, const TrainConfig& c, Distributed& d)
    : task(t),
      train_set(tr),
      val_set(va),
      cfg(c),
      dist(d),
      dir(c.resume.empty() ? c.out : c.resume),
      optimizer(make_optimizer(c, t.module->parameters())),
      key(run_key(c, *t.module, d.size())) {}

}  // namespace detail

namespace {

using detail::Run;
using detail::RunState;

constexpr const char* kMetrics = "metrics.csv";

/// Keeps freed memory in the process between training steps. With glibc's defaults every
/// step's large temporaries (activations, gradients, the optimizer's buffers: 0.1-3 MB each)
/// are mmapped and unmapped, or trimmed off the heap, so each step page-faults its memory
/// back in from the kernel, zero-filled: measured 40 % of a ResAlignNet step at batch 256.
/// Serving them from the heap and never trimming it: 1270 -> 1980 samples/s (1 thread).
void keep_freed_memory() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum; larger blocks (the packs) still mmap
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
}

std::atomic<int> g_stop_signal{0};

void on_signal(int sig) {
  g_stop_signal.store(sig);
  stop_requested().store(true);
}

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
  r.optimizer->step();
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
  drop_gradients(*r.optimizer);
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
  drop_gradients(*r.optimizer);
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
  for (auto& group : r.optimizer->param_groups()) group.options().set_lr(lr);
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
  if (st.metrics_csv.empty()) st.metrics_csv = detail::metrics_header(r.val_names);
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
}  // namespace

std::atomic<bool>& stop_requested() {
  static std::atomic<bool> flag{false};
  return flag;
}

int stop_signal() { return g_stop_signal.load(); }

void install_stop_handlers() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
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
    st = detail::load_checkpoint(r);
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
      detail::save_checkpoint(r, st);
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
    result.stopped_early = detail::early_stop(r, st, epoch, v.loss);
    st.epochs_done = epoch + 1;
    st.step = 0;
    st.loss_sum = 0.0;
    st.seen = 0;
    detail::save_checkpoint(r, st);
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
  result.model_file =
      group.is_root() ? detail::export_best(r, st, metadata) : r.dir / (task.kind + ".pt");
  return result;
}

}  // namespace dvlinit::train
