#include "dvlinit/models/import.hpp"

#include <stdexcept>

namespace dvlinit::models {

namespace {

namespace nn = torch::nn;

/// A parameter or buffer of the scripted module, as float on the CPU.
torch::Tensor attr(const torch::jit::Module& m, const std::string& name, const std::string& file) {
  if (!m.hasattr(name))
    throw std::runtime_error(file + ": expected the exported parameter '" + name +
                             "' (an export of this architecture by dvlinit's export_torchscript)");
  return m.attr(name).toTensor().detach().to(torch::kCPU, torch::kFloat).clone();
}

void assign(torch::Tensor& target, const torch::Tensor& value, const std::string& what,
            const std::string& file) {
  if (target.sizes() != value.sizes())
    throw std::runtime_error(file + ": parameter " + what + " has shape " +
                             std::to_string(value.numel()) + " elements " +
                             c10::str(value.sizes()) + ", the architecture expects " +
                             c10::str(target.sizes()));
  torch::NoGradGuard no_grad;
  target.copy_(value);
}

/// The [C_out, C_in, kernel] weight of a ShortConvPlan matrix (short_conv.hpp), unused taps 0.
torch::Tensor weight_from_matrix(const torch::Tensor& M, const ShortConvPlan& plan, int64_t co,
                                 int64_t ci, int64_t kernel) {
  // [C_out * L_out, C_in * used] -> [C_out, L_out, C_in, used] -> [C_out, C_in, L_out * used]
  const auto cols =
      M.view({co, plan.length_out, ci, plan.used}).permute({0, 2, 1, 3}).reshape({co, ci, -1});
  auto w = torch::zeros({co, ci, kernel});
  w.index_copy_(2, plan.taps,
                cols);  // a tap met by several (t', t) pairs gets the same value each time
  return w;
}

/// A folded convolution back into conv + an identity BatchNorm carrying the bias.
void load_folded(nn::Conv1d& conv, nn::BatchNorm1d& bn, const torch::Tensor& w,
                 const torch::Tensor& b, const std::string& what, const std::string& file) {
  assign(conv->weight, w, what + " weight", file);
  torch::NoGradGuard no_grad;
  bn->weight.fill_(1.0);
  assign(bn->bias, b.flatten(), what + " bias", file);
  bn->running_mean.zero_();
  bn->running_var.fill_(1.0 - bn->options.eps());
}

/// The model's kind must be `kind`; a metadata key missing or of the wrong type names the file.
template <class F>
auto with_metadata(const LoadedModel& model, const std::string& file, const char* kind, F build) {
  const std::string got = model.metadata.value("kind", "");
  if (got != kind)
    throw std::runtime_error(file + ": expected a " + std::string(kind) +
                             " model to import, got '" + got + "'");
  try {
    return build(model.metadata);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(file + ": metadata.json does not describe a " + std::string(kind) +
                             " export of this version: " + e.what());
  }
}

}  // namespace

ResAlignNet import_resalignnet(const LoadedModel& model, const std::string& file) {
  return with_metadata(model, file, kKindResAlignNet, [&](const nlohmann::json& meta) {
    const auto& a = meta.at("architecture");
    const auto& norm = meta.at("normalisation");
    ResAlignNet net(ResAlignNetOptions(meta.at("window").get<int64_t>())
                        .in_channels(a.at("in_channels").get<int64_t>())
                        .base_channels(a.at("base_channels").get<int64_t>())
                        .blocks_per_stage(a.at("blocks_per_stage").get<std::vector<int64_t>>())
                        .stem_kernel(a.at("stem_kernel").get<int64_t>())
                        .outputs(a.at("outputs").get<int64_t>())
                        .prealign(a.value("prealign", false))
                        .uncertainty(a.value("uncertainty", false))
                        .input_mean(norm.at("input_mean").get<std::vector<double>>())
                        .input_std(norm.at("input_std").get<std::vector<double>>()));
    const auto& m = model.module;
    load_folded(net->stem_conv, net->stem_bn, attr(m, "stem_w", file), attr(m, "stem_b", file),
                "stem", file);
    auto blocks = net->blocks();
    for (std::size_t i = 0; i < blocks.size(); ++i) {
      BasicBlock1dImpl& blk = *blocks[i].get();
      const std::string p = "block" + std::to_string(i) + "_";
      auto conv = [&](nn::Conv1d& c, nn::BatchNorm1d& bn, const std::optional<ShortConvPlan>& plan,
                      const std::string& name) {
        const auto& w = c->weight;
        const torch::Tensor weight = plan
                                         ? weight_from_matrix(attr(m, p + name + "_m", file), *plan,
                                                              w.size(0), w.size(1), w.size(2))
                                         : attr(m, p + name + "_w", file);
        torch::Tensor bias = attr(m, p + name + "_b", file);
        if (plan)
          bias = bias.view({w.size(0), plan->length_out}).select(1, 0);  // repeat_interleave'd
        load_folded(c, bn, weight, bias, p + name, file);
      };
      conv(blk.conv1, blk.bn1, blk.plan1, "conv1");
      conv(blk.conv2, blk.bn2, blk.plan2, "conv2");
      if (blk.has_projection())
        conv(blk.shortcut_conv, blk.shortcut_bn, blk.plan_shortcut, "shortcut");
    }
    assign(net->fc->weight, attr(m, "fc_w", file), "fc weight", file);
    assign(net->fc->bias, attr(m, "fc_b", file), "fc bias", file);
    if (net->options.uncertainty())
      assign(net->sigma_scale, attr(m, "sigma_scale", file).flatten(), "sigma_scale", file);
    net->eval();
    return net;
  });
}

DCNet import_dcnet(const LoadedModel& model, const std::string& file) {
  return with_metadata(model, file, kKindDCNet, [&](const nlohmann::json& meta) {
    const auto& a = meta.at("architecture");
    const auto& norm = meta.at("normalisation");
    DCNet net(DCNetOptions(meta.at("window").get<int64_t>())
                  .head1_channels(a.at("head1_channels").get<int64_t>())
                  .head1_layers(a.at("head1_layers").get<int64_t>())
                  .head1_dilation(a.at("head1_dilation").get<int64_t>())
                  .head2_channels(a.at("head2_channels").get<int64_t>())
                  .head2_layers(a.at("head2_layers").get<int64_t>())
                  .kernel_size(a.at("kernel_size").get<int64_t>())
                  .fc_hidden(a.at("fc_hidden").get<std::vector<int64_t>>())
                  .negative_slope(a.at("negative_slope").get<double>())
                  .dropout(a.at("dropout").get<double>())
                  .k_scale(a.at("k_scale").get<double>())
                  .b_scale(a.at("b_scale").get<double>())
                  .uncertainty(a.value("uncertainty", false))
                  .input_mean(norm.at("input_mean").get<std::vector<double>>())
                  .input_std(norm.at("input_std").get<std::vector<double>>())
                  .diff_std(norm.at("diff_std").get<std::vector<double>>()));
    const auto& m = model.module;
    for (std::size_t i = 0; i < net->head1->size(); ++i) {
      auto conv = net->head1->ptr<nn::Conv1dImpl>(i);
      const std::string p = "head1_" + std::to_string(i) + "_";
      const auto& w = conv->weight;
      // A dilated layer was stored as [C_out, k * C_in], tap-major.
      const torch::Tensor weight =
          m.hasattr(p + "m")
              ? attr(m, p + "m", file).view({w.size(0), w.size(2), w.size(1)}).permute({0, 2, 1})
              : attr(m, p + "w", file);
      assign(conv->weight, weight.contiguous(), p + "weight", file);
      assign(conv->bias, attr(m, p + "b", file).flatten(), p + "bias", file);
    }
    for (std::size_t i = 0; i < net->head2->size(); ++i) {
      auto conv = net->head2->ptr<nn::Conv2dImpl>(i);
      const std::string p = "head2_" + std::to_string(i) + "_";
      assign(conv->weight, attr(m, p + "w", file).reshape(conv->weight.sizes()), p + "weight",
             file);
      assign(conv->bias, attr(m, p + "b", file), p + "bias", file);
    }
    for (std::size_t i = 0; i < net->fc->size(); ++i) {
      auto lin = net->fc->ptr<nn::LinearImpl>(i);
      const std::string p = "fc" + std::to_string(i) + "_";
      assign(lin->weight, attr(m, p + "w", file), p + "weight", file);
      assign(lin->bias, attr(m, p + "b", file), p + "bias", file);
    }
    if (net->options.uncertainty())
      assign(net->sigma_scale, attr(m, "sigma_scale", file).flatten(), "sigma_scale", file);
    net->eval();
    return net;
  });
}

void freeze_batchnorm(torch::nn::Module& module) {
  for (const auto& m : module.modules(/*include_self=*/true))
    if (dynamic_cast<torch::nn::BatchNorm1dImpl*>(m.get())) m->eval();
}

}  // namespace dvlinit::models
