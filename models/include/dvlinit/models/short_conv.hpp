#pragma once
/// Convolutions over short sequences as one matrix product.
///
/// At the window of 25 samples, ResAlignNet's last stages see sequences of 1 or 2 samples, where a
/// 3-tap convolution with padding 1 spends a third or more of its multiplications on the zero
/// padding, and where PyTorch's convolution (im2col + GEMM with a 1- or 2-column right-hand side)
/// runs far below the matrix-vector speed of the machine. Such a convolution is exactly a linear
/// map from the flattened input positions it uses to the flattened output:
///
///     y[b, o * L_out + t'] = sum_{c, t} M[o * L_out + t', c * L_used + t] x[b, c, first + t],
///     M[(o, t'), (c, t)] = weight[o, c, first + t - t' * stride + padding],
///
/// and when every (t', t) pair falls on a real tap, M has no structural zeros: the product does
/// only the useful multiplications. `short_conv_plan` says when that holds (for a 3-tap kernel
/// with padding 1: inputs of 1 or 2 samples); the matrix is built from the weight with
/// differentiable indexing, so training uses the same form with the same parameters.
#include <torch/torch.h>

#include <cstdint>
#include <optional>

namespace dvlinit::models {

/// Which input positions a short convolution uses, and the tap of every (output, input) pair.
struct ShortConvPlan {
  int64_t length_in = 0;   ///< the input length the plan is for
  int64_t length_out = 0;  ///< output positions
  int64_t first = 0;       ///< first input position used
  int64_t used = 0;        ///< input positions used, [first, first + used)
  torch::Tensor taps;      ///< [length_out * used] int64: the tap index of each (t', t)

  /// Multiply-adds per output channel and input channel (= length_out * used).
  int64_t macs_per_channel_pair() const { return length_out * used; }
};

/// The plan of a Conv1d (no dilation) over `length_in` samples, or nothing when the matrix would
/// hold structural zeros (then the convolution itself is the cheaper form).
std::optional<ShortConvPlan> short_conv_plan(int64_t length_in, int64_t kernel, int64_t stride,
                                             int64_t padding);

/// M of the file comment from a `[C_out, C_in, kernel]` weight: `[C_out * L_out, C_in * used]`.
/// Differentiable in the weight.
torch::Tensor short_conv_matrix(const torch::Tensor& weight, const ShortConvPlan& plan);

/// The per-output bias of the flattened output (`[C_out]` -> `[C_out * L_out]`).
torch::Tensor short_conv_bias(const torch::Tensor& bias, const ShortConvPlan& plan);

/// The convolution of `x` (`[B, C_in, length_in]`) through M (and an optional flattened bias):
/// `[B, C_out, L_out]`.
torch::Tensor short_conv(const torch::Tensor& x, const torch::Tensor& matrix,
                         const ShortConvPlan& plan, const torch::Tensor& flat_bias = {});

}  // namespace dvlinit::models
