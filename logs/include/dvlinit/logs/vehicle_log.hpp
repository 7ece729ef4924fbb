#pragma once
/// A vehicle log in memory, whatever file it came from (read.hpp reads every format into it):
/// the DVL's velocity stream, the reference and the body rates, each at its own stamps
/// (streams.hpp), with the input's axes convention, its frame ids and, per DVL sample, the input's
/// own covariance. A-KIT folders and the plain CSV log are `regular`: the DVL and the reference
/// share their stamps at one rate, and the calibration window is cut from them sample for sample.
/// The corrected log is the other way out: a corrected velocity per DVL sample, with its
/// covariance, that the writers of read.hpp turn into a CSV, a bag or an MCAP.
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/core/trajectory.hpp"
#include "dvlinit/logs/frames.hpp"
#include "dvlinit/logs/streams.hpp"

namespace dvlinit::logs {

/// The installation a log states for its DVL (ROS 2: the chain of /tf_static transforms from the
/// DVL message's frame up to the body's frame), in the streams' frames.
struct StatedMounting {
  Mat3 T_d_to_b = Mat3::Identity();  ///< the DVL's axes as read (dvl.v) to the body (FRD)
  Vec3 lever_arm_m = Vec3::Zero();   ///< the DVL's position in the body frame (FRD) [m]
  std::string source;                ///< "/tf_static base_link -> dvl_link"
};

struct VehicleLog {
  std::string name;             ///< for output file names: "Trajectory7", "log1", ...
  std::string source;           ///< file or folder it came from
  std::string format;           ///< "akit", "csv", "csv-map", "bag", "mcap", "db3"
  Stream dvl;                   ///< DVL velocity, DVL frame (FRD convention) [m/s]
  std::optional<Stream> ref;    ///< reference velocity, body frame (FRD) [m/s]
  std::optional<Stream> omega;  ///< body angular rate (FRD) [rad/s]
  std::vector<Mat3>
      dvl_covariance;  ///< per DVL sample, the input's own covariance (FRD); empty if none
  BodyFrame body_frame = BodyFrame::frd;    ///< the input's convention: outputs are given in it
  std::string body_frame_id, dvl_frame_id;  ///< frame ids of the input (ROS), "" when it has none
  std::string dvl_topic;                    ///< the DVL's topic (bags)
  /// The DVL's axes as read, in parse_dvl_axes' form (frames.hpp): dvl.v = parse_dvl_axes(dvl_axes)
  /// * (the vector as the log has it). "frd" (the A-KIT layout, a plain CSV,
  /// marine_acoustic_msgs/Dvl, which documents its own axes), "flu" (a ROS twist of an FLU
  /// body), or "phi,theta,psi" (--dvl-frame).
  std::string dvl_axes = "frd";
  /// True where the reader took dvl_axes from the body's convention (a ROS twist, whose message
  /// type does not document its axes), not from the message type, the layout or a column map.
  /// read_log refuses such a twist in a frame other than the body's with no transform stated for
  /// it, unless --dvl-frame names its axes (PROTOCOL section 1).
  bool dvl_axes_assumed = false;
  /// What the log states of the DVL's installation (nullopt: nothing; the profile's nominal
  /// mounting then stands). T_d_to_b follows dvl_axes (--dvl-frame turns both).
  std::optional<StatedMounting> stated_mounting;
  /// What the reader noticed (a file cut off, repeated stamps, ...): each starts with the file it
  /// concerns ("FILE: ..." or "FILE:LINE: ..."), as a DataError's message does, and appears once.
  std::vector<std::string> warnings;
  std::string sensor;    ///< the sensor profile the log names (a name or a file), "" when none
  bool regular = false;  ///< DVL and reference on the same stamps at one rate (the A-KIT layout,
                         ///< the plain CSV)
  double rate_hz = 0.0;  ///< that rate, or the DVL's median rate
  std::size_t size() const { return dvl.size(); }
};

/// The calibration window of a log at rate_hz. A regular log whose rate is within 1 % of it
/// gives its own samples from start_s (window_samples, as the benchmark cuts them); any other
/// (irregular stamps, another rate, dropouts) goes through calibration_window of streams.hpp.
/// Throws DataError naming the log when it has no reference or no such window.
StreamWindow log_calibration_window(const VehicleLog& log, double rate_hz, double start_s,
                                    double window_s, const ResampleOptions& options = {});

/// The window of the whole log: its own samples when regular at rate_hz, else its longest DVL
/// span inside the reference's stamps (from the later of the two starts, on the grid of rate_hz);
/// DataError naming the log when there is none longer than two samples.
StreamWindow whole_window(const VehicleLog& log, double rate_hz);

/// The corrected body velocity (FRD) at the valid DVL samples of a log, at their stamps, with
/// covariances (pipeline/apply_log.hpp makes it; the writers of read.hpp write it).
struct CorrectedLog {
  std::vector<double> time_s;       ///< stamps of the corrected samples
  Series3 v_b;                      ///< corrected velocity, body frame FRD [m/s]
  std::vector<Mat3> covariance;     ///< of each [m^2/s^2]
  std::vector<std::size_t> sample;  ///< index of the DVL sample each comes from
  std::size_t skipped = 0;          ///< valid samples that could not be corrected
  std::size_t invalid = 0;          ///< samples flagged invalid in the input
};

}  // namespace dvlinit::logs
