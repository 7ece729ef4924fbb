#pragma once
/// The windows of a pack as tensors kept whole in memory, split by trajectory into training and
/// validation (never by window), and the per-channel statistics of the input normalisation.
#include <torch/torch.h>

#include <cstdint>
#include <utility>
#include <vector>

#include "dvlinit/train/pack_reader.hpp"

namespace dvlinit::train {

/// Whole-split tensors.
struct TensorSet {
  torch::Tensor inputs;      ///< [N, 6, W] float32
  torch::Tensor euler_deg;   ///< [N, 3]
  torch::Tensor trajectory;  ///< [N] int32
  /// [N, 6] float32: the true terms [k, b] of each window's ETC in the correction model
  /// (noise::true_terms: k = 1 / (1 + scale) - 1, b = -(T pinv(H) bias_beam) ./ (1 + scale)).
  torch::Tensor terms;
  std::int64_t size() const { return inputs.defined() ? inputs.size(0) : 0; }
  TensorSet select(const torch::Tensor& index) const;
};

/// Tensors of a pack (one copy).
TensorSet to_tensors(const PackData& pack);
/// Splits by trajectory: windows of val_ids go to .second. Throws ConfigError when a side is empty.
std::pair<TensorSet, TensorSet> split_by_trajectory(const TensorSet& all,
                                                    const std::vector<int>& val_ids);
/// Per-channel mean and std over windows and time ([6] each).
std::pair<std::vector<double>, std::vector<double>> channel_stats(const torch::Tensor& inputs);

}  // namespace dvlinit::train
