#pragma once
/// The neural pipeline at inference time (PROTOCOL section 4): ResAlignNet gives
/// [phi, theta, psi] -> T_d^b; the aligned DVL u = T_d^b v_d_meas and v_b_ref go
/// to DCNet, which gives k[3], b[3]; v_hat = (1 + k) .* u + b. Only the
/// TorchScript files are needed (no model classes, no training code); their
/// metadata is checked against the data (kind, window, rate, protocol).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/pipeline/correction.hpp"

namespace torch::jit {
struct Module;
}

namespace dvlinit::pipeline {

/// One loaded model file, as reported in estimate.json and reports.
struct ModelInfo {
  std::string file, kind, sha256;
  int window = 0;
  double rate_hz = 0.0;
  nlohmann::json metadata;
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
  NeuralInitializer(const std::filesystem::path& resalign_file, const std::filesystem::path& dcnet_file);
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

  /// ResAlignNet only: T_d^b from a window (L x 3 each, L >= window(); longer
  /// windows average the predictions over model windows at stride window()/5).
  Correction align(const Series3& v_b_ref, const Series3& v_d_meas) const;
  /// ResAlignNet then DCNet.
  Correction full(const Series3& v_b_ref, const Series3& v_d_meas) const;
  /// DCNet only, on the DVL aligned by a given T_d^b.
  Correction calibrate(const Mat3& T_d_to_b, const Series3& v_b_ref, const Series3& v_d_meas) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dvlinit::pipeline
