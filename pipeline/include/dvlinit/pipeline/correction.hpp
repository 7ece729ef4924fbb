#pragma once
/// What an initialization produces and how it is applied: every method's result
/// is an affine map of the measured DVL, v_hat = A v_d_meas + c, in the body frame.
///   baseline:   A = s T_d^b,              c = 0
///   neural:     A = diag(1 + k) T_d^b,    c = b        (PROTOCOL section 4)
///   oracle:     A = T_d^b diag(1/(1+k)),  c = -A pinv(H) bias_beam
#include <optional>
#include <string>

#include "dvlinit/core/geometry.hpp"
#include "dvlinit/core/trajectory.hpp"

namespace dvlinit::pipeline {

struct Correction {
  std::string method;               ///< row name of the report
  Mat3 A = Mat3::Identity();        ///< linear part (DVL frame -> body frame)
  Vec3 c = Vec3::Zero();            ///< offset [m/s], body frame
  std::optional<Mat3> T_d_to_b;     ///< the rotation estimate, when the method makes one
  Vec3 k = Vec3::Zero();            ///< per-axis scale terms (fraction), for reports
  Vec3 b = Vec3::Zero();            ///< per-axis bias terms [m/s], for reports

  /// v_hat = A v + c, row by row.
  Series3 apply(const Series3& v_d_meas) const;
  /// The neural form v_hat = (1 + k) .* (T_d^b v) + b.
  static Correction from_terms(std::string method, const Mat3& T_d_to_b, const Vec3& k,
                               const Vec3& b);
  /// Rotation only (ResAlignNet without calibration).
  static Correction rotation_only(std::string method, const Mat3& T_d_to_b);
};

/// Rotates a series: out.row(i) = R * v.row(i).
Series3 rotate(const Mat3& R, const Series3& v);

}  // namespace dvlinit::pipeline
