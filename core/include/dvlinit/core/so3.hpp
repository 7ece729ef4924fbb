#pragma once
/// The calculus of SO(3), the one home of it: the hat map, exp and log (Rodrigues), the left
/// Jacobian and its inverse, and the Jacobian of the Euler angles of PROTOCOL section 1 with
/// respect to a rotation error. Perturbations are on the left, in the frame the rotation maps
/// into (the body frame for T_d^b): T_true = exp([theta]x) T_hat. Conventions of the Euler
/// angles are geometry.hpp's. Every Jacobian here is checked against finite differences in
/// tests/test_geometry.cpp.
#include "dvlinit/core/geometry.hpp"

namespace dvlinit {

/// Skew-symmetric matrix [v]x with [v]x w = v x w.
Mat3 skew(const Vec3& v);
/// Rotation vector (axis * angle, rad) of a rotation matrix, angle in [0, pi].
Vec3 log_so3(const Mat3& R);
/// Rotation matrix of a rotation vector (Rodrigues).
Mat3 exp_so3(const Vec3& rotvec_rad);
/// Left Jacobian of SO(3), J_l(t) = I + (1 - cos a) / a^2 [t]x + (a - sin a) / a^3 [t]x^2
/// (a = |t|): exp(t + e) ~ exp(J_l(t) e) exp(t) for a small e.
Mat3 left_jacobian(const Vec3& rotvec_rad);
/// Its inverse, J_l(t)^-1 = I - [t]x / 2 + (1 / a^2 - (1 + cos a) / (2 a sin a)) [t]x^2:
/// log(exp(e) exp(t)) ~ t + J_l(t)^-1 e.
Mat3 left_jacobian_inverse(const Vec3& rotvec_rad);
/// d euler(exp([theta]x) R) / d theta at theta = 0 [deg/rad]: how a small rotation error
/// theta (rad, in the frame R maps into) moves [roll, pitch, yaw]; turns the covariance of a
/// rotation vector into that of the Euler angles, J cov J^T (central differences).
Mat3 euler_jacobian_deg(const Mat3& R);
/// The rotation about from x to that carries the direction of `from` onto that of `to` with no
/// twist (Rodrigues: I + K + K^2 / (1 + c), K = [a x b]x, c = a . b for the unit vectors); the
/// identity when either is zero, a half turn about an axis normal to both when they are opposite.
Mat3 minimal_rotation(const Vec3& from, const Vec3& to);

}  // namespace dvlinit
