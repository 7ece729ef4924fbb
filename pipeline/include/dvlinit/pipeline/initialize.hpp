#pragma once
/// The initialization of one calibration window by name, as dvl_infer and the Python module
/// (dvlinit.initialize) run it: the same methods, the same refusal where data and prior disagree
/// and the same fields of estimate.json (PROTOCOL section 6), so that the two give one estimate for
/// one window.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dvlinit/pipeline/correction.hpp"
#include "dvlinit/pipeline/neural.hpp"
#include "dvlinit/pipeline/prior_check.hpp"
#include "dvlinit/pipeline/sensor_profile.hpp"

namespace dvlinit::pipeline {

/// The methods of a calibration window: baseline (SVD + scalar scale), physics (the window
/// posterior with the profile's prior), resalign (its rotation with ResAlignNet fused in) and full
/// (rotation, k and b with ResAlignNet fused in; dvl_infer's "neural").
const std::vector<std::string>& window_methods();

/// The method's name in window_methods() ("neural" is full); a ConfigError naming `flag` and the
/// methods for any other.
std::string window_method(const std::string& name, const std::string& flag);

/// Whether the method needs the networks (resalign, full).
bool uses_networks(const std::string& method);

/// The estimate of one window (rows of v_b_ref and v_d_meas, FRD; at least the networks' window
/// for resalign and full) by a method of window_methods(); `net` is needed by resalign and full
/// only. The window alone, without the installation (the 9 terms).
Correction estimate_window(const std::string& method, const Series3& v_b_ref,
                           const Series3& v_d_meas, const SensorProfile& profile,
                           const NeuralInitializer* net);
/// The same of a window in its series (with the body rate where it has one): physics with the
/// installation posterior where install (and a profile that states its [installation]); the
/// networks' methods as `net` was made (NeuralOptions::install).
Correction estimate_window(const std::string& method, const CalibrationData& data,
                           const SensorProfile& profile, const NeuralInitializer* net,
                           bool install);

/// Refuses a window that the profile's prior cannot explain (prior_check.hpp): a DataError naming
/// `source` that says which axes convention (`dvl_axes`, as read) the data point to, if any.
/// Where data and prior disagree no estimate is given: it would be the prior's, not the data's.
/// Returns the agreement (its message) when they agree.
PriorAgreement require_prior_agreement(const Series3& v_b_ref, const Series3& v_d_meas,
                                       const SensorProfile& profile, const std::string& source,
                                       const std::string& dvl_axes);

/// The terms of an estimate as estimate.json gives them (in the frame of `shown`): euler_deg,
/// euler_sigma_deg, T_d_to_b, k, k_sigma, b, b_sigma (null where the method fixes the term),
/// uncertainty (uncertainty_json, with `fixed`: the covariance rows that mean "not estimated") and
/// correction (v_b = A v_d_meas + c).
nlohmann::ordered_json estimate_terms_json(const Correction& shown, const SensorProfile& profile);

/// What initialize_window_json is asked for.
struct WindowRequest {
  std::string method = "full";  ///< a name of window_methods() ("neural" is full)
  std::string sensor;           ///< a profile name or file ("": generic)
  std::string model_dir;        ///< resalignnet.pt and dcnet.pt ("": the shipped models)
  bool dcnet_prior = false;     ///< full: DCNet's k and b fused in
  /// The installation posterior (dt, and the lever arm where omega_b is given): as dvl_infer's
  /// --install auto; false: the 9 terms (--install none).
  bool install = true;
};

/// The whole initialization of one window in memory (the Python module's initialize, and its
/// reference in the benchmark): the profile, the networks (loaded once per model folder, profile
/// and option, and kept), the rate and window checks, require_prior_agreement and the estimate,
/// as {method, body_frame "frd", estimate_terms_json's fields, prior_agreement, sensor, models}.
/// Safe to call from several threads.
/// omega_b: the body rate of every sample (nullptr: none, the lever arm stays at its prior).
nlohmann::ordered_json initialize_window_json(const Series3& v_b_ref, const Series3& v_d_meas,
                                              double rate_hz, const WindowRequest& request,
                                              const Series3* omega_b = nullptr);

}  // namespace dvlinit::pipeline
