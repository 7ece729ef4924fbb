// Property tests of the frame conventions (PROTOCOL section 1): identity,
// near-identity, random and edge cases (gimbal lock, wrap at 180 deg).
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <vector>

#include "dvlinit/core/geometry.hpp"
#include "dvlinit/core/so3.hpp"

using namespace dvlinit;

namespace {

double max_abs(const Mat3& M) { return M.cwiseAbs().maxCoeff(); }

Mat3 random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  return q.toRotationMatrix();
}

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Vec3(n(rng), n(rng), n(rng)).normalized();
}

}  // namespace

TEST_CASE("elementary rotations are PROTOCOL's exact forms", "[geometry]") {
  for (double a : {0.0, 0.3, -1.2, 2.9, kPi}) {
    const double c = std::cos(a), s = std::sin(a);
    Mat3 X, Y, Z;
    X << 1, 0, 0, 0, c, -s, 0, s, c;
    Y << c, 0, s, 0, 1, 0, -s, 0, c;
    Z << c, -s, 0, s, c, 0, 0, 0, 1;
    CHECK(rot_x(a) == X);
    CHECK(rot_y(a) == Y);
    CHECK(rot_z(a) == Z);
  }
  // Active rotations: a positive yaw turns north (x) towards east (y).
  CHECK((rot_z(kPi / 2) * Vec3::UnitX() - Vec3::UnitY()).norm() < 1e-15);
  CHECK((rot_y(kPi / 2) * Vec3::UnitZ() - Vec3::UnitX()).norm() < 1e-15);
  CHECK((rot_x(kPi / 2) * Vec3::UnitY() - Vec3::UnitZ()).norm() < 1e-15);
}

TEST_CASE("R(roll, pitch, yaw) = Rz(yaw) Ry(pitch) Rx(roll)", "[geometry]") {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  for (int i = 0; i < 100; ++i) {
    const Vec3 rpy(u(rng), u(rng) / 2, u(rng));
    const Mat3 R = euler_to_matrix(rpy);
    CHECK(max_abs(R - rot_z(rpy[2]) * rot_y(rpy[1]) * rot_x(rpy[0])) == 0.0);
    const Mat3 ref =
        (Eigen::AngleAxisd(rpy[2], Vec3::UnitZ()) * Eigen::AngleAxisd(rpy[1], Vec3::UnitY()) *
         Eigen::AngleAxisd(rpy[0], Vec3::UnitX()))
            .toRotationMatrix();
    CHECK(max_abs(R - ref) < 1e-14);
    CHECK(max_abs(euler_deg_to_matrix(rpy * kRadToDeg) - R) < 1e-14);
  }
}

TEST_CASE("identity and near-identity round trips", "[geometry]") {
  CHECK(euler_to_matrix(Vec3::Zero()) == Mat3::Identity());
  CHECK(matrix_to_euler(Mat3::Identity()).norm() == 0.0);
  CHECK(log_so3(Mat3::Identity()).norm() == 0.0);
  CHECK(exp_so3(Vec3::Zero()) == Mat3::Identity());
  CHECK(geodesic_angle_deg(Mat3::Identity(), Mat3::Identity()) == 0.0);
  for (const Vec3& rpy : {Vec3(1e-8, 0, 0), Vec3(0, 1e-8, 0), Vec3(0, 0, 1e-8),
                          Vec3(1e-8, -1e-8, 1e-8), Vec3(-3e-9, 2e-8, -1e-8)}) {
    CAPTURE(rpy.transpose());
    const Vec3 back = matrix_to_euler(euler_to_matrix(rpy));
    CHECK((back - rpy).cwiseAbs().maxCoeff() < 1e-15);
    const Vec3 w = log_so3(exp_so3(rpy));
    CHECK((w - rpy).cwiseAbs().maxCoeff() < 1e-20 + 1e-8 * rpy.norm());
  }
}

TEST_CASE("random Euler/matrix round trips (1000 cases)", "[geometry]") {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  for (int i = 0; i < 1000; ++i) {
    // euler -> matrix -> euler, away from gimbal lock where the angles are unique.
    const Vec3 rpy(u(rng), std::asin(std::sin(u(rng))) * 0.999, u(rng));
    const Vec3 back = matrix_to_euler(euler_to_matrix(rpy));
    CAPTURE(rpy.transpose(), back.transpose());
    REQUIRE(back[0] == Approx(rpy[0]).margin(1e-9));
    REQUIRE(back[1] == Approx(rpy[1]).margin(1e-9));
    REQUIRE(back[2] == Approx(rpy[2]).margin(1e-9));
    REQUIRE(std::abs(back[1]) <= kPi / 2);
    // matrix -> euler -> matrix.
    const Mat3 R = random_rotation(rng);
    REQUIRE(is_rotation(R, 1e-12));
    REQUIRE(max_abs(euler_to_matrix(matrix_to_euler(R)) - R) < 1e-12);
    const Vec3 deg = matrix_to_euler_deg(R);
    REQUIRE(max_abs(euler_deg_to_matrix(deg) - R) < 1e-12);
  }
}

TEST_CASE("gimbal lock: matrix_to_euler still reproduces the matrix", "[geometry]") {
  for (double pitch_deg : {90.0, -90.0, 90.0 - 1e-7, -90.0 + 1e-9, 89.9999}) {
    for (double roll_deg : {0.0, 30.0, -120.0, 179.0}) {
      for (double yaw_deg : {0.0, 45.0, -170.0}) {
        CAPTURE(pitch_deg, roll_deg, yaw_deg);
        const Mat3 R = euler_deg_to_matrix(Vec3(roll_deg, pitch_deg, yaw_deg));
        const Vec3 e = matrix_to_euler(R);
        CHECK(std::isfinite(e.norm()));
        CHECK(std::abs(e[1]) <= kPi / 2);
        CHECK(max_abs(euler_to_matrix(e) - R) < 1e-9);
      }
    }
  }
  // Exactly at the lock the roll is set to 0 (the documented choice).
  const Vec3 e = matrix_to_euler(euler_deg_to_matrix(Vec3(30.0, 90.0, 10.0)));
  CHECK(e[1] == kPi / 2);
}

TEST_CASE("wrap_deg and wrap_rad map onto (-180, 180]", "[geometry]") {
  CHECK(wrap_deg(180.0) == 180.0);
  CHECK(wrap_deg(-180.0) == 180.0);
  CHECK(wrap_deg(540.0) == 180.0);
  CHECK(wrap_deg(-540.0) == 180.0);
  CHECK(wrap_deg(-181.0) == 179.0);
  CHECK(wrap_deg(181.0) == -179.0);
  CHECK(wrap_deg(0.0) == 0.0);
  CHECK(wrap_deg(360.0) == 0.0);
  CHECK(wrap_deg(-360.0) == 0.0);
  CHECK(wrap_deg(-179.5) == -179.5);
  CHECK(wrap_deg(725.25) == Approx(5.25).margin(1e-12));
  CHECK(wrap_rad(kPi) == kPi);
  CHECK(wrap_rad(-kPi) == kPi);
  CHECK(wrap_rad(0.0) == 0.0);
  CHECK(wrap_rad(2 * kPi) == 0.0);
  CHECK(wrap_rad(kPi + 0.1) == Approx(-kPi + 0.1).margin(1e-12));
  CHECK(wrap_rad(-kPi - 0.1) == Approx(kPi - 0.1).margin(1e-12));
  CHECK(wrap_rad(7.0) == Approx(7.0 - 2 * kPi).margin(1e-12));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-2000.0, 2000.0);
  for (int i = 0; i < 1000; ++i) {
    const double a = u(rng);
    const double w = wrap_deg(a);
    REQUIRE(w > -180.0);
    REQUIRE(w <= 180.0);
    REQUIRE(std::remainder(w - a, 360.0) == Approx(0.0).margin(1e-9));
    const double r = wrap_rad(a * kDegToRad);
    REQUIRE(r > -kPi);
    REQUIRE(r <= kPi);
    REQUIRE(std::remainder(r - a * kDegToRad, 2 * kPi) == Approx(0.0).margin(1e-12));
  }
}

TEST_CASE("geodesic angle: known angle about an axis, symmetric, accurate near 0 and 180 deg",
          "[geometry]") {
  std::mt19937_64 rng(3);
  for (double angle_deg : {0.0, 1e-7, 1e-3, 0.5, 10.0, 90.0, 179.0, 180.0 - 1e-6, 180.0}) {
    for (int k = 0; k < 20; ++k) {
      CAPTURE(angle_deg);
      const Mat3 R_a = random_rotation(rng);
      const Vec3 axis = random_unit(rng);
      const Mat3 R_b = R_a * Eigen::AngleAxisd(angle_deg * kDegToRad, axis).toRotationMatrix();
      const double g = geodesic_angle_deg(R_a, R_b);
      CHECK(g == Approx(angle_deg).margin(1e-9));
      CHECK(geodesic_angle_deg(R_b, R_a) == Approx(g).margin(1e-12));
      CHECK(g >= 0.0);
      CHECK(g <= 180.0);
    }
  }
}

TEST_CASE("exp/log round trip", "[geometry]") {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0.0, kPi - 1e-6);
  for (int i = 0; i < 1000; ++i) {
    const Vec3 w = random_unit(rng) * u(rng);
    const Mat3 R = exp_so3(w);
    REQUIRE(is_rotation(R, 1e-12));
    REQUIRE((log_so3(R) - w).norm() < 1e-9);
    REQUIRE(log_so3(R).norm() <= kPi);
    REQUIRE(max_abs(exp_so3(log_so3(R)) - R) < 1e-12);
  }
  // exp agrees with Rodrigues via skew: R = I + sin(a) K + (1 - cos(a)) K^2.
  const Vec3 axis = Vec3(1, 2, -0.5).normalized();
  const double a = 0.7;
  const Mat3 K = skew(axis);
  CHECK(max_abs(exp_so3(axis * a) -
                (Mat3::Identity() + std::sin(a) * K + (1 - std::cos(a)) * K * K)) < 1e-15);
  CHECK((skew(Vec3(1, 2, 3)) * Vec3(-1, 0.5, 2) - Vec3(1, 2, 3).cross(Vec3(-1, 0.5, 2))).norm() ==
        0.0);
  // The angle of log is in [0, pi], also at pi.
  CHECK(log_so3(rot_z(kPi)).norm() == Approx(kPi).margin(1e-12));
}

TEST_CASE("project_to_so3 and is_rotation", "[geometry]") {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n(0.0, 0.01);
  for (int i = 0; i < 200; ++i) {
    const Mat3 R = random_rotation(rng);
    CHECK(max_abs(project_to_so3(R) - R) < 1e-12);
    Mat3 noisy = R;
    for (int k = 0; k < 9; ++k) noisy.data()[k] += n(rng);
    CHECK_FALSE(is_rotation(noisy));
    const Mat3 P = project_to_so3(noisy);
    CHECK(is_rotation(P, 1e-12));
    CHECK(geodesic_angle_deg(P, R) < 3.0);
    // Nearest in the Frobenius norm: no nearby rotation is closer.
    for (int k = 0; k < 5; ++k) {
      const Mat3 Q = P * exp_so3(random_unit(rng) * 1e-3);
      CHECK((noisy - P).norm() <= (noisy - Q).norm());
    }
  }
  // A reflection is projected onto a proper rotation (det +1), not kept.
  const Mat3 reflection = Vec3(1, 1, -1).asDiagonal();
  CHECK_FALSE(is_rotation(reflection));
  const Mat3 P = project_to_so3(reflection);
  CHECK(is_rotation(P, 1e-12));
  CHECK(P.determinant() == Approx(1.0).margin(1e-12));
  const Mat3 R = random_rotation(rng);
  const Mat3 P2 = project_to_so3(-R);  // det(-R) = -1
  CHECK(is_rotation(P2, 1e-12));
  CHECK(is_rotation(R));
  CHECK_FALSE(is_rotation(2.0 * R));
  CHECK_FALSE(is_rotation(-R));
}

// ---- SO(3) calculus (so3.hpp): each Jacobian against finite differences -------------------------

namespace {

/// Central differences of f: R^3 -> R^3 at x (column j: (f(x + h e_j) - f(x - h e_j)) / 2h).
template <class F>
Mat3 numeric_jacobian(const F& f, const Vec3& x, double h = 1e-6) {
  Mat3 J;
  for (int j = 0; j < 3; ++j) {
    Vec3 d = Vec3::Zero();
    d[j] = h;
    J.col(j) = (f(x + d) - f(x - d)) / (2 * h);
  }
  return J;
}

/// Rotation vectors from tiny to near a half turn, where the closed forms switch branches.
std::vector<Vec3> test_rotvecs(std::mt19937_64& rng) {
  std::vector<Vec3> out;
  for (const double a : {0.0, 1e-9, 1e-7, 5e-7, 2e-6, 5e-5, 2e-4, 0.01, 0.3, 1.0, 2.0, 3.0})
    for (int k = 0; k < 4; ++k) out.push_back(random_unit(rng) * a);
  return out;
}

}  // namespace

TEST_CASE("left Jacobian: exp(t + e) = exp(J_l(t) e) exp(t) to first order", "[geometry][so3]") {
  std::mt19937_64 rng(31);
  for (const Vec3& t : test_rotvecs(rng)) {
    const Mat3 R = exp_so3(t);
    // d/de of log(exp(t + e) R^T) at e = 0 is J_l(t).
    const Mat3 numeric = numeric_jacobian(
        [&](const Vec3& e) { return log_so3(exp_so3(t + e) * R.transpose()); }, Vec3::Zero());
    INFO("t = " << t.transpose());
    CHECK(max_abs(left_jacobian(t) - numeric) < 1e-8);
  }
}

TEST_CASE("inverse left Jacobian: log(exp(e) exp(t)) = t + J_l(t)^-1 e to first order",
          "[geometry][so3]") {
  std::mt19937_64 rng(32);
  for (const Vec3& t : test_rotvecs(rng)) {
    const Mat3 R = exp_so3(t);
    const Mat3 numeric =
        numeric_jacobian([&](const Vec3& e) { return log_so3(exp_so3(e) * R); }, Vec3::Zero());
    INFO("t = " << t.transpose());
    CHECK(max_abs(left_jacobian_inverse(t) - numeric) < 1e-8);
    CHECK(max_abs(left_jacobian_inverse(t) * left_jacobian(t) - Mat3::Identity()) < 1e-9);
  }
}

TEST_CASE("Euler Jacobian: matches the analytic inverse of the ZYX rate matrix",
          "[geometry][so3]") {
  // R = Rz(psi) Ry(theta) Rx(phi) perturbed on the left by exp([w]x): the rotation vector w of a
  // small change of the angles is E d[phi, theta, psi] with E = [Rz Ry e_x, Rz e_y, e_z], so
  // d euler / d w = E^-1 (an independent derivation of what euler_jacobian_deg differences).
  std::mt19937_64 rng(33);
  std::uniform_real_distribution<double> angle(-179.0, 179.0), pitch(-80.0, 80.0);
  for (int i = 0; i < 300; ++i) {
    const Vec3 e_deg(angle(rng), pitch(rng), angle(rng));
    const Vec3 e = e_deg * kDegToRad;
    Mat3 E;
    E.col(0) = rot_z(e[2]) * rot_y(e[1]) * Vec3::UnitX();
    E.col(1) = rot_z(e[2]) * Vec3::UnitY();
    E.col(2) = Vec3::UnitZ();
    const Mat3 analytic_deg = E.inverse() * kRadToDeg;
    const Mat3 J = euler_jacobian_deg(euler_deg_to_matrix(e_deg));
    INFO("euler = " << e_deg.transpose());
    CHECK(max_abs(J - analytic_deg) < 1e-5 * std::max(1.0, max_abs(analytic_deg)));
  }
  // Roll and yaw at the wrap (+-180 deg): the local slope, not a jump of 360.
  for (const Vec3& e_deg : {Vec3(180.0, 10.0, -30.0), Vec3(-20.0, 5.0, 180.0)}) {
    const Mat3 J = euler_jacobian_deg(euler_deg_to_matrix(e_deg));
    CHECK(J.allFinite());
    CHECK(max_abs(J) < 100.0);
  }
}

TEST_CASE("minimal rotation carries one direction onto the other without twist",
          "[geometry][so3]") {
  std::mt19937_64 rng(34);
  for (int i = 0; i < 200; ++i) {
    const Vec3 a = random_unit(rng), b = random_unit(rng);
    const Mat3 R = minimal_rotation(2.0 * a, 0.5 * b);
    REQUIRE(is_rotation(R, 1e-12));
    CHECK((R * a - b).norm() < 1e-12);
    // No twist: the rotation axis is normal to both directions.
    const Vec3 w = log_so3(R);
    if (w.norm() > 1e-9) {
      CHECK(std::abs(w.normalized().dot(a)) < 1e-9);
      CHECK(std::abs(w.normalized().dot(b)) < 1e-9);
    }
  }
  CHECK(max_abs(minimal_rotation(Vec3::Zero(), Vec3::UnitX()) - Mat3::Identity()) == 0.0);
  const Mat3 half = minimal_rotation(Vec3::UnitX(), -Vec3::UnitX());
  CHECK((half * Vec3::UnitX() + Vec3::UnitX()).norm() < 1e-12);
}
