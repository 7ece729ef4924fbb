#pragma once
/// Methods of initialization as objects (PROTOCOL section 4): each gives an estimate, with its
/// uncertainty, from the calibration window of a regular series. The benchmark and the tools loop
/// over methods; the rows that are not methods of a window (oracle: the truth; hindsight: a fit on
/// the evaluation data) are the benchmark's own.
///
/// Data flows: calibration data (whole series + the window's samples) -> Method::estimate ->
/// Correction -> apply_estimate on any series (with or without the installation terms).
/// The installation decorator runs its method on the DVL shifted by the installation's time
/// offset (the whole series is shifted, then the window cut, so that its first samples are
/// interpolated from real ones) and applies its estimate with the lever arm removed after it.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dvlinit/pipeline/correction.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/install_posterior.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

namespace dvlinit::pipeline {

class Method {
 public:
  explicit Method(std::string name) : name_(std::move(name)) {}
  virtual ~Method() = default;
  /// The row name of reports ("baseline", "full+install").
  const std::string& name() const { return name_; }
  /// The estimate from the calibration window.
  virtual Correction estimate(const CalibrationData& data) const = 0;
  /// The shortest window it takes [samples] (the networks: their window).
  virtual int min_window() const { return 3; }
  /// The installation terms its estimates are applied with (nullptr: none).
  virtual const InstallTerms* install() const { return nullptr; }

 private:
  std::string name_;
};
using MethodPtr = std::shared_ptr<const Method>;

/// A window estimator as a method.
using WindowEstimator = std::function<Correction(const Series3& v_b_ref, const Series3& v_d_meas)>;
MethodPtr make_method(std::string name, WindowEstimator estimator, int min_window = 3);
/// An estimator of the window in its series (the installation posterior reads the DVL beyond the
/// window's edges and the body rate) as a method.
using DataEstimator = std::function<Correction(const CalibrationData& data)>;
MethodPtr make_data_method(std::string name, DataEstimator estimator, int min_window = 3);

/// The installation decorator of the file comment, named `name` ("full+install").
MethodPtr with_install(std::string name, MethodPtr inner, InstallTerms terms);

/// The methods without a network under a sensor profile: baseline, physics and seed_baseline;
/// physics with the installation posterior where install (install_posterior.hpp).
std::vector<MethodPtr> model_free_methods(const SensorProfile& profile, bool install = false);

/// The one way an estimate is applied to a regular series: v_hat = A v + c; with installation
/// terms the DVL shifted by dt first (shift_series) and the lever arm removed after, with the body
/// rates omega_b (the residual rotation absorbed by a method that estimated the rotation, undone
/// for the oracle, which only knows the ETC's); t0_s the time of the first sample, where the terms
/// have jumps of their time offset.
Series3 apply_estimate(const Correction& correction, const Series3& v_d_meas, double rate_hz,
                       const InstallTerms* install = nullptr, const Series3* omega_b = nullptr,
                       ResidualRotation rotation = ResidualRotation::absorbed_by_method,
                       double t0_s = 0.0);

}  // namespace dvlinit::pipeline
