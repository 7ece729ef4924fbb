#include "dvlinit/models/dcnet.hpp"

#include "dvlinit/models/resalignnet.hpp"

namespace dvlinit::models {
namespace {
namespace nn = torch::nn;
}  // namespace

DCNetImpl::DCNetImpl(DCNetOptions options_) : options(std::move(options_)) { reset(); }

int64_t DCNetImpl::head1_features() const {
  const auto& o = options;
  const int64_t len = o.window() - (o.kernel_size() - 1) * o.head1_dilation() -
                      (o.head1_layers() - 1) * (o.kernel_size() - 1);
  return o.head1_channels() * len;
}

int64_t DCNetImpl::head2_features() const {
  const auto& o = options;
  const int64_t len = o.window() - o.head2_layers() * (o.kernel_size() - 1);
  return o.head2_channels() * 3 * len;  // three axis pairs
}

void DCNetImpl::reset() {
  const auto& o = options;
  TORCH_CHECK(o.head1_layers() >= 1 && o.head2_layers() >= 1,
              "DCNet: need at least one layer per head, got ", o.head1_layers(), " and ",
              o.head2_layers());
  TORCH_CHECK(o.head1_channels() > 0 && o.head2_channels() > 0 && o.kernel_size() > 0 &&
                  o.head1_dilation() > 0,
              "DCNet: channels, kernel_size and dilation must be positive");
  TORCH_CHECK(head1_features() > 0 && head2_features() > 0, "DCNet: window ", o.window(),
              " is too short for the convolution heads (kernel ", o.kernel_size(), ", dilation ",
              o.head1_dilation(), ")");
  TORCH_CHECK(o.dropout() >= 0.0 && o.dropout() < 1.0, "DCNet: dropout must be in [0, 1), got ",
              o.dropout());
  TORCH_CHECK(o.input_mean().size() == 6 && o.input_std().size() == 6,
              "DCNet: input_mean/input_std need 6 values, got ", o.input_mean().size(), "/",
              o.input_std().size());
  for (double s : o.input_std()) TORCH_CHECK(s > 0.0, "DCNet: input_std must be > 0, got ", s);
  TORCH_CHECK(o.diff_std().size() == 3, "DCNet: diff_std needs 3 values, got ",
              o.diff_std().size());
  for (double s : o.diff_std()) TORCH_CHECK(s > 0.0, "DCNet: diff_std must be > 0, got ", s);

  input_mean = register_buffer("input_mean", torch::tensor(o.input_mean(), torch::kFloat));
  input_std = register_buffer("input_std", torch::tensor(o.input_std(), torch::kFloat));
  diff_std = register_buffer("diff_std", torch::tensor(o.diff_std(), torch::kFloat));
  output_scale = register_buffer(
      "output_scale", torch::tensor(std::vector<double>{o.k_scale(), o.k_scale(), o.k_scale(),
                                                        o.b_scale(), o.b_scale(), o.b_scale()},
                                    torch::kFloat));

  head1 = register_module("head1", nn::ModuleList());
  for (int64_t i = 0; i < o.head1_layers(); ++i) {
    head1->push_back(nn::Conv1d(
        nn::Conv1dOptions(i == 0 ? 3 : o.head1_channels(), o.head1_channels(), o.kernel_size())
            .dilation(i == 0 ? o.head1_dilation() : 1)));
  }
  head2 = register_module("head2", nn::ModuleList());
  for (int64_t i = 0; i < o.head2_layers(); ++i) {
    // First layer: height 2 dilated by 3 pairs row r (reference axis) with row r+3 (DVL axis).
    auto opts =
        i == 0 ? nn::Conv2dOptions(1, o.head2_channels(), {2, o.kernel_size()}).dilation({3, 1})
               : nn::Conv2dOptions(o.head2_channels(), o.head2_channels(), {1, o.kernel_size()});
    head2->push_back(nn::Conv2d(opts));
  }
  fc = register_module("fc", nn::ModuleList());
  int64_t in = head1_features() + head2_features();
  for (int64_t width : o.fc_hidden()) {
    TORCH_CHECK(width > 0, "DCNet: fc_hidden widths must be positive, got ", width);
    fc->push_back(nn::Linear(in, width));
    in = width;
  }
  fc->push_back(nn::Linear(in, o.uncertainty() ? 12 : 6));
  dropout = register_module("dropout", nn::Dropout(o.dropout()));
  if (o.uncertainty()) {
    sigma_scale = register_buffer("sigma_scale", torch::ones({6}));
    // Start the sigmas at about half the output scale (the stated prior's order), not at
    // exp(noise).
    torch::NoGradGuard no_grad;
    auto last = fc->ptr<nn::LinearImpl>(fc->size() - 1);
    last->weight.slice(0, 6).mul_(0.01);
    last->bias.slice(0, 6).fill_(std::log(0.5));
  }
}

torch::Tensor DCNetImpl::forward(const torch::Tensor& x) {
  TORCH_CHECK(x.dim() == 3 && x.size(1) == 6 && x.size(2) == options.window(),
              "DCNet: expected input [B, 6, ", options.window(), "], got ", x.sizes());
  const double slope = options.negative_slope();
  const auto xn = (x - input_mean.view({1, 6, 1})) / input_std.view({1, 6, 1});

  auto h1 = (x.slice(1, 3, 6) - x.slice(1, 0, 3)) / diff_std.view({1, 3, 1});
  for (const auto& m : *head1) h1 = torch::leaky_relu(m->as<nn::Conv1d>()->forward(h1), slope);
  auto h2 = xn.unsqueeze(1);
  for (const auto& m : *head2) h2 = torch::leaky_relu(m->as<nn::Conv2d>()->forward(h2), slope);

  auto y = torch::cat({h1.flatten(1), h2.flatten(1)}, 1);
  const auto n = fc->size();
  for (std::size_t i = 0; i + 1 < n; ++i)
    y = dropout(torch::leaky_relu(fc->ptr<nn::LinearImpl>(i)->forward(y), slope));
  const auto head = fc->ptr<nn::LinearImpl>(n - 1)->forward(y);
  const auto terms = head.slice(1, 0, 6) * output_scale;
  if (!options.uncertainty()) return terms;
  return torch::cat(
      {terms, head.slice(1, 6, 12).clamp(kLogSigmaMin, kLogSigmaMax) + torch::log(output_scale)},
      1);
}

torch::Tensor DCNetImpl::calibrate(const torch::Tensor& terms, const torch::Tensor& u_b) {
  TORCH_CHECK(terms.dim() == 2 && terms.size(1) == 6,
              "DCNet::calibrate: expected terms [B, 6], got ", terms.sizes());
  TORCH_CHECK(u_b.dim() == 3 && u_b.size(1) == 3 && u_b.size(0) == terms.size(0),
              "DCNet::calibrate: expected u [", terms.size(0), ", 3, W], got ", u_b.sizes());
  const auto k = terms.slice(1, 0, 3).unsqueeze(2);
  const auto b = terms.slice(1, 3, 6).unsqueeze(2);
  return (1.0 + k) * u_b + b;
}

void DCNetImpl::pretty_print(std::ostream& stream) const {
  const auto& o = options;
  stream << "dvlinit::models::DCNet(window=" << o.window() << ", head1=" << o.head1_layers() << "x"
         << o.head1_channels() << " (dilation " << o.head1_dilation()
         << "), head2=" << o.head2_layers() << "x" << o.head2_channels()
         << ", kernel=" << o.kernel_size() << ", fc=[";
  for (std::size_t i = 0; i < o.fc_hidden().size(); ++i)
    stream << (i ? "," : "") << o.fc_hidden()[i];
  stream << "], slope=" << o.negative_slope() << ", dropout=" << o.dropout()
         << ", k_scale=" << o.k_scale() << ", b_scale=" << o.b_scale()
         << (o.uncertainty() ? ", uncertainty=true" : "") << ")";
}

torch::Tensor dcnet_loss(const torch::Tensor& terms, const torch::Tensor& input) {
  TORCH_CHECK(input.dim() == 3 && input.size(1) == 6, "dcnet_loss: expected input [B, 6, W], got ",
              input.sizes());
  const auto v_hat = DCNetImpl::calibrate(terms.slice(1, 0, 6), input.slice(1, 3, 6));
  return (v_hat - input.slice(1, 0, 3)).pow(2).mean();
}

}  // namespace dvlinit::models
