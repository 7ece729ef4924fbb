#pragma once
/// The trajectories a data tool takes (--trajectories, --calib, --eval): each entry of a list an
/// id of --data ("7"; "3-6" expands), a TrajectoryN folder, or a log of any format read_log reads
/// (a ROS 1 bag, MCAP, db3, CSV), read as a trajectory (logs/log_trajectory.hpp: the reference
/// stands for the truth). Ids and TrajectoryN folders keep their number N (the noise of a
/// trajectory is seeded by it: "7" with --data D and "D/Trajectory7" are one trajectory); other
/// logs are numbered kLogTrajectoryIdOffset + 1, + 2, ... in the order the tool first names them,
/// so that the same log in two lists is one trajectory. Two different trajectories with one
/// number are refused.
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dvlinit/logs/log_trajectory.hpp"

namespace dvlinit {

class TrajectoryList {
 public:
  /// options: how logs are read (LogFlags::options(), with --data for the ids); rate_hz: the rate
  /// logs are resampled at (0: each log's own).
  explicit TrajectoryList(logs::LogOptions options, double rate_hz = 0.0);
  /// The ids of a list; a ConfigError naming `what` for a bad id, a range or an empty list.
  std::vector<int> ids(const std::string& list, const std::string& what);
  /// The id of a single entry (--calib); a ConfigError naming `what` for a list.
  int single_id(const std::string& entry, const std::string& what);
  /// The trajectory of an id of ids(), read on first use (DataError naming the log).
  const logs::LogTrajectory& get(int id);
  /// Those of several ids, by id.
  std::map<int, Trajectory> trajectories(const std::vector<int>& ids);
  /// The log each id given as a log stands for, {"2001": "mission.mcap", ...}, for reports.
  nlohmann::ordered_json logs_json() const;
  /// Whether an entry named an id of --data (else --data was not read).
  bool uses_data_dir() const { return uses_data_dir_; }
  /// "7" or "3-6": an entry that names ids of --data; false for a log, which must then exist (a
  /// ConfigError naming `what` and the list, for a typo such as "1-x").
  static bool is_id_entry(const std::string& entry, const std::string& list,
                          const std::string& what);

 private:
  void add(int id, const std::string& spec, const std::string& place, const std::string& what);
  static bool is_plain_id(const std::string& spec) {
    return !spec.empty() && spec.find_first_not_of("0123456789") == std::string::npos;
  }
  logs::LogOptions options_;
  double rate_hz_;
  std::map<std::string, int> log_ids_;  ///< canonical path of a log -> its number
  std::map<int, std::string> specs_;    ///< number -> the spec read
  std::map<int, std::string> places_;   ///< number -> the canonical folder or file
  std::map<int, logs::LogTrajectory> read_;
  bool uses_data_dir_ = false;
};

}  // namespace dvlinit
