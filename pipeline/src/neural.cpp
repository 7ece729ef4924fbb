#include "dvlinit/pipeline/neural.hpp"

#include <ATen/Parallel.h>
#include <torch/script.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <stdexcept>

#include "dvlinit/core/threads.hpp"
#include "dvlinit/models/torchscript_io.hpp"
#include "dvlinit/pipeline/baseline.hpp"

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
  i.uncertainty = m.module.find_method("predict").has_value();
  i.metadata = m.metadata;
  return i;
}

}  // namespace

struct NeuralInitializer::Impl {
  models::LoadedModel resalign, dcnet;
  ModelInfo resalign_info, dcnet_info;
  NeuralOptions options;
};

NeuralInitializer::NeuralInitializer(const std::filesystem::path& resalign_file,
                                     const std::filesystem::path& dcnet_file, NeuralOptions options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.profile.is_valid(&why))
    throw std::invalid_argument("neural pipeline: priors: " + why);
  impl_->options = std::move(options);
  impl_->resalign = models::load_torchscript(resalign_file, models::kKindResAlignNet);
  impl_->resalign_info = info_of(resalign_file, impl_->resalign);
  if (dcnet_file.empty()) {
    if (impl_->options.dcnet_prior)
      throw std::runtime_error(resalign_file.string() +
                               ": DCNet's terms as a prior need a dcnet.pt beside it");
    return;
  }
  impl_->dcnet =
      models::load_torchscript(dcnet_file, models::kKindDCNet, impl_->resalign_info.window);
  impl_->dcnet_info = info_of(dcnet_file, impl_->dcnet);
  if (std::abs(impl_->dcnet_info.rate_hz - impl_->resalign_info.rate_hz) >
      0.01 * impl_->resalign_info.rate_hz)
    throw std::runtime_error(dcnet_file.string() + ": expected the rate of " +
                             resalign_file.string() + " (" + hz(impl_->resalign_info.rate_hz) +
                             " Hz), got " + hz(impl_->dcnet_info.rate_hz) + " Hz");
}

NeuralInitializer::~NeuralInitializer() = default;
NeuralInitializer::NeuralInitializer(NeuralInitializer&&) noexcept = default;

int NeuralInitializer::window() const { return impl_->resalign_info.window; }
double NeuralInitializer::rate_hz() const { return impl_->resalign_info.rate_hz; }
const ModelInfo& NeuralInitializer::resalign_info() const { return impl_->resalign_info; }
const ModelInfo& NeuralInitializer::dcnet_info() const { return impl_->dcnet_info; }
const NeuralOptions& NeuralInitializer::options() const { return impl_->options; }
bool NeuralInitializer::has_dcnet() const { return !impl_->dcnet_info.file.empty(); }

void NeuralInitializer::check_rate(double data_rate_hz, const std::string& what) const {
  if (std::abs(data_rate_hz - rate_hz()) > 0.01 * rate_hz())
    throw std::runtime_error(what + ": expected data at the models' rate of " + hz(rate_hz()) +
                             " Hz (" + impl_->resalign_info.file + "), got " + hz(data_rate_hz) +
                             " Hz");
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
torch::Tensor batch_tensor(const Series3& ref, const Series3& dvl,
                           const std::vector<Eigen::Index>& starts, int w) {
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

/// Outputs of a model over the sub-windows of a window, averaged: `forward`'s [S, n], or with
/// `predict` [S, 2 n] (means, then sigmas). The sigma of the average is the mean sigma: the
/// sub-windows overlap and share their errors, so averaging does not shrink them.
NetworkOutput run_model(const torch::jit::Module& model, int window, const Series3& ref,
                        const Series3& dvl, bool with_sigma, int n_out) {
  if (ref.rows() < window || dvl.rows() != ref.rows())
    throw std::runtime_error("neural pipeline: expected a calibration window of at least " +
                             std::to_string(window) + " samples (the models' window), got " +
                             std::to_string(ref.rows()));
  torch::InferenceMode guard;
  const auto starts = sub_windows(ref.rows(), window);
  auto module = model;  // a handle: methods are not const
  const auto x = batch_tensor(ref, dvl, starts, window);
  const auto out = (with_sigma ? module.get_method("predict")({x}) : module.forward({x}))
                       .toTensor()
                       .to(torch::kFloat64)
                       .mean(0)
                       .contiguous();
  const double* p = out.data_ptr<double>();
  NetworkOutput o;
  o.mean = Eigen::Map<const Eigen::VectorXd>(p, n_out);
  if (with_sigma) o.sigma = Eigen::Map<const Eigen::VectorXd>(p + n_out, n_out);
  return o;
}

}  // namespace

Mat3 resalign_rotation(const torch::jit::Module& resalignnet, int window, const Series3& v_b_ref,
                       const Series3& v_d_meas) {
  const NetworkOutput o = run_model(resalignnet, window, v_b_ref, v_d_meas, false, 3);
  return euler_deg_to_matrix(Vec3(o.mean[0], o.mean[1], o.mean[2]));
}

std::function<Mat3(const Series3&, const Series3&)> resalign_aligner(
    const std::filesystem::path& resalignnet_file) {
  auto model = std::make_shared<models::LoadedModel>(
      models::load_torchscript(resalignnet_file, models::kKindResAlignNet));
  return [model](const Series3& v_b_ref, const Series3& v_d_meas) {
    return resalign_rotation(model->module, static_cast<int>(v_b_ref.rows()), v_b_ref, v_d_meas);
  };
}

void set_torch_threads(int n) { at::set_num_threads(n > 0 ? n : default_threads()); }

NetworkOutput NeuralInitializer::resalign_output(const Series3& v_b_ref,
                                                 const Series3& v_d_meas) const {
  return run_model(impl_->resalign.module, window(), v_b_ref, v_d_meas,
                   impl_->resalign_info.uncertainty, 3);
}

NetworkOutput NeuralInitializer::dcnet_output(const Mat3& T_d_to_b, const Series3& v_b_ref,
                                              const Series3& v_d_meas) const {
  if (!has_dcnet())
    throw std::logic_error("neural pipeline: no DCNet loaded beside " + impl_->resalign_info.file);
  return run_model(impl_->dcnet.module, window(), v_b_ref, rotate(T_d_to_b, v_d_meas),
                   impl_->dcnet_info.uncertainty, 6);
}

namespace {

/// ResAlignNet as a source of the rotation: its three angles with their sigmas (Euler sigmas about
/// its rotation), stating only the rotation about body x (its roll): pitch and yaw it states
/// independently of roll, which a window that crabs does not (there pitch is known only together
/// with roll), so offered pitch and yaw would turn its pitch into a roll it does not know. None
/// without `predict` (a network that states no sigma cannot be weighed against the window).
std::optional<TermSource> resalign_source(const NetworkOutput& net) {
  if (net.sigma.size() != 3) return std::nullopt;
  TermSource s;
  s.name = "resalignnet";
  s.T_d_to_b = euler_deg_to_matrix(Vec3(net.mean[0], net.mean[1], net.mean[2]));
  s.covariance.topLeftCorner<3, 3>() =
      rotation_covariance_from_euler(s.T_d_to_b, Vec3(net.sigma[0], net.sigma[1], net.sigma[2]));
  s.informs = {true, false, false, false, false, false, false, false, false};
  return s;
}

/// DCNet's six terms as a source of k and b.
std::optional<TermSource> dcnet_source(const NetworkOutput& net) {
  if (net.sigma.size() != 6) return std::nullopt;
  TermSource s;
  s.name = "dcnet";
  s.k = net.mean.head<3>();
  s.b = net.mean.tail<3>();
  for (int i = 0; i < 6; ++i) s.covariance(3 + i, 3 + i) = net.sigma[i] * net.sigma[i];
  s.informs = {false, false, false, true, true, true, true, true, true};
  return s;
}

}  // namespace

Correction NeuralInitializer::posterior(const CalibrationData& data, bool fit_terms,
                                        const std::string& method) const {
  // (fit_terms false: the rotation alone, k = b = 0 held fixed.)
  const auto& o = impl_->options;
  InstallPosteriorOptions po = posterior_options(o.profile);
  po.fit_terms = fit_terms;
  po.install = o.install && o.profile.installation.stated;
  const Series3 ref = data.ref_window(), dvl = data.dvl_window();
  const Mat3 start = direction_rotation(ref, dvl, o.profile.nominal_T_d_to_b());
  const Correction window = install_posterior(method, data, profile_prior13(o.profile), po,
                                              systematic_prior13(o.profile), &start)
                                .correction;
  // The network saw this very window (every model window of it, averaged): it may only stand in
  // where the window is weaker than its own error (fusion.hpp), never add to what the window says.
  const auto net = resalign_source(resalign_output(ref, dvl));
  return net ? fuse(window, *net, Dependence::same_data) : window;
}

namespace {
CalibrationData whole(const Series3& v_b_ref, const Series3& v_d_meas) {
  return {v_b_ref, v_d_meas, 0, static_cast<std::size_t>(v_b_ref.rows()), 1.0};
}
}  // namespace

Correction NeuralInitializer::align(const Series3& v_b_ref, const Series3& v_d_meas) const {
  return align(whole(v_b_ref, v_d_meas));
}

Correction NeuralInitializer::full(const Series3& v_b_ref, const Series3& v_d_meas) const {
  return full(whole(v_b_ref, v_d_meas));
}

Correction NeuralInitializer::align(const CalibrationData& data) const {
  // The alignment stage: the rotation of the joint posterior, whose covariance accounts for the
  // scale and bias it leaves uncorrected (a rotation fitted alone would absorb them and state a
  // sigma that does not).
  const Correction joint = posterior(data, true, "resalign");
  Correction c = Correction::rotation_only("resalign", *joint.T_d_to_b);
  c.covariance.topLeftCorner<3, 3>() = joint.covariance.topLeftCorner<3, 3>();
  c.has_covariance = true;
  if (joint.prior_ratio) {
    Vec13 r = Vec13::Ones();
    r.head<3>() = joint.prior_ratio->head<3>();
    c.prior_ratio = r;
  }
  if (joint.prior_shift) {
    Vec13 s = Vec13::Zero();
    s.head<3>() = joint.prior_shift->head<3>();
    c.prior_shift = s;
  }
  // The installation terms it was estimated with travel with it (they are applied with it).
  c.estimates_install = joint.estimates_install;
  c.dt_s = joint.dt_s;
  c.lever_arm_m = joint.lever_arm_m;
  if (joint.estimates_install) {
    c.covariance13 = joint.covariance13;
    c.covariance13.block<6, 13>(3, 0).setZero();
    c.covariance13.block<13, 6>(0, 3).setZero();
  }
  return c;
}

Correction NeuralInitializer::full(const CalibrationData& data) const {
  Correction c = posterior(data, true, "full");
  if (!impl_->options.dcnet_prior) return c;
  // DCNet on the DVL aligned by that estimate, fused by the same rule: its k and b stand in only
  // where the window is weaker than DCNet's stated error.
  const auto dc = dcnet_source(dcnet_output(*c.T_d_to_b, data.ref_window(), data.dvl_window()));
  return dc ? fuse(c, *dc, Dependence::same_data) : c;
}

Correction NeuralInitializer::network_alone(const Series3& v_b_ref, const Series3& v_d_meas) const {
  const NetworkOutput o = resalign_output(v_b_ref, v_d_meas);
  Correction c = Correction::rotation_only(
      "resalignnet", euler_deg_to_matrix(Vec3(o.mean[0], o.mean[1], o.mean[2])));
  if (const auto src = resalign_source(o)) {
    c.covariance.topLeftCorner<3, 3>() = src->covariance.topLeftCorner<3, 3>();
    c.has_covariance = true;
  }
  return c;
}

Correction NeuralInitializer::seed_pipeline(const Series3& v_b_ref, const Series3& v_d_meas,
                                            bool with_dcnet, const std::string& method) const {
  const NetworkOutput o = resalign_output(v_b_ref, v_d_meas);
  const Mat3 T = euler_deg_to_matrix(Vec3(o.mean[0], o.mean[1], o.mean[2]));
  if (!with_dcnet) return Correction::rotation_only(method, T);
  const NetworkOutput terms = dcnet_output(T, v_b_ref, v_d_meas);
  return Correction::from_terms(method, T, terms.mean.head<3>(), terms.mean.tail<3>(),
                                ScaleAxes::body);
}

std::vector<MethodPtr> seed_methods(std::shared_ptr<const NeuralInitializer> net) {
  const int w = net->window();
  std::vector<MethodPtr> out{make_method(
      "seed_resalign",
      [net](const Series3& r, const Series3& d) {
        return net->seed_pipeline(r, d, false, "seed_resalign");
      },
      w)};
  if (net->has_dcnet())
    out.push_back(make_method(
        "seed_full",
        [net](const Series3& r, const Series3& d) {
          return net->seed_pipeline(r, d, true, "seed_full");
        },
        w));
  return out;
}

std::filesystem::path models_for_window(const std::filesystem::path& dir, double window_s) {
  const std::filesystem::path sub = dir / ("window_" + hz(window_s) + "s");
  return std::filesystem::exists(sub / "resalignnet.pt") ? sub : dir;
}

std::vector<MethodPtr> neural_methods(std::shared_ptr<const NeuralInitializer> net,
                                      const std::string& suffix) {
  const int w = net->window();
  return {make_method(
              "resalignnet" + suffix,
              [net](const Series3& r, const Series3& d) { return net->network_alone(r, d); }, w),
          make_data_method(
              "resalign" + suffix, [net](const CalibrationData& d) { return net->align(d); }, w),
          make_data_method(
              "full" + suffix, [net](const CalibrationData& d) { return net->full(d); }, w)};
}

}  // namespace dvlinit::pipeline
