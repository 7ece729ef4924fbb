#pragma once
/// ResAlignNet: a 1D ResNet-18 that regresses the DVL mounting angles.
///
/// Input `[B, 6, W]`, channels `[ref_x, ref_y, ref_z, dvl_x, dvl_y, dvl_z]`
/// (`v_b_ref`, `v_d_meas`, PROTOCOL section 4). With `prealign` the DVL channels
/// are first rotated by the window's mean-direction rotation (prealign.hpp). The input is
/// normalised with the stored `input_mean` / `input_std` buffers (so they travel with the model),
/// then stem conv -> BN -> ReLU -> max pool, four stages of basic residual blocks, global average
/// pool and a linear layer to
/// `[phi, theta, psi]` of `T_d^b` in degrees.
#include <torch/torch.h>

#include <cstdint>
#include <optional>
#include <vector>

#include "dvlinit/models/prealign.hpp"
#include "dvlinit/models/short_conv.hpp"

namespace dvlinit::models {

/// Hyperparameters of ResAlignNet; the window is required, the rest default to
/// the paper's 1D ResNet-18.
struct ResAlignNetOptions {
  /// Window length in samples (W of the `[B, 6, W]` input).
  explicit ResAlignNetOptions(int64_t window) : window_(window) {}
  /// Window length in samples; forward() rejects any other length.
  TORCH_ARG(int64_t, window);
  /// Input channels: 3 reference + 3 DVL velocity axes.
  TORCH_ARG(int64_t, in_channels) = 6;
  /// Channels of the stem and first stage; each later stage doubles them.
  TORCH_ARG(int64_t, base_channels) = 64;
  /// Basic residual blocks per stage (ResNet-18: four stages of two).
  TORCH_ARG(std::vector<int64_t>, blocks_per_stage) = std::vector<int64_t>{2, 2, 2, 2};
  /// Kernel size of the wide stem convolution (odd, padded to keep alignment).
  TORCH_ARG(int64_t, stem_kernel) = 7;
  /// Outputs: `[phi, theta, psi]` in degrees.
  TORCH_ARG(int64_t, outputs) = 3;
  /// Per-channel input mean subtracted before the stem (in_channels values, m/s).
  TORCH_ARG(std::vector<double>, input_mean) = std::vector<double>(6, 0.0);
  /// Per-channel input standard deviation the input is divided by (m/s, > 0).
  TORCH_ARG(std::vector<double>, input_std) = std::vector<double>(6, 1.0);
  /// Compute the convolutions over inputs no longer than their kernel (the last stages at short
  /// windows) as one matrix product, in training and in the exported model (exact, fewer
  /// multiplications; short_conv.hpp). False keeps Conv1d everywhere, for comparison.
  TORCH_ARG(bool, short_conv) = true;
  /// Pre-align the DVL by the window's mean velocity direction and read the network's angles as
  /// the rotation left after it (prealign.hpp). input_mean / input_std then describe the
  /// pre-aligned input.
  TORCH_ARG(bool, prealign) = false;
  /// Also give a 1-sigma per angle: `outputs` more linear outputs read as log(sigma [deg]) (a
  /// heteroscedastic head; trained by the Gaussian negative log-likelihood, resalign_loss).
  TORCH_ARG(bool, uncertainty) = false;
};

/// `bn` applied to a `[B, C, L]` input as BatchNorm of its `[B * L, C]` rows, returned as a
/// `[B, C, L]` view: the same statistics (per channel, over the batch and the length), parameters
/// and running buffers as `bn(x)`. LibTorch 1.13's CPU kernels reduce a `[B, C, L > 1]` input
/// channel by channel over strided runs of L values; the rows go through its vectorized path:
/// forward and backward of all 20 layers 6-10x faster at batch 256 (`bench/batchnorm_layout.py`;
/// docs/PERFORMANCE.md, optimization 4). Other inputs (L = 1, already that path; 2-D) go to
/// `bn` as they are.
torch::Tensor batch_norm_rows(torch::nn::BatchNorm1d& bn, const torch::Tensor& x);

/// One basic residual block: conv3-BN-ReLU-conv3-BN plus the shortcut, then ReLU.
/// The shortcut is a 1x1 conv + BN when the stride or the width changes.
/// With `length_in` > 0 (the input length the block will see) and `short_conv`, each convolution
/// with a ShortConvPlan at that length runs as a matrix product over the same weight.
class BasicBlock1dImpl : public torch::nn::Cloneable<BasicBlock1dImpl> {
 public:
  BasicBlock1dImpl(int64_t in_channels, int64_t out_channels, int64_t stride, int64_t length_in = 0,
                   bool short_conv = false);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  void pretty_print(std::ostream& stream) const override;
  /// True when the shortcut is a projection (1x1 conv + BN) and not the identity.
  bool has_projection() const { return !shortcut_conv.is_empty(); }

  /// The length of the block's output for an input of `length_in` samples.
  int64_t length_out() const { return (length_in - 1) / stride + 1; }

  int64_t in_channels, out_channels, stride, length_in;
  bool use_short_conv;
  /// Plans of conv1, conv2 and the shortcut at `length_in` (empty: the convolution runs).
  std::optional<ShortConvPlan> plan1, plan2, plan_shortcut;
  torch::nn::Conv1d conv1{nullptr}, conv2{nullptr}, shortcut_conv{nullptr};
  torch::nn::BatchNorm1d bn1{nullptr}, bn2{nullptr}, shortcut_bn{nullptr};
};
TORCH_MODULE(BasicBlock1d);

/// The network; see the file comment for the data flow.
class ResAlignNetImpl : public torch::nn::Cloneable<ResAlignNetImpl> {
 public:
  explicit ResAlignNetImpl(ResAlignNetOptions options);
  void reset() override;
  /// `[B, in_channels, window]` -> `[B, outputs]` (degrees); with `uncertainty`
  /// `[B, 2 outputs]`: the angles, then log(sigma [deg]) of each (clamped to [log 0.01, log 60]).
  torch::Tensor forward(const torch::Tensor& x);
  void pretty_print(std::ostream& stream) const override;
  /// The residual blocks of all stages, in order (for export and inspection).
  std::vector<BasicBlock1d> blocks() const;

  ResAlignNetOptions options;
  torch::nn::Conv1d stem_conv{nullptr};
  torch::nn::BatchNorm1d stem_bn{nullptr};
  std::vector<torch::nn::Sequential> stages;
  torch::nn::Linear fc{nullptr};
  torch::Tensor input_mean, input_std;  ///< buffers, shape [in_channels]
  /// Buffer [outputs], with `uncertainty`: factors on sigma fitted on validation data after
  /// training (sigma_calibration); the export multiplies sigma by them.
  torch::Tensor sigma_scale;
  torch::jit::Module prealign_methods;  ///< kPrealignSource, when options.prealign()
};
TORCH_MODULE(ResAlignNet);

/// Bounds of log(sigma) of the heteroscedastic heads (ResAlignNet [deg], DCNet [output units]).
inline constexpr double kLogSigmaMin = -4.605170185988091;  // log 0.01
inline constexpr double kLogSigmaMax = 4.0943445622221;     // log 60

/// The training loss of a head with uncertainty: the squared error of the mean (its scale
/// `unit`) plus the Gaussian negative log-likelihood of log sigma against the detached error,
///   mean(((mu - y) / unit)^2) + mean(log sigma + 0.5 ((mu - y).detach() / sigma)^2),
/// so that the mean is trained as with the MSE alone and sigma learns the size of its error.
/// `out` is [B, 2 n] (mean, log sigma), `y` [B, n]; without uncertainty (`out` [B, n]) the MSE.
torch::Tensor mean_sigma_loss(const torch::Tensor& out, const torch::Tensor& y, double unit = 1.0);
/// The same with a unit per output (`unit` broadcastable to [n]).
torch::Tensor mean_sigma_loss(const torch::Tensor& out, const torch::Tensor& y,
                              const torch::Tensor& unit);

/// Per output, the factor that makes sigma fit its errors on data: sqrt(mean((mu - y)^2 / sigma^2))
/// (1 for a calibrated sigma). `out` [B, 2 n] in the convention of mean_sigma_loss.
torch::Tensor sigma_calibration(const torch::Tensor& out, const torch::Tensor& y);

}  // namespace dvlinit::models
