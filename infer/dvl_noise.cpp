/// dvl_noise: applies one ETC (PROTOCOL section 3) to A-KIT trajectories, or to logs of any
/// format read as trajectories (logs/log_trajectory.hpp: the reference stands for the GT, the
/// attitude is integrated from the log's body rate, in a frame of its own; trajectory 2000 + i),
/// and writes a new data folder in the A-KIT layout. Per trajectory N it writes
///   TrajectoryN/DVL_trajectoryN.csv   DVL columns = v_d_meas (DVL frame!)
///   TrajectoryN/GT_trajectoryN.csv    unchanged GT
///   TrajectoryN/REF_trajectoryN.csv   v_b_ref, the noised reference
///   TrajectoryN/TRUTH_trajectoryN.json the true terms and the seed
/// Everything is validated (config, ETC, every input trajectory) before the
/// first file is written, and the files are published together at the end, so
/// a bad run (or a full disk) leaves no output behind.
#include <spdlog/spdlog.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/app/trajectories.hpp"
#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/protocol.hpp"
#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/akit.hpp"
#include "dvlinit/noise/etc.hpp"
#include "dvlinit/noise/noise_model.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/parameter_files.hpp"

namespace fs = std::filesystem;
using namespace dvlinit;

namespace {

struct NoiseToolOptions {
  LogFlags log;               ///< the input A-KIT folder (log.data) and how logs are read
  std::string trajectories;   ///< ids such as "1,2" or "1-5", logs; empty = all in log.data
  double log_rate_hz = 0.0;   ///< the rate logs are resampled at (0: each log's own)
  std::string etcs_file;      ///< ETC table (TOML)
  std::string etc_name;       ///< which ETC of the table
  int seed = 1;               ///< run seed (>= 0)
  std::string role = "eval";  ///< train | calib | eval
  std::string base = "dvl";   ///< base velocity: dvl (recorded) | gt
  std::string out_dir;        ///< output A-KIT folder
  std::string
      inject_install;  ///< install.json whose dt and lever arm the DVL gets (base = GT with them)
};

noise::Role parse_role(const std::string& s) {
  if (s == "train") return noise::Role::train;
  if (s == "calib") return noise::Role::calib;
  if (s == "eval") return noise::Role::eval;
  throw ConfigError("--role: expected train, calib or eval, got '" + s + "'");
}

const noise::Etc& find_etc(const std::vector<noise::Etc>& etcs, const std::string& name,
                           const std::string& file) {
  std::string names;
  for (const auto& e : etcs) {
    if (e.name == name) return e;
    names += (names.empty() ? "" : ", ") + e.name;
  }
  throw ConfigError("--etc: no ETC named '" + name + "' in " + file +
                    "; expected one of: " + names);
}

nlohmann::json truth_json(const noise::Etc& etc, int id, std::uint64_t seed,
                          const NoiseToolOptions& o) {
  const Mat3 T = etc.T_d_to_b();
  const Vec3 k = etc.k();
  const Vec3 bias_d = noise::janus_pinv() * etc.bias_beam;
  nlohmann::json j;
  j["protocol"] = kProtocol;
  j["trajectory"] = id;
  j["etc"] = etc.name;
  j["euler_deg"] = {etc.euler_deg[0], etc.euler_deg[1], etc.euler_deg[2]};
  j["T_d_to_b"] = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) j["T_d_to_b"].push_back({T(r, 0), T(r, 1), T(r, 2)});
  j["k"] = {k[0], k[1], k[2]};
  j["scale_pct"] = {etc.scale_pct[0], etc.scale_pct[1], etc.scale_pct[2]};
  j["bias_beam"] = {etc.bias_beam[0], etc.bias_beam[1], etc.bias_beam[2], etc.bias_beam[3]};
  j["bias_dvl_frame"] = {bias_d[0], bias_d[1], bias_d[2]};
  j["dvl_std"] = etc.dvl_std;
  j["gnss_std"] = etc.gnss_std;
  j["seed"] = seed;
  j["run_seed"] = o.seed;
  j["role"] = o.role;
  j["base"] = o.base;
  j["dvl_columns"] = "v_d_meas, DVL frame";
  if (!o.inject_install.empty())
    j["injected_install"] = pipeline::load_install(o.inject_install).to_json();
  return j;
}

void write_ref_csv(OutputSet& outputs, const fs::path& file, const std::vector<double>& time_s,
                   const Series3& v_b_ref) {
  outputs.add(file, [&](std::ostream& out) {
    out << "Time [s],Ref X [m/s],Ref Y [m/s],Ref Z [m/s]\n";
    for (Eigen::Index i = 0; i < v_b_ref.rows(); ++i)
      out << format_double(time_s[static_cast<std::size_t>(i)]) << ','
          << format_double(v_b_ref(i, 0)) << ',' << format_double(v_b_ref(i, 1)) << ','
          << format_double(v_b_ref(i, 2)) << '\n';
  });
}

void run(const NoiseToolOptions& o) {
  if ((o.log.data.empty() && o.trajectories.empty()) || o.etcs_file.empty() || o.etc_name.empty() ||
      o.out_dir.empty())
    throw ConfigError(
        "dvl_noise: --data (or --trajectories with logs), --etcs, --etc and --out "
        "are required");
  if (o.seed < 0)
    throw ConfigError("--seed: expected an integer >= 0, got " + std::to_string(o.seed));
  const fs::path data = o.log.data, out = o.out_dir;
  if (!o.log.data.empty() && fs::weakly_canonical(data) == fs::weakly_canonical(out))
    throw ConfigError("--out: must differ from --data (" + o.log.data +
                      "); refusing to overwrite the input");
  const noise::Role role = parse_role(o.role);
  const noise::BaseVelocity base = noise::parse_base_velocity(o.base, "--base");
  const auto etcs = noise::load_etc_table(o.etcs_file);
  const noise::Etc& etc = find_etc(etcs, o.etc_name, o.etcs_file);
  std::string list_text = o.trajectories;
  if (list_text.empty())
    for (const int id : logs::list_trajectories(data))
      list_text += (list_text.empty() ? "" : ",") + std::to_string(id);
  if (list_text.empty()) throw ConfigError("--data: no TrajectoryN folders in " + o.log.data);
  TrajectoryList list(o.log.options(), o.log_rate_hz);
  std::vector<Trajectory> trajs;
  for (const int id : list.ids(list_text, "--trajectories")) {
    const logs::LogTrajectory& t = list.get(id);
    if (!o.inject_install.empty() && !t.has_body_rates)
      throw ConfigError("--inject-install: " + t.trajectory.source +
                        " has no body rate (odometry's angular twist, --imu-topic), which the "
                        "lever arm needs");
    trajs.push_back(t.trajectory);
  }
  if (!o.inject_install.empty()) {
    // The base becomes the GT as an installation with these terms records it.
    if (base != noise::BaseVelocity::recorded_dvl)
      throw ConfigError(
          "--inject-install: replaces the recorded DVL by the GT with the installation terms; "
          "it cannot be combined with --base gt");
    const pipeline::InstallTerms terms = pipeline::load_install(o.inject_install);
    for (Trajectory& t : trajs) t.v_b_dvl = pipeline::install_dvl_from_gt(t, terms);
    spdlog::info("injected dt {:.3f} s, lever arm [{:.3f}, {:.3f}, {:.3f}] m from {}", terms.dt_s,
                 terms.lever_arm_m[0], terms.lever_arm_m[1], terms.lever_arm_m[2],
                 o.inject_install);
  }

  check_output_dir(out);  // the OutputSet below creates it
  // All or nothing: every file is written unnamed and named only once all are
  // written, so a failure part way (a full disk) leaves no output behind.
  OutputSet outputs;
  for (const Trajectory& traj : trajs) {
    const std::uint64_t seed =
        noise::derive_seed(static_cast<std::uint64_t>(o.seed), etc.name, traj.id, role);
    const noise::NoisedInputs noised = noise::apply_etc(traj, etc, seed, base);
    Trajectory written = traj;
    written.v_b_dvl = noised.v_d_meas;  // DVL frame, not body frame: the point of the ETC
    logs::write_akit(out, written, &outputs);
    const fs::path dir = logs::trajectory_dir(out, traj.id);
    const std::string n = std::to_string(traj.id);
    write_ref_csv(outputs, dir / ("REF_trajectory" + n + ".csv"), traj.time_s, noised.v_b_ref);
    const std::string truth = truth_json(etc, traj.id, seed, o).dump(2) + "\n";
    outputs.add(dir / ("TRUTH_trajectory" + n + ".json"), [&](std::ostream& f) { f << truth; });
    spdlog::info("Trajectory{}: {} samples, {} {} base, seed {} -> {}", traj.id, traj.size(),
                 etc.name, o.base, seed, dir.string());
  }
  outputs.commit();
  spdlog::info("wrote {} trajectories noised with {} ({} role) to {}", trajs.size(), etc.name,
               o.role, o.out_dir);
}

}  // namespace

int main(int argc, char** argv) {
  ConfigBinder binder(
      "Applies an error-term combination (PROTOCOL section 3) to A-KIT trajectories or logs");
  NoiseToolOptions o;
  bind_log_flags(binder, o.log, "input A-KIT data folder, for trajectory ids");
  binder.bind("trajectories", o.trajectories,
              "trajectory ids of --data, e.g. 1,2 or 1-5 (default: all in --data), and logs of any "
              "format (ROS 1 bag, MCAP, db3, CSV), written as Trajectory2001, ...");
  binder.bind("log_rate_hz", o.log_rate_hz,
              "rate the logs are resampled at (default: each log's own, or its DVL's median)");
  binder.bind("etcs", o.etcs_file, "ETC table (TOML, [[etc]] entries)");
  binder.bind("etc", o.etc_name, "name of the ETC to apply");
  binder.bind("seed", o.seed,
              "run seed; each trajectory's seed is derived from it, the ETC, the id and the role");
  binder.bind("role", o.role, "train | calib | eval");
  binder.bind("base", o.base, "base velocity: dvl (recorded DVL) | gt (GT body velocity)");
  binder.bind("out", o.out_dir, "output A-KIT data folder (must differ from --data)");
  binder.bind(
      "inject_install", o.inject_install,
      "install.json (dvl_calibrate_install's format): noise the GT as a DVL with this time offset, "
      "lever arm and rotation would record it, instead of the recorded DVL");
  return run_tool(binder, argc, argv, [&] {
    binder.apply();
    spdlog::info("dvl_noise config: {}", binder.resolved().dump());
    run(o);
  });
}
