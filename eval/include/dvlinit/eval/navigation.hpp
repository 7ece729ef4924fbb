#pragma once
/// What an initialization buys in navigation (issue 41, dead reckoning): the DVL velocity as a
/// method corrects it, v_b = A v_dvl + c (estimate.json's `correction`), turned by the log's
/// attitude, v_n = C_b^n v_b, and integrated (trapezoid) from the log's first position, against
/// two references that must be named: the log's position (LLH to a local NED about the first
/// fix, on the WGS-84 meridian and prime-vertical radii) and the integral of its reference
/// velocity (GT v_n). The drift is the horizontal position error as % of the distance travelled
/// (the integral of the horizontal reference speed): at the end, the largest over the run (of
/// the whole distance), and at the end of each straight leg (heading rate below 1 deg/s for at
/// least 30 s), where a lawnmower's reciprocal legs have not yet cancelled a constant error.
#include <string>
#include <vector>

#include "dvlinit/core/trajectory.hpp"

namespace dvlinit::eval {

struct DriftPoint {
  double t_s = 0.0, distance_m = 0.0, error_m = 0.0, pct = 0.0;
};

struct Drift {
  double distance_m = 0.0;  ///< travelled, the reference's horizontal speed integrated
  double final_pct = 0.0, largest_pct = 0.0;
  std::vector<DriftPoint> leg_ends;
};

struct DeadReckoning {
  std::vector<double> time_s;
  Series3 position_n;                     ///< the method's track, local NED [m]
  Series3 reference_position_n;           ///< the log's position, local NED [m]
  Series3 reference_velocity_integral_n;  ///< the reference velocity integrated [m]
  Drift against_position, against_velocity_integral;
};

/// Dead reckoning of one trajectory with the DVL corrected by v_b = A v + c.
DeadReckoning dead_reckon(const Trajectory& t, const Mat3& A, const Vec3& c);

/// The log's position in a local NED about its first sample [m].
Series3 local_ned(const Series3& pos_llh);

}  // namespace dvlinit::eval
