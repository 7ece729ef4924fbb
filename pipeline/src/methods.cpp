#include "dvlinit/pipeline/methods.hpp"

#include <stdexcept>

#include "dvlinit/pipeline/baseline.hpp"

namespace dvlinit::pipeline {

namespace {

class FunctionMethod final : public Method {
 public:
  FunctionMethod(std::string name, WindowEstimator f, int min_window)
      : Method(std::move(name)), f_(std::move(f)), min_window_(min_window) {}
  Correction estimate(const CalibrationData& d) const override {
    Correction c = f_(d.ref_window(), d.dvl_window());
    c.method = name();
    return c;
  }
  int min_window() const override { return min_window_; }

 private:
  WindowEstimator f_;
  int min_window_;
};

class DataMethod final : public Method {
 public:
  DataMethod(std::string name, DataEstimator f, int min_window)
      : Method(std::move(name)), f_(std::move(f)), min_window_(min_window) {}
  Correction estimate(const CalibrationData& d) const override {
    Correction c = f_(d);
    c.method = name();
    return c;
  }
  int min_window() const override { return min_window_; }

 private:
  DataEstimator f_;
  int min_window_;
};

class InstallMethod final : public Method {
 public:
  InstallMethod(std::string name, MethodPtr inner, InstallTerms terms)
      : Method(std::move(name)), inner_(std::move(inner)), terms_(std::move(terms)) {}
  Correction estimate(const CalibrationData& d) const override {
    const Series3 shifted = shift_series(d.v_d_meas, d.rate_hz, terms_.dt_s);
    Correction c = inner_->estimate({d.v_b_ref, shifted, d.start, d.count, d.rate_hz, d.omega_b});
    c.method = name();
    return c;
  }
  int min_window() const override { return inner_->min_window(); }
  const InstallTerms* install() const override { return &terms_; }

 private:
  MethodPtr inner_;
  InstallTerms terms_;
};

}  // namespace

MethodPtr make_method(std::string name, WindowEstimator estimator, int min_window) {
  return std::make_shared<FunctionMethod>(std::move(name), std::move(estimator), min_window);
}

MethodPtr make_data_method(std::string name, DataEstimator estimator, int min_window) {
  return std::make_shared<DataMethod>(std::move(name), std::move(estimator), min_window);
}

MethodPtr with_install(std::string name, MethodPtr inner, InstallTerms terms) {
  return std::make_shared<InstallMethod>(std::move(name), std::move(inner), std::move(terms));
}

std::vector<MethodPtr> model_free_methods(const SensorProfile& profile, bool install) {
  return {make_method("baseline",
                      [profile](const Series3& r, const Series3& d) {
                        return baseline_correction(r, d, profile);
                      }),
          make_data_method("physics",
                           [profile, install](const CalibrationData& d) {
                             return physics_correction(d, profile, install);
                           }),
          make_method("seed_baseline", [](const Series3& r, const Series3& d) {
            return seed_baseline_correction(r, d);
          })};
}

Series3 apply_estimate(const Correction& c, const Series3& v_d_meas, double rate_hz,
                       const InstallTerms* install, const Series3* omega_b,
                       ResidualRotation rotation, double t0_s) {
  if (!install) return c.apply(v_d_meas);
  if (!omega_b)
    throw std::invalid_argument("apply_estimate: installation terms need the body rates");
  return remove_lever_arm(c.apply(shift_series(v_d_meas, rate_hz, *install, t0_s)), *omega_b,
                          *install, rotation);
}

}  // namespace dvlinit::pipeline
