#include "dvlinit/pipeline/initialize.hpp"

#include <algorithm>
#include <map>
#include <memory>
#include <mutex>

#include "dvlinit/core/data_dir.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/json.hpp"
#include "dvlinit/pipeline/baseline.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

namespace dvlinit::pipeline {

const std::vector<std::string>& window_methods() {
  static const std::vector<std::string> names{"baseline", "physics", "resalign", "full"};
  return names;
}

std::string window_method(const std::string& name, const std::string& flag) {
  if (name == "neural") return "full";
  const auto& names = window_methods();
  if (std::find(names.begin(), names.end(), name) != names.end()) return name;
  throw ConfigError(flag + ": expected baseline, physics, resalign or full (neural), got '" + name +
                    "'");
}

bool uses_networks(const std::string& method) {
  const std::string m = window_method(method, "method");
  return m == "resalign" || m == "full";
}

Correction estimate_window(const std::string& method, const Series3& v_b_ref,
                           const Series3& v_d_meas, const SensorProfile& profile,
                           const NeuralInitializer* net) {
  const std::string m = window_method(method, "method");
  if (m == "baseline") return baseline_correction(v_b_ref, v_d_meas, profile);
  if (m == "physics") return physics_correction(v_b_ref, v_d_meas, profile);
  if (net == nullptr) throw ConfigError("method " + m + ": needs the networks (no models loaded)");
  return m == "resalign" ? net->align(v_b_ref, v_d_meas) : net->full(v_b_ref, v_d_meas);
}

Correction estimate_window(const std::string& method, const CalibrationData& data,
                           const SensorProfile& profile, const NeuralInitializer* net,
                           bool install) {
  const std::string m = window_method(method, "method");
  if (m == "baseline") return baseline_correction(data.ref_window(), data.dvl_window(), profile);
  if (m == "physics") return physics_correction(data, profile, install);
  if (net == nullptr) throw ConfigError("method " + m + ": needs the networks (no models loaded)");
  return m == "resalign" ? net->align(data) : net->full(data);
}

PriorAgreement require_prior_agreement(const Series3& v_b_ref, const Series3& v_d_meas,
                                       const SensorProfile& profile, const std::string& source,
                                       const std::string& dvl_axes) {
  const PriorAgreement a = check_prior_agreement(v_b_ref, v_d_meas, profile);
  if (a.agrees) return a;
  const std::string other = dvl_axes == "flu" ? "frd" : dvl_axes == "frd" ? "flu" : "";
  throw DataError(
      source, 0, 0,
      a.message + ". The DVL's axes were read as " + dvl_axes +
          (a.other_convention_agrees && !other.empty()
               ? "; read as " + other +
                     " the window agrees with the prior: the data point to --dvl-frame " + other
               : "; no axes convention of frd and flu makes the two agree: check --dvl-frame "
                 "(flu, frd or 'phi,theta,psi') and the profile's nominal mounting (--sensor)") +
          ". No estimate is given: it would be the prior's, not the data's");
}

nlohmann::ordered_json estimate_terms_json(const Correction& shown, const SensorProfile& profile) {
  nlohmann::ordered_json est;
  const Mat3 T = shown.T_d_to_b.value_or(Mat3::Identity());
  est["euler_deg"] = vec_json(matrix_to_euler_deg(T));
  est["euler_sigma_deg"] = vec_json(shown.euler_sigma_deg());
  est["T_d_to_b"] = mat_json(T);
  est["k"] = vec_json(shown.k);
  // A term the method fixes (the baseline's b = 0) has no sigma: null, never 0 (PROTOCOL 6).
  const nlohmann::ordered_json none = {nullptr, nullptr, nullptr};
  est["k_sigma"] = shown.estimates_k ? vec_json(shown.k_sigma()) : none;
  est["b"] = vec_json(shown.b);
  est["b_sigma"] = shown.estimates_b ? vec_json(shown.b_sigma()) : none;
  est["uncertainty"] = uncertainty_json(shown, profile);
  est["uncertainty"]["fixed"] = nlohmann::ordered_json::array();  // rows of 0: not estimated
  for (const char* t : {"k_x", "k_y", "k_z"})
    if (!shown.estimates_k) est["uncertainty"]["fixed"].push_back(t);
  for (const char* t : {"b_x", "b_y", "b_z"})
    if (!shown.estimates_b) est["uncertainty"]["fixed"].push_back(t);
  est["correction"] = {
      {"A", mat_json(shown.A)}, {"c", vec_json(shown.c)}, {"formula", "v_b = A v_d_meas + c"}};
  if (shown.estimates_install)
    est["installation"] = {
        {"dt_s", shown.dt_s},
        {"dt_sigma_s", shown.dt_sigma_s()},
        {"lever_arm_m", vec_json(shown.lever_arm_m)},
        {"lever_arm_sigma_m", vec_json(shown.lever_arm_sigma_m())},
        {"model",
         "v_b_ref(t) = T ((1 + k) .* v_d_meas(t - dt)) + b - omega_b(t) x l_b (PROTOCOL section "
         "4c), estimated with the other terms on the calibration window"}};
  // Sigma (a): this log's own installation, for a filter started on this log; the fields above
  // are sigma (b), for another recording of the same vehicle (PROTOCOL section 4c).
  if (shown.this_log) {
    const ThisLogEstimate& a = *shown.this_log;
    const Correction ca = this_log_correction(shown);
    const Vec3 ls = a.covariance.block<3, 3>(10, 10).diagonal().cwiseMax(0.0).cwiseSqrt();
    est["this_log"] = {
        {"meaning",
         "sigma (a): this log's installation (the apparent terms: the DVL's own misalignment and "
         "scale and the floor included), for a filter started on this log; the estimate's own "
         "fields are sigma (b), for another recording of the same vehicle"},
        {"euler_deg", vec_json(matrix_to_euler_deg(a.T_d_to_b))},
        {"euler_sigma_deg", vec_json(ca.euler_sigma_deg())},
        {"k", vec_json(a.k)},
        {"k_sigma", shown.estimates_k ? vec_json(ca.k_sigma()) : none},
        {"b", vec_json(a.b)},
        {"b_sigma", shown.estimates_b ? vec_json(ca.b_sigma()) : none}};
    if (shown.estimates_install) {
      est["this_log"]["dt_s"] = a.dt_s;
      est["this_log"]["dt_sigma_s"] = std::sqrt(std::max(0.0, a.covariance(9, 9)));
      est["this_log"]["lever_arm_m"] = vec_json(a.lever_arm_m);
      est["this_log"]["lever_arm_sigma_m"] = vec_json(ls);
    }
    nlohmann::ordered_json m = nlohmann::ordered_json::array();
    for (Eigen::Index r = 0; r < 13; ++r) {
      nlohmann::ordered_json row = nlohmann::ordered_json::array();
      for (Eigen::Index k = 0; k < 13; ++k) row.push_back(a.covariance(r, k));
      m.push_back(row);
    }
    est["this_log"]["covariance13"] = m;
  }
  return est;
}

namespace {

/// The loaded networks, kept between calls (loading costs far more than an estimate): one per
/// model folder, profile and fusion option.
std::shared_ptr<const NeuralInitializer> networks(const std::string& model_dir,
                                                  const SensorProfile& profile, bool dcnet_prior,
                                                  bool install) {
  static std::mutex mutex;
  static std::map<std::string, std::shared_ptr<const NeuralInitializer>> cache;
  const std::filesystem::path dir = model_dir.empty() ? shipped_path(kPretrainedModels, "model_dir")
                                                      : std::filesystem::path(model_dir);
  const std::string key = dir.string() + "\n" + profile.to_json().dump() +
                          (dcnet_prior ? "\n1" : "\n0") + (install ? "1" : "0");
  std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[key];
  if (!slot)
    slot = std::make_shared<const NeuralInitializer>(dir / "resalignnet.pt", dir / "dcnet.pt",
                                                     NeuralOptions{profile, dcnet_prior, install});
  return slot;
}

}  // namespace

nlohmann::ordered_json initialize_window_json(const Series3& v_b_ref, const Series3& v_d_meas,
                                              double rate_hz, const WindowRequest& request,
                                              const Series3* omega_b) {
  const std::string method = window_method(request.method, "method");
  const ChosenProfile chosen = choose_profile(request.sensor, "", "arrays", "sensor");
  std::shared_ptr<const NeuralInitializer> net;
  if (uses_networks(method)) {
    net = networks(request.model_dir, chosen.profile, request.dcnet_prior, request.install);
    try {
      net->check_rate(rate_hz, "rate_hz");
    } catch (const std::runtime_error& e) {
      throw ConfigError(e.what());  // an option that does not fit the models, as dvl_infer's
    }
    if (v_d_meas.rows() < net->window())
      throw ConfigError("v_b_ref, v_d_meas: " + std::to_string(v_d_meas.rows()) +
                        " rows; the models take at least " + std::to_string(net->window()) + " (" +
                        std::to_string(net->window() / net->rate_hz()) + " s at " +
                        std::to_string(net->rate_hz()) + " Hz)");
  }
  const PriorAgreement agreement =
      require_prior_agreement(v_b_ref, v_d_meas, chosen.profile, "v_d_meas", "frd");
  if (omega_b && omega_b->rows() != v_b_ref.rows())
    throw ConfigError("omega_b: " + std::to_string(omega_b->rows()) + " rows; v_b_ref has " +
                      std::to_string(v_b_ref.rows()));
  const CalibrationData data{v_b_ref, v_d_meas,
                             0,       static_cast<std::size_t>(v_b_ref.rows()),
                             rate_hz, request.install ? omega_b : nullptr};
  const Correction corr = estimate_window(method, data, chosen.profile, net.get(), request.install);
  nlohmann::ordered_json est;
  est["method"] = method;
  est["body_frame"] = "frd";
  est.update(estimate_terms_json(corr, chosen.profile));
  est["prior_agreement"] = agreement.message;
  est["sensor"] = chosen.profile.to_json();
  est["sensor"]["chosen"] = chosen.reason;
  if (net)
    for (const auto* m : {&net->resalign_info(), &net->dcnet_info()})
      est["models"][m->kind] = {{"file", m->file}, {"sha256", m->sha256}};
  return est;
}

}  // namespace dvlinit::pipeline
