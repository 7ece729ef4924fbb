// Consistency statistics of stated covariances (consistency.hpp): per term z = error / sigma,
// per group the NEES, per term the SBC rank histogram, and the chi-square distribution they are
// judged against. The report writers (JSON, Markdown) are consistency_report.cpp.
//
// The chi-square tails are the regularized incomplete gamma functions P(a, y) and Q(a, y) at
// a = dof / 2, y = x / 2: P by its power series below y = a + 1, Q by its continued fraction
// above (each where it converges fast and its own tail is the smaller one, so neither is taken as
// 1 minus a number near 1). Their common factor y^a e^-y / Gamma(a) is computed for large a as
// exp(a (log1p(t) - t) + log(a / 2 pi) / 2 - stirling(a)) with y = a (1 + t), which keeps the
// 1e6-sized terms of a log y - y - lgamma(a) from cancelling.
#include "dvlinit/eval/consistency.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <stdexcept>

#include "dvlinit/eval/metrics.hpp"

namespace dvlinit::eval {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxGammaIterations = 10'000'000;

/// log1p(t) - t, by its series for small |t| (where the difference cancels).
double log1p_minus_x(double t) {
  if (std::abs(t) >= 1e-2) return std::log1p(t) - t;
  // -t^2/2 + t^3/3 - t^4/4 + ...: |t| < 0.01 reaches 1e-18 of the sum within 10 terms.
  double power = t * t, sum = 0.0;
  for (int n = 2; n < 14; ++n, power *= t) sum += (n % 2 == 0 ? -power : power) / n;
  return sum;
}

/// lgamma(a) - [(a - 1/2) log a - a + log(2 pi) / 2] for a >= 10 (Stirling's series, with terms
/// B_2n / (2n (2n - 1) a^(2n - 1)); the first omitted one is below 2e-14 at a = 10).
double stirling_remainder(double a) {
  const double r = 1.0 / a, r2 = r * r;
  return r * (1.0 / 12 - r2 * (1.0 / 360 - r2 * (1.0 / 1260 - r2 * (1.0 / 1680 - r2 / 1188))));
}

/// log(y^a e^-y / Gamma(a)), the factor of both tails and of the density.
double log_gamma_factor(double a, double y) {
  if (a < 10) return a * std::log(y) - y - std::lgamma(a);
  const double t = (y - a) / a;
  return a * log1p_minus_x(t) + 0.5 * std::log(a / (2 * kPi)) - stirling_remainder(a);
}

/// P(a, y) by its power series, P = y^a e^-y / Gamma(a + 1) sum_n y^n / ((a + 1) ... (a + n)).
double gamma_p_series(double a, double y) {
  double term = 1.0, sum = 1.0;
  for (int n = 1; n < kMaxGammaIterations; ++n) {
    term *= y / (a + n);
    sum += term;
    if (term < sum * 1e-17) return std::exp(log_gamma_factor(a, y) - std::log(a)) * sum;
  }
  throw std::runtime_error("chi2: the series of P(a, y) did not converge");
}

/// Q(a, y) by its continued fraction, Q = y^a e^-y / Gamma(a) /
/// (y + 1 - a - 1 (1 - a) / (y + 3 - a - 2 (2 - a) / (y + 5 - a - ...))), evaluated forwards by
/// the modified Lentz method (Lentz 1976; Thompson and Barnett 1986).
double gamma_q_fraction(double a, double y) {
  constexpr double tiny = 1e-300;
  double b = y + 1.0 - a;
  double c = 1.0 / tiny, d = 1.0 / b, f = d;
  for (int n = 1; n < kMaxGammaIterations; ++n) {
    const double an = -n * (n - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double delta = c * d;
    f *= delta;
    if (std::abs(delta - 1.0) < 1e-15) return std::exp(log_gamma_factor(a, y)) * f;
  }
  throw std::runtime_error("chi2: the continued fraction of Q(a, y) did not converge");
}

void check_dof(double dof, const char* function) {
  if (!(dof > 0.0) || !std::isfinite(dof))
    throw std::invalid_argument(std::string(function) + ": expected dof > 0, got " +
                                std::to_string(dof));
}

/// Both tails of a chi-square at x: {P(X <= x), P(X > x)}, the smaller one computed directly.
std::pair<double, double> chi2_tails(double x, double dof) {
  if (x <= 0.0) return {0.0, 1.0};
  if (x == kInf) return {1.0, 0.0};
  const double a = 0.5 * dof, y = 0.5 * x;
  if (y < a + 1.0) {
    const double p = gamma_p_series(a, y);
    return {p, 1.0 - p};
  }
  const double q = gamma_q_fraction(a, y);
  return {1.0 - q, q};
}

/// Chi-square density at x > 0: d/dx P(a, x / 2) = (x/2)^a e^(-x/2) / Gamma(a) / x.
double chi2_pdf(double x, double dof) { return std::exp(log_gamma_factor(0.5 * dof, 0.5 * x)) / x; }

/// Standard normal quantile by Newton's method on Phi from 0 (monotone: Phi is convex on the
/// side of the root that the smaller tail puts it on); only a starting point for chi2_quantile.
double normal_quantile(double p) {
  const double tail = std::min(p, 1.0 - p);
  double z = 0.0;  // z <= 0 with Phi(z) = tail
  for (int i = 0; i < 200; ++i) {
    const double phi = std::exp(-0.5 * z * z) / std::sqrt(2 * kPi);
    const double step = (0.5 * std::erfc(-z / std::sqrt(2.0)) - tail) / phi;
    z -= step;
    if (std::abs(step) < 1e-12 * (1.0 + std::abs(z))) break;
  }
  return p < 0.5 ? z : -z;
}

/// A first guess of the quantile: Wilson and Hilferty (1931), (X / k)^(1/3) ~ N(1 - 2/(9k),
/// 2/(9k)); below 0 (small dof, small p) the small-x limit P(a, y) ~ y^a / Gamma(a + 1).
double chi2_quantile_guess(double p, double dof) {
  const double v = 2.0 / (9.0 * dof);
  const double c = 1.0 - v + normal_quantile(p) * std::sqrt(v);
  if (c > 0.0) return dof * c * c * c;
  const double a = 0.5 * dof;
  return 2.0 * std::exp((std::log(p) + std::lgamma(a + 1.0)) / a);
}

}  // namespace

double chi2_sf(double x, double dof) {
  check_dof(dof, "chi2_sf");
  if (std::isnan(x)) throw std::invalid_argument("chi2_sf: expected a number x, got NaN");
  return chi2_tails(x, dof).second;
}

double chi2_quantile(double p, double dof) {
  check_dof(dof, "chi2_quantile");
  if (!(p >= 0.0 && p <= 1.0))
    throw std::invalid_argument("chi2_quantile: expected 0 <= p <= 1, got " + std::to_string(p));
  if (p == 0.0) return 0.0;
  if (p == 1.0) return kInf;
  // Newton on g(x) = +-(log tail(x) - log tail), which increases through 0 at the quantile. The
  // tail is the smaller one (1 - p is exact for p >= 0.5), so a p near 1 keeps its digits; its
  // log makes the far tails, which fall like exp(-x / 2), nearly straight lines for Newton.
  const bool lower = p <= 0.5;
  const double log_target = std::log(lower ? p : 1.0 - p);
  double lo = 0.0, hi = kInf, x = chi2_quantile_guess(p, dof);
  for (int i = 0; i < 400; ++i) {
    const auto [cdf, sf] = chi2_tails(x, dof);
    const double tail = lower ? cdf : sf;
    const double gx = lower ? std::log(tail) - log_target : log_target - std::log(tail);
    if (gx == 0.0) return x;
    (gx < 0.0 ? lo : hi) = x;
    double next = x - gx * tail / chi2_pdf(x, dof);  // g' = pdf / tail
    if (!(next > lo && next < hi)) next = hi == kInf ? 2.0 * x : 0.5 * (lo + hi);
    if (std::abs(next - x) <= 1e-14 * next || (hi < kInf && hi - lo <= 4e-16 * hi)) return next;
    x = next;
  }
  if (hi - lo <= 1e-12 * hi) return 0.5 * (lo + hi);  // rounding noise of g stalls Newton
  throw std::runtime_error("chi2_quantile: no convergence at p = " + std::to_string(p) +
                           ", dof = " + std::to_string(dof));
}

const std::array<const char*, kConsistencyTerms>& consistency_term_names() {
  static const std::array<const char*, kConsistencyTerms> names{
      "roll", "pitch", "yaw", "k_x", "k_y", "k_z", "b_x", "b_y", "b_z", "dt", "l_x", "l_y", "l_z"};
  return names;
}

namespace {

double mean(const std::vector<double>& v) {
  if (v.empty()) return kNaN;
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double rms(const std::vector<double>& v) {
  if (v.empty()) return kNaN;
  double s = 0.0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// FNV-1a over bytes, continued from h.
std::uint64_t fnv1a(std::uint64_t h, const void* data, std::size_t size) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) h = (h ^ bytes[i]) * 0x100000001b3ULL;
  return h;
}

/// The seed of one record's and term's SBC draws: independent of the record's position, the
/// same on every platform (the fields are hashed as fixed-width integers and the strings' bytes).
std::uint64_t sbc_seed(std::uint64_t seed, const ConsistencyRecord& r, int term) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  const std::uint64_t sizes[2] = {r.method.size(), r.window.size()};
  const std::uint64_t fields[3] = {static_cast<std::uint64_t>(r.draw),
                                   static_cast<std::uint64_t>(static_cast<std::int64_t>(r.repeat)),
                                   static_cast<std::uint64_t>(term)};
  h = fnv1a(h, sizes, sizeof sizes);  // lengths first: ("ab", "c") and ("a", "bc") differ
  h = fnv1a(h, r.method.data(), r.method.size());
  h = fnv1a(h, r.window.data(), r.window.size());
  for (std::uint64_t f : fields) h = fnv1a(h, &f, sizeof f);
  return splitmix64(splitmix64(seed) ^ h);
}

/// Rank of the truth among `samples` draws from N(estimate, sigma^2), estimate = truth + error:
/// a draw is below the truth when error + sigma n < 0, i.e. n < -z.
int sbc_rank(double z, int samples, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  int rank = 0;
  for (int j = 0; j < samples; ++j) rank += n01(rng) < -z ? 1 : 0;
  return rank;
}

/// The SBC histogram of ranks 0..L in `bins` equal-width bins of rank / (L + 1), with Pearson's
/// chi-square against the uniform ranks. When L + 1 is not a multiple of bins, the bins hold
/// different numbers of ranks and each is compared with its own share.
void sbc_statistics(const std::vector<int>& ranks, const ConsistencyOptions& o, TermStats& t) {
  const int levels = o.sbc_samples + 1, bins = o.sbc_bins;
  const auto bin_of = [&](int rank) {
    return static_cast<std::size_t>(static_cast<long long>(rank) * bins / levels);
  };
  t.sbc_histogram.assign(static_cast<std::size_t>(bins), 0);
  std::vector<double> share(static_cast<std::size_t>(bins), 0.0);
  for (int rank = 0; rank < levels; ++rank) share[bin_of(rank)] += 1.0 / levels;
  for (int rank : ranks) ++t.sbc_histogram[bin_of(rank)];
  if (ranks.empty()) {
    t.sbc_chi2 = t.sbc_p = kNaN;
    return;
  }
  double chi2 = 0.0;
  for (std::size_t b = 0; b < t.sbc_histogram.size(); ++b) {
    const double expected = share[b] * static_cast<double>(ranks.size());
    const double d = static_cast<double>(t.sbc_histogram[b]) - expected;
    chi2 += d * d / expected;
  }
  t.sbc_chi2 = chi2;
  t.sbc_p = chi2_sf(chi2, bins - 1);
}

TermStats term_stats(const std::vector<const ConsistencyRecord*>& records, int term,
                     const ConsistencyOptions& options) {
  TermStats t;
  std::vector<double> errors, sigmas, ratios;
  std::vector<int> ranks;
  std::size_t within[3] = {0, 0, 0};
  double sum_z = 0.0, sum_z2 = 0.0;
  for (const ConsistencyRecord* r : records) {
    if (!r->estimated[static_cast<std::size_t>(term)]) continue;
    const double error = r->error[term], sigma = std::sqrt(r->covariance(term, term));
    if (!(sigma > 0.0) || !std::isfinite(sigma) || !std::isfinite(error)) {
      ++t.skipped;
      continue;
    }
    const double z = error / sigma;
    t.z.push_back(z);
    sum_z += z;
    sum_z2 += z * z;
    for (int k = 0; k < 3; ++k) within[k] += std::abs(z) <= k + 1 ? 1 : 0;
    errors.push_back(error);
    sigmas.push_back(sigma);
    if (r->prior_sigma[term] > 0.0) ratios.push_back(sigma / r->prior_sigma[term]);
    ranks.push_back(sbc_rank(z, options.sbc_samples, sbc_seed(options.seed, *r, term)));
  }
  t.count = t.z.size();
  const double n = static_cast<double>(t.count);
  t.mean_z = t.count ? sum_z / n : kNaN;
  t.mean_z2 = t.count ? sum_z2 / n : kNaN;
  t.within_1 = t.count ? within[0] / n : kNaN;
  t.within_2 = t.count ? within[1] / n : kNaN;
  t.within_3 = t.count ? within[2] / n : kNaN;
  t.rms_error = rms(errors);
  t.median_sigma = median(sigmas);
  t.median_sigma_over_prior = median(ratios);
  sbc_statistics(ranks, options, t);
  return t;
}

/// NEES of one record over the terms `subset`, or nullopt when its covariance there is not
/// positive definite (see NeesStats).
std::optional<double> record_nees(const ConsistencyRecord& r, const std::vector<int>& subset) {
  const TermVector& error = r.nees_error ? *r.nees_error : r.error;
  const TermMatrix& covariance = r.nees_covariance ? *r.nees_covariance : r.covariance;
  const auto d = static_cast<Eigen::Index>(subset.size());
  Eigen::VectorXd u(d), sigma(d);
  Eigen::MatrixXd R(d, d);
  for (Eigen::Index i = 0; i < d; ++i) {
    sigma[i] = std::sqrt(covariance(subset[i], subset[i]));
    if (!(sigma[i] > 0.0) || !std::isfinite(sigma[i])) return std::nullopt;
    u[i] = error[subset[i]] / sigma[i];
  }
  for (Eigen::Index i = 0; i < d; ++i)
    for (Eigen::Index j = 0; j < d; ++j)  // symmetrised: only the mean of C(i, j), C(j, i)
      R(i, j) = 0.5 * (covariance(subset[i], subset[j]) + covariance(subset[j], subset[i])) /
                (sigma[i] * sigma[j]);
  if (!u.allFinite() || !R.allFinite()) return std::nullopt;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(R);
  if (eig.info() != Eigen::Success) return std::nullopt;
  const Eigen::VectorXd& lambda = eig.eigenvalues();  // ascending
  if (!(lambda[0] > 1e-12 * lambda[d - 1])) return std::nullopt;
  const Eigen::VectorXd w = eig.eigenvectors().transpose() * u;
  return w.cwiseAbs2().cwiseQuotient(lambda).sum();
}

NeesStats nees_stats(const std::vector<const ConsistencyRecord*>& records, const char* group) {
  NeesStats s;
  s.group = group;
  const bool angles = s.group == "angles";
  std::vector<double> nees;
  for (const ConsistencyRecord* r : records) {
    std::vector<int> subset;
    for (int i = 0; i < (angles ? 3 : kConsistencyTerms); ++i)
      if (r->estimated[static_cast<std::size_t>(i)]) subset.push_back(i);
    if (subset.empty() || (angles && subset.size() != 3)) continue;
    const std::optional<double> e = record_nees(*r, subset);
    if (!e) {
      ++s.singular;
      continue;
    }
    nees.push_back(*e);
    s.dof = std::max(s.dof, static_cast<int>(subset.size()));
    s.dof_total += subset.size();
  }
  s.count = nees.size();
  s.anees = mean(nees);
  if (s.count == 0) {
    s.interval_lo = s.interval_hi = kNaN;
    return s;
  }
  const double n = static_cast<double>(s.count), dof = static_cast<double>(s.dof_total);
  s.interval_lo = chi2_quantile(0.025, dof) / n;
  s.interval_hi = chi2_quantile(0.975, dof) / n;
  s.inside = s.interval_lo <= s.anees && s.anees <= s.interval_hi;
  return s;
}

std::optional<SharpnessStats> sharpness_stats(
    const std::vector<const ConsistencyRecord*>& records) {
  std::array<std::vector<double>, 2> errors, crbs, sigmas;
  for (const ConsistencyRecord* r : records) {
    if (!r->crb_pitch_yaw_deg || !r->estimated[1] || !r->estimated[2]) continue;
    if (!std::isfinite(r->error[1]) || !std::isfinite(r->error[2])) continue;
    for (int a = 0; a < 2; ++a) {
      errors[a].push_back(r->error[a + 1]);
      crbs[a].push_back((*r->crb_pitch_yaw_deg)[static_cast<std::size_t>(a)]);
      const double sigma = std::sqrt(r->covariance(a + 1, a + 1));
      if (sigma > 0.0 && std::isfinite(sigma)) sigmas[a].push_back(sigma);
    }
  }
  if (errors[0].empty()) return std::nullopt;
  SharpnessStats s;
  s.count = errors[0].size();
  for (std::size_t a = 0; a < 2; ++a) {
    s.rms_error_deg[a] = rms(errors[a]);
    s.rms_crb_deg[a] = rms(crbs[a]);
    s.ratio[a] = s.rms_crb_deg[a] > 0.0 ? s.rms_error_deg[a] / s.rms_crb_deg[a] : kNaN;
    s.median_sigma_deg[a] = median(sigmas[a]);
  }
  return s;
}

void check_options(const ConsistencyOptions& o) {
  if (o.sbc_samples < 1)
    throw std::invalid_argument("consistency_stats: expected sbc_samples >= 1, got " +
                                std::to_string(o.sbc_samples));
  if (o.sbc_bins < 2 || o.sbc_bins > o.sbc_samples + 1)
    throw std::invalid_argument("consistency_stats: expected sbc_bins in [2, sbc_samples + 1 = " +
                                std::to_string(o.sbc_samples + 1) + "], got " +
                                std::to_string(o.sbc_bins));
}

}  // namespace

std::vector<MethodConsistency> consistency_stats(const std::vector<ConsistencyRecord>& records,
                                                 const ConsistencyOptions& options) {
  check_options(options);
  std::vector<std::string> order;
  std::map<std::string, std::vector<const ConsistencyRecord*>> by_method;
  for (const ConsistencyRecord& r : records) {
    auto& list = by_method[r.method];
    if (list.empty()) order.push_back(r.method);
    list.push_back(&r);
  }
  std::vector<MethodConsistency> out;
  for (const std::string& name : order) {
    const auto& list = by_method.at(name);
    MethodConsistency m;
    m.method = name;
    m.records = list.size();
    m.sbc_samples = options.sbc_samples;
    for (int i = 0; i < kConsistencyTerms; ++i)
      m.terms[static_cast<std::size_t>(i)] = term_stats(list, i, options);
    m.angles = nees_stats(list, "angles");
    m.all = nees_stats(list, "all");
    m.sharpness = sharpness_stats(list);
    out.push_back(std::move(m));
  }
  return out;
}

}  // namespace dvlinit::eval
