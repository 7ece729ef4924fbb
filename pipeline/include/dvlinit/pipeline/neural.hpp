#pragma once
/// The neural pipeline at inference time (PROTOCOL section 4), fused with what the window itself
/// determines (uncertainty.hpp). The window posterior comes first, with the sensor profile's prior
/// and systematic terms, over rotation, k and b: "full" is all of it, "resalign" (the alignment
/// stage) its rotation alone, with k and b left uncorrected. ResAlignNet
/// gives [phi, theta, psi] and, when its file has a `predict` method, a 1-sigma of each; it ran on
/// the same window, so it is fused by the rule of fusion.hpp that counts the window's information
/// once: it stands in only where the window is weaker than the network's own error (the rotation
/// about the velocity on a straight run). With dcnet_prior, DCNet's k and b (on the DVL aligned by
/// that estimate) are fused by the same rule. Only the TorchScript files are needed (no model
/// classes, no training code); their metadata is checked against the data (kind, window, rate,
/// protocol).
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/pipeline/correction.hpp"
#include "dvlinit/pipeline/fusion.hpp"
#include "dvlinit/pipeline/methods.hpp"
#include "dvlinit/pipeline/sensor_profile.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

namespace torch::jit {
struct Module;
}

namespace dvlinit::pipeline {

/// One loaded model file, as reported in estimate.json and reports.
struct ModelInfo {
  std::string file, kind, sha256;
  int window = 0;
  double rate_hz = 0.0;
  bool uncertainty = false;  ///< the file has `predict` (its outputs with a 1-sigma each)
  nlohmann::json metadata;
};

/// What a network says of one calibration window (predictions averaged over its model windows).
struct NetworkOutput {
  Eigen::VectorXd mean;   ///< ResAlignNet: [phi, theta, psi] [deg]; DCNet: [k (3), b (3)]
  Eigen::VectorXd sigma;  ///< 1-sigma of each; empty when the file has no `predict`
};

/// How the networks and the window are combined.
struct NeuralOptions {
  SensorProfile profile;  ///< the prior, the systematic terms and the floor of the sensor
  /// full: DCNet's terms fused in (fusion.hpp, same data). Off by default: on windows that carry
  /// no information about b, DCNet's sigma of b sits 20 % below the stated prior, which is not
  /// information it can have (docs/results/README.md, "DCNet as a prior").
  bool dcnet_prior = false;
  /// The installation posterior of all 13 terms (install_posterior.hpp) where the profile states
  /// its [installation]; false: the window posterior of 9 (the seed's protocol).
  bool install = false;
};

/// T_d^b from a window (L x 3 each, L >= the model's window) with one loaded
/// ResAlignNet file: longer windows average the predictions over model windows
/// at stride W/5. Used alone to align DCNet training windows (dvl_pack).
Mat3 resalign_rotation(const torch::jit::Module& resalignnet, int window, const Series3& v_b_ref,
                       const Series3& v_d_meas);

/// resalign_rotation of a ResAlignNet file loaded once (its kind checked), as a function of a
/// window: the aligner of dvl_pack --align-model, for a caller that includes no LibTorch.
std::function<Mat3(const Series3& v_b_ref, const Series3& v_d_meas)> resalign_aligner(
    const std::filesystem::path& resalignnet_file);

/// Sets LibTorch's intra-op thread count (the networks' and any tensor work); n <= 0: all cores
/// (default_threads). The one call the tools make of LibTorch, so that they include none of it.
void set_torch_threads(int n);

class NeuralInitializer {
 public:
  /// Loads both models; throws std::runtime_error naming the file on a bad
  /// file, a wrong kind, or windows that differ between the two. An empty dcnet_file: ResAlignNet
  /// alone (no dcnet_prior, no seed_full).
  NeuralInitializer(const std::filesystem::path& resalign_file,
                    const std::filesystem::path& dcnet_file, NeuralOptions options = {});
  ~NeuralInitializer();
  NeuralInitializer(NeuralInitializer&&) noexcept;

  /// Window length [samples] both models take.
  int window() const;
  /// Rate the models were trained at [Hz].
  double rate_hz() const;
  /// Throws when the data rate differs from the models' by more than 1 %.
  void check_rate(double data_rate_hz, const std::string& what) const;
  const ModelInfo& resalign_info() const;
  const ModelInfo& dcnet_info() const;
  bool has_dcnet() const;

  /// The alignment stage: T_d^b with its covariance from a window (L x 3 each, L >= window();
  /// longer windows average the predictions over model windows at stride window()/5, counted
  /// once: fusion.hpp).
  Correction align(const Series3& v_b_ref, const Series3& v_d_meas) const;
  /// The whole initialization: rotation, k and b with their covariance.
  Correction full(const Series3& v_b_ref, const Series3& v_d_meas) const;
  /// The same of the window in its series (with options().install, the installation posterior,
  /// which reads the DVL beyond the window's edges and the body rate).
  Correction align(const CalibrationData& data) const;
  Correction full(const CalibrationData& data) const;
  /// ResAlignNet alone: its angles, with the covariance of its own sigmas (none without `predict`).
  Correction network_alone(const Series3& v_b_ref, const Series3& v_d_meas) const;
  /// The seed paper's pipeline (Damari, Yampolsky and Klein): ResAlignNet's rotation, then (with
  /// dcnet) DCNet's six terms on the DVL it aligned, in the seed's body-axis form
  /// v_hat = (1 + k) .* (T_d^b v_d_meas) + b. No sigma (the seed states none): reports show it
  /// as missing. Meant for files trained as the seed is (configs/train_seed_*.toml).
  Correction seed_pipeline(const Series3& v_b_ref, const Series3& v_d_meas, bool with_dcnet,
                           const std::string& method) const;
  /// The raw network outputs on a window (DCNet on the DVL aligned by T_d_to_b).
  NetworkOutput resalign_output(const Series3& v_b_ref, const Series3& v_d_meas) const;
  NetworkOutput dcnet_output(const Mat3& T_d_to_b, const Series3& v_b_ref,
                             const Series3& v_d_meas) const;
  const NeuralOptions& options() const;

 private:
  /// The posterior (rotation only, or with k and b) with ResAlignNet fused in.
  Correction posterior(const CalibrationData& data, bool fit_terms,
                       const std::string& method) const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The neural rows as methods of a loaded initializer: "resalignnet<suffix>" (the network alone),
/// "resalign<suffix>" (the alignment stage) and "full<suffix>", each taking the initializer's
/// window.
std::vector<MethodPtr> neural_methods(std::shared_ptr<const NeuralInitializer> net,
                                      const std::string& suffix = "");

/// The seed paper's rows of an initializer loaded from seed-trained files: "seed_resalign"
/// (ResAlignNet only) and, with its DCNet, "seed_full" (ResAlignNet then DCNet).
std::vector<MethodPtr> seed_methods(std::shared_ptr<const NeuralInitializer> net);

/// The folder of the networks for a calibration window of `window_s` seconds: `dir/window_<W>s`
/// (W as %g) when it holds a resalignnet.pt, else `dir` itself.
std::filesystem::path models_for_window(const std::filesystem::path& dir, double window_s);

}  // namespace dvlinit::pipeline
