#pragma once
/// The consistency procedure (PROTOCOL section 5a): the true terms drawn from a sensor profile's
/// prior ranges with a seed, every method run on each draw's noised calibration windows, and one
/// ConsistencyRecord (consistency.hpp) per method, draw, repeat and window, with the Cramer-Rao
/// bound of pitch and yaw of that window.
///
/// Data flows: profile ranges -> draw_etcs (uniform, seeded) -> per draw and repeat: each window's
/// trajectory noised as the benchmark's calibration trajectory is (noise::apply_etc, role calib)
/// -> Method::estimate on the window -> the error against noise::true_terms and the covariance in
/// the terms' units -> records.
///
/// With draw_install, each draw also gets an installation from the assumed profile's
/// [installation] prior (dt and each lever-arm axis uniform over +- sqrt(3) sigma about its value,
/// the variance the prior states): the trajectory's DVL is remade from its GT with that time offset
/// and lever arm (install_dvl_from_gt, body rates from its attitude) before the ETC, and the
/// methods that model the installation are judged on dt and l_b too. A method's sigma (a), this
/// log's installation (Correction::this_log), is recorded as a row of its own, "<method> (a)",
/// against the same truth: on data without own terms of the base sensor (simulated recordings)
/// this log's installation is the drawn one.
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/eval/consistency.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/pipeline/methods.hpp"
#include "dvlinit/pipeline/sensor_profile.hpp"

namespace dvlinit::eval {

/// A calibration window of a trajectory.
struct ConsistencyWindow {
  const Trajectory* trajectory = nullptr;
  std::size_t start = 0, count = 0;
  std::string name;  ///< "Trajectory7 from 0 s"
};

/// The calibration window of a trajectory from start_s, window_s long, as the benchmark cuts it
/// (logs::window_samples), named "Trajectory<id> from <start_s> s".
ConsistencyWindow calibration_window(const Trajectory& trajectory, double start_s, double window_s);

/// n ETCs with every term uniform in the profile's ranges (angles about its nominal mounting,
/// each scale, each beam bias, the noise in [lo, hi]), named "D1", "D2", ..., seeded by seed.
std::vector<noise::Etc> draw_etcs(const pipeline::SensorProfile& ranges, int n, std::uint64_t seed);

struct ConsistencyRunOptions {
  int repeats = 2;         ///< noise realisations per draw
  std::uint64_t seed = 1;  ///< run seed (the noise of each realisation, as the benchmark's)
  noise::BaseVelocity base = noise::BaseVelocity::recorded_dvl;
  bool draw_install = false;  ///< each draw's installation from the prior (file comment)
  bool this_log = false;      ///< records of sigma (a) as "<method> (a)" (file comment)
};

/// The installations of n draws from a profile's [installation] prior (file comment), seeded.
std::vector<pipeline::InstallTerms> draw_installs(const pipeline::SensorProfile& prior, int n,
                                                  std::uint64_t seed);

/// Every method on every draw, repeat and window; `assumed` is the profile the methods use (its
/// prior sigmas go into the records' posterior/prior ratio).
/// `installs`: each draw's installation (empty: none drawn).
std::vector<ConsistencyRecord> run_consistency(
    const std::vector<pipeline::MethodPtr>& methods, const std::vector<ConsistencyWindow>& windows,
    const std::vector<noise::Etc>& draws, const pipeline::SensorProfile& assumed,
    const ConsistencyRunOptions& options = {},
    const std::vector<pipeline::InstallTerms>& installs = {});

/// The whole check, as dvl_consistency and dvl_benchmark --consistency-draws run it: `draws` ETCs
/// drawn from `drawn`'s ranges (seeded by options.seed), run_consistency, and the statistics
/// (their SBC draws seeded by the same seed).
struct ConsistencyCheck {
  std::vector<ConsistencyRecord> records;
  std::vector<MethodConsistency> stats;
};
ConsistencyCheck check_consistency(const std::vector<pipeline::MethodPtr>& methods,
                                   const std::vector<ConsistencyWindow>& windows,
                                   const pipeline::SensorProfile& drawn,
                                   const pipeline::SensorProfile& assumed, int draws,
                                   const ConsistencyRunOptions& options);
/// The checks of several window lengths side by side (dvl_consistency --window-s 25,100,300): per
/// length, method and term the count, mean z, mean z^2, median sigma and RMS error, and per
/// method the ANEES of all its terms with its interval and pitch and yaw's RMS error over the
/// Cramer-Rao bound; as JSON (lengths.json) and Markdown (lengths.md).
nlohmann::ordered_json lengths_json(
    const std::vector<std::pair<double, ConsistencyCheck>>& by_length);
std::string lengths_markdown(const std::vector<std::pair<double, ConsistencyCheck>>& by_length,
                             const std::string& title);

/// Adds consistency.json, consistency.md and the records (CSV, records_file) in dir to outputs.
void write_consistency(OutputSet& outputs, const std::filesystem::path& dir,
                       const ConsistencyCheck& check, const nlohmann::ordered_json& meta,
                       const std::string& records_file);

/// The Bayesian Cramer-Rao bound of pitch and yaw [deg] of one noised window at the truth: the
/// inverse of the window's Fisher information under the draw's white noise (the reference's per
/// axis, the DVL's per beam through pinv(H) and T) plus the assumed prior's information, over all
/// nine terms, mapped to the Euler angles.
std::array<double, 2> crb_pitch_yaw_deg(const Series3& v_d_meas, const noise::Etc& etc,
                                        const pipeline::SensorProfile& assumed);

}  // namespace dvlinit::eval
