// bench_flops: the FLOP count of one window through each network, derived from
// its layers (models/include/dvlinit/models): the networks are built with their
// default options at window W, each Conv1d/Conv2d/Linear/BatchNorm1d layer is
// run once on a zero batch of 1 to get its output shape, and counted as
//   Conv:      2 * (C_in / groups) * prod(kernel) * C_out * prod(output size), + C_out *
//   prod(output size) with bias Linear:    2 * in * out, + out with bias BatchNorm: 2 per output
//   element (scale and shift, as at inference)
// Activations, pooling, residual adds and the input normalisation are not
// counted (< 0.5 % of either network). Training is counted as 3 x the forward
// pass (backward: the gradients of the inputs and of the weights, each about a
// forward); the optimizer step and the gradient clipping are not counted.
// A convolution that dvlinit runs as a short-convolution matrix product
// (models/include/dvlinit/models/short_conv.hpp) multiplies no padding: its
// executed count is 2 * C_in * C_out * L_out * used (+ bias adds). The totals
// "forward_flops" (the formula above for every layer, what PyTorch's convolution
// does) and "forward_flops_executed" (what dvlinit does) give both.
// bench/flops_python.py counts the same layers with forward hooks in Python.
//   bench_flops [W]   -> one JSON object on stdout
#include <torch/torch.h>

#include <cstdio>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/models/dcnet.hpp"
#include "dvlinit/models/resalignnet.hpp"

namespace nn = torch::nn;
using nlohmann::json;

namespace {

struct Counter {
  json layers = json::array();
  int64_t total = 0, executed = 0;

  void add(const std::string& name, const std::string& type, int64_t flops, const at::Tensor& out,
           int64_t executed_flops = -1) {
    if (executed_flops < 0) executed_flops = flops;
    layers.push_back({{"name", name},
                      {"type", type},
                      {"flops", flops},
                      {"executed_flops", executed_flops},
                      {"output", out.sizes().vec()}});
    total += flops;
    executed += executed_flops;
  }

  template <typename Conv>
  at::Tensor conv(const std::string& name, Conv c, const at::Tensor& x,
                  const std::optional<dvlinit::models::ShortConvPlan>& plan = std::nullopt) {
    const auto y = c->forward(x);
    const auto& o = c->options;
    int64_t k = 1;
    for (auto v : *o.kernel_size()) k *= v;
    const int64_t out_elems = y.numel() / y.size(0);  // C_out * prod(output size), per window
    const int64_t bias = o.bias() ? out_elems : 0;
    const int64_t macs = (o.in_channels() / o.groups()) * k * out_elems;
    const int64_t executed_macs =
        plan ? o.in_channels() * o.out_channels() * plan->macs_per_channel_pair() : macs;
    add(name, plan ? "short_conv" : "conv", 2 * macs + bias, y, 2 * executed_macs + bias);
    return y;
  }

  at::Tensor linear(const std::string& name, nn::Linear l, const at::Tensor& x) {
    const auto y = l->forward(x);
    const auto& o = l->options;
    add(name, "linear", 2 * o.in_features() * o.out_features() + (o.bias() ? o.out_features() : 0),
        y);
    return y;
  }

  at::Tensor bn(const std::string& name, nn::BatchNorm1d b, const at::Tensor& x) {
    const auto y = b->forward(x);
    add(name, "batchnorm", 2 * (y.numel() / y.size(0)), y);
    return y;
  }
};

/// The counts of a network: the FLOPs of a forward pass and of a training step (3 x), the same as
/// dvlinit executes them (short convolutions multiply no padding), parameters, and the layers.
json summary(const Counter& c, const torch::nn::Module& net) {
  int64_t params = 0;
  for (const auto& p : net.parameters()) params += p.numel();
  return {{"forward_flops", c.total},
          {"train_flops", 3 * c.total},
          {"forward_flops_executed", c.executed},
          {"train_flops_executed", 3 * c.executed},
          {"parameters", params},
          {"layers", c.layers}};
}

json count_resalignnet(int64_t w) {
  auto net = dvlinit::models::ResAlignNet(dvlinit::models::ResAlignNetOptions(w));
  net->eval();
  Counter c;
  auto x = torch::zeros({1, net->options.in_channels(), w});
  x = torch::relu(c.bn("stem_bn", net->stem_bn, c.conv("stem_conv", net->stem_conv, x)));
  x = torch::max_pool1d(x, 3, 2, 1);  // as in ResAlignNetImpl::forward (no module: not counted)
  auto blocks = net->blocks();
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    auto& b = *blocks[i];
    const std::string p = "block" + std::to_string(i) + ".";
    auto y = c.bn(p + "bn1", b.bn1, c.conv(p + "conv1", b.conv1, x, b.plan1));
    c.bn(p + "bn2", b.bn2, c.conv(p + "conv2", b.conv2, torch::relu(y), b.plan2));
    if (b.has_projection())
      c.bn(p + "shortcut_bn", b.shortcut_bn,
           c.conv(p + "shortcut_conv", b.shortcut_conv, x, b.plan_shortcut));
    x = blocks[i]->forward(x);  // the block's own output for the next block
  }
  c.linear("fc", net->fc, x.mean(2));
  return summary(c, *net);
}

json count_dcnet(int64_t w) {
  auto net = dvlinit::models::DCNet(dvlinit::models::DCNetOptions(w));
  net->eval();
  Counter c;
  auto h1 = torch::zeros({1, 3, w});
  for (std::size_t i = 0; i < net->head1->size(); ++i) {
    auto conv = nn::Conv1d(net->head1->ptr<nn::Conv1dImpl>(i));
    h1 = c.conv("head1." + std::to_string(i), conv, h1);
  }
  auto h2 = torch::zeros({1, 1, 6, w});
  for (std::size_t i = 0; i < net->head2->size(); ++i) {
    auto conv = nn::Conv2d(net->head2->ptr<nn::Conv2dImpl>(i));
    h2 = c.conv("head2." + std::to_string(i), conv, h2);
  }
  auto y = torch::cat({h1.flatten(1), h2.flatten(1)}, 1);
  for (std::size_t i = 0; i < net->fc->size(); ++i) {
    auto lin = nn::Linear(net->fc->ptr<nn::LinearImpl>(i));
    y = c.linear("fc." + std::to_string(i), lin, y);
  }
  return summary(c, *net);
}

}  // namespace

int main(int argc, char** argv) {
  const int64_t w = argc > 1 ? std::stoll(argv[1]) : 25;
  torch::NoGradGuard no_grad;
  const json out = {
      {"window", w},
      {"convention",
       "2 FLOPs per multiply-add of Conv/Linear, + bias adds, BatchNorm 2 per element; "
       "training = 3 x forward (optimizer not counted)"},
      {"resalignnet", count_resalignnet(w)},
      {"dcnet", count_dcnet(w)}};
  std::printf("%s\n", out.dump().c_str());
}
