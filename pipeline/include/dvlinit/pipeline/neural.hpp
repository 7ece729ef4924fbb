#pragma once
/// The neural pipeline at inference time (PROTOCOL section 4), fused with what the window itself
/// determines (uncertainty.hpp). ResAlignNet gives [phi, theta, psi] and, when its file has a
/// `predict` method, a 1-sigma of each. Its roll, with that sigma, is the prior of the rotation
/// about the DVL's x axis; pitch and yaw keep the stated prior, so that the window's mean
/// directions decide them. Alignment ("resalign") is the window posterior of the rotation alone;
/// "full" fits rotation, k and b together, the terms with the stated prior, or DCNet's output
/// (with its sigma) for the terms the window leaves at their prior when dcnet_prior is set. The
/// base sensor's floor is deconvolved in both. Only the TorchScript files are needed (no model
/// classes, no training code); their metadata is checked against the data (kind, window, rate,
/// protocol).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/pipeline/correction.hpp"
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
  StatedPriors priors;  ///< stated priors and the base sensor's floor
  /// full: DCNet's terms as the prior of the terms the window leaves free. Off by default: on
  /// windows that carry no information about b, DCNet's sigma of b sits 20 % below the stated
  /// prior, which is not information it can have (docs/results/README.md, "DCNet as a prior").
  bool dcnet_prior = false;
};

/// T_d^b from a window (L x 3 each, L >= the model's window) with one loaded
/// ResAlignNet file: longer windows average the predictions over model windows
/// at stride W/5. Used alone to align DCNet training windows (dvl_pack).
Mat3 resalign_rotation(const torch::jit::Module& resalignnet, int window, const Series3& v_b_ref,
                       const Series3& v_d_meas);

class NeuralInitializer {
 public:
  /// Loads both models; throws std::runtime_error naming the file on a bad
  /// file, a wrong kind, or windows that differ between the two.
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

  /// The alignment stage: T_d^b with its covariance from a window (L x 3 each, L >= window();
  /// longer windows average the predictions over model windows at stride window()/5).
  Correction align(const Series3& v_b_ref, const Series3& v_d_meas) const;
  /// The whole initialization: rotation, k and b with their covariance.
  Correction full(const Series3& v_b_ref, const Series3& v_d_meas) const;
  /// The raw network outputs on a window (DCNet on the DVL aligned by T_d_to_b).
  NetworkOutput resalign_output(const Series3& v_b_ref, const Series3& v_d_meas) const;
  NetworkOutput dcnet_output(const Mat3& T_d_to_b, const Series3& v_b_ref,
                             const Series3& v_d_meas) const;
  const NeuralOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dvlinit::pipeline
