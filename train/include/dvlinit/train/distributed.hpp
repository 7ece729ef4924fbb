#pragma once
/// Data-parallel training over torch.distributed's c10d with Gloo (CPU), as PyTorch's
/// DistributedDataParallel does it, for processes started by `torchrun` (or by hand with RANK,
/// WORLD_SIZE, MASTER_ADDR, MASTER_PORT).
///
/// Data flows: the launcher's environment (DistEnv) -> Distributed joins the group: a TCPStore
/// (torchrun's agent serves it, TORCHELASTIC_USE_AGENT_STORE=True; started by hand, rank 0 does),
/// every rank announces itself and waits for the others (naming the ranks that never came), then
/// a ProcessGroupGloo on the address that routes to MASTER_ADDR -> the trainer: rank 0's weights
/// broadcast, each rank its share of every global batch, GradientReducer all-reducing the
/// gradients in buckets from autograd hooks while the backward pass goes on -> identical weights
/// on every rank after every step.
///
/// Failures: a collective that fails (a peer's connection closed, or no answer within
/// DistConfig::timeout_s) becomes a DistributedError that names the rank at fault: the one that
/// published its error in the store (report_failure), else the one whose heartbeat (a counter in
/// the store, every second) stopped, else rank 0 when the store itself is gone.
#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "dvlinit/core/validation.hpp"
#include "dvlinit/train/dist_config.hpp"

namespace dvlinit::train {

/// The launcher's environment: RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT,
/// TORCHELASTIC_USE_AGENT_STORE, TORCHELASTIC_RESTART_COUNT.
struct DistEnv {
  int rank = 0;
  int world_size = 1;
  int local_rank = 0;
  int local_world_size = 1;  ///< ranks on this machine (LOCAL_WORLD_SIZE; default WORLD_SIZE)
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  bool agent_store = false;  ///< torchrun's agent serves the store: every rank is a client
  int restart_count = 0;     ///< keys of an earlier attempt under torchrun are not read
  /// Without WORLD_SIZE (or with 1): a single process. Throws ConfigError naming the variable
  /// that is missing or out of range.
  static DistEnv from_environment();
};

/// A rank failed, died, hung or never connected; the message names it.
class DistributedError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class GradientReducer;

/// The process group of a run. Default-constructed: a single process, every collective a no-op.
class Distributed {
 public:
  Distributed();
  /// Joins the group of env (world_size > 1). Throws DistributedError naming the ranks that did
  /// not join within cfg.timeout_s, or the store that cannot be reached or served.
  Distributed(const DistEnv& env, const DistConfig& cfg);
  ~Distributed();
  Distributed(const Distributed&) = delete;
  Distributed& operator=(const Distributed&) = delete;

  int rank() const;
  int size() const;
  bool is_root() const { return rank() == 0; }
  const DistConfig& config() const;
  /// Intra-op threads for `--threads 0`: the cores shared by the ranks on this machine (all
  /// cores for a single process).
  int default_threads() const;

  /// In place: the sum over ranks (blocking).
  void allreduce_sum(torch::Tensor& t);
  /// In place: root's values on every rank (tensors of one dtype travel as one buffer).
  void broadcast(const std::vector<torch::Tensor>& tensors, int root = 0);
  /// root's bytes on every rank (the other ranks' argument is ignored).
  std::string broadcast_bytes(std::string bytes, int root = 0);
  /// True when every rank holds bit-identical tensors (a 64-bit hash of their contents).
  bool identical_on_all_ranks(const std::vector<torch::Tensor>& tensors);
  /// Runs body on every rank. When it throws on one, it throws on all: the failing rank its own
  /// exception, the others a DistributedError naming it with its message.
  void agree(const std::function<void()>& body);
  /// Publishes this rank's fatal error in the store, so that the others can name it (best
  /// effort, never throws).
  void report_failure(const std::string& message) noexcept;

 private:
  friend class GradientReducer;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The group of the launcher's environment, or nullptr for a single process (WORLD_SIZE unset
/// or 1). Also tags the log lines with the rank and keeps ranks > 0 to warnings and errors.
std::unique_ptr<Distributed> join_from_environment(const DistConfig& cfg);

/// Runs body; when it throws, publishes the error for the other ranks first (dist may be null).
template <class F>
auto reporting_failures(Distributed* dist, F&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const DistributedError&) {
    throw;  // another rank's failure: that rank has said so
  } catch (const std::exception& e) {
    if (dist) dist->report_failure(e.what());
    throw;
  }
}

/// Bucketed all-reduce of the gradients of `params`, as DDP's reducer: the parameters in
/// reverse order (about the order in which backward produces their gradients) in buckets of
/// DistConfig::bucket_mb; with overlap, an autograd hook per parameter copies its gradient into
/// its bucket (scaled by this rank's share of the global batch) and a bucket is all-reduced,
/// asynchronously, as soon as it and every bucket before it are full, so that every rank
/// launches the same collectives in the same order. Each parameter's gradient is then a view
/// of its bucket (no copy back). With a single process it does nothing.
class GradientReducer {
 public:
  GradientReducer(Distributed& dist, std::vector<torch::Tensor> params);
  ~GradientReducer();
  GradientReducer(const GradientReducer&) = delete;
  GradientReducer& operator=(const GradientReducer&) = delete;
  /// Before backward: this rank's share of the global batch (its windows / all windows), so
  /// that the sum over ranks is the gradient of the global batch's mean loss.
  void begin_step(double share);
  /// After backward (or instead of it, on a rank without windows in this step): all-reduces
  /// what is left and `control` (float64, e.g. the loss and flags) with it, waits, and leaves
  /// in every parameter's grad the global gradient (undefined for a parameter that no rank gave
  /// a gradient, as in a single process). Returns the sum of `control` over ranks.
  torch::Tensor finish_step(const torch::Tensor& control);
  /// Seconds this process spent blocked in finish_step since the last call (the all-reduce
  /// time that the backward pass did not hide).
  double take_wait_seconds();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dvlinit::train
