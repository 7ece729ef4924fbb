#pragma once
/// The model-based baseline of PROTOCOL section 4: SVD solution of Wahba's
/// problem (Wahba 1965; Umeyama 1991)
///   T_d^b = argmin_{T in SO(3)} sum_i |v_b_ref[i] - T v_d_meas[i]|^2
///         = U diag(1, 1, det(U V^T)) V^T,  with  B = sum_i v_b_ref[i] v_d_meas[i]^T = U S V^T,
/// then the scalar scale factor s = sum(v_b_ref . u) / sum(u . u), u = T_d^b v_d_meas.
/// The observability diagnostic reads the singular values of B: on a straight
/// run B is nearly rank one and the rotation about the velocity is not observable.
/// Its uncertainty: the information of the Wahba problem about the rotation (Shuster 1989: the
/// sum of -[u_i]x W [u_i]x over the window, u_i = s T v_d_meas[i]) and the least-squares
/// information of s (sum u_i^T W u_i), jointly, with the weights of the residual noise
/// (uncertainty.hpp), then the errors of its scalar model. The baseline has no prior: an axis the
/// window does not excite gets a sigma of the order of 180 deg (a 180 deg prior keeps it finite),
/// which is what the SVD's roll on a straight run is worth.
#include <string>

#include "dvlinit/pipeline/correction.hpp"
#include "dvlinit/pipeline/install_posterior.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

namespace dvlinit::pipeline {

/// Singular values of the velocity cross-covariance and what they imply.
struct Observability {
  Vec3 singular_values = Vec3::Zero();  ///< s1 >= s2 >= s3 of B [m^2/s^2]
  double ratio_21 = 0.0;                ///< s2 / s1: 0 for a straight line
  bool rotation_observable = false;     ///< ratio_21 >= threshold
  double threshold = 0.0;               ///< the threshold used
  std::string message;                  ///< a sentence for logs and reports
};

/// Default threshold on s2/s1 below which the rotation about the velocity
/// direction is reported as not excited.
constexpr double kObservabilityThreshold = 1e-2;

/// Diagnostic of a calibration window.
Observability observability(const Series3& v_b_ref, const Series3& v_d_meas,
                            double threshold = kObservabilityThreshold);

/// Wahba/SVD rotation T_d^b with the reflection guard.
Mat3 align_svd(const Series3& v_b_ref, const Series3& v_d_meas);

/// Scalar scale factor s with u = T_d^b v_d_meas (least squares, all axes).
double scalar_scale(const Series3& v_b_ref, const Series3& u);

/// The whole baseline: SVD alignment then the scalar scale factor, with its covariance (k = s - 1
/// on every axis, fully correlated; b = 0, not estimated): the noise's, plus the errors of its
/// own model under the profile's prior (a scalar cannot be the per-axis terms; the bias and the
/// sensor's systematic terms move it), so that it never states a sigma its model cannot have.
Correction baseline_correction(const Series3& v_b_ref, const Series3& v_d_meas,
                               const SensorProfile& profile);

/// The seed's baseline as its authors' public code computes it (the seed_baseline row, issue 28):
/// the SVD solution U V^T of Wahba's problem without the reflection guard, then the scalar scale.
/// Where det(U V^T) < 0 (a window that barely excites the rotation about the velocity leaves the
/// sign of the third singular direction to the noise) the map is a reflection, not a rotation:
/// it is applied as it is (A = s U V^T), with no rotation estimate (T_d_to_b empty) and no sigma.
Correction seed_baseline_correction(const Series3& v_b_ref, const Series3& v_d_meas);

/// The posterior with the profile's prior and no network (the "physics" row): the prior is the
/// profile's about the nominal mounting; Gauss-Newton starts from direction_rotation; the
/// systematic terms are deconvolved (uncertainty.hpp). With install (and a profile that states
/// its [installation]), the installation posterior of all 13 terms (install_posterior.hpp), on
/// the window of data in its series; else the window posterior of 9.
Correction physics_correction(const CalibrationData& data, const SensorProfile& profile,
                              bool install);
/// The window of two series alone, without the installation (the 9 terms).
Correction physics_correction(const Series3& v_b_ref, const Series3& v_d_meas,
                              const SensorProfile& profile);

/// A start of the window posterior: the nominal mounting turned by the minimal rotation that
/// carries the window's mean DVL direction onto its mean reference direction.
Mat3 direction_rotation(const Series3& v_b_ref, const Series3& v_d_meas,
                        const Mat3& T_nom = Mat3::Identity());

}  // namespace dvlinit::pipeline
