#pragma once
/// Packing training windows (PROTOCOL section 6). Data flows: A-KIT trajectories
/// -> per trajectory, draws_per_trajectory random training ETCs (EtcSampler, the
/// evaluation ETCs excluded) -> apply_etc once over the whole trajectory -> cut
/// windows of W samples every stride samples (from sample j mod stride for draw j
/// with stagger) -> one HDF5 file (pack_schema.hpp), written to a temp file next to
/// the target and renamed when complete.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "dvlinit/core/validation.hpp"
#include "dvlinit/logs/log_trajectory.hpp"
#include "dvlinit/noise/etc.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/train/pack_schema.hpp"

namespace dvlinit::train {

/// Options of one packing run.
struct PackConfig {
  std::vector<std::string> data_dirs;            ///< A-KIT data folders to read
  std::vector<int> trajectories{1, 3, 4, 5, 6};  ///< trajectory ids (public training split)
  std::string kind = "resalign";  ///< "resalign" (v_d_meas) | "dcnet" (u = T_hat v_d_meas)
  double window_s = 25.0;         ///< window length [s]
  double stride_s = 1.0;          ///< step between window starts [s]
  int draws_per_trajectory = 40;  ///< random training ETCs per trajectory
  /// Start draw j's windows at sample j mod stride, so that many draws with a
  /// long stride still cover every start position (the last partial stride of
  /// a trajectory is dropped for every draw, to keep a fixed count per draw).
  bool stagger = false;
  noise::EtcRanges ranges;  ///< ranges of the ETC draws
  /// ETC table excluded from the draws ("" = none); relative to the working directory (dvl_pack
  /// defaults to the shipped one, dvlinit/core/data_dir.hpp).
  std::string exclude_etcs = "configs/etc_paper.toml";
  std::int64_t seed = 1;           ///< run seed (>= 0): sampler, noise, perturbations
  std::string base = "dvl";        ///< base velocity: "dvl" (recorded) | "gt"
  double align_perturb_deg = 0.5;  ///< dcnet: per-axis STD of the T_hat perturbation [deg]
  std::vector<int> forbid_ids{2, 7, 8, 9,
                              10};       ///< calibration/evaluation split, refused by default
  bool allow_eval_trajectories = false;  ///< pack forbid_ids anyway (explicit opt-in)
  /// Rotate each training trajectory's recorded DVL onto its GT (a Wahba fit over
  /// the whole trajectory) before noising, removing the data's own static offset.
  bool debias_recorded_dvl = false;
  /// install.json (dvl_calibrate_install): remove the installation terms (time
  /// offset, lever arm, residual rotation) from each recorded DVL before noising,
  /// for networks that run after the installation stage ("" = off).
  std::string install;
  /// A folder of simulated vehicles (dvl_simulate --fleet) packed beside the data folders, so
  /// that a network also sees vehicles, manoeuvres and DVL error shapes the recording lacks
  /// ("" = none). Its trajectory v is trajectory kFleetIdOffset + v in the pack's /meta.
  std::string fleet;
  std::vector<int> fleet_trajectories;  ///< vehicles of the fleet to pack (empty: every one)
  int fleet_draws_per_trajectory = 0;   ///< ETC draws per vehicle (0: draws_per_trajectory)
  static constexpr int kFleetIdOffset = 1000;
  /// Vehicle logs of any format read_log reads (a ROS 1 bag, MCAP, db3, CSV, an A-KIT folder),
  /// each as one trajectory (logs/log_trajectory.hpp: the reference stands for the truth), packed
  /// as trajectory N for a TrajectoryN folder, else kLogIdOffset + i (i = 1, 2, ...), with
  /// draws_per_trajectory draws.
  std::vector<std::string> logs;
  logs::LogOptions log_options;  ///< how they are read (topics, frames, column map)
  double log_rate_hz = 0.0;      ///< the rate the logs are resampled at (0: each log's own)
  static constexpr int kLogIdOffset = logs::kLogTrajectoryIdOffset;

  /// False (with the reason) for impossible or forbidden settings.
  /// The first value that is out of range, by its config key.
  Validity check() const;
};

/// Summary of a finished packing run.
struct PackSummary {
  std::size_t n_windows = 0;      ///< N
  std::size_t n_draws = 0;        ///< D
  int window = 0;                 ///< W [samples]
  int stride = 0;                 ///< stride [samples]
  double rate_hz = 0.0;           ///< sample rate [Hz]
  std::size_t rejected = 0;       ///< sampler draws rejected by the exclusion rule
  std::uintmax_t file_bytes = 0;  ///< size of the written file
};

/// The ETC of every draw of a run, in draw order (global index d): the same
/// sequence pack_windows uses: data dir major, then trajectory, then draw; one
/// EtcSampler seeded with cfg.seed. Draw d of trajectory t is named "train<t>_<d>".
std::vector<noise::Etc> pack_draws(const PackConfig& cfg, std::size_t* rejected = nullptr);

/// The rotation vector r [deg] of one dcnet draw, T_hat = T_true exp(r): each axis
/// N(0, std_deg^2) from a generator seeded by derive_seed(seed, "align/" + etc_name,
/// trajectory_id, Role::train), so it never shares a stream with the noise.
Vec3 align_perturbation_deg(std::uint64_t seed, const std::string& etc_name, int trajectory_id,
                            double std_deg);

/// An alignment estimator for DCNet packs: T_d^b from one window (W x 3 each),
/// e.g. a trained ResAlignNet, so that DCNet learns on the residual error that
/// network really leaves. Empty: the true alignment perturbed by align_perturb_deg.
using AlignModel = std::function<Mat3(const Series3& v_b_ref, const Series3& v_d_meas)>;

/// Packs cfg into out (HDF5). Validates cfg and reads every trajectory before
/// writing; writes through a PendingFile (atomic_file.hpp). Throws
/// ConfigError / DataError / std::runtime_error; leaves no partial file.
/// The resolved cfg is stored as JSON in the "config" attribute.
PackSummary pack_windows(const PackConfig& cfg, const std::filesystem::path& out,
                         const AlignModel& align_model = {});

/// cfg as JSON text (the "config" attribute).
std::string config_json(const PackConfig& cfg);

}  // namespace dvlinit::train
