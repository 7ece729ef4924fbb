#include "dvlinit/pipeline/correction.hpp"

namespace dvlinit::pipeline {

Series3 rotate(const Mat3& R, const Series3& v) { return v * R.transpose(); }

Series3 Correction::apply(const Series3& v_d_meas) const {
  Series3 out = v_d_meas * A.transpose();
  out.rowwise() += c.transpose();
  return out;
}

Correction Correction::from_terms(std::string method, const Mat3& T, const Vec3& k, const Vec3& b) {
  Correction corr;
  corr.method = std::move(method);
  corr.A = (Vec3::Ones() + k).asDiagonal() * T;
  corr.c = b;
  corr.T_d_to_b = T;
  corr.k = k;
  corr.b = b;
  return corr;
}

Correction Correction::rotation_only(std::string method, const Mat3& T) {
  return from_terms(std::move(method), T, Vec3::Zero(), Vec3::Zero());
}

}  // namespace dvlinit::pipeline
