#pragma once
/// Frame and rotation conventions of PROTOCOL section 1: the one home of them.
///
/// Euler angles [roll, pitch, yaw] always mean the intrinsic ZYX sequence,
/// R(roll, pitch, yaw) = Rz(yaw) * Ry(pitch) * Rx(roll). The vehicle attitude is
/// C_b^n = R(roll, pitch, yaw); the DVL mounting is T_d^b = R(phi, theta, psi)
/// (maps DVL-frame vectors into the body frame). Angle errors are wrapped to
/// (-180, 180] deg; rotation distances are the geodesic angle |log(Ra^T Rb)|.
/// The calculus of SO(3) (exp, log, their Jacobians, the Euler angles' Jacobian) is so3.hpp.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

namespace dvlinit {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kRadToDeg = 180.0 / kPi;

/// Elementary rotations of PROTOCOL section 1 (angle in rad).
Mat3 rot_x(double angle_rad);
Mat3 rot_y(double angle_rad);
Mat3 rot_z(double angle_rad);

/// R = Rz(yaw) Ry(pitch) Rx(roll), from [roll, pitch, yaw] in rad.
Mat3 euler_to_matrix(const Vec3& rpy_rad);
/// Inverse of euler_to_matrix: [roll, pitch, yaw] in rad, pitch in [-pi/2, pi/2],
/// roll and yaw in (-pi, pi]. At gimbal lock (|pitch| = 90 deg) roll is set to 0
/// and the whole rotation about the vertical goes to yaw.
Vec3 matrix_to_euler(const Mat3& R);
/// Degree versions of the two above ([phi, theta, psi] of T_d^b in deg).
Mat3 euler_deg_to_matrix(const Vec3& euler_deg);
Vec3 matrix_to_euler_deg(const Mat3& R);
/// "[phi, theta, psi]" to 3 significant digits, for messages.
std::string euler_text(const Vec3& euler_deg);

/// Wraps an angle to (-180, 180] deg.
double wrap_deg(double angle_deg);
/// Wraps an angle to (-pi, pi] rad.
double wrap_rad(double angle_rad);

/// Geodesic angle |log(Ra^T Rb)| in deg, in [0, 180].
double geodesic_angle_deg(const Mat3& R_a, const Mat3& R_b);

/// Nearest rotation to M in the Frobenius norm: M = U S V^T, d = det(U V^T),
/// R = U diag(1, 1, d) V^T (the reflection guard of Umeyama 1991).
Mat3 project_to_so3(const Mat3& M);
/// True when R^T R = I and det R = +1 within tol.
bool is_rotation(const Mat3& R, double tol = 1e-9);

}  // namespace dvlinit
