#include "dvlinit/pipeline/neural.hpp"

#include <torch/script.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "dvlinit/models/torchscript_io.hpp"

namespace dvlinit::pipeline {

namespace {

/// A rate for messages: "1", "0.997506" (not std::to_string's "1.000000").
std::string hz(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

ModelInfo info_of(const std::filesystem::path& file, const models::LoadedModel& m) {
  ModelInfo i;
  i.file = file.string();
  i.kind = m.metadata.value("kind", "");
  i.sha256 = m.sha256;
  i.window = m.metadata.value("window", 0);
  i.rate_hz = m.metadata.value("rate_hz", 0.0);
  i.metadata = m.metadata;
  return i;
}

}  // namespace

struct NeuralInitializer::Impl {
  models::LoadedModel resalign, dcnet;
  ModelInfo resalign_info, dcnet_info;
};

NeuralInitializer::NeuralInitializer(const std::filesystem::path& resalign_file,
                                     const std::filesystem::path& dcnet_file)
    : impl_(std::make_unique<Impl>()) {
  impl_->resalign = models::load_torchscript(resalign_file, models::kKindResAlignNet);
  impl_->resalign_info = info_of(resalign_file, impl_->resalign);
  impl_->dcnet = models::load_torchscript(dcnet_file, models::kKindDCNet, impl_->resalign_info.window);
  impl_->dcnet_info = info_of(dcnet_file, impl_->dcnet);
  if (std::abs(impl_->dcnet_info.rate_hz - impl_->resalign_info.rate_hz) > 0.01 * impl_->resalign_info.rate_hz)
    throw std::runtime_error(dcnet_file.string() + ": expected the rate of " + resalign_file.string() + " (" +
                             hz(impl_->resalign_info.rate_hz) + " Hz), got " + hz(impl_->dcnet_info.rate_hz) +
                             " Hz");
}

NeuralInitializer::~NeuralInitializer() = default;
NeuralInitializer::NeuralInitializer(NeuralInitializer&&) noexcept = default;

int NeuralInitializer::window() const { return impl_->resalign_info.window; }
double NeuralInitializer::rate_hz() const { return impl_->resalign_info.rate_hz; }
const ModelInfo& NeuralInitializer::resalign_info() const { return impl_->resalign_info; }
const ModelInfo& NeuralInitializer::dcnet_info() const { return impl_->dcnet_info; }

void NeuralInitializer::check_rate(double data_rate_hz, const std::string& what) const {
  if (std::abs(data_rate_hz - rate_hz()) > 0.01 * rate_hz())
    throw std::runtime_error(what + ": expected data at the models' rate of " + hz(rate_hz()) + " Hz (" +
                             impl_->resalign_info.file + "), got " + hz(data_rate_hz) + " Hz");
}

namespace {

/// Start indices of the model windows covering a longer calibration window:
/// stride W/5, always ending on the last sample.
std::vector<Eigen::Index> sub_windows(Eigen::Index length, int w) {
  std::vector<Eigen::Index> starts;
  const Eigen::Index stride = std::max(1, w / 5);
  for (Eigen::Index s = 0; s + w <= length; s += stride) starts.push_back(s);
  if (starts.back() + w < length) starts.push_back(length - w);
  return starts;
}

/// [S, 6, W] float32: the sub-windows of two series.
torch::Tensor batch_tensor(const Series3& ref, const Series3& dvl, const std::vector<Eigen::Index>& starts, int w) {
  auto t = torch::empty({static_cast<int64_t>(starts.size()), 6, w}, torch::kFloat32);
  auto a = t.accessor<float, 3>();
  for (std::size_t k = 0; k < starts.size(); ++k)
    for (int i = 0; i < w; ++i)
      for (int c = 0; c < 3; ++c) {
        a[k][c][i] = static_cast<float>(ref(starts[k] + i, c));
        a[k][3 + c][i] = static_cast<float>(dvl(starts[k] + i, c));
      }
  return t;
}

}  // namespace

Mat3 resalign_rotation(const torch::jit::Module& resalignnet, int window, const Series3& v_b_ref,
                       const Series3& v_d_meas) {
  // A window longer than the model's is covered by model windows whose
  // predictions are averaged (the angles are small, so averaging them is sound).
  if (v_b_ref.rows() < window || v_d_meas.rows() != v_b_ref.rows())
    throw std::runtime_error("neural pipeline: expected a calibration window of at least " + std::to_string(window) +
                             " samples (the models' window), got " + std::to_string(v_b_ref.rows()));
  torch::InferenceMode guard;
  const auto starts = sub_windows(v_b_ref.rows(), window);
  auto module = resalignnet;  // a handle: forward is not const
  const auto out =
      module.forward({batch_tensor(v_b_ref, v_d_meas, starts, window)}).toTensor().to(torch::kFloat64).mean(0);
  return euler_deg_to_matrix(Vec3(out[0].item<double>(), out[1].item<double>(), out[2].item<double>()));
}

Correction NeuralInitializer::align(const Series3& v_b_ref, const Series3& v_d_meas) const {
  return Correction::rotation_only("resalign", resalign_rotation(impl_->resalign.module, window(), v_b_ref, v_d_meas));
}

Correction NeuralInitializer::full(const Series3& v_b_ref, const Series3& v_d_meas) const {
  return calibrate(*align(v_b_ref, v_d_meas).T_d_to_b, v_b_ref, v_d_meas);
}

Correction NeuralInitializer::calibrate(const Mat3& T_d_to_b, const Series3& v_b_ref, const Series3& v_d_meas) const {
  const Series3 u = rotate(T_d_to_b, v_d_meas);
  torch::InferenceMode guard;
  const auto starts = sub_windows(v_b_ref.rows(), window());
  const auto terms =
      impl_->dcnet.module.forward({batch_tensor(v_b_ref, u, starts, window())}).toTensor().to(torch::kFloat64).mean(0);
  Vec3 k, b;
  for (int i = 0; i < 3; ++i) {
    k[i] = terms[i].item<double>();
    b[i] = terms[3 + i].item<double>();
  }
  return Correction::from_terms("full", T_d_to_b, k, b);
}

}  // namespace dvlinit::pipeline
