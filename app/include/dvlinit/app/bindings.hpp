#pragma once
/// The config keys and flags of the library option structs the tools share (ConfigBinder):
/// where a key of a library's options is named, so that the libraries know nothing of CLI11 or
/// of config files. The training options are bound in train/ (training_tool.cpp: they
/// are the trainer's).
#include <string>

#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/logs/read.hpp"
#include "dvlinit/noise/etc.hpp"

namespace dvlinit {

/// Binds the ranges to config keys "etc_ranges.<field>" and flags "--etc-ranges-<field>".
void bind_etc_ranges(ConfigBinder& binder, noise::EtcRanges& ranges);

/// How every tool that reads logs is told where and how (logs::read_log): the same keys and
/// flags everywhere: data (--data), csv_map, dvl_topic, ref_topic, imu_topic, body_frame,
/// dvl_frame.
struct LogFlags {
  std::string data;  ///< the folder of trajectory ids
  std::string csv_map, dvl_topic = "/dvl/twist", ref_topic = "/nav/odom", imu_topic,
                       body_frame = "flu", dvl_frame;
  /// The reader's options; ConfigError naming --body-frame or --dvl-frame for a bad value.
  logs::LogOptions options() const;
};
/// Binds the keys above; `data_help` says what --data is for the tool ("": the tool binds its own
/// --data, and LogFlags::data stays empty).
void bind_log_flags(ConfigBinder& binder, LogFlags& flags, const std::string& data_help);

}  // namespace dvlinit
