#pragma once
/// An estimate applied to a whole vehicle log in memory (logs/vehicle_log.hpp): the log with an
/// installation's time offset, and the corrected body velocity at every valid DVL sample with its
/// covariance. Reading and writing the log's files is logs/read.hpp's.
#include "dvlinit/logs/vehicle_log.hpp"
#include "dvlinit/pipeline/correction.hpp"
#include "dvlinit/pipeline/install.hpp"

namespace dvlinit::pipeline {

/// The log with its DVL moved by an installation's time offset (the DVL reports v(t + dt)):
/// a regular log's samples shifted on its grid (shift_series), a stream's stamps moved by +dt
/// (the offset at each stamp, where the terms have jumps).
logs::VehicleLog with_time_offset(const logs::VehicleLog& log, const InstallTerms& terms);

/// The corrected body velocity (FRD) at every valid DVL sample of a log, at its stamp, with its
/// covariance (corrected_velocity_covariance of uncertainty.hpp, with the input's own covariance).
/// With installation terms: the DVL at t - dt (the regular log: shift_series; streams: linear
/// interpolation inside its span), then the lever arm removed with the body rate at t; a sample
/// whose t - dt or rate falls in a gap is skipped and counted. A log without a body rate takes
/// terms without a lever arm only.
/// --install auto on a whole log (estimate_install_auto of install.hpp): the correction applied to
/// the DVL of its longest span that the reference covers (logs::whole_window, on the log's own
/// grid or at its DVL's median rate), against the reference, with the log's body rate (none: the
/// lever arm is not estimated and nothing but a stated prior offset can be applied).
AutoInstall estimate_log_install(const logs::VehicleLog& log, const Correction& correction,
                                 const InstallPrior& prior, const AutoInstallOptions& options = {});

logs::CorrectedLog correct_log(const logs::VehicleLog& log, const Correction& correction,
                               const InstallTerms* install);

}  // namespace dvlinit::pipeline
