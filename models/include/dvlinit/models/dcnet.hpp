#pragma once
/// DCNet: the multi-head calibration network (per-axis scale and bias).
///
/// Input `[B, 6, W]`, channels `[ref_x, ref_y, ref_z, u_x, u_y, u_z]`: the
/// reference `v_b_ref` and the aligned DVL `u = T_d^b v_d_meas` (PROTOCOL
/// section 4). After the stored input normalisation:
/// - head 1 (Conv1d) sees the raw difference `u - v_b_ref` divided by its own
///   `diff_std`: under the error model it isolates the scale and bias
///   contribution, which is ~100x smaller than the velocities, so it gets its
///   own normalisation rather than the velocities'; its first layer is dilated;
/// - head 2 (Conv2d over `[B, 1, 6, W]`) uses a kernel of height 2 dilated by 3
///   along the channel axis, so each kernel sees DVL axis i with reference axis
///   i (rows i and i+3); later layers keep the three axes apart (height 1);
/// - both heads are flattened, concatenated and go through the FC layers with
///   LeakyReLU and dropout to 6 raw outputs, scaled by `k_scale` / `b_scale`
///   to the terms `[k_x, k_y, k_z, b_x, b_y, b_z]` (k a fraction, b in m/s).
/// The corrected velocity is `v_hat = (1 + k) .* u + b`.
#include <torch/torch.h>

#include <cstdint>
#include <vector>

namespace dvlinit::models {

/// Hyperparameters of DCNet; the window is required.
struct DCNetOptions {
  /// Window length in samples (W of the `[B, 6, W]` input).
  explicit DCNetOptions(int64_t window) : window_(window) {}
  /// Window length in samples; forward() rejects any other length.
  TORCH_ARG(int64_t, window);
  /// Channels of every head-1 Conv1d layer.
  TORCH_ARG(int64_t, head1_channels) = 32;
  /// Number of head-1 Conv1d layers.
  TORCH_ARG(int64_t, head1_layers) = 2;
  /// Dilation (samples) of the first head-1 layer: a wider view of the window.
  TORCH_ARG(int64_t, head1_dilation) = 3;
  /// Channels of every head-2 Conv2d layer.
  TORCH_ARG(int64_t, head2_channels) = 16;
  /// Number of head-2 Conv2d layers.
  TORCH_ARG(int64_t, head2_layers) = 3;
  /// Temporal kernel size of all convolutions (samples).
  TORCH_ARG(int64_t, kernel_size) = 3;
  /// Hidden widths of the fully connected block.
  TORCH_ARG(std::vector<int64_t>, fc_hidden) = std::vector<int64_t>{128, 256, 128};
  /// Negative slope of every LeakyReLU.
  TORCH_ARG(double, negative_slope) = 0.05;
  /// Dropout probability after every hidden FC layer (training only).
  TORCH_ARG(double, dropout) = 0.3;
  /// Factor on the three raw scale outputs, so that initial k terms are small.
  TORCH_ARG(double, k_scale) = 0.01;
  /// Factor on the three raw bias outputs (m/s), so that initial b terms are small.
  TORCH_ARG(double, b_scale) = 0.01;
  /// Per-channel input mean (6 values, m/s).
  TORCH_ARG(std::vector<double>, input_mean) = std::vector<double>(6, 0.0);
  /// Per-channel input standard deviation (6 values, m/s, > 0).
  TORCH_ARG(std::vector<double>, input_std) = std::vector<double>(6, 1.0);
  /// Per-axis standard deviation the head-1 difference `u - v_b_ref` is divided by (3 values, m/s,
  /// > 0).
  TORCH_ARG(std::vector<double>, diff_std) = std::vector<double>(3, 1.0);
  /// Also give a 1-sigma per term: 6 more outputs read as log(sigma / scale) with the scale of
  /// the term (k_scale, b_scale) (a heteroscedastic head, trained with mean_sigma_loss on the
  /// true terms).
  TORCH_ARG(bool, uncertainty) = false;
};

/// The network; see the file comment for the data flow.
class DCNetImpl : public torch::nn::Cloneable<DCNetImpl> {
 public:
  explicit DCNetImpl(DCNetOptions options);
  void reset() override;
  /// `[B, 6, window]` -> terms `[B, 6]` = `[k_x, k_y, k_z, b_x, b_y, b_z]`; with `uncertainty`
  /// `[B, 12]`: the terms, then log(sigma) of each in its own unit (fraction, m/s).
  torch::Tensor forward(const torch::Tensor& x);
  void pretty_print(std::ostream& stream) const override;
  /// `v_hat = (1 + k) .* u + b` for terms `[B, 6]` and u `[B, 3, W]`.
  static torch::Tensor calibrate(const torch::Tensor& terms, const torch::Tensor& u_b);
  /// Flattened width of head 1 and head 2 (the FC input is their sum).
  int64_t head1_features() const;
  int64_t head2_features() const;

  DCNetOptions options;
  torch::nn::ModuleList head1{nullptr}, head2{nullptr}, fc{nullptr};
  torch::nn::Dropout dropout{nullptr};
  torch::Tensor input_mean, input_std;  ///< buffers, shape [6]
  torch::Tensor diff_std;               ///< buffer [3]
  torch::Tensor output_scale;           ///< buffer [6]: k_scale x3, b_scale x3
  /// Buffer [6], with `uncertainty`: factors on sigma fitted on validation data
  /// (sigma_calibration).
  torch::Tensor sigma_scale;
};
TORCH_MODULE(DCNet);

/// The DCNet training loss: mean over batch, window and axes of
/// `|v_hat - v_b_ref|^2`, with u and v_b_ref taken from the `[B, 6, W]` input.
torch::Tensor dcnet_loss(const torch::Tensor& terms, const torch::Tensor& input);

}  // namespace dvlinit::models
