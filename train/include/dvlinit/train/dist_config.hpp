#pragma once
/// The settings of data-parallel training (config table [dist], flags --dist-*), apart from the
/// process group itself (distributed.hpp), so that the training options can be read without
/// LibTorch.
#include "dvlinit/core/validation.hpp"

namespace dvlinit::train {

/// Settings of the process group (config table [dist], flags --dist-*).
struct DistConfig {
  /// Collectives, the rendezvous and the store give up after this: a rank that hangs or never
  /// connects ends the run within it [s]. A rank that dies is noticed at once (its connections
  /// close).
  double timeout_s = 60.0;
  /// Gradient bucket size [MiB]: gradients are all-reduced in buckets of about this size.
  double bucket_mb = 4.0;
  /// All-reduce each bucket from the autograd hooks as soon as its gradients are ready, during
  /// the rest of the backward pass (false: every bucket after the backward pass).
  bool overlap = true;
  /// When every rank is on one machine, all-reduce the gradients through a shared-memory
  /// segment (train/src/shm_reduce.hpp) instead of Gloo's loopback TCP: the same sums, a third
  /// of the CPU time. Falls back to Gloo, on every rank, when any rank cannot map it.
  bool shared_memory = true;
  /// Every N steps, check that every rank holds bit-identical weights (0: never; for tests).
  int check_every = 0;
  /// The first value that is out of range, by its config key.
  Validity check() const;
};

}  // namespace dvlinit::train
