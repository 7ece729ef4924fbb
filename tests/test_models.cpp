// Tests of dvlinit::models: ResAlignNet, DCNet, their TorchScript export and loader.
// LibTorch first: its glog defines CHECK, which Catch's CHECK must replace.
#include <torch/script.h>
#include <torch/torch.h>
#undef CHECK

#include <catch2/catch.hpp>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "dvlinit/core/geometry.hpp"
#include "dvlinit/core/sha256.hpp"
#include "dvlinit/models/dcnet.hpp"
#include "dvlinit/models/export.hpp"
#include "dvlinit/models/import.hpp"
#include "dvlinit/models/prealign.hpp"
#include "dvlinit/models/resalignnet.hpp"
#include "dvlinit/models/short_conv.hpp"
#include "dvlinit/models/torchscript_io.hpp"
#include "test_helpers.hpp"

using dvlinit::sha256_file;
using dvlinit::sha256_hex;
using namespace dvlinit::models;
using dvlinit::test::TempDir;

namespace {

void setup(uint64_t seed) {
  torch::set_num_threads(2);
  torch::manual_seed(seed);
}

int64_t count_parameters(const torch::nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

/// Every parameter got a gradient with at least one non-zero entry.
void require_gradients_everywhere(const torch::nn::Module& m) {
  for (const auto& p : m.named_parameters()) {
    INFO("parameter " << p.key());
    REQUIRE(p.value().grad().defined());
    CHECK(p.value().grad().abs().max().item<double>() > 0.0);
  }
}

/// Random running statistics and affine terms on every BN layer, so that folding is really tested.
void randomise_batchnorm(torch::nn::Module& m) {
  torch::NoGradGuard no_grad;
  for (const auto& child : m.modules(/*include_self=*/false)) {
    if (auto* bn = dynamic_cast<torch::nn::BatchNorm1dImpl*>(child.get())) {
      bn->running_mean.uniform_(-0.5, 0.5);
      bn->running_var.uniform_(0.5, 2.0);
      bn->weight.uniform_(0.5, 1.5);
      bn->bias.uniform_(-0.2, 0.2);
    }
  }
}

/// DCNet inputs `[B, 6, W]` whose reference is `(1 + k) .* u + b` for per-window terms `[B, 6]`.
std::pair<torch::Tensor, torch::Tensor> dcnet_windows(int64_t batch, int64_t window) {
  const auto v0 = torch::stack(
      {torch::empty({batch}).uniform_(0.5, 2.0), torch::empty({batch}).uniform_(-0.3, 0.3),
       torch::empty({batch}).uniform_(-0.1, 0.1)},
      1);
  const auto u = v0.unsqueeze(2) + 0.05 * torch::randn({batch, 3, window});
  const auto terms = torch::empty({batch, 6}).uniform_(-0.01, 0.01);
  const auto ref = DCNetImpl::calibrate(terms, u);
  return {torch::cat({ref, u}, 1), terms};
}

void write_f32(const std::filesystem::path& file, const torch::Tensor& t) {
  const auto c = t.detach().to(torch::kFloat).contiguous();
  std::ofstream out(file, std::ios::binary);
  out.write(reinterpret_cast<const char*>(c.data_ptr<float>()),
            static_cast<std::streamsize>(c.numel() * 4));
  REQUIRE(out.good());
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "<no exception>";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

const std::vector<double> kMean = {1.0, 0.1, -0.05, 0.9, 0.12, -0.04};
const std::vector<double> kStd = {0.6, 0.3, 0.1, 0.55, 0.35, 0.12};
/// The head-1 difference is of the order of the terms: 1 % of ~1 m/s plus ~1 cm/s.
const std::vector<double> kDiffStd = {0.01, 0.01, 0.01};

}  // namespace

// ---------------------------------------------------------------- ResAlignNet

TEST_CASE("ResAlignNet output shape for 25 and 50 sample windows", "[resalign]") {
  setup(1);
  for (int64_t w : {25, 50}) {
    ResAlignNet net{ResAlignNetOptions(w)};
    net->eval();
    torch::NoGradGuard no_grad;
    const auto y = net->forward(torch::randn({4, 6, w}));
    CHECK(y.sizes() == torch::IntArrayRef({4, 3}));
    CHECK(torch::isfinite(y).all().item<bool>());
  }
}

TEST_CASE("ResAlignNet has the ResNet-18 parameter count and checks its input", "[resalign]") {
  setup(2);
  ResAlignNet net(ResAlignNetOptions(25));
  // stem 2688+128, stages 49664 + 181504 + 723456 + 2888704, fc 1539.
  CHECK(count_parameters(*net) == 3847683);
  CHECK(net->blocks().size() == 8);
  CHECK(net->blocks()[2]->has_projection());
  CHECK_FALSE(net->blocks()[1]->has_projection());
  CHECK(net->buffers().size() >= 2);  // normalisation buffers travel with the model

  const auto wrong_window = error_of([&] { net->forward(torch::randn({2, 6, 24})); });
  CHECK(contains(wrong_window, "[B, 6, 25]"));
  CHECK(contains(wrong_window, "24"));
  CHECK_THROWS(net->forward(torch::randn({2, 5, 25})));
  const std::vector<double> zero_std = {1, 1, 1, 0, 1, 1}, short_mean = {0, 0};
  CHECK_THROWS(ResAlignNet(ResAlignNetOptions(25).input_std(zero_std)));
  CHECK_THROWS(ResAlignNet(ResAlignNetOptions(25).input_mean(short_mean)));

  std::ostringstream s;
  net->pretty_print(s);
  CHECK(contains(s.str(), "window=25"));
}

TEST_CASE("ResAlignNet gradients reach every parameter", "[resalign]") {
  setup(3);
  ResAlignNet net(ResAlignNetOptions(25));
  net->train();
  const auto y = net->forward(torch::randn({8, 6, 25}));
  torch::mse_loss(y, torch::randn({8, 3})).backward();
  require_gradients_everywhere(*net);
}

TEST_CASE("prealign: Q0 carries the mean DVL direction onto the reference's, no twist",
          "[resalign][prealign]") {
  setup(21);
  auto m = prealign_module();
  const dvlinit::Mat3 T = dvlinit::euler_deg_to_matrix(dvlinit::Vec3(4.0, -5.5, 6.5));  // T_d^b
  // Forward motion at 2 m/s with heave and sway, 25 samples; v_d = T^T v_b.
  auto vb = torch::tensor({2.0, 0.1, -0.05}, torch::kDouble).view({1, 3, 1}) +
            0.05 * torch::randn({1, 3, 25}, torch::kDouble);
  torch::Tensor Tt = torch::empty({3, 3}, torch::kDouble);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) Tt[i][j] = T(j, i);
  const auto vd = torch::matmul(Tt, vb[0]).unsqueeze(0);
  const auto x = torch::cat({vb, vd}, 1).to(torch::kFloat);
  const auto [in, q] = prealign_inputs(m, x);
  REQUIRE(q.sizes() == torch::IntArrayRef({1, 3, 3}));
  const auto Q = q[0].to(torch::kDouble);
  CHECK(torch::allclose(torch::matmul(Q, Q.t()), torch::eye(3, torch::kDouble), 0, 1e-6));
  CHECK(torch::det(Q).item<double>() == Approx(1.0).margin(1e-6));
  // The pre-aligned DVL's mean points along the reference's mean.
  const auto a = in.slice(1, 3, 6).mean(2)[0].to(torch::kDouble), b = vb.mean(2)[0];
  const double angle = std::acos(std::min(1.0, (a.dot(b) / a.norm() / b.norm()).item<double>()));
  CHECK(angle < 1e-5);
  // Minimal: Q0's rotation axis is perpendicular to both directions (no twist about them).
  const auto a0 = x.slice(1, 3, 6).mean(2)[0].to(torch::kDouble);
  const auto axis = torch::stack({Q[2][1] - Q[1][2], Q[0][2] - Q[2][0], Q[1][0] - Q[0][1]});
  CHECK(std::abs(axis.dot(a0 / a0.norm()).item<double>()) < 1e-6);
  CHECK(std::abs(axis.dot(b / b.norm()).item<double>()) < 1e-6);
  // Zero input gives the identity; anti-parallel means stay finite.
  const auto [in0, q0] = prealign_inputs(m, torch::zeros({2, 6, 25}));
  CHECK(torch::equal(q0, torch::eye(3).expand({2, 3, 3})));
  CHECK(torch::isfinite(prealign_inputs(m, torch::cat({vb, -vb}, 1).to(torch::kFloat)).second)
            .all()
            .item<bool>());
}

TEST_CASE("prealign: compose gives the Euler angles of R(e) Q0 (PROTOCOL section 1)",
          "[resalign][prealign]") {
  setup(22);
  auto m = prealign_module();
  const auto e = torch::empty({16, 3}).uniform_(-20.0, 20.0);
  const auto e2 = torch::empty({16, 3}).uniform_(-7.0, 7.0);
  auto q = torch::empty({16, 3, 3});
  for (int i = 0; i < 16; ++i) {
    const auto Q = dvlinit::euler_deg_to_matrix(
        dvlinit::Vec3(e2[i][0].item<double>(), e2[i][1].item<double>(), e2[i][2].item<double>()));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) q[i][r][c] = Q(r, c);
  }
  const auto got = compose_prealigned(m, e, q);
  for (int i = 0; i < 16; ++i) {
    const dvlinit::Vec3 ei(e[i][0].item<double>(), e[i][1].item<double>(), e[i][2].item<double>());
    dvlinit::Mat3 Q;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) Q(r, c) = q[i][r][c].item<double>();
    const dvlinit::Vec3 want = dvlinit::matrix_to_euler_deg(dvlinit::euler_deg_to_matrix(ei) * Q);
    for (int a = 0; a < 3; ++a) CHECK(got[i][a].item<double>() == Approx(want[a]).margin(2e-4));
  }
}

TEST_CASE("ResAlignNet with prealign: output shape, gradients reach every parameter",
          "[resalign][prealign]") {
  setup(23);
  ResAlignNet net(ResAlignNetOptions(25).prealign(true));
  net->train();
  const auto x = torch::cat({torch::full({8, 1, 25}, 2.0), 0.1 * torch::randn({8, 5, 25})}, 1);
  const auto y = net->forward(x);
  REQUIRE(y.sizes() == torch::IntArrayRef({8, 3}));
  torch::mse_loss(y, torch::randn({8, 3})).backward();
  require_gradients_everywhere(*net);
}

TEST_CASE("ResAlignNet overfits 64 windows", "[resalign]") {
  setup(4);
  ResAlignNet net(ResAlignNetOptions(25));
  net->train();
  const auto x = torch::randn({64, 6, 25});
  const auto target = torch::empty({64, 3}).uniform_(-7.0, 7.0);
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3));
  const double initial = torch::mse_loss(net->forward(x), target).item<double>();
  double loss = initial;
  int steps = 0;
  // 10x falls within a few steps (BN in training mode): ask for 100x, a real memorisation.
  for (; steps < 300 && loss > initial / 100.0; ++steps) {
    opt.zero_grad();
    auto l = torch::mse_loss(net->forward(x), target);
    l.backward();
    opt.step();
    loss = l.item<double>();
  }
  INFO("initial " << initial << " final " << loss << " after " << steps << " steps");
  CHECK(loss < initial / 100.0);
}

TEST_CASE("ResAlignNet torch::save / torch::load round trip", "[resalign]") {
  setup(5);
  TempDir dir;
  ResAlignNet a(ResAlignNetOptions(25).input_mean(kMean).input_std(kStd));
  randomise_batchnorm(*a);
  torch::save(a, (dir.path / "a.pt").string());
  torch::manual_seed(99);
  ResAlignNet b(ResAlignNetOptions(25).input_mean(kMean).input_std(kStd));
  torch::load(b, (dir.path / "a.pt").string());
  a->eval();
  b->eval();
  torch::NoGradGuard no_grad;
  const auto x = torch::randn({3, 6, 25});
  CHECK(torch::equal(a->forward(x), b->forward(x)));
  CHECK(torch::equal(a->input_std, b->input_std));

  const auto clone = std::dynamic_pointer_cast<ResAlignNetImpl>(a->clone());
  REQUIRE(clone);
  clone->eval();
  CHECK(torch::equal(a->forward(x), clone->forward(x)));
}

// ---------------------------------------------------------------- DCNet

TEST_CASE("short_conv_plan: which convolutions become one matrix product", "[short_conv]") {
  auto taps = [](const ShortConvPlan& p) {
    const auto t = p.taps.contiguous();
    return std::vector<int64_t>(t.data_ptr<int64_t>(), t.data_ptr<int64_t>() + t.numel());
  };
  // Length 1, 3 taps, padding 1: only the centre tap meets a real sample.
  auto p = short_conv_plan(1, 3, 1, 1);
  REQUIRE(p);
  CHECK(p->length_out == 1);
  CHECK(p->first == 0);
  CHECK(p->used == 1);
  CHECK(taps(*p) == std::vector<int64_t>{1});
  // Length 2, stride 1: out[0] = w1 x0 + w2 x1, out[1] = w0 x0 + w1 x1.
  p = short_conv_plan(2, 3, 1, 1);
  REQUIRE(p);
  CHECK(p->length_out == 2);
  CHECK(taps(*p) == std::vector<int64_t>{1, 2, 0, 1});
  // Length 2, stride 2: out[0] = w1 x0 + w2 x1.
  p = short_conv_plan(2, 3, 2, 1);
  REQUIRE(p);
  CHECK(p->length_out == 1);
  CHECK(taps(*p) == std::vector<int64_t>{1, 2});
  // The 1x1 stride-2 shortcut over 2 samples uses x0 alone.
  p = short_conv_plan(2, 1, 2, 0);
  REQUIRE(p);
  CHECK(p->first == 0);
  CHECK(p->used == 1);
  CHECK(taps(*p) == std::vector<int64_t>{0});
  // Longer inputs would put structural zeros in the matrix: the convolution stays.
  CHECK_FALSE(short_conv_plan(4, 3, 2, 1));
  CHECK_FALSE(short_conv_plan(4, 1, 2, 0));
  CHECK_FALSE(short_conv_plan(3, 3, 1, 1));  // out[0] would meet x2 through a tap past the end
  CHECK_FALSE(short_conv_plan(7, 3, 1, 1));
  CHECK_THROWS(short_conv_plan(0, 3, 1, 1));
}

TEST_CASE("short_conv equals conv1d in values and gradients", "[short_conv]") {
  setup(21);
  struct Case {
    int64_t length, kernel, stride, padding;
  };
  for (const Case c : {Case{1, 3, 1, 1}, Case{2, 3, 1, 1}, Case{2, 3, 2, 1}, Case{2, 1, 2, 0},
                       Case{1, 1, 1, 0}, Case{3, 5, 1, 2}}) {
    INFO("length " << c.length << ", kernel " << c.kernel << ", stride " << c.stride << ", padding "
                   << c.padding);
    const auto plan = short_conv_plan(c.length, c.kernel, c.stride, c.padding);
    REQUIRE(plan);
    const auto opts = torch::TensorOptions().dtype(torch::kDouble).requires_grad(true);
    auto w1 = torch::randn({5, 4, c.kernel}, opts), b1 = torch::randn({5}, opts);
    auto x1 = torch::randn({3, 4, c.length}, opts);
    auto w2 = w1.detach().clone().requires_grad_(), b2 = b1.detach().clone().requires_grad_();
    auto x2 = x1.detach().clone().requires_grad_();
    const auto expected = torch::conv1d(x1, w1, b1, c.stride, c.padding);
    const auto got =
        short_conv(x2, short_conv_matrix(w2, *plan), *plan, short_conv_bias(b2, *plan));
    REQUIRE(got.sizes() == expected.sizes());
    CHECK(torch::allclose(got, expected, 1e-12, 1e-12));
    const auto g = torch::randn_like(expected);
    (expected * g).sum().backward();
    (got * g).sum().backward();
    CHECK(torch::allclose(w2.grad(), w1.grad(), 1e-12, 1e-12));
    CHECK(torch::allclose(b2.grad(), b1.grad(), 1e-12, 1e-12));
    CHECK(torch::allclose(x2.grad(), x1.grad(), 1e-12, 1e-12));
  }
}

TEST_CASE("ResAlignNet with and without short_conv: same function, same gradients",
          "[resalign][short_conv]") {
  setup(22);
  ResAlignNet fast(ResAlignNetOptions(25));
  ResAlignNet plain(ResAlignNetOptions(25).short_conv(false));
  {
    torch::NoGradGuard no_grad;
    auto src = fast->named_parameters(), dst = plain->named_parameters();
    REQUIRE(src.size() == dst.size());
    for (const auto& item : src) dst[item.key()].copy_(item.value());
  }
  std::ostringstream printed;
  printed << *fast->blocks().back();
  CHECK(printed.str().find("short_conv=12") != std::string::npos);
  const auto x = torch::randn({8, 6, 25});
  const auto y_fast = fast->forward(x), y_plain = plain->forward(x);  // training mode: batch stats
  INFO("max abs difference " << (y_fast - y_plain).abs().max().item<double>());
  CHECK(torch::allclose(y_fast, y_plain, 1e-4, 1e-4));
  y_fast.pow(2).sum().backward();
  y_plain.pow(2).sum().backward();
  auto gp = plain->named_parameters();
  for (const auto& item : fast->named_parameters()) {
    INFO(item.key());
    const auto a = item.value().grad(), b = gp[item.key()].grad();
    CHECK(torch::allclose(a, b, 1e-3, 1e-4 * b.abs().max().item<double>()));
  }
}

TEST_CASE("batch_norm_rows equals BatchNorm1d: output, gradients, running buffers", "[resalign]") {
  setup(23);
  for (const int64_t length : {1, 2, 7, 13}) {
    INFO("length " << length);
    torch::nn::BatchNorm1d rows(5), plain(5);
    {
      torch::NoGradGuard no_grad;
      rows->weight.uniform_(0.5, 2.0);
      rows->bias.uniform_(-1.0, 1.0);
      plain->weight.copy_(rows->weight);
      plain->bias.copy_(rows->bias);
    }
    rows->to(torch::kDouble);
    plain->to(torch::kDouble);
    const auto opts = torch::TensorOptions().dtype(torch::kDouble);
    auto x1 = (torch::randn({6, 5, length}, opts) * 3.0 + 1.5).requires_grad_();
    auto x2 = x1.detach().clone().requires_grad_();
    const auto expected = plain(x1), got = batch_norm_rows(rows, x2);
    REQUIRE(got.sizes() == expected.sizes());
    CHECK(torch::allclose(got, expected, 1e-12, 1e-12));
    const auto g = torch::randn_like(expected);
    (expected * g).sum().backward();
    (got * g).sum().backward();
    CHECK(torch::allclose(x2.grad(), x1.grad(), 1e-12, 1e-12));
    CHECK(torch::allclose(rows->weight.grad(), plain->weight.grad(), 1e-12, 1e-12));
    CHECK(torch::allclose(rows->bias.grad(), plain->bias.grad(), 1e-12, 1e-12));
    CHECK(torch::allclose(rows->running_mean, plain->running_mean, 1e-12, 1e-12));
    CHECK(torch::allclose(rows->running_var, plain->running_var, 1e-12, 1e-12));
    CHECK(rows->num_batches_tracked.item<int64_t>() == 1);
    rows->eval();
    plain->eval();
    CHECK(torch::allclose(batch_norm_rows(rows, x2.detach()), plain(x1.detach()), 1e-12, 1e-12));
  }
}

TEST_CASE("DCNet output shape and parameter count", "[dcnet]") {
  setup(6);
  // head1 3424 + head2 1680 + fc (in*128+128) + 33024 + 32896 + 774, in = 32(W-8) + 48(W-6).
  for (auto [w, params] : {std::pair<int64_t, int64_t>{25, 258294}, {50, 514294}}) {
    DCNet net{DCNetOptions(w)};
    net->eval();
    CHECK(count_parameters(*net) == params);
    torch::NoGradGuard no_grad;
    const auto y = net->forward(torch::randn({5, 6, w}));
    CHECK(y.sizes() == torch::IntArrayRef({5, 6}));
    // k_scale/b_scale keep the untrained terms small.
    CHECK(y.abs().max().item<double>() < 0.05);
  }
  DCNet net(DCNetOptions(25));
  CHECK(contains(error_of([&] { net->forward(torch::randn({2, 6, 26})); }), "26"));
  CHECK_THROWS(DCNet(DCNetOptions(8)));  // too short for the heads
  // A 5-sample window (the 5 s networks at 1 Hz): head 1 undilated with one layer, head 2 with
  // two, as scripts/train_all.sh trains it; the export round trip keeps those heads.
  CHECK_THROWS(DCNet(DCNetOptions(5)));
  DCNet short_net(DCNetOptions(5).head1_dilation(1).head1_layers(1).head2_layers(2));
  short_net->eval();
  torch::NoGradGuard no_grad;
  const auto x = torch::randn({3, 6, 5});
  const auto y = short_net->forward(x);
  CHECK(y.sizes() == torch::IntArrayRef({3, 6}));
  TempDir dir;
  export_torchscript(short_net, {{"rate_hz", 1.0}}, dir.path / "dcnet5.pt");
  auto loaded = load_torchscript(dir.path / "dcnet5.pt", "dcnet", 5);
  CHECK(torch::allclose(loaded.module.forward({x}).toTensor(), y, 1e-5, 1e-7));
  CHECK(loaded.metadata.at("architecture").at("head2_layers") == 2);
}

TEST_CASE("DCNet head 2 pairs DVL axis i with reference axis i", "[dcnet]") {
  setup(7);
  DCNet net(DCNetOptions(25));
  torch::NoGradGuard no_grad;
  const auto conv = net->head2->ptr<torch::nn::Conv2dImpl>(0);
  auto x = torch::randn({1, 1, 6, 25});
  const auto y0 = conv->forward(x);
  CHECK(y0.sizes() == torch::IntArrayRef({1, 16, 3, 23}));
  for (int64_t axis = 0; axis < 3; ++axis) {
    for (int64_t row : {axis, axis + 3}) {
      auto xp = x.clone();
      xp.select(2, row).add_(1.0);
      const auto diff = (conv->forward(xp) - y0).abs().amax({0, 1, 3});  // per output row
      for (int64_t r = 0; r < 3; ++r) {
        INFO("input row " << row << " output row " << r);
        CHECK((diff[r].item<double>() > 0.0) == (r == axis));
      }
    }
  }
}

TEST_CASE("DCNet gradients reach every parameter", "[dcnet]") {
  setup(8);
  DCNet net(DCNetOptions(25));
  net->train();
  auto [x, terms] = dcnet_windows(8, 25);
  dcnet_loss(net->forward(x), x).backward();
  require_gradients_everywhere(*net);
}

TEST_CASE("DCNet fixed weights give known outputs", "[dcnet]") {
  setup(9);
  DCNet net(DCNetOptions(25));
  net->eval();
  torch::NoGradGuard no_grad;
  auto last = net->fc->ptr<torch::nn::LinearImpl>(net->fc->size() - 1);
  last->weight.zero_();
  last->bias.zero_();
  const auto x = torch::randn({2, 6, 25});
  CHECK(net->forward(x).abs().max().item<double>() == 0.0);

  // Raw outputs 1..6 scaled by k_scale = b_scale = 0.01.
  last->bias.copy_(torch::tensor({1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f}));
  const auto terms = net->forward(x);
  const auto expected_terms =
      torch::tensor({0.01f, 0.02f, 0.03f, 0.04f, 0.05f, 0.06f}).expand({2, 6});
  CHECK(torch::allclose(terms, expected_terms, 1e-6, 1e-7));

  // v_hat = (1 + k) u + b by hand: u = 2 on x, -1 on y, 0.5 on z.
  const auto u = torch::tensor({2.0f, -1.0f, 0.5f}).view({1, 3, 1}).expand({2, 3, 25});
  const auto v_hat = DCNetImpl::calibrate(terms, u);
  const auto expected =
      torch::tensor({1.01f * 2.0f + 0.04f, 1.02f * -1.0f + 0.05f, 1.03f * 0.5f + 0.06f});
  CHECK(torch::allclose(v_hat.select(2, 7).select(0, 1), expected, 1e-6, 1e-6));

  // Loss: reference 0.1 above v_hat on every axis and sample gives 0.01.
  const auto input = torch::cat({v_hat + 0.1, u}, 1);
  CHECK(dcnet_loss(terms, input).item<double>() == Approx(0.01).epsilon(1e-4));
  CHECK_THROWS(DCNetImpl::calibrate(terms, torch::zeros({2, 6, 25})));
}

TEST_CASE("DCNet overfits 64 windows: the calibrated-velocity loss falls 10x", "[dcnet]") {
  setup(10);
  DCNet net(DCNetOptions(25).diff_std(kDiffStd));
  // Only the loss is judged: u varies by 5 cm/s of white noise about 0.5-2 m/s, which tells k
  // from b too weakly for 300 steps to find them. The terms are judged by the test below, on
  // windows whose speed changes.
  const auto x = dcnet_windows(64, 25).first;
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3));
  // The loss is judged in eval mode (no dropout): the quantity inference sees.
  auto eval_loss = [&] {
    net->eval();
    torch::NoGradGuard no_grad;
    const double l = dcnet_loss(net->forward(x), x).item<double>();
    net->train();
    return l;
  };
  const double initial = eval_loss();
  double loss = initial;
  int steps = 0;
  for (; steps < 300 && loss > initial / 10.0; ++steps) {
    opt.zero_grad();
    dcnet_loss(net->forward(x), x).backward();
    opt.step();
    if (steps % 10 == 9) loss = eval_loss();
  }
  loss = eval_loss();
  INFO("initial " << initial << " final " << loss << " after " << steps << " steps");
  CHECK(loss < initial / 10.0);
}

namespace {

/// DCNet windows `[B, 6, W]` with known terms `[B, 6]` (uniform in +-0.01, fraction and m/s) and a
/// reference `(1 + k) .* u + b + n`, n white of `noise_sd` per sample and axis. With `changing`
/// every axis of u changes within the window (forward speed a ramp of 1-2 m/s about 1-2 m/s; sway
/// and heave one period of a 0.3 and 0.2 m/s sine about offsets of up to 0.3 and 0.1 m/s), so
/// that each axis's k and b are told apart by the window; without, u is constant and only
/// (1 + k) u + b is. Built in double; also returns, per window and axis, the variance the least
/// squares fit of (k, b) to that window has under the noise (the floor no estimator beats):
/// var_k = s^2 N / det, var_b = s^2 sum(u^2) / det, det = N sum(u^2) - (sum u)^2.
struct TermWindows {
  torch::Tensor x, terms;      ///< [B, 6, W] float32, [B, 6] float64
  torch::Tensor var_k, var_b;  ///< [B, 3] float64 (infinite for constant u)
};

TermWindows term_windows(int64_t batch, int64_t window, double noise_sd, bool changing) {
  const auto opt = torch::TensorOptions().dtype(torch::kFloat64);
  const auto t =
      (torch::arange(window, opt) / static_cast<double>(window - 1) - 0.5).view({1, window});
  const auto on = changing ? 1.0 : 0.0;
  auto uni = [&](double lo, double hi) { return torch::empty({batch, 1}, opt).uniform_(lo, hi); };
  const auto sign =
      torch::where(uni(0, 1) < 0.5, -torch::ones({batch, 1}, opt), torch::ones({batch, 1}, opt));
  const double two_pi = 2.0 * dvlinit::kPi;
  const auto ux = uni(1.0, 2.0) + on * sign * uni(1.0, 2.0) * t;
  const auto uy = uni(-0.3, 0.3) + on * 0.3 * torch::sin(two_pi * t + uni(0, two_pi));
  const auto uz = uni(-0.1, 0.1) + on * 0.2 * torch::sin(two_pi * t + uni(0, two_pi));
  const auto u = torch::stack({ux, uy, uz}, 1);  // [B, 3, W]
  TermWindows w;
  w.terms = torch::empty({batch, 6}, opt).uniform_(-0.01, 0.01);
  const auto ref =
      DCNetImpl::calibrate(w.terms, u) + noise_sd * torch::randn({batch, 3, window}, opt);
  w.x = torch::cat({ref, u}, 1).to(torch::kFloat);
  const double n = static_cast<double>(window);
  const auto s1 = u.sum(2), s2 = u.pow(2).sum(2);
  const auto det = n * s2 - s1.pow(2);
  w.var_k = noise_sd * noise_sd * n / det;
  w.var_b = noise_sd * noise_sd * s2 / det;
  return w;
}

/// A small DCNet (no dropout: the fit is judged as inference runs it) trained with the
/// calibrated-velocity loss on the windows for `steps` full-batch Adam steps; its terms on them
/// [B, 6] float64. One thread: at this size a second one only waits (several times slower on a
/// busy machine).
torch::Tensor fitted_terms(const TermWindows& w, int steps) {
  torch::set_num_threads(1);
  DCNet net(DCNetOptions(w.x.size(2))
                .input_mean(kMean)
                .input_std(kStd)
                .diff_std(kDiffStd)
                .head1_channels(16)
                .head2_channels(8)
                .fc_hidden({64})
                .dropout(0.0));
  net->train();
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(2e-3));
  for (int i = 0; i < steps; ++i) {
    opt.zero_grad();
    dcnet_loss(net->forward(w.x), w.x).backward();
    opt.step();
  }
  net->eval();
  torch::NoGradGuard no_grad;
  return net->forward(w.x).to(torch::kFloat64);
}

double rms(const torch::Tensor& t) { return t.pow(2).mean().sqrt().item<double>(); }

}  // namespace

TEST_CASE("DCNet recovers k and b to the noise floor where the speed changes in the window",
          "[dcnet]") {
  // Trained only on the calibrated velocity (dcnet_loss), a network can find each window's terms
  // only where the window tells k from b: per axis the loss is lowest at the least-squares fit of
  // (k, b), whose error has the variances of term_windows. Over the 64 x 3 terms of each kind the
  // RMS error of that fit is E = sqrt(mean var) (computed below: about 5.1e-4 for k, 2.4e-4 m/s
  // for b), with a relative spread of sqrt(2 / 192) / 2 = 5 % (a chi-square of 192 terms); the
  // network's own fitting error adds to it (its regularised fit may also come out a little under
  // E). Measured with this seed: 0.88 E for k, 1.15 E for b. The bound 2 E sits 17 spreads above
  // the larger; the second bound, 0.4 of the terms' own RMS (0.0058, uniform in +-0.01; measured
  // 0.08 and 0.05 of it), is what a network that cannot tell k from b does not reach: the
  // constant-speed control below, the same network and training, is left at 0.9 of it.
  setup(14);
  constexpr double kNoise = 0.0005;  // m/s per sample and axis
  constexpr int kSteps = 1500;       // about 15 s on one core
  const TermWindows w = term_windows(64, 25, kNoise, true);
  const auto terms = fitted_terms(w, kSteps);
  const double floor_k = std::sqrt(w.var_k.mean().item<double>());
  const double floor_b = std::sqrt(w.var_b.mean().item<double>());
  const double err_k = rms(terms.slice(1, 0, 3) - w.terms.slice(1, 0, 3));
  const double err_b = rms(terms.slice(1, 3, 6) - w.terms.slice(1, 3, 6));
  const double spread_k = rms(w.terms.slice(1, 0, 3)), spread_b = rms(w.terms.slice(1, 3, 6));
  INFO("k: RMS error " << err_k << ", noise floor " << floor_k << ", terms' RMS " << spread_k);
  INFO("b: RMS error " << err_b << " m/s, noise floor " << floor_b << ", terms' RMS " << spread_b);
  CHECK(err_k < 2.0 * floor_k);
  CHECK(err_b < 2.0 * floor_b);
  CHECK(err_k < 0.4 * spread_k);
  CHECK(err_b < 0.4 * spread_b);

  // The control: the same on windows of constant u, where only (1 + k) u + b is determined.
  setup(14);
  const TermWindows c = term_windows(64, 25, kNoise, false);
  const auto control = fitted_terms(c, kSteps);
  const double ctrl_k = rms(control.slice(1, 0, 3) - c.terms.slice(1, 0, 3));
  INFO("constant-speed control: k RMS error " << ctrl_k << " (terms' RMS "
                                              << rms(c.terms.slice(1, 0, 3)) << ")");
  CHECK(ctrl_k > 0.4 * rms(c.terms.slice(1, 0, 3)));
}

TEST_CASE("DCNet torch::save / torch::load round trip", "[dcnet]") {
  setup(11);
  TempDir dir;
  DCNet a(DCNetOptions(25).input_mean(kMean).input_std(kStd).k_scale(0.02));
  torch::save(a, (dir.path / "a.pt").string());
  torch::manual_seed(123);
  DCNet b(DCNetOptions(25).input_mean(kMean).input_std(kStd).k_scale(0.02));
  torch::load(b, (dir.path / "a.pt").string());
  a->eval();
  b->eval();
  torch::NoGradGuard no_grad;
  const auto x = torch::randn({3, 6, 25});
  CHECK(torch::equal(a->forward(x), b->forward(x)));
}

// ---------------------------------------------------------------- export

namespace {

ResAlignNet trained_resalignnet(int64_t window, bool prealign = false) {
  ResAlignNet net(ResAlignNetOptions(window).input_mean(kMean).input_std(kStd).prealign(prealign));
  net->train();
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3));
  for (int i = 0; i < 3; ++i) {
    opt.zero_grad();
    torch::mse_loss(net->forward(torch::randn({16, 6, window})), torch::randn({16, 3})).backward();
    opt.step();
  }
  randomise_batchnorm(*net);
  net->eval();
  return net;
}

DCNet trained_dcnet(int64_t window) {
  DCNet net(DCNetOptions(window).input_mean(kMean).input_std(kStd).diff_std(kDiffStd));
  net->train();
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3));
  for (int i = 0; i < 3; ++i) {
    auto [x, terms] = dcnet_windows(16, window);
    opt.zero_grad();
    dcnet_loss(net->forward(x), x).backward();
    opt.step();
  }
  net->eval();
  return net;
}

torch::Tensor random_input(int64_t batch, int64_t window) {
  return torch::tensor(kMean).to(torch::kFloat).view({1, 6, 1}) + torch::randn({batch, 6, window});
}

torch::Tensor script_call(torch::jit::Module& m, const std::string& method,
                          const torch::Tensor& x) {
  torch::NoGradGuard no_grad;
  return m.get_method(method)({x}).toTensor();
}

/// The scripted ResAlignNet gives the C++ module's output on a batch and on a single window
/// (the matrix-vector path of the scripted layers), within atol (rtol 1e-5).
void check_export_matches(ResAlignNet& net, torch::jit::Module& scripted, double atol) {
  const auto x = random_input(7, 25);
  torch::NoGradGuard no_grad;
  const auto expected = net->forward(x);
  const auto got = script_call(scripted, "forward", x);
  INFO("max abs difference " << (got - expected).abs().max().item<double>());
  CHECK(torch::allclose(got, expected, 1e-5, atol));
  CHECK(expected.abs().max().item<double>() > 1e-3);  // a non-trivial output
  const auto one = x.slice(0, 2, 3);
  CHECK(torch::allclose(script_call(scripted, "forward", one), net->forward(one), 1e-5, atol));
}

}  // namespace

TEST_CASE("Exported ResAlignNet matches the C++ module and carries its metadata",
          "[export][resalign]") {
  setup(12);
  TempDir dir;
  auto net = trained_resalignnet(25);
  const auto file = dir.path / "resalign.pt";
  const nlohmann::json meta = {{"rate_hz", 1.0},
                               {"training", {{"trajectories", {1, 3, 4, 5, 6}}, {"epochs", 3}}}};
  export_torchscript(net, meta, file);
  for (const auto& e : std::filesystem::directory_iterator(dir.path))
    CHECK(e.path().filename() == "resalign.pt");  // the temporary file was renamed away

  auto loaded = load_torchscript(file, "resalignnet", 25);
  check_export_matches(net, loaded.module, 1e-5);

  const auto& m = loaded.metadata;
  CHECK(m.at("kind") == "resalignnet");
  CHECK(m.at("protocol") == "dvlinit-akit-v1");
  CHECK(m.at("window") == 25);
  CHECK(m.at("rate_hz") == 1.0);
  CHECK(m.at("window_s") == 25.0);
  CHECK(m.at("architecture").at("parameters") == 3847683);
  // Stage 3 but its first conv and shortcut, all of stage 4.
  CHECK(m.at("short_conv").size() == 8);
  CHECK(m.at("short_conv").at("block7_conv2").at("taps") == std::vector<int>{1});
  CHECK((m.at("architecture").at("blocks_per_stage") == std::vector<int>{2, 2, 2, 2}));
  CHECK(m.at("normalisation").at("input_std").get<std::vector<double>>()[2] == Approx(0.1));
  CHECK(m.at("training").at("epochs") == 3);
  CHECK(loaded.sha256 == sha256_file(file));
  CHECK(loaded.sha256.size() == 64);
  // The scripted forward keeps the window check.
  CHECK_THROWS(script_call(loaded.module, "forward", random_input(1, 24)));
}

TEST_CASE("Exported ResAlignNet with prealign matches the C++ module",
          "[export][resalign][prealign]") {
  setup(13);
  TempDir dir;
  auto net = trained_resalignnet(25, true);
  const auto file = dir.path / "resalign.pt";
  export_torchscript(net, {{"rate_hz", 1.0}}, file);
  auto loaded = load_torchscript(file, "resalignnet", 25);
  CHECK(loaded.metadata.at("architecture").at("prealign") == true);
  check_export_matches(net, loaded.module, 1e-4);
  const auto x = random_input(7, 25);
  torch::NoGradGuard no_grad;
  const auto expected = net->forward(x);
  // Without prealign the same weights give another function: the layer is really in the file.
  ResAlignNet plain(ResAlignNetOptions(25).input_mean(kMean).input_std(kStd));
  torch::load(plain, [&] {
    const auto f = (dir.path / "w.pt").string();
    torch::save(net, f);
    return f;
  }());
  plain->eval();
  CHECK((plain->forward(x) - expected).abs().max().item<double>() > 1e-3);
}

TEST_CASE("Exported DCNet matches the C++ module, forward and calibrate", "[export][dcnet]") {
  setup(13);
  TempDir dir;
  auto net = trained_dcnet(25);
  const auto file = dir.path / "dcnet.pt";
  export_torchscript(net, {{"rate_hz", 2.0}, {"config", {{"lr", 1e-3}}}}, file);
  auto loaded = load_torchscript(file, "dcnet", 25);
  auto [x, terms] = dcnet_windows(6, 25);
  torch::NoGradGuard no_grad;
  const auto expected = net->forward(x);
  CHECK(torch::allclose(script_call(loaded.module, "forward", x), expected, 1e-5, 1e-7));
  const auto one = x.slice(0, 4, 5);
  CHECK(torch::allclose(script_call(loaded.module, "forward", one), net->forward(one), 1e-5, 1e-7));
  CHECK(torch::allclose(script_call(loaded.module, "calibrate", x),
                        DCNetImpl::calibrate(expected, x.slice(1, 3, 6)), 1e-5, 1e-6));
  CHECK(loaded.metadata.at("window_s") == 12.5);
  CHECK(loaded.metadata.at("architecture").at("k_scale") == 0.01);
  CHECK(loaded.metadata.at("config").at("lr") == 1e-3);
  CHECK(loaded.metadata.at("normalisation").at("diff_std").get<std::vector<double>>()[1] ==
        Approx(0.01));
}

TEST_CASE("Heads with uncertainty: mean and log sigma, the loss trains the mean as the MSE does",
          "[uncertainty]") {
  setup(21);
  ResAlignNet r(
      ResAlignNetOptions(25).input_mean(kMean).input_std(kStd).prealign(true).uncertainty(true));
  DCNet d(DCNetOptions(25).input_mean(kMean).input_std(kStd).diff_std(kDiffStd).uncertainty(true));
  const auto x = random_input(5, 25);
  const auto ro = r->forward(x), dout = d->forward(x);
  CHECK(ro.sizes() == torch::IntArrayRef({5, 6}));
  CHECK(dout.sizes() == torch::IntArrayRef({5, 12}));
  // Fresh heads start near the stated prior (4 deg) and half the output scale, not at exp(noise).
  CHECK(torch::exp(ro.slice(1, 3, 6)).mean().item<double>() == Approx(4.0).epsilon(0.2));
  CHECK(torch::exp(dout.slice(1, 6, 9)).mean().item<double>() == Approx(0.005).epsilon(0.3));
  // The loss: mean((mu - y)^2 / unit^2) + mean(log s + 0.5 (mu - y)^2 / s^2), the second term
  // with the error detached, so that d loss / d mu is that of the MSE alone.
  auto out = torch::tensor({{1.0, 2.0, std::log(0.5), std::log(2.0)}}, torch::requires_grad());
  const auto y = torch::tensor({{0.5, 2.5}});
  const auto loss = mean_sigma_loss(out, y, 0.5);
  const double expected =
      (1.0 + 1.0) / 2 + (std::log(0.5) + 0.5 * 0.25 / 0.25 + std::log(2.0) + 0.5 * 0.25 / 4.0) / 2;
  CHECK(loss.item<double>() == Approx(expected).epsilon(1e-6));
  loss.backward();
  CHECK(out.grad()[0][0].item<double>() == Approx(2 * 0.5 / 0.25 / 2).epsilon(1e-6));  // MSE only
  CHECK(out.grad()[0][2].item<double>() ==
        Approx((1 - 0.25 / 0.25) / 2).epsilon(1e-6));  // d/d log s
  CHECK(out.grad()[0][3].item<double>() == Approx((1 - 0.25 / 4.0) / 2).epsilon(1e-6));
  // Without sigmas it is the MSE.
  CHECK(mean_sigma_loss(torch::tensor({{1.0, 2.0}}), y, 1.0).item<double>() == Approx(0.25));
  // sigma_calibration: the RMS of error / sigma per output (2 and 0.5 here).
  const auto errs = torch::tensor({{2.0, 0.5}, {-2.0, -0.5}});
  const auto cal =
      sigma_calibration(torch::cat({errs, torch::zeros({2, 2})}, 1), torch::zeros({2, 2}));
  CHECK(cal[0].item<double>() == Approx(2.0));
  CHECK(cal[1].item<double>() == Approx(0.5));
}

TEST_CASE("Exported heads with uncertainty: forward the mean, predict the mean and sigma",
          "[export][uncertainty]") {
  setup(22);
  TempDir dir;
  ResAlignNet r(
      ResAlignNetOptions(25).input_mean(kMean).input_std(kStd).prealign(true).uncertainty(true));
  DCNet d(DCNetOptions(25).input_mean(kMean).input_std(kStd).diff_std(kDiffStd).uncertainty(true));
  randomise_batchnorm(*r);
  {
    torch::NoGradGuard no_grad;
    r->sigma_scale.copy_(torch::tensor({1.5, 0.5, 2.0}));
    d->sigma_scale.copy_(torch::tensor({1.1, 1.2, 1.3, 0.7, 0.8, 0.9}));
  }
  r->eval();
  d->eval();
  export_torchscript(r, nlohmann::json::object(), dir.path / "r.pt");
  export_torchscript(d, nlohmann::json::object(), dir.path / "d.pt");
  auto rl = load_torchscript(dir.path / "r.pt", "resalignnet", 25);
  auto dl = load_torchscript(dir.path / "d.pt", "dcnet", 25);
  CHECK(rl.metadata.at("architecture").at("uncertainty") == true);
  CHECK(rl.metadata.at("sigma_scale").get<std::vector<double>>()[2] == Approx(2.0));
  const auto x = random_input(4, 25);
  torch::NoGradGuard no_grad;
  const auto ro = r->forward(x), dout = d->forward(x);
  const auto r_sigma = torch::exp(ro.slice(1, 3, 6)) * r->sigma_scale;
  const auto d_sigma = torch::exp(dout.slice(1, 6, 12)) * d->sigma_scale;
  CHECK(torch::allclose(script_call(rl.module, "forward", x), ro.slice(1, 0, 3), 1e-4, 1e-4));
  CHECK(torch::allclose(script_call(rl.module, "predict", x),
                        torch::cat({ro.slice(1, 0, 3), r_sigma}, 1), 1e-4, 1e-4));
  CHECK(torch::allclose(script_call(dl.module, "forward", x), dout.slice(1, 0, 6), 1e-5, 1e-7));
  CHECK(torch::allclose(script_call(dl.module, "predict", x),
                        torch::cat({dout.slice(1, 0, 6), d_sigma}, 1), 1e-5, 1e-7));
  // A file without uncertainty has no predict.
  export_torchscript(ResAlignNet(ResAlignNetOptions(25)), nlohmann::json::object(),
                     dir.path / "plain.pt");
  CHECK_FALSE(load_torchscript(dir.path / "plain.pt", "resalignnet", 25)
                  .module.find_method("predict")
                  .has_value());
}

TEST_CASE("Import of an exported model gives back a module with the same function",
          "[export][import]") {
  setup(23);
  TempDir dir;
  for (const bool prealign : {false, true}) {
    ResAlignNet r(
        ResAlignNetOptions(25).input_mean(kMean).input_std(kStd).prealign(prealign).uncertainty(
            prealign));
    randomise_batchnorm(*r);
    r->eval();
    const auto f = dir.path / "r.pt";
    export_torchscript(r, nlohmann::json::object(), f);
    const auto loaded = load_torchscript(f, "resalignnet", 25);
    ResAlignNet back = import_resalignnet(loaded, f.string());
    const auto x = random_input(6, 25);
    torch::NoGradGuard no_grad;
    INFO("prealign " << prealign);
    // Folded BN, short convolutions rebuilt from their matrices: the same outputs in eval mode.
    CHECK(torch::allclose(back->forward(x), r->forward(x), 1e-4, 1e-4));
    CHECK(back->options.prealign() == prealign);
    // And the import is trainable: every parameter takes a gradient in training mode with the
    // statistics frozen, and the frozen BatchNorm keeps the function.
    back->train();
    freeze_batchnorm(*back);
    CHECK(torch::allclose(back->forward(x), r->forward(x), 1e-4, 1e-4));
  }
  DCNet d(DCNetOptions(25).input_mean(kMean).input_std(kStd).diff_std(kDiffStd).uncertainty(true));
  d->eval();
  const auto f = dir.path / "d.pt";
  export_torchscript(d, nlohmann::json::object(), f);
  DCNet back = import_dcnet(load_torchscript(f, "dcnet", 25), f.string());
  const auto x = random_input(6, 25);
  torch::NoGradGuard no_grad;
  CHECK(torch::allclose(back->forward(x), d->forward(x), 1e-5, 1e-7));
  // A file of another architecture is refused with its name.
  CHECK(contains(error_of([&] {
                   import_dcnet(load_torchscript(dir.path / "r.pt", "resalignnet", 25), "r.pt");
                 }),
                 "r.pt"));
}

TEST_CASE("Loading checks kind, window, protocol and the file format", "[export]") {
  setup(14);
  TempDir dir;
  const auto dc_file = dir.path / "dcnet.pt";
  export_torchscript(DCNet(DCNetOptions(25)), nlohmann::json::object(), dc_file);

  const auto kind = error_of([&] { load_torchscript(dc_file, "resalignnet", 25); });
  CHECK(contains(kind, "expected a resalignnet model, got dcnet"));
  CHECK(contains(kind, dc_file.string()));

  const auto window = error_of([&] { load_torchscript(dc_file, "dcnet", 50); });
  CHECK(contains(window, "50"));
  CHECK(contains(window, "25"));
  CHECK_NOTHROW(load_torchscript(dc_file, "dcnet", std::nullopt));

  const auto text = dir.path / "notes.txt";
  std::ofstream(text) << "this is not a model\n";
  const auto not_ts = error_of([&] { load_torchscript(text, "dcnet", 25); });
  CHECK(contains(not_ts, text.string()));
  CHECK(contains(not_ts, "not a TorchScript model"));

  CHECK(contains(error_of([&] { load_torchscript(dir.path / "missing.pt", "dcnet", 25); }),
                 "missing.pt"));

  // TorchScript without metadata, and with the wrong protocol.
  torch::jit::Module bare("__torch__.Bare");
  bare.define("def forward(self, x):\n    return x\n");
  bare.save((dir.path / "bare.pt").string());
  CHECK(contains(error_of([&] { load_torchscript(dir.path / "bare.pt", "dcnet", 25); }),
                 "metadata.json"));
  bare.save((dir.path / "old.pt").string(),
            {{"metadata.json", R"({"kind": "dcnet", "protocol": "dvlinit-v0", "window": 25})"}});
  const auto protocol = error_of([&] { load_torchscript(dir.path / "old.pt", "dcnet", 25); });
  CHECK(contains(protocol, "dvlinit-akit-v1"));
  CHECK(contains(protocol, "dvlinit-v0"));
}

TEST_CASE("Export rejects metadata that contradicts the model", "[export]") {
  setup(15);
  TempDir dir;
  CHECK_THROWS_AS(export_torchscript(DCNet(DCNetOptions(25)), nlohmann::json({{"window", 50}}),
                                     dir.path / "a.pt"),
                  std::invalid_argument);
  CHECK_THROWS_AS(export_torchscript(DCNet(DCNetOptions(25)),
                                     nlohmann::json({{"kind", "resalignnet"}}), dir.path / "a.pt"),
                  std::invalid_argument);
  CHECK_FALSE(std::filesystem::exists(dir.path / "a.pt"));
}

TEST_CASE("SHA-256 of known vectors", "[export]") {
  CHECK(sha256_hex("") == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  CHECK(sha256_hex("abc") == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  CHECK(sha256_hex(std::string(1000, 'a')) ==
        "41edece42d63e8d9bf515a9ba6932e1c20cbc9f5a5d134645adb5db1b9737ea3");
}

// Hidden from the default run; CTest runs it as test_models_python.
TEST_CASE("Python torch.jit.load reproduces the exported models", "[export][.python]") {
  setup(16);
  const std::string python = "/usr/bin/python3";
  DVLINIT_NEEDS(dvlinit::test::run(python + " -c 'import torch'") == 0,
                python << " cannot import torch");
  TempDir dir;
  const std::string script = std::string(DVLINIT_SOURCE_DIR) + "/tests/python/check_torchscript.py";
  auto check = [&](const std::string& name, const std::string& kind, const std::string& method,
                   const torch::Tensor& x, const torch::Tensor& y, const char* tol = "1e-5") {
    write_f32(dir.path / (name + ".in.f32"), x);
    write_f32(dir.path / (name + ".out.f32"), y);
    std::ostringstream cmd;
    cmd << python << " '" << script << "' '" << (dir.path / (name + ".pt")).string() << "' --kind "
        << kind << " --method " << method << " --input '"
        << (dir.path / (name + ".in.f32")).string() << "' --shape " << x.size(0) << "," << x.size(1)
        << "," << x.size(2) << " --expected '" << (dir.path / (name + ".out.f32")).string()
        << "' --tol " << tol;
    std::string out;
    const int rc = dvlinit::test::run(cmd.str(), &out);
    INFO(cmd.str() << "\n" << out);
    CHECK(rc == 0);
  };

  auto align = trained_resalignnet(25);
  auto aligned = trained_resalignnet(25, /*prealign=*/true);
  auto calib = trained_dcnet(25);
  torch::NoGradGuard no_grad;
  export_torchscript(align, nlohmann::json::object(), dir.path / "align.pt");
  const auto xa = random_input(4, 25);
  check("align", "resalignnet", "forward", xa, align->forward(xa));
  // With the prealign layer (its TorchScript methods run in Python too); the C++ module keeps BN
  // unfolded, hence the tolerance of the prealign export test.
  export_torchscript(aligned, nlohmann::json::object(), dir.path / "prealign.pt");
  check("prealign", "resalignnet", "forward", xa, aligned->forward(xa), "1e-4");

  export_torchscript(calib, nlohmann::json::object(), dir.path / "calib.pt");
  auto [xc, terms] = dcnet_windows(4, 25);
  const auto tc = calib->forward(xc);
  check("calib", "dcnet", "forward", xc, tc);
  check("calib", "dcnet", "calibrate", xc, DCNetImpl::calibrate(tc, xc.slice(1, 3, 6)));

  // The heads with uncertainty: predict gives the means and the sigmas in Python as in C++.
  ResAlignNet ru(
      ResAlignNetOptions(25).input_mean(kMean).input_std(kStd).prealign(true).uncertainty(true));
  DCNet du(DCNetOptions(25).input_mean(kMean).input_std(kStd).diff_std(kDiffStd).uncertainty(true));
  ru->eval();
  du->eval();
  export_torchscript(ru, nlohmann::json::object(), dir.path / "ru.pt");
  export_torchscript(du, nlohmann::json::object(), dir.path / "du.pt");
  const auto ro = ru->forward(xa), dout = du->forward(xc);
  check("ru", "resalignnet", "predict", xa,
        torch::cat({ro.slice(1, 0, 3), torch::exp(ro.slice(1, 3, 6))}, 1), "1e-4");
  check("du", "dcnet", "predict", xc,
        torch::cat({dout.slice(1, 0, 6), torch::exp(dout.slice(1, 6, 12))}, 1));

  // The checker itself must fail on a wrong expectation.
  write_f32(dir.path / "bad.out.f32", tc + 1e-3);
  std::ostringstream bad;
  bad << python << " '" << script << "' '" << (dir.path / "calib.pt").string()
      << "' --kind dcnet --input '" << (dir.path / "calib.in.f32").string()
      << "' --shape 4,6,25 --expected '" << (dir.path / "bad.out.f32").string() << "'";
  CHECK(dvlinit::test::run(bad.str()) == 1);
}
