#include "dvlinit/app/bindings.hpp"

namespace dvlinit {

void bind_etc_ranges(ConfigBinder& binder, noise::EtcRanges& r) {
  binder.bind("etc_ranges.euler_deg", r.euler_deg, "training Euler angle range lo,hi [deg]");
  binder.bind("etc_ranges.scale_pct", r.scale_pct, "training scale factor range lo,hi [%]");
  binder.bind("etc_ranges.bias_beam", r.bias_beam, "training beam bias range lo,hi [m/s]");
  binder.bind("etc_ranges.dvl_std", r.dvl_std, "training beam noise STD range lo,hi [m/s]");
  binder.bind("etc_ranges.gnss_std", r.gnss_std, "training reference noise STD range lo,hi [m/s]");
  binder.bind("etc_ranges.exclusion_deg", r.exclusion_deg,
              "reject training draws this close on all 3 angles to an evaluation ETC [deg]");
}

void bind_log_flags(ConfigBinder& cfg, LogFlags& f, const std::string& data_help) {
  if (!data_help.empty()) cfg.bind("data", f.data, data_help);
  cfg.bind("csv_map", f.csv_map,
           "column map (TOML) for CSV logs of any layout (configs/csv_map_rostopic.toml)");
  cfg.bind("dvl_topic", f.dvl_topic,
           "ROS logs: the DVL topic (TwistWithCovarianceStamped, TwistStamped, Vector3Stamped, "
           "marine_acoustic_msgs/Dvl)");
  cfg.bind("ref_topic", f.ref_topic,
           "ROS logs: the reference topic (Odometry, TwistWithCovarianceStamped, TwistStamped)");
  cfg.bind("imu_topic", f.imu_topic,
           "ROS logs: an optional sensor_msgs/Imu topic for the body rate");
  cfg.bind("body_frame", f.body_frame,
           "ROS logs: the body frame's convention, flu (REP-103 base_link) or frd");
  cfg.bind("dvl_frame", f.dvl_frame,
           "the axes the DVL's velocity is logged in: frd, flu or 'phi,theta,psi' [deg] of the "
           "DVL axes in FRD (default: from the log: the message type where it documents them "
           "(marine_acoustic_msgs/Dvl: frd), else the body's convention)");
}

logs::LogOptions LogFlags::options() const {
  logs::LogOptions o;
  o.data_dir = data;
  o.csv_map = csv_map;
  o.topics = {dvl_topic, ref_topic, imu_topic, logs::parse_body_frame(body_frame, "--body-frame"),
              dvl_frame};
  if (!dvl_frame.empty()) logs::parse_dvl_axes(dvl_frame, "--dvl-frame");  // fail early
  return o;
}

}  // namespace dvlinit
