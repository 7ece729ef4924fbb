/// The consistency procedure (consistency_run.hpp).
#include "dvlinit/eval/consistency_run.hpp"

#include <Eigen/Cholesky>
#include <random>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/seed.hpp"
#include "dvlinit/core/so3.hpp"
#include "dvlinit/logs/streams.hpp"
#include "dvlinit/pipeline/install.hpp"
#include "dvlinit/pipeline/install_posterior.hpp"
#include "dvlinit/pipeline/uncertainty.hpp"

namespace dvlinit::eval {

using pipeline::Correction;

std::vector<noise::Etc> draw_etcs(const pipeline::SensorProfile& p, int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto u = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  std::vector<noise::Etc> out;
  for (int i = 0; i < n; ++i) {
    noise::Etc e;
    e.name = "D" + std::to_string(i + 1);
    for (int a = 0; a < 3; ++a) {
      const double r = p.misalignment_range_deg[a];
      e.euler_deg[a] = wrap_deg(p.nominal_euler_deg[a] + u(-r, r));
      e.scale_pct[a] = u(-p.scale_range_pct[a], p.scale_range_pct[a]);
    }
    for (int b = 0; b < 4; ++b) e.bias_beam[b] = u(-p.bias_beam_range_mps, p.bias_beam_range_mps);
    e.dvl_std = u(p.beam_noise_mps[0], p.beam_noise_mps[1]);
    e.gnss_std = u(p.reference_noise_mps[0], p.reference_noise_mps[1]);
    out.push_back(e);
  }
  return out;
}

std::array<double, 2> crb_pitch_yaw_deg(const Series3& v_d_meas, const noise::Etc& etc,
                                        const pipeline::SensorProfile& assumed) {
  const noise::TrueTerms t = noise::true_terms(etc);
  const Mat3 T = etc.T_d_to_b();
  const auto& Hp = noise::janus_pinv();
  // Per sample: v_ref - model = m + (1 + k) .* (T pinv(H) n) to first order.
  const Mat3 D = (Vec3::Ones() + t.k).asDiagonal();
  const Mat3 R = etc.gnss_std * etc.gnss_std * Mat3::Identity() +
                 etc.dvl_std * etc.dvl_std * D * T * Hp * Hp.transpose() * T.transpose() * D;
  const Mat3 W = R.inverse();
  const pipeline::TermPrior prior = pipeline::profile_prior(assumed);
  Eigen::Matrix<double, 9, 9> info = prior.covariance.inverse();
  for (Eigen::Index i = 0; i < v_d_meas.rows(); ++i) {
    const Vec3 u = T * v_d_meas.row(i).transpose();
    Eigen::Matrix<double, 3, 9> J;
    J.leftCols<3>() = -D * skew(u);
    J.block<3, 3>(0, 3) = u.asDiagonal();
    J.rightCols<3>() = Mat3::Identity();
    info += J.transpose() * W * J;
  }
  const Mat3 C = info.ldlt().solve(Eigen::Matrix<double, 9, 9>::Identity()).topLeftCorner<3, 3>();
  const Mat3 J = euler_jacobian_deg(T);
  const Mat3 E = J * C * J.transpose();
  return {std::sqrt(E(1, 1)), std::sqrt(E(2, 2))};
}

std::vector<pipeline::InstallTerms> draw_installs(const pipeline::SensorProfile& p, int n,
                                                  std::uint64_t seed) {
  // A stream of its own (seed ^ a constant), so that the ETC draws stay what they were.
  std::mt19937_64 rng(seed ^ 0x5851F42D4C957F2DULL);
  auto u = [&](double centre, double sd) {
    const double h = std::sqrt(3.0) * sd;
    return std::uniform_real_distribution<double>(centre - h, centre + h)(rng);
  };
  std::vector<pipeline::InstallTerms> out;
  for (int i = 0; i < n; ++i) {
    pipeline::InstallTerms t;
    t.dt_s = u(p.installation.dt_s, p.installation.dt_sd_s);
    for (int a = 0; a < 3; ++a)
      t.lever_arm_m[a] = u(p.installation.lever_arm_m[a], p.installation.lever_arm_sd_m[a]);
    out.push_back(t);
  }
  return out;
}

namespace {

/// The assumed profile's prior sigma per term, in the records' units (deg, fraction, m/s, s, m).
TermVector prior_sigmas(const pipeline::SensorProfile& assumed) {
  const pipeline::TermPrior13 prior = pipeline::profile_prior13(assumed);
  const Vec3 es = assumed.euler_sigma_deg();
  TermVector s;
  for (int i = 0; i < kConsistencyTerms; ++i)
    s[i] = i < 3 ? es[i] : std::sqrt(prior.covariance(i, i));
  return s;
}

/// What one estimate states: sigma (b) (the estimate itself) or sigma (a) (this_log).
struct Answer {
  std::optional<Mat3> T;
  Vec3 k, b, l;
  double dt;
  pipeline::Mat13 covariance;
  bool has_covariance, estimates_k, estimates_b, estimates_install;
};
Answer answer_b(const Correction& c) {
  return {c.T_d_to_b,         c.k,           c.b,
          c.lever_arm_m,      c.dt_s,        c.full_covariance(),
          c.has_covariance,   c.estimates_k, c.estimates_b,
          c.estimates_install};
}
Answer answer_a(const Correction& c) {
  const pipeline::ThisLogEstimate& a = *c.this_log;
  return {a.T_d_to_b,   a.k,  a.b,           a.lever_arm_m, a.dt_s,
          a.covariance, true, c.estimates_k, c.estimates_b, c.estimates_install};
}

/// The record of one answer against the truth of its draw (installation: the drawn one, or none
/// to judge).
ConsistencyRecord record_of(const std::string& method, const Answer& c, const noise::Etc& etc,
                            const pipeline::InstallTerms* install, const TermVector& prior_sigma) {
  ConsistencyRecord r;
  r.method = method;
  const noise::TrueTerms t = noise::true_terms(etc);
  pipeline::Correction shape;  // the Euler covariance of the rotation as Correction computes it
  if (c.T) {
    const Vec3 e = matrix_to_euler_deg(*c.T);
    for (int a = 0; a < 3; ++a) r.error[a] = wrap_deg(e[a] - t.euler_deg[a]);
  }
  r.error.segment<3>(3) = c.k - t.k;
  r.error.segment<3>(6) = c.b - t.b;
  const bool judge_install = c.estimates_install && install;
  if (judge_install) {
    r.error[9] = c.dt - install->dt_s;
    r.error.tail<3>() = c.l - install->lever_arm_m;
  }
  if (c.has_covariance) {
    TermMatrix M = TermMatrix::Identity();
    if (c.T) M.topLeftCorner<3, 3>() = euler_jacobian_deg(*c.T);
    r.covariance = M * c.covariance * M.transpose();
    // The Euler block as the method reports it (linearised, or its unscented second moment for
    // a rotation known only to tens of degrees).
    if (c.T) {
      shape.T_d_to_b = c.T;
      shape.covariance = c.covariance.topLeftCorner<9, 9>();
      shape.has_covariance = true;
      r.covariance.topLeftCorner<3, 3>() = shape.euler_covariance_deg2();
    }
    TermVector e = r.error;
    // estimate - truth, as the other terms: T_hat = exp([e]x) T_true.
    if (c.T) e.head<3>() = log_so3(*c.T * etc.T_d_to_b().transpose());
    r.nees_error = e;
    r.nees_covariance = c.covariance;
  }
  r.prior_sigma = prior_sigma;
  for (int i = 0; i < kConsistencyTerms; ++i) {
    const bool fixed = (i < 3 && !c.T) || (i >= 3 && i < 6 && !c.estimates_k) ||
                       (i >= 6 && i < 9 && !c.estimates_b) || (i >= 9 && !judge_install);
    r.estimated[static_cast<std::size_t>(i)] = c.has_covariance && !fixed && r.covariance(i, i) > 0;
  }
  return r;
}

}  // namespace

std::vector<ConsistencyRecord> run_consistency(
    const std::vector<pipeline::MethodPtr>& methods, const std::vector<ConsistencyWindow>& windows,
    const std::vector<noise::Etc>& draws, const pipeline::SensorProfile& assumed,
    const ConsistencyRunOptions& o, const std::vector<pipeline::InstallTerms>& installs) {
  std::vector<ConsistencyRecord> out;
  const TermVector prior_sigma = prior_sigmas(assumed);
  for (std::size_t d = 0; d < draws.size(); ++d) {
    const noise::Etc& etc = draws[d];
    const pipeline::InstallTerms* install = d < installs.size() ? &installs[d] : nullptr;
    for (int rep = 0; rep < o.repeats; ++rep) {
      const std::uint64_t rs = repeat_seed(o.seed, rep);
      for (const ConsistencyWindow& w : windows) {
        const Trajectory& traj = *w.trajectory;
        Trajectory installed;
        if (install) {  // the DVL this installation records from the GT
          installed = traj;
          installed.v_b_dvl = pipeline::install_dvl_from_gt(traj, *install);
        }
        const Trajectory& src = install ? installed : traj;
        const noise::NoisedInputs in = noise::apply_etc(
            src, etc, noise::derive_seed(rs, etc.name, traj.id, noise::Role::calib), o.base);
        const Series3 omega = body_rates(traj);
        const pipeline::CalibrationData data{in.v_b_ref, in.v_d_meas,  w.start,
                                             w.count,    traj.rate_hz, &omega};
        const auto crb = crb_pitch_yaw_deg(data.dvl_window(), etc, assumed);
        for (const auto& m : methods) {
          const Correction c = m->estimate(data);
          std::vector<ConsistencyRecord> rows{
              record_of(m->name(), answer_b(c), etc, install, prior_sigma)};
          if (o.this_log && c.this_log)
            rows.push_back(record_of(m->name() + " (a)", answer_a(c), etc, install, prior_sigma));
          for (ConsistencyRecord& r : rows) {
            r.draw = d;
            r.repeat = rep;
            r.window = w.name;
            r.crb_pitch_yaw_deg = crb;
            out.push_back(std::move(r));
          }
        }
      }
    }
  }
  return out;
}

ConsistencyWindow calibration_window(const Trajectory& trajectory, double start_s,
                                     double window_s) {
  const auto [start, count] = logs::window_samples(trajectory, start_s, window_s);
  return {&trajectory, start, count,
          "Trajectory" + std::to_string(trajectory.id) + " from " + format_double(start_s) + " s"};
}

ConsistencyCheck check_consistency(const std::vector<pipeline::MethodPtr>& methods,
                                   const std::vector<ConsistencyWindow>& windows,
                                   const pipeline::SensorProfile& drawn,
                                   const pipeline::SensorProfile& assumed, int draws,
                                   const ConsistencyRunOptions& options) {
  ConsistencyCheck c;
  const std::vector<pipeline::InstallTerms> installs =
      options.draw_install ? draw_installs(assumed, draws, options.seed)
                           : std::vector<pipeline::InstallTerms>{};
  c.records = run_consistency(methods, windows, draw_etcs(drawn, draws, options.seed), assumed,
                              options, installs);
  ConsistencyOptions co;
  co.seed = options.seed;
  c.stats = consistency_stats(c.records, co);
  return c;
}

void write_consistency(OutputSet& outputs, const std::filesystem::path& dir,
                       const ConsistencyCheck& check, const nlohmann::ordered_json& meta,
                       const std::string& records_file) {
  const auto json = consistency_json(check.stats, meta);
  outputs.add(dir / "consistency.json", [&json](std::ostream& f) { f << json.dump(2) << "\n"; });
  outputs.add(dir / "consistency.md",
              [&](std::ostream& f) { f << consistency_markdown(check.stats, meta); });
  outputs.add(dir / records_file,
              [&](std::ostream& f) { f << consistency_records_csv(check.records); });
}

}  // namespace dvlinit::eval
