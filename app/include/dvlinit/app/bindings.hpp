#pragma once
/// The config keys and flags of the library option structs the tools share (ConfigBinder):
/// where a key of a library's options is named, so that the libraries know nothing of CLI11 or
/// of config files. The training options are bound in train/ (training_tool.hpp: they need
/// LibTorch).
#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/noise/etc.hpp"

namespace dvlinit {

/// Binds the ranges to config keys "etc_ranges.<field>" and flags "--etc-ranges-<field>".
void bind_etc_ranges(ConfigBinder& binder, noise::EtcRanges& ranges);

}  // namespace dvlinit
