#include "dvlinit/models/short_conv.hpp"

#include <vector>

namespace dvlinit::models {

std::optional<ShortConvPlan> short_conv_plan(int64_t length_in, int64_t kernel, int64_t stride,
                                             int64_t padding) {
  TORCH_CHECK(length_in > 0 && kernel > 0 && stride > 0 && padding >= 0,
              "short_conv_plan: bad sizes length=", length_in, " kernel=", kernel,
              " stride=", stride, " padding=", padding);
  const int64_t length_out = (length_in + 2 * padding - kernel) / stride + 1;
  if (length_out <= 0) return std::nullopt;
  // The tap of (t', t) is t - t' * stride + padding; it is real when it lies in [0, kernel).
  auto tap = [&](int64_t to, int64_t t) { return t - to * stride + padding; };
  auto real = [&](int64_t to, int64_t t) { return tap(to, t) >= 0 && tap(to, t) < kernel; };
  int64_t first = length_in, last = -1;  // input positions some output uses
  for (int64_t to = 0; to < length_out; ++to)
    for (int64_t t = 0; t < length_in; ++t)
      if (real(to, t)) {
        first = std::min(first, t);
        last = std::max(last, t);
      }
  if (last < first) return std::nullopt;
  std::vector<int64_t> taps;
  for (int64_t to = 0; to < length_out; ++to)
    for (int64_t t = first; t <= last; ++t) {
      if (!real(to, t)) return std::nullopt;  // a structural zero: keep the convolution
      taps.push_back(tap(to, t));
    }
  ShortConvPlan plan;
  plan.length_in = length_in;
  plan.length_out = length_out;
  plan.first = first;
  plan.used = last - first + 1;
  plan.taps = torch::tensor(taps, torch::kLong);
  return plan;
}

torch::Tensor short_conv_matrix(const torch::Tensor& weight, const ShortConvPlan& plan) {
  TORCH_CHECK(weight.dim() == 3, "short_conv_matrix: expected a [C_out, C_in, kernel] weight, got ",
              weight.sizes());
  const int64_t co = weight.size(0), ci = weight.size(1);
  // [C_out, C_in, L_out * used] -> [C_out, L_out, C_in, used] -> [C_out * L_out, C_in * used]
  return weight.index_select(2, plan.taps.to(weight.device()))
      .view({co, ci, plan.length_out, plan.used})
      .permute({0, 2, 1, 3})
      .reshape({co * plan.length_out, ci * plan.used});
}

torch::Tensor short_conv_bias(const torch::Tensor& bias, const ShortConvPlan& plan) {
  return bias.repeat_interleave(plan.length_out);
}

torch::Tensor short_conv(const torch::Tensor& x, const torch::Tensor& matrix,
                         const ShortConvPlan& plan, const torch::Tensor& flat_bias) {
  TORCH_CHECK(x.dim() == 3 && x.size(2) == plan.length_in, "short_conv: expected [B, C, ",
              plan.length_in, "], got ", x.sizes());
  const auto v = x.slice(2, plan.first, plan.first + plan.used).flatten(1);
  return torch::nn::functional::linear(v, matrix, flat_bias).view({x.size(0), -1, plan.length_out});
}

}  // namespace dvlinit::models
