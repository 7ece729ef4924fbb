#include "dvlinit/models/resalignnet.hpp"

#include <sstream>

namespace dvlinit::models {
namespace {

namespace nn = torch::nn;

nn::Conv1d conv1d(int64_t in, int64_t out, int64_t kernel, int64_t stride, int64_t padding) {
  // No bias: every convolution is followed by BN, whose shift makes it redundant.
  return nn::Conv1d(nn::Conv1dOptions(in, out, kernel).stride(stride).padding(padding).bias(false));
}

std::string join(const std::vector<int64_t>& v) {
  std::ostringstream s;
  for (std::size_t i = 0; i < v.size(); ++i) s << (i ? "," : "") << v[i];
  return s.str();
}

}  // namespace

torch::Tensor batch_norm_rows(torch::nn::BatchNorm1d& bn, const torch::Tensor& x) {
  if (x.dim() != 3 || x.size(2) == 1) return bn(x);
  const auto rows = bn(x.transpose(1, 2).reshape({-1, x.size(1)}));
  return rows.view({x.size(0), x.size(2), x.size(1)}).transpose(1, 2);
}

BasicBlock1dImpl::BasicBlock1dImpl(int64_t in_channels_, int64_t out_channels_, int64_t stride_,
                                   int64_t length_in_, bool short_conv_)
    : in_channels(in_channels_),
      out_channels(out_channels_),
      stride(stride_),
      length_in(length_in_),
      use_short_conv(short_conv_) {
  reset();
}

void BasicBlock1dImpl::reset() {
  TORCH_CHECK(in_channels > 0 && out_channels > 0 && stride > 0,
              "BasicBlock1d: bad sizes in=", in_channels, " out=", out_channels,
              " stride=", stride);
  conv1 = register_module("conv1", conv1d(in_channels, out_channels, 3, stride, 1));
  bn1 = register_module("bn1", nn::BatchNorm1d(out_channels));
  conv2 = register_module("conv2", conv1d(out_channels, out_channels, 3, 1, 1));
  bn2 = register_module("bn2", nn::BatchNorm1d(out_channels));
  shortcut_conv = nullptr;
  shortcut_bn = nullptr;
  if (stride != 1 || in_channels != out_channels) {
    shortcut_conv =
        register_module("shortcut_conv", conv1d(in_channels, out_channels, 1, stride, 0));
    shortcut_bn = register_module("shortcut_bn", nn::BatchNorm1d(out_channels));
  }
  plan1 = plan2 = plan_shortcut = std::nullopt;
  if (use_short_conv && length_in > 0) {
    plan1 = short_conv_plan(length_in, 3, stride, 1);
    plan2 = short_conv_plan(length_out(), 3, 1, 1);
    if (has_projection()) plan_shortcut = short_conv_plan(length_in, 1, stride, 0);
  }
}

namespace {
torch::Tensor run(nn::Conv1d& conv, const std::optional<ShortConvPlan>& plan,
                  const torch::Tensor& x) {
  if (plan && x.size(2) == plan->length_in)
    return short_conv(x, short_conv_matrix(conv->weight, *plan), *plan);  // no bias (BN follows)
  return conv(x);
}
}  // namespace

torch::Tensor BasicBlock1dImpl::forward(const torch::Tensor& x) {
  auto y = torch::relu(batch_norm_rows(bn1, run(conv1, plan1, x)));
  y = batch_norm_rows(bn2, run(conv2, plan2, y));
  const auto shortcut =
      has_projection() ? batch_norm_rows(shortcut_bn, run(shortcut_conv, plan_shortcut, x)) : x;
  return torch::relu(y + shortcut);
}

void BasicBlock1dImpl::pretty_print(std::ostream& stream) const {
  stream << "dvlinit::models::BasicBlock1d(" << in_channels << " -> " << out_channels
         << ", stride=" << stride << (has_projection() ? ", projection" : "");
  if (plan1 || plan2 || plan_shortcut)
    stream << ", short_conv=" << (plan1 ? "1" : "-") << (plan2 ? "2" : "-")
           << (plan_shortcut ? "s" : "");
  stream << ")";
}

ResAlignNetImpl::ResAlignNetImpl(ResAlignNetOptions options_) : options(std::move(options_)) {
  reset();
}

void ResAlignNetImpl::reset() {
  const auto& o = options;
  TORCH_CHECK(o.window() > 0, "ResAlignNet: window must be positive, got ", o.window());
  TORCH_CHECK(o.in_channels() > 0 && o.base_channels() > 0 && o.outputs() > 0,
              "ResAlignNet: in_channels, base_channels and outputs must be positive, got ",
              o.in_channels(), ", ", o.base_channels(), ", ", o.outputs());
  TORCH_CHECK(o.stem_kernel() > 0 && o.stem_kernel() % 2 == 1,
              "ResAlignNet: stem_kernel must be odd, got ", o.stem_kernel());
  TORCH_CHECK(!o.blocks_per_stage().empty(), "ResAlignNet: blocks_per_stage is empty");
  TORCH_CHECK(static_cast<int64_t>(o.input_mean().size()) == o.in_channels() &&
                  static_cast<int64_t>(o.input_std().size()) == o.in_channels(),
              "ResAlignNet: input_mean/input_std need ", o.in_channels(), " values, got ",
              o.input_mean().size(), "/", o.input_std().size());
  for (double s : o.input_std())
    TORCH_CHECK(s > 0.0, "ResAlignNet: input_std must be > 0, got ", s);

  input_mean = register_buffer("input_mean", torch::tensor(o.input_mean(), torch::kFloat));
  input_std = register_buffer("input_std", torch::tensor(o.input_std(), torch::kFloat));

  stem_conv = register_module("stem_conv", conv1d(o.in_channels(), o.base_channels(),
                                                  o.stem_kernel(), 2, o.stem_kernel() / 2));
  stem_bn = register_module("stem_bn", nn::BatchNorm1d(o.base_channels()));

  stages.clear();
  int64_t in = o.base_channels();
  // Lengths after the stem (stride 2) and the max pool (stride 2), for the short convolutions.
  int64_t length = ((o.window() - 1) / 2) / 2 + 1;
  for (std::size_t s = 0; s < o.blocks_per_stage().size(); ++s) {
    TORCH_CHECK(o.blocks_per_stage()[s] > 0, "ResAlignNet: stage ", s, " has ",
                o.blocks_per_stage()[s], " blocks");
    const int64_t out = o.base_channels() << s;
    nn::Sequential stage;
    for (int64_t b = 0; b < o.blocks_per_stage()[s]; ++b) {
      // The first block of every stage but the first halves the length.
      const int64_t stride = (b == 0 && s > 0) ? 2 : 1;
      BasicBlock1d block(b == 0 ? in : out, out, stride, length, o.short_conv());
      length = block->length_out();
      stage->push_back(block);
    }
    in = out;
    stages.push_back(register_module("layer" + std::to_string(s + 1), stage));
  }
  fc = register_module("fc", nn::Linear(in, o.uncertainty() ? 2 * o.outputs() : o.outputs()));
  if (o.uncertainty()) {
    sigma_scale = register_buffer("sigma_scale", torch::ones({o.outputs()}));
    // Start the sigmas near the stated prior of the angles (4 deg), not at exp(noise).
    torch::NoGradGuard no_grad;
    fc->weight.slice(0, o.outputs()).mul_(0.01);
    fc->bias.slice(0, o.outputs()).fill_(std::log(4.0));
  }
  if (o.prealign()) {
    TORCH_CHECK(o.in_channels() == 6 && o.outputs() == 3,
                "ResAlignNet: prealign needs 6 input channels and 3 outputs, got ", o.in_channels(),
                " and ", o.outputs());
    prealign_methods = prealign_module();
  }
}

torch::Tensor ResAlignNetImpl::forward(const torch::Tensor& x) {
  TORCH_CHECK(x.dim() == 3 && x.size(1) == options.in_channels() && x.size(2) == options.window(),
              "ResAlignNet: expected input [B, ", options.in_channels(), ", ", options.window(),
              "], got ", x.sizes());
  torch::Tensor in = x, q;
  if (options.prealign()) std::tie(in, q) = prealign_inputs(prealign_methods, x);
  auto y = (in - input_mean.view({1, -1, 1})) / input_std.view({1, -1, 1});
  y = torch::relu(batch_norm_rows(stem_bn, stem_conv(y)));
  y = torch::max_pool1d(y, 3, 2, 1);
  for (auto& stage : stages) y = stage->forward(y);
  const auto head = fc(y.mean(2));
  const int64_t n = options.outputs();
  const auto e = head.slice(1, 0, n);
  const auto angles = options.prealign() ? compose_prealigned(prealign_methods, e, q) : e;
  if (!options.uncertainty()) return angles;
  return torch::cat({angles, head.slice(1, n, 2 * n).clamp(kLogSigmaMin, kLogSigmaMax)}, 1);
}

torch::Tensor mean_sigma_loss(const torch::Tensor& out, const torch::Tensor& y, double unit) {
  return mean_sigma_loss(out, y, torch::full({y.size(1)}, unit, y.options()));
}

torch::Tensor mean_sigma_loss(const torch::Tensor& out, const torch::Tensor& y,
                              const torch::Tensor& unit) {
  const int64_t n = y.size(1);
  TORCH_CHECK(
      out.dim() == 2 && (out.size(1) == n || out.size(1) == 2 * n) && out.size(0) == y.size(0),
      "mean_sigma_loss: expected out [B, ", n, "] or [B, ", 2 * n, "] for y ", y.sizes(), ", got ",
      out.sizes());
  const auto err = out.slice(1, 0, n) - y;
  const auto mse = (err / unit.view({1, -1})).pow(2).mean();
  if (out.size(1) == n) return mse;
  const auto log_sigma = out.slice(1, n, 2 * n);
  const auto nll = (log_sigma + 0.5 * (err.detach() * torch::exp(-log_sigma)).pow(2)).mean();
  return mse + nll;
}

torch::Tensor sigma_calibration(const torch::Tensor& out, const torch::Tensor& y) {
  const int64_t n = y.size(1);
  TORCH_CHECK(out.dim() == 2 && out.size(1) == 2 * n, "sigma_calibration: expected out [B, ", 2 * n,
              "], got ", out.sizes());
  const auto z = (out.slice(1, 0, n) - y) * torch::exp(-out.slice(1, n, 2 * n));
  return z.pow(2).mean(0).sqrt();
}

std::vector<BasicBlock1d> ResAlignNetImpl::blocks() const {
  std::vector<BasicBlock1d> out;
  for (const auto& stage : stages)
    for (std::size_t i = 0; i < stage->size(); ++i)
      out.emplace_back(stage->ptr<BasicBlock1dImpl>(i));
  return out;
}

void ResAlignNetImpl::pretty_print(std::ostream& stream) const {
  const auto& o = options;
  stream << "dvlinit::models::ResAlignNet(window=" << o.window()
         << ", in_channels=" << o.in_channels() << ", base_channels=" << o.base_channels()
         << ", blocks_per_stage=[" << join(o.blocks_per_stage())
         << "], stem_kernel=" << o.stem_kernel() << ", outputs=" << o.outputs()
         << ", short_conv=" << (o.short_conv() ? "true" : "false")
         << ", prealign=" << (o.prealign() ? "true" : "false")
         << (o.uncertainty() ? ", uncertainty=true" : "") << ")";
}

}  // namespace dvlinit::models
