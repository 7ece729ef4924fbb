#pragma once
/// The evaluation procedure of PROTOCOL section 5. For each ETC and repeat: noise
/// the calibration trajectory (role calib) and each evaluation trajectory (role
/// eval), run each method on the calibration window, apply its correction to each
/// whole evaluation trajectory, and take the VRMSE against the GT body velocity;
/// an ETC's figure is the mean over evaluation trajectories, then mean and STD
/// over repeats. Methods are objects (methods.hpp), so that higher layers (the neural
/// rows) plug in without this file knowing about them; oracle and hindsight are its own rows.
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/core/validation.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/pipeline/baseline.hpp"
#include "dvlinit/pipeline/correction.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/methods.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

namespace dvlinit::eval {

/// Options of one benchmark run; the defaults are the public split.
struct BenchmarkOptions {
  int calib_id = 7;                        ///< calibration trajectory
  std::vector<int> eval_ids{2, 8, 9, 10};  ///< evaluation trajectories
  double window_s = 25.0;                  ///< calibration window length [s]
  double calib_start_s = 0.0;              ///< start of the calibration window [s]
  int repeats = 5;                         ///< noise realisations per ETC
  std::uint64_t seed = 1;                  ///< run seed
  std::vector<std::string> methods{"baseline", "oracle", "hindsight"};  ///< rows, in order
  noise::BaseVelocity base = noise::BaseVelocity::recorded_dvl;         ///< noising base
  /// --install FILE: one installation for every log and every row: the calibration window is
  /// estimated on the DVL shifted by its time offset (with_install of methods.hpp) and every
  /// estimate applied with it.
  std::optional<pipeline::InstallTerms> install;
  /// --install auto (the default of the tools; PROTOCOL section 4c): every row is applied to each
  /// evaluation log with that log's own terms (estimate_install_auto of install.hpp, the row's
  /// correction applied to it, against the sensor profile's [installation] prior); a row whose
  /// estimate models no installation (the baseline, the seed's rows) has the calibration log's
  /// terms estimated first and its window estimated again on the shifted DVL, one that does
  /// (the installation posterior of physics and full) takes them from its own window. Hindsight
  /// fits its own terms and takes none. Neither (--install none): the seed's protocol.
  bool install_auto = false;
  pipeline::AutoInstallOptions install_auto_options;
  /// The first value that is out of range, by its config key (the keys of dvl_benchmark).
  Validity check() const;
};

/// Results of one method on one ETC.
struct MethodResult {
  std::vector<double> vrmse;  ///< per repeat: mean over evaluation trajectories [m/s]
  std::map<int, std::vector<double>> per_traj;  ///< per evaluation trajectory, per repeat [m/s]
  std::vector<double> align_err_deg;  ///< per repeat: geodesic error of T_d^b [deg] (hindsight:
                                      ///< mean over eval trajectories)
  std::vector<Vec3> euler_err_deg;    ///< per repeat: wrapped per-angle error [deg]
  std::vector<pipeline::Correction>
      corrections;  ///< per repeat (hindsight: of the first eval trajectory)
  /// --install auto: per repeat, the terms of the calibration log and of each evaluation log.
  std::vector<pipeline::AutoInstall> install_calib;
  std::map<int, std::vector<pipeline::AutoInstall>> install_per_traj;
};

struct EtcResult {
  noise::Etc etc;
  std::map<std::string, MethodResult> methods;
  pipeline::Observability calib_observability;  ///< of the first repeat's calibration window
  /// Velocity error norm |v_b_gt - v_hat| [m/s] over time on the first evaluation
  /// trajectory in the first repeat, per method (for plots).
  std::map<std::string, std::vector<double>> error_series;
  std::vector<double> error_time_s;  ///< time stamps of error_series
};

struct BenchmarkResult {
  BenchmarkOptions options;
  std::string data_dir, etc_file;
  int window = 0;        ///< calibration window [samples]
  double rate_hz = 0.0;  ///< rate of the calibration trajectory
  std::vector<EtcResult> etcs;
};

class Benchmark {
 public:
  /// Registers the model-free methods (baseline, physics) under a sensor profile (physics with
  /// the installation posterior where install); oracle and hindsight are built in.
  explicit Benchmark(const pipeline::SensorProfile& profile = {}, bool install = false);
  /// Adds (or replaces) a method under its name.
  void add(pipeline::MethodPtr method);
  /// Names that can be asked for.
  std::vector<std::string> available() const;
  /// The method registered under a name (oracle and hindsight are rows, not methods): nullptr
  /// when there is none.
  pipeline::MethodPtr method(const std::string& name) const;
  /// The shortest calibration window a row takes [samples] (3 for oracle, hindsight and rows of
  /// unknown methods; "X+install" that of X).
  int min_window(const std::string& row) const;
  /// Runs the procedure on trajectories keyed by id (must hold calib and eval ids).
  BenchmarkResult run(const BenchmarkOptions& opt, const std::vector<noise::Etc>& etcs,
                      const std::map<int, Trajectory>& trajectories) const;

 private:
  std::map<std::string, pipeline::MethodPtr> methods_;
  pipeline::SensorProfile profile_;
};

/// Mean and sample standard deviation (n - 1; 0 for one value) of the values that are not NaN (a
/// repeat without an angle: a reflection).
std::pair<double, double> mean_std(const std::vector<double>& v);

}  // namespace dvlinit::eval
