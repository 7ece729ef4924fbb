#include "dvlinit/models/export.hpp"

#include <spdlog/spdlog.h>
#include <torch/script.h>

#include <sstream>
#include <stdexcept>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/models/prealign.hpp"
#include "dvlinit/models/short_conv.hpp"
#include "dvlinit/models/torchscript_io.hpp"

namespace dvlinit::models {
namespace {

namespace nn = torch::nn;
using nlohmann::json;

/// Collects the parameters of the scripted module and the lines of its source.
struct ScriptBuilder {
  torch::jit::Module module;
  std::ostringstream src;

  explicit ScriptBuilder(const std::string& class_name)
      : module(c10::QualifiedName("__torch__.dvlinit." + class_name)) {
    if (!module.hasattr("training"))
      module.register_attribute("training", c10::BoolType::get(), false);
  }

  /// Registers a frozen float copy of `t` and returns the expression naming it.
  std::string add(const std::string& name, const torch::Tensor& t) {
    module.register_parameter(
        name, t.detach().to(torch::kCPU, torch::kFloat).clone().set_requires_grad(false),
        /*is_buffer=*/false);
    return "self." + name;
  }
  std::string add_buffer(const std::string& name, const torch::Tensor& t) {
    module.register_buffer(name, t.detach().to(torch::kCPU, torch::kFloat).clone());
    return "self." + name;
  }
};

/// BN folded into the convolution before it, in double so that folding adds no error of its own:
/// w' = w * gamma / sqrt(var + eps), b' = beta + (b - mean) * gamma / sqrt(var + eps).
std::pair<torch::Tensor, torch::Tensor> fold_bn(const torch::Tensor& conv_weight,
                                                const torch::Tensor& conv_bias,
                                                const nn::BatchNorm1d& bn) {
  TORCH_CHECK(bn->options.affine() && bn->options.track_running_stats(),
              "fold_bn: BN needs affine and running stats");
  const auto w = conv_weight.detach().to(torch::kDouble);
  const auto gamma = bn->weight.detach().to(torch::kDouble);
  const auto beta = bn->bias.detach().to(torch::kDouble);
  const auto mean = bn->running_mean.detach().to(torch::kDouble);
  const auto var = bn->running_var.detach().to(torch::kDouble);
  const auto scale = gamma / torch::sqrt(var + bn->options.eps());
  std::vector<int64_t> shape(static_cast<std::size_t>(w.dim()), 1);
  shape[0] = -1;
  const auto b =
      conv_bias.defined() ? conv_bias.detach().to(torch::kDouble) : torch::zeros_like(mean);
  return {w * scale.view(shape), beta + (b - mean) * scale};
}

std::vector<double> to_vector(const torch::Tensor& t) {
  const auto c = t.detach().to(torch::kCPU, torch::kDouble).contiguous();
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}

int64_t count_parameters(const nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

/// The export's own keys merged over the caller's; a caller key that contradicts one is a bug
/// upstream.
json merge_metadata(const json& caller, json own) {
  if (!caller.is_null() && !caller.is_object())
    throw std::invalid_argument("export_torchscript: metadata must be a JSON object, got " +
                                caller.dump());
  json out = caller.is_object() ? caller : json::object();
  const double rate_hz = out.value("rate_hz", 1.0);
  if (!(rate_hz > 0.0))
    throw std::invalid_argument("export_torchscript: rate_hz must be > 0, got " +
                                std::to_string(rate_hz));
  own["rate_hz"] = rate_hz;
  own["window_s"] = own.at("window").get<double>() / rate_hz;
  for (auto it = own.begin(); it != own.end(); ++it) {
    if (out.contains(it.key()) && out[it.key()] != it.value() && it.key() != "rate_hz")
      throw std::invalid_argument("export_torchscript: metadata key '" + it.key() + "' is " +
                                  out[it.key()].dump() + " but the model has " + it.value().dump());
    out[it.key()] = it.value();
  }
  return out;
}

/// Defines the source, checks it runs, and saves atomically with metadata.json.
void finish(ScriptBuilder& b, const json& metadata, const std::filesystem::path& file,
            int64_t window) {
  b.module.define(b.src.str());
  b.module.eval();
  {
    // A smoke run catches source/shape mistakes here rather than in the inference tool.
    torch::NoGradGuard no_grad;
    b.module.forward({torch::zeros({1, 6, window})});
  }
  PendingFile out(file);
  torch::jit::ExtraFilesMap extra{{kMetadataFile, metadata.dump(2)}};
  b.module.save(out.write_path().string(), extra);
  out.commit();
  spdlog::info("exported {} model (window {} samples) to {}",
               metadata.at("kind").get<std::string>(), window, file.string());
}

// A single window (batch 1) goes through addmv: GEMM with a one-column right-hand side runs
// several times slower than the matrix-vector product on the same weights.
constexpr const char* kLinearSource =
    R"(def _linear(self, x: Tensor, w: Tensor, b: Tensor) -> Tensor:
        if x.size(0) == 1:
            return torch.addmv(b, w, x[0]).unsqueeze(0)
        return torch.addmm(b, x, w.t())
)";

// A convolution over a short input as one matrix product (short_conv.hpp): the input positions
// [first, first + used) flattened, times the matrix, viewed as [B, C_out, length_out].
constexpr const char* kShortSource =
    R"(def _short(self, x: Tensor, w: Tensor, b: Tensor, first: int, used: int, length_out: int) -> Tensor:
        y = self._linear(x[:, :, first:first + used].flatten(1), w, b)
        return y.view(x.size(0), -1, length_out)
)";

std::string window_assert(const std::string& what, int64_t window) {
  std::ostringstream s;
  s << "        assert x.dim() == 3 and x.size(1) == 6 and x.size(2) == " << window << ", \""
    << what << " expects input [B, 6, " << window << "]\"\n";
  return s.str();
}

/// ResAlignNet's trunk as `_head(x) -> (fc output, pre-alignment rotation)`, BatchNorm folded;
/// the convolutions stored as ShortConvPlan matrices are described in the returned JSON.
json resalign_trunk(ScriptBuilder& b, const ResAlignNetImpl& net, const std::string& mean,
                    const std::string& std_) {
  const auto& o = net.options;
  auto& s = b.src;
  s << "def _head(self, x: Tensor) -> Tuple[Tensor, Tensor]:\n"
    << window_assert("ResAlignNet", o.window());
  if (o.prealign()) {
    s << "        x, q = self._prealign(x)\n";
  }
  s << "        x = (x - " << mean << ") / " << std_ << "\n";
  {
    auto [w, bias] = fold_bn(net.stem_conv->weight, {}, net.stem_bn);
    s << "        x = torch.relu(torch.conv1d(x, " << b.add("stem_w", w) << ", "
      << b.add("stem_b", bias) << ", 2, " << o.stem_kernel() / 2 << "))\n";
  }
  s << "        x = torch.max_pool1d(x, 3, 2, 1)\n";
  const auto blocks = net.blocks();
  // The layers stored as ShortConvPlan matrices, with their plans: enough to rebuild the
  // convolution weight from `<name>_m` (the taps no sample meets at this window are not stored).
  json short_layers = json::object();
  // A convolution of the block: its ShortConvPlan's matrix (from the folded weight) or conv1d.
  auto conv = [&](const std::string& name, const std::string& input,
                  const std::optional<ShortConvPlan>& plan, const torch::Tensor& w,
                  const torch::Tensor& bias, int64_t stride, int64_t padding) {
    std::ostringstream e;
    if (plan) {
      const auto taps = plan->taps.contiguous();
      short_layers[name] = {
          {"length_in", plan->length_in},
          {"length_out", plan->length_out},
          {"first", plan->first},
          {"used", plan->used},
          {"kernel", w.size(2)},
          {"taps", std::vector<int64_t>(taps.data_ptr<int64_t>(),
                                        taps.data_ptr<int64_t>() + taps.numel())}};
      e << "self._short(" << input << ", " << b.add(name + "_m", short_conv_matrix(w, *plan))
        << ", " << b.add(name + "_b", short_conv_bias(bias, *plan)) << ", " << plan->first << ", "
        << plan->used << ", " << plan->length_out << ")";
    } else {
      e << "torch.conv1d(" << input << ", " << b.add(name + "_w", w) << ", "
        << b.add(name + "_b", bias) << ", " << stride << ", " << padding << ")";
    }
    return e.str();
  };
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    const auto& blk = *blocks[i];
    const std::string p = "block" + std::to_string(i) + "_";
    auto [w1, b1] = fold_bn(blk.conv1->weight, {}, blk.bn1);
    auto [w2, b2] = fold_bn(blk.conv2->weight, {}, blk.bn2);
    s << "        y = torch.relu(" << conv(p + "conv1", "x", blk.plan1, w1, b1, blk.stride, 1)
      << ")\n";
    s << "        y = " << conv(p + "conv2", "y", blk.plan2, w2, b2, 1, 1) << "\n";
    if (blk.has_projection()) {
      auto [ws, bs] = fold_bn(blk.shortcut_conv->weight, {}, blk.shortcut_bn);
      s << "        x = torch.relu(y + "
        << conv(p + "shortcut", "x", blk.plan_shortcut, ws, bs, blk.stride, 0) << ")\n";
    } else {
      s << "        x = torch.relu(y + x)\n";
    }
  }
  s << "        h = self._linear(x.mean(2), " << b.add("fc_w", net.fc->weight) << ", "
    << b.add("fc_b", net.fc->bias) << ")\n";
  s << "        return h, " << (o.prealign() ? "q" : "h") << "\n";
  return short_layers;
}

json resalign_metadata(const ResAlignNetImpl& net, json short_layers) {
  const auto& o = net.options;
  return {
      {"kind", kKindResAlignNet},
      {"protocol", kProtocol},
      {"window", o.window()},
      {"architecture",
       {{"in_channels", o.in_channels()},
        {"base_channels", o.base_channels()},
        {"blocks_per_stage", o.blocks_per_stage()},
        {"stem_kernel", o.stem_kernel()},
        {"outputs", o.outputs()},
        {"prealign", o.prealign()},
        {"uncertainty", o.uncertainty()},
        {"parameters", count_parameters(net)}}},
      {"normalisation",
       {{"input_mean", to_vector(net.input_mean)}, {"input_std", to_vector(net.input_std)}}},
      {"input", "[B, 6, W]: v_b_ref xyz (m/s), v_d_meas xyz (m/s)"},
      {"output", "[B, 3]: phi, theta, psi of T_d^b (deg)"},
      {"methods", o.uncertainty() ? json::array({"forward", "predict"}) : json::array({"forward"})},
      {"predict",
       o.uncertainty()
           ? json("[B, 6]: phi, theta, psi of T_d^b (deg), then the 1-sigma of each (deg)")
           : json(nullptr)},
      {"sigma_scale", o.uncertainty() ? json(to_vector(net.sigma_scale)) : json(nullptr)},
      {"batchnorm_folded", true},
      {"short_conv", std::move(short_layers)}};
}

}  // namespace

void export_torchscript(const ResAlignNet& model, const json& metadata,
                        const std::filesystem::path& file) {
  const auto& net = *model;
  const auto& o = net.options;
  TORCH_CHECK(o.in_channels() == 6,
              "export_torchscript: ResAlignNet export needs 6 input channels, got ",
              o.in_channels());
  torch::NoGradGuard no_grad;
  ScriptBuilder b("ResAlignNet");
  const auto mean = b.add_buffer("input_mean", net.input_mean.view({1, -1, 1}));
  const auto std_ = b.add_buffer("input_std", net.input_std.view({1, -1, 1}));

  auto& s = b.src;
  // The trunk is _head(x) -> (fc output, pre-alignment rotation); forward and predict read it.
  const int64_t n_out = o.outputs();
  std::ostringstream bounds;
  bounds.precision(17);
  bounds << kLogSigmaMin << ", " << kLogSigmaMax;
  const std::string angles = o.prealign()
                                 ? "self._compose(h[:, 0:" + std::to_string(n_out) + "], q)"
                                 : "h[:, 0:" + std::to_string(n_out) + "]";
  s << "def forward(self, x):\n"
    << "        h, q = self._head(x)\n"
    << "        return " << angles << "\n";
  if (o.uncertainty()) {
    const auto scale = b.add_buffer("sigma_scale", net.sigma_scale.view({1, -1}));
    s << "def predict(self, x):\n"
      << "        h, q = self._head(x)\n"
      << "        sigma = torch.exp(h[:, " << n_out << ":" << 2 * n_out << "].clamp("
      << bounds.str() << ")) * " << scale << "\n"
      << "        return torch.cat([" << angles << ", sigma], 1)\n";
  }
  json short_layers = resalign_trunk(b, net, mean, std_);
  s << kShortSource << kLinearSource;
  if (o.prealign()) s << kPrealignSource;
  finish(b, merge_metadata(metadata, resalign_metadata(net, std::move(short_layers))), file,
         o.window());
}

namespace {

/// DCNet's head 1 (the DVL minus reference channels), on `h1`.
void dcnet_head1(ScriptBuilder& b, const DCNetImpl& net, const std::string& slope) {
  const auto& o = net.options;
  auto& s = b.src;
  // The dilated layers as undilated products (exact): PyTorch's dilated convolution is a slow
  // generic path, several times slower than the rest of DCNet together at batch 1.
  int64_t length = o.window();
  for (std::size_t i = 0; i < net.head1->size(); ++i) {
    const auto conv = net.head1->ptr<nn::Conv1dImpl>(i);
    const std::string p = "head1_" + std::to_string(i) + "_";
    const int64_t k = o.kernel_size(), d = i == 0 ? o.head1_dilation() : 1;
    const int64_t out_length = length - d * (k - 1);
    std::string call;
    if (d > 1) {
      // im2col by k slices (tap-major rows), times the weight as [C_out, k * C_in].
      const auto& w = conv->weight;
      std::ostringstream cols;
      for (int64_t j = 0; j < k; ++j)
        cols << (j ? ", " : "") << "h1[:, :, " << j * d << ":" << j * d + out_length << "]";
      call = "torch.matmul(" + b.add(p + "m", w.permute({0, 2, 1}).reshape({w.size(0), -1})) +
             ", torch.cat([" + cols.str() + "], 1)) + " +
             b.add(p + "b", conv->bias.view({1, -1, 1}));
    } else {
      call = "torch.conv1d(h1, " + b.add(p + "w", conv->weight) + ", " +
             b.add(p + "b", conv->bias) + ")";
    }
    s << "        h1 = torch.leaky_relu(" << call << ", " << slope << ")\n";
    length = out_length;
  }
}

json dcnet_metadata(const DCNetImpl& net) {
  const auto& o = net.options;
  return {
      {"kind", kKindDCNet},
      {"protocol", kProtocol},
      {"window", o.window()},
      {"architecture",
       {{"head1_channels", o.head1_channels()},
        {"head1_layers", o.head1_layers()},
        {"head1_dilation", o.head1_dilation()},
        {"head2_channels", o.head2_channels()},
        {"head2_layers", o.head2_layers()},
        {"kernel_size", o.kernel_size()},
        {"fc_hidden", o.fc_hidden()},
        {"negative_slope", o.negative_slope()},
        {"dropout", o.dropout()},
        {"k_scale", o.k_scale()},
        {"b_scale", o.b_scale()},
        {"uncertainty", o.uncertainty()},
        {"parameters", count_parameters(net)}}},
      {"normalisation",
       {{"input_mean", to_vector(net.input_mean)},
        {"input_std", to_vector(net.input_std)},
        {"diff_std", to_vector(net.diff_std)}}},
      {"input", "[B, 6, W]: v_b_ref xyz (m/s), u = T_d^b v_d_meas xyz (m/s)"},
      {"output", "[B, 6]: k_x, k_y, k_z (fraction), b_x, b_y, b_z (m/s); v_hat = (1 + k) .* u + b"},
      {"methods", o.uncertainty() ? json::array({"forward", "calibrate", "predict"})
                                  : json::array({"forward", "calibrate"})},
      {"predict", o.uncertainty()
                      ? json("[B, 12]: the 6 terms, then the 1-sigma of each (fraction, m/s)")
                      : json(nullptr)},
      {"sigma_scale", o.uncertainty() ? json(to_vector(net.sigma_scale)) : json(nullptr)},
      {"batchnorm_folded", false}};
}

}  // namespace

void export_torchscript(const DCNet& model, const json& metadata,
                        const std::filesystem::path& file) {
  const auto& net = *model;
  const auto& o = net.options;
  torch::NoGradGuard no_grad;
  ScriptBuilder b("DCNet");
  const auto mean = b.add_buffer("input_mean", net.input_mean.view({1, 6, 1}));
  const auto std_ = b.add_buffer("input_std", net.input_std.view({1, 6, 1}));
  const auto diff_std = b.add_buffer("diff_std", net.diff_std.view({1, 3, 1}));
  const auto scale = b.add_buffer("output_scale", net.output_scale.view({1, 6}));
  std::ostringstream slope_s;
  slope_s.precision(17);
  slope_s << o.negative_slope();
  const std::string slope = slope_s.str();

  auto& s = b.src;
  std::ostringstream bounds;
  bounds.precision(17);
  bounds << kLogSigmaMin << ", " << kLogSigmaMax;
  s << "def forward(self, x):\n"
    << "        return self._head(x)[:, 0:6] * " << scale << "\n";
  if (o.uncertainty()) {
    const auto sigma_scale = b.add_buffer("sigma_scale", net.sigma_scale.view({1, 6}));
    s << "def predict(self, x):\n"
      << "        y = self._head(x)\n"
      << "        sigma = torch.exp(y[:, 6:12].clamp(" << bounds.str() << ")) * " << scale << " * "
      << sigma_scale << "\n"
      << "        return torch.cat([y[:, 0:6] * " << scale << ", sigma], 1)\n";
  }
  s << "def _head(self, x):\n" << window_assert("DCNet", o.window());
  s << "        xn = (x - " << mean << ") / " << std_ << "\n";
  s << "        h1 = (x[:, 3:6, :] - x[:, 0:3, :]) / " << diff_std << "\n";
  dcnet_head1(b, net, slope);
  // Head 2's first layer pairs row r with row r + 3 of the 6 rows: on the rows viewed as
  // [2, 3] (pair member, axis) it is an undilated convolution with 2 input channels.
  s << "        h2 = xn.view(xn.size(0), 2, 3, " << o.window() << ")\n";
  for (std::size_t i = 0; i < net.head2->size(); ++i) {
    const auto conv = net.head2->ptr<nn::Conv2dImpl>(i);
    const std::string p = "head2_" + std::to_string(i) + "_";
    const auto w = i == 0 ? conv->weight.reshape({conv->weight.size(0), 2, 1, -1}) : conv->weight;
    s << "        h2 = torch.leaky_relu(torch.conv2d(h2, " << b.add(p + "w", w) << ", "
      << b.add(p + "b", conv->bias) << "), " << slope << ")\n";
  }
  s << "        y = torch.cat([h1.flatten(1), h2.flatten(1)], 1)\n";
  const std::size_t n_fc = net.fc->size();
  for (std::size_t i = 0; i < n_fc; ++i) {
    const auto lin = net.fc->ptr<nn::LinearImpl>(i);
    const std::string p = "fc" + std::to_string(i) + "_";
    const std::string call =
        "self._linear(y, " + b.add(p + "w", lin->weight) + ", " + b.add(p + "b", lin->bias) + ")";
    if (i + 1 < n_fc) {
      s << "        y = torch.leaky_relu(" << call << ", " << slope << ")\n";
    } else {
      s << "        return " << call << "\n";
    }
  }
  s << kLinearSource;
  s << "def calibrate(self, x):\n"
    << "        terms = self.forward(x)\n"
    << "        k = terms[:, 0:3].unsqueeze(2)\n"
    << "        b = terms[:, 3:6].unsqueeze(2)\n"
    << "        return (1.0 + k) * x[:, 3:6, :] + b\n";

  finish(b, merge_metadata(metadata, dcnet_metadata(net)), file, o.window());
}

}  // namespace dvlinit::models
