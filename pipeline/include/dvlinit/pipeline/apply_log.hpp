#pragma once
/// An estimate applied to a whole vehicle log in memory (logs/vehicle_log.hpp): the log with an
/// installation's time offset, and the corrected body velocity at every valid DVL sample with its
/// covariance. Reading and writing the log's files is logs/read.hpp's.
#include "dvlinit/logs/vehicle_log.hpp"
#include "dvlinit/pipeline/correction.hpp"
#include "dvlinit/pipeline/install.hpp"

namespace dvlinit::pipeline {

/// The log with its DVL moved by an installation's time offset (the DVL reports v(t + dt)):
/// a regular log's samples shifted on its grid (shift_series), a stream's stamps moved by +dt.
logs::VehicleLog with_time_offset(const logs::VehicleLog& log, double dt_s);

/// The corrected body velocity (FRD) at every valid DVL sample of a log, at its stamp, with its
/// covariance (corrected_velocity_covariance of uncertainty.hpp, with the input's own covariance).
/// With installation terms: the DVL at t - dt (the regular log: shift_series; streams: linear
/// interpolation inside its span), then the lever arm removed with the body rate at t; a sample
/// whose t - dt or rate falls in a gap is skipped and counted.
logs::CorrectedLog correct_log(const logs::VehicleLog& log, const Correction& correction,
                               const InstallTerms* install);

}  // namespace dvlinit::pipeline
