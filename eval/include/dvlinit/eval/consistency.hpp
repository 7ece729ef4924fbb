#pragma once
/// Consistency of the stated uncertainty (the dvl_consistency tool, the benchmark's summary):
/// the true terms are drawn from a sensor profile's prior, every method estimates them with a
/// covariance, and per term the normalised error z = (estimate - truth) / sigma is collected.
/// A method whose sigmas are right has mean z = 0 and mean z^2 = 1 per term, its NEES over a
/// group of terms follows a chi-square of their count, and the rank of the truth among draws
/// from its posterior is uniform (simulation-based calibration, Talts et al. 2018).
///
/// Data flows: ConsistencyRecord (one method on one draw; made by the driver) ->
/// consistency_stats (per method: per term, per group) -> consistency_json /
/// consistency_markdown (the report) and the z histograms' data for scripts/plot_consistency.py.
///
/// The 13 terms are, in order, roll, pitch, yaw [deg] (Euler angles of T_d^b, PROTOCOL section 1),
/// k_x, k_y, k_z [fraction], b_x, b_y, b_z [m/s], then the installation's dt [s] and l_x, l_y, l_z
/// [m] (PROTOCOL section 4c); errors of the angles are wrapped to (-180, 180] deg. Terms a method
/// does not estimate (fixed at 0: the baseline's b, the alignment stage's k and b, the
/// installation where it is not modelled) are left out of every statistic of that method.
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/core/geometry.hpp"

namespace dvlinit::eval {

/// The terms judged (file comment).
inline constexpr int kConsistencyTerms = 13;
using TermVector = Eigen::Matrix<double, kConsistencyTerms, 1>;
using TermMatrix = Eigen::Matrix<double, kConsistencyTerms, kConsistencyTerms>;

/// Names of the 13 terms in the order above.
const std::array<const char*, kConsistencyTerms>& consistency_term_names();

/// One method's estimate on one draw, with the truth.
struct ConsistencyRecord {
  std::string method;    ///< row name ("full", "baseline", ...)
  std::size_t draw = 0;  ///< index of the draw (the ETC) it belongs to
  int repeat = 0;        ///< noise realisation of that draw
  std::string window;    ///< which calibration window ("Trajectory7 from 0 s")
  /// estimate - truth per term (angles wrapped, deg; k fraction; b m/s).
  TermVector error = TermVector::Zero();
  /// Covariance of the estimate over the same 13 terms in the same units (the Euler block
  /// J cov_theta J^T); only the rows and columns of estimated terms are read.
  TermMatrix covariance = TermMatrix::Zero();
  /// The prior's sigma of each term in the same units (for the posterior/prior ratio: what the
  /// data moved); 0 where unknown.
  TermVector prior_sigma = TermVector::Zero();
  /// Which terms the method estimates (false: fixed at 0 by the method, not judged).
  std::array<bool, kConsistencyTerms> estimated{};
  /// The NEES's error and covariance where they differ from the above: the rotation as the
  /// rotation vector log(T_hat T_true^T) [rad] (left perturbation, body frame: the coordinates
  /// the methods state their covariance in, exact at any size), then k and b. Euler-angle errors
  /// are that vector through the Jacobian only to first order; a roll left at its 4 deg prior
  /// leaks into them at second order by as much as a window's pitch precision, which would show
  /// as a NEES the method does not have. Unset: error and covariance.
  std::optional<TermVector> nees_error;
  std::optional<TermMatrix> nees_covariance;
  /// Cramer-Rao bound of pitch and yaw [deg] for this window (from the draw's noise, the
  /// window's velocity excitation and its effective sample size), when the driver computed it.
  std::optional<std::array<double, 2>> crb_pitch_yaw_deg;
};

/// Statistics of one term of one method over its records (the means, fractions, medians and
/// SBC chi-square and p are NaN when count is 0).
struct TermStats {
  std::size_t count = 0;  ///< records in which the method estimated the term
  /// Records that estimate the term but cannot be judged (sigma not > 0, or a non-finite error
  /// or sigma); left out of every statistic of the term, counted here.
  std::size_t skipped = 0;
  double mean_z = 0.0;        ///< mean of error / sigma
  double mean_z2 = 0.0;       ///< mean of (error / sigma)^2: 1 for right sigmas
  double within_1 = 0.0;      ///< fraction with |z| <= 1 (0.683 for a Gaussian)
  double within_2 = 0.0;      ///< |z| <= 2 (0.954)
  double within_3 = 0.0;      ///< |z| <= 3 (0.997)
  double rms_error = 0.0;     ///< RMS of the error (the term's units)
  double median_sigma = 0.0;  ///< median stated sigma (the term's units)
  /// Median of sigma / prior sigma: near 1 the data did not move the term (z^2 = 1 by
  /// construction there), below 0.5 the window determined it. NaN without prior sigmas.
  double median_sigma_over_prior = 0.0;
  /// SBC: histogram of the rank of the truth among `sbc_samples` draws from N(estimate, sigma^2),
  /// in `sbc_bins` bins of equal width; uniform for right sigmas.
  std::vector<std::size_t> sbc_histogram;
  double sbc_chi2 = 0.0;  ///< Pearson chi-square of the histogram against uniform
  double sbc_p = 0.0;     ///< its p-value (bins - 1 degrees of freedom)
  std::vector<double> z;  ///< every z, for the histograms of the plot
};

/// NEES of a group of terms (the 3 angles; all 13) over the records that estimate all of them:
/// NEES = e^T C^-1 e per record, its mean (ANEES) and the chi-square 95 % interval of the mean of
/// `count` independent chi-square(dof) values, [chi2_0.025(count dof), chi2_0.975(count dof)] /
/// count.
/// "angles" uses the records that estimate all 3 angles; "all" uses, per record, every term the
/// method estimates in it (the baseline's 6). Should records of one method estimate different
/// counts of terms, the interval is that of the sum of their chi-squares,
/// [chi2_0.025(dof_total), chi2_0.975(dof_total)] / count, and `dof` the largest count.
/// C^-1 is taken on the correlation form of C (C scaled by its sigmas) by a symmetric eigen
/// decomposition; a record whose C is not positive definite there (smallest eigenvalue <= 1e-12
/// of the largest, a sigma not > 0 or anything non-finite) is left out and counted in `singular`.
struct NeesStats {
  std::string group;         ///< "angles" or "all"
  int dof = 0;               ///< terms in the group the method estimates
  std::size_t count = 0;     ///< records used
  double anees = 0.0;        ///< mean NEES
  double interval_lo = 0.0;  ///< chi-square 95 % interval of the ANEES
  double interval_hi = 0.0;
  bool inside = false;        ///< interval_lo <= anees <= interval_hi
  std::size_t dof_total = 0;  ///< sum of the records' dof: the chi-square of the interval
  std::size_t singular = 0;   ///< records of the group left out: C not positive definite
};

/// Sharpness of pitch and yaw: RMS error against the RMS Cramer-Rao bound over the records that
/// carry one and estimate both angles (the target: ratio <= 1.5); median_sigma_deg over
/// those of them with sigma > 0.
struct SharpnessStats {
  std::size_t count = 0;
  std::array<double, 2> rms_error_deg{};  ///< pitch, yaw
  std::array<double, 2> rms_crb_deg{};    ///< pitch, yaw
  std::array<double, 2> ratio{};          ///< rms error / rms CRB
  std::array<double, 2> median_sigma_deg{};
};

/// Everything about one method.
struct MethodConsistency {
  std::string method;
  std::size_t records = 0;
  int sbc_samples = 0;  ///< posterior draws per record of the SBC (ConsistencyOptions)
  std::array<TermStats, kConsistencyTerms> terms;
  NeesStats angles, all;
  std::optional<SharpnessStats> sharpness;
};

struct ConsistencyOptions {
  int sbc_samples = 99;  ///< posterior draws per record for the rank statistic
  int sbc_bins = 10;     ///< bins of the rank histogram
  /// Seeds the posterior draws of the SBC: each record and term draws from a std::mt19937_64
  /// seeded from this and a stable hash of (method, draw, repeat, window, term), so the
  /// statistics do not depend on the order of the records.
  std::uint64_t seed = 1;
};

/// Statistics of every method in records (methods in order of first appearance). Throws
/// std::invalid_argument when sbc_samples < 1 or sbc_bins is not in [2, sbc_samples + 1].
std::vector<MethodConsistency> consistency_stats(const std::vector<ConsistencyRecord>& records,
                                                 const ConsistencyOptions& options = {});

/// Chi-square quantile of `dof` degrees of freedom at probability p (0 < p < 1; 0 and +inf at
/// p = 0 and 1), by a bracketed Newton iteration on the regularized incomplete gamma function,
/// to about 1e-13 relative for dof up to 1e6 and beyond. Throws std::invalid_argument for p
/// outside [0, 1] or dof not > 0.
double chi2_quantile(double p, double dof);
/// Upper tail probability P(X > x) of a chi-square of `dof` degrees of freedom: Q(dof/2, x/2),
/// by the power series of P below x/2 = dof/2 + 1 and the continued fraction of Q above.
/// Throws std::invalid_argument for a NaN x or dof not > 0.
double chi2_sf(double x, double dof);

/// consistency.json: per method, per term and per group, plus `meta` (what was drawn, from which
/// profile and data, the command) as given:
///   {"meta": meta, "methods": {name: {"records", "sbc_samples",
///     "terms": {term: {"unit", "count", "skipped", "mean_z", "mean_z2", "within_1", "within_2",
///                      "within_3", "rms_error", "median_sigma", "median_sigma_over_prior",
///                      "sbc": {"histogram", "chi2", "p"},
///                      "z_histogram": {"lo": -5, "hi": 5, "bin_width": 0.25, "counts" (40),
///                                      "underflow", "overflow"}}},
///     "nees": {"angles"|"all": {"dof", "dof_total", "count", "singular", "anees",
///                               "interval_lo", "interval_hi", "inside"}},
///     "sharpness": {"count", "rms_error_deg", "rms_crb_deg", "ratio", "median_sigma_deg"}
///                  ([pitch, yaw] each) or null}}}
/// Numbers that are NaN (no value: no records, no prior sigma) are null.
nlohmann::ordered_json consistency_json(const std::vector<MethodConsistency>& stats,
                                        const nlohmann::ordered_json& meta);
/// consistency.md: the tables of consistency_json with the targets beside them.
std::string consistency_markdown(const std::vector<MethodConsistency>& stats,
                                 const nlohmann::ordered_json& meta);
/// The summary the benchmark report carries: per method, mean z^2 of each term (bold outside
/// [0.5, 2]) and the ANEES of the angles and of all terms with their 95 % intervals.
std::string consistency_summary_markdown(const std::vector<MethodConsistency>& stats,
                                         const nlohmann::ordered_json& meta);
/// Its JSON: {"meta", "methods": {name: {"mean_z": [9], "mean_z2": [9], "sigma_over_prior": [9],
/// "anees_angles", "anees_all": {"anees", "interval_lo", "interval_hi", "inside"}}}}.
nlohmann::ordered_json consistency_summary_json(const std::vector<MethodConsistency>& stats,
                                                const nlohmann::ordered_json& meta);
/// records.csv: one row per record, for numpy: the errors and the upper triangle of the covariance
/// in the terms' units (deg, fraction, m/s), NaN where the method does not estimate the term.
std::string consistency_records_csv(const std::vector<ConsistencyRecord>& records);

}  // namespace dvlinit::eval
