#pragma once
/// Vehicle logs as dvl_infer takes them: a trajectory folder in the A-KIT layout
/// (TrajectoryN/ with DVL_ and GT_ files; the DVL columns are the DVL-frame
/// measurement, the reference is REF_trajectoryN.csv when dvl_noise wrote one,
/// else the GT body velocity), a trajectory id inside a data folder, or a CSV
/// log with the header `time,dvl_x,dvl_y,dvl_z` and optionally `ref_x,ref_y,ref_z`.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/core/trajectory.hpp"

namespace dvlinit::pipeline {

struct VehicleLog {
  std::string name;              ///< for output file names: "Trajectory7", "log1", ...
  std::string source;            ///< file or folder it came from
  std::vector<double> time_s;    ///< time stamps [s], regular
  double rate_hz = 0.0;          ///< sample rate [Hz]
  Series3 v_d_meas;              ///< DVL velocity, DVL frame [m/s]
  std::optional<Series3> v_b_ref;  ///< reference velocity, body frame [m/s], when the log has one
  std::optional<Series3> omega_b;  ///< body angular rate [rad/s], when the log has attitude
  std::size_t size() const { return time_s.size(); }
};

/// Reads a log spec: a TrajectoryN folder, an id (with data_dir), or a CSV file.
/// Throws DataError naming the file, line and column.
VehicleLog read_log(const std::string& spec, const std::filesystem::path& data_dir = {});

/// Header of the CSV log form.
const std::vector<std::string>& csv_log_header(bool with_reference);

/// Writes `time,v_x,v_y,v_z` (body frame).
void write_corrected_csv(std::ostream& out, const std::vector<double>& time_s, const Series3& v_b);

}  // namespace dvlinit::pipeline
