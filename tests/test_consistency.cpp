// Consistency statistics (eval/consistency.hpp): the chi-square functions against known values,
// and records whose errors are drawn from a known covariance, stated rightly, 4 times too wide,
// 4 times too narrow, biased, or with terms the method does not estimate; the report's keys.
#include <Eigen/Cholesky>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <sstream>

#include "dvlinit/eval/consistency.hpp"

using namespace dvlinit;
using namespace dvlinit::eval;
using Catch::Matchers::Contains;

namespace {

// The tests draw the 9 terms of the window posterior; the records hold 13 (the installation's
// dt and lever arm last), which these methods do not estimate.
using Vec9 = Eigen::Matrix<double, 9, 1>;
using Mat9 = Eigen::Matrix<double, 9, 9>;

/// A random covariance in the units of the 9 terms (deg, fraction, m/s), correlated.
Mat9 random_covariance(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  Mat9 A;
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 9; ++j) A(i, j) = n01(rng);
  Vec9 scale;
  scale << 0.5, 0.3, 1.0, 0.003, 0.004, 0.002, 0.002, 0.001, 0.0015;
  const Mat9 R = A * A.transpose() / 9.0 + 0.3 * Mat9::Identity();
  return scale.asDiagonal() * R * scale.asDiagonal();
}

struct Draws {
  std::string method = "full";
  std::size_t count = 4000;
  Mat9 true_covariance = random_covariance(7);
  double stated_scale = 1.0;        ///< the records state stated_scale * true_covariance
  Vec9 bias_sigmas = Vec9::Zero();  ///< bias of the error, in true sigmas of each term
  std::array<bool, 9> estimated{true, true, true, true, true, true, true, true, true};
  std::uint64_t seed = 11;
};

/// Records whose errors are N(bias, true_covariance) and whose covariance is the stated one.
std::vector<ConsistencyRecord> draw_records(const Draws& d) {
  std::mt19937_64 rng(d.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  const Mat9 L = d.true_covariance.llt().matrixL();
  const Vec9 sigma = d.true_covariance.diagonal().cwiseSqrt();
  std::vector<ConsistencyRecord> records;
  for (std::size_t k = 0; k < d.count; ++k) {
    ConsistencyRecord r;
    r.method = d.method;
    r.draw = k / 2;
    r.repeat = static_cast<int>(k % 2);
    r.window = "Trajectory7 from 0 s";
    Vec9 n;
    for (int i = 0; i < 9; ++i) n[i] = n01(rng);
    r.error.head<9>() = L * n + d.bias_sigmas.cwiseProduct(sigma);
    r.covariance.topLeftCorner<9, 9>() = d.stated_scale * d.true_covariance;
    r.prior_sigma.head<9>() = 2.0 * sigma;
    std::copy(d.estimated.begin(), d.estimated.end(), r.estimated.begin());
    records.push_back(r);
  }
  return records;
}

MethodConsistency only(const std::vector<MethodConsistency>& stats) {
  REQUIRE(stats.size() == 1);
  return stats.front();
}

}  // namespace

TEST_CASE("chi2_quantile and chi2_sf match known values to 1e-10", "[consistency]") {
  // References: mpmath at 40 digits (regularized incomplete gamma and its root).
  struct Q {
    double p, dof, x;
  };
  for (const Q& q :
       {Q{0.975, 1, 5.023886187314889}, Q{0.025, 10, 3.2469727802368411},
        Q{0.95, 100, 124.34211340400408}, Q{0.025, 1, 0.00098206911717525591},
        Q{0.5, 2, 1.3862943611198906}, Q{0.999, 3, 16.266236196238131},
        Q{1e-10, 5, 0.00032335571462496934}, Q{0.975, 1000, 1089.5309127749135},
        Q{0.025, 1e4, 9724.7183773897982}, Q{0.975, 1e6, 1002773.701467926},
        Q{0.025, 1e6, 997230.0871432901}, Q{0.5, 1e6, 999999.33333341235},
        Q{0.999999999, 1e5, 102705.65960579477}, Q{0.025, 2.5e6, 2495619.2819105033}}) {
    INFO("p = " << q.p << ", dof = " << q.dof);
    CHECK(chi2_quantile(q.p, q.dof) == Approx(q.x).epsilon(1e-10));
  }
  struct S {
    double x, dof, sf;
  };
  for (const S& s : {S{3.84, 1, 0.050043521248705103}, S{10, 4, 0.040427681994512803},
                     S{150, 100, 0.00090393204235400909}, S{1002000, 1e6, 0.078718661386129633},
                     S{0.001, 2, 0.99950012497916927}, S{50, 3, 7.9891792449514711e-11},
                     S{1e6, 1e6, 0.4998119368033945}, S{300, 9, 2.6102773472070237e-59}}) {
    INFO("x = " << s.x << ", dof = " << s.dof);
    CHECK(chi2_sf(s.x, s.dof) == Approx(s.sf).epsilon(1e-10));
  }
}

TEST_CASE("chi2_quantile inverts chi2_sf and meets the normal limit at large dof",
          "[consistency]") {
  for (double dof : {1.0, 2.0, 3.0, 7.5, 10.0, 100.0, 1e3, 1e4, 1e5, 1e6}) {
    for (double p : {0.5, 0.7, 0.9, 0.975, 0.999, 1 - 1e-6, 1 - 1e-10}) {
      INFO("p = " << p << ", dof = " << dof);
      CHECK(chi2_sf(chi2_quantile(p, dof), dof) == Approx(1.0 - p).epsilon(1e-9));
    }
  }
  // The chi-square of dof d is the sum of d squares: (X - d) / sqrt(2 d) -> N(0, 1). With the
  // Cornish-Fisher correction 2 (z^2 - 1) / 3 of the skewness, what is left of the quantile is
  // O(1 / sqrt(d)) (0.005 at d = 1e4 for p = 0.975).
  const double z975 = 1.959963984540054;
  for (double dof : {1e4, 1e5, 1e6}) {
    INFO("dof = " << dof);
    const double skew = 2.0 * (z975 * z975 - 1) / 3.0;
    const double hi = dof + z975 * std::sqrt(2 * dof) + skew;
    const double lo = dof - z975 * std::sqrt(2 * dof) + skew;
    CHECK(std::abs(chi2_quantile(0.975, dof) - hi) < 0.6 / std::sqrt(dof));
    CHECK(std::abs(chi2_quantile(0.025, dof) - lo) < 0.6 / std::sqrt(dof));
    CHECK(std::abs(chi2_quantile(0.975, dof) - hi) > 0.1 / std::sqrt(dof));  // the O(1/sqrt(d))
  }
  // The far tails converge (Newton on the log of the tail) and stay in order.
  for (double dof : {1.0, 1e3, 1e7}) {
    INFO("dof = " << dof);
    const double q300 = chi2_quantile(1e-300, dof), q20 = chi2_quantile(1e-20, dof);
    CHECK(q300 < q20);
    CHECK(q20 < chi2_quantile(0.025, dof));
    CHECK(chi2_sf(chi2_quantile(1 - 1e-16, dof), dof) == Approx(1.1102230246251565e-16));
  }
  CHECK(chi2_quantile(0.0, 3) == 0.0);
  CHECK(std::isinf(chi2_quantile(1.0, 3)));
  CHECK(chi2_sf(0.0, 3) == 1.0);
  CHECK(chi2_sf(-1.0, 3) == 1.0);
  CHECK(chi2_sf(INFINITY, 3) == 0.0);
  CHECK_THROWS_WITH(chi2_quantile(1.5, 3), Contains("expected 0 <= p <= 1"));
  CHECK_THROWS_WITH(chi2_quantile(0.5, 0), Contains("expected dof > 0"));
  CHECK_THROWS_WITH(chi2_sf(NAN, 3), Contains("NaN"));
}

TEST_CASE("Right covariances: mean z^2 near 1, ANEES inside, SBC ranks uniform", "[consistency]") {
  const Draws d;
  const MethodConsistency m = only(consistency_stats(draw_records(d)));
  CHECK(m.method == "full");
  CHECK(m.records == d.count);
  for (std::size_t i = 0; i < 9; ++i) {
    const TermStats& t = m.terms[i];
    INFO("term " << consistency_term_names()[i]);
    CHECK(t.count == d.count);
    CHECK(t.skipped == 0);
    CHECK(t.z.size() == d.count);
    // Standard errors at 4000 records: mean z 0.016, mean z^2 0.022, within 1 sigma 0.007.
    CHECK(std::abs(t.mean_z) < 0.06);
    CHECK(t.mean_z2 == Approx(1.0).margin(0.08));
    CHECK(t.within_1 == Approx(0.683).margin(0.03));
    CHECK(t.within_2 == Approx(0.954).margin(0.015));
    CHECK(t.within_3 == Approx(0.997).margin(0.004));
    CHECK(t.median_sigma == Approx(std::sqrt(d.true_covariance(i, i))).epsilon(1e-12));
    CHECK(t.median_sigma_over_prior == Approx(0.5).epsilon(1e-12));
    CHECK(t.rms_error == Approx(std::sqrt(d.true_covariance(i, i))).epsilon(0.05));
    REQUIRE(t.sbc_histogram.size() == 10);
    std::size_t total = 0;
    for (std::size_t c : t.sbc_histogram) total += c;
    CHECK(total == d.count);
    CHECK(t.sbc_p > 0.01);
  }
  for (const NeesStats* s : {&m.angles, &m.all}) {
    INFO("group " << s->group);
    CHECK(s->count == d.count);
    CHECK(s->singular == 0);
    CHECK(s->inside);
    CHECK(s->interval_lo < s->dof);
    CHECK(s->interval_hi > s->dof);
  }
  CHECK(m.angles.dof == 3);
  CHECK(m.all.dof == 9);
  CHECK(m.all.dof_total == 9 * d.count);
  CHECK(m.all.anees == Approx(9.0).margin(0.2));
  CHECK_FALSE(m.sharpness.has_value());
}

TEST_CASE("The ANEES interval holds the ANEES of right covariances 95 % of the time",
          "[consistency]") {
  ConsistencyOptions o;
  o.sbc_samples = 9;  // the ranks are not judged here
  int inside_angles = 0, inside_all = 0;
  const int trials = 200;
  for (int k = 0; k < trials; ++k) {
    Draws d;
    d.count = 40;
    d.seed = 1000 + static_cast<std::uint64_t>(k);
    const MethodConsistency m = only(consistency_stats(draw_records(d), o));
    inside_angles += m.angles.inside ? 1 : 0;
    inside_all += m.all.inside ? 1 : 0;
  }
  // Binomial(200, 0.95): standard deviation 3 trials.
  CHECK(inside_angles >= 180);
  CHECK(inside_angles <= 198);
  CHECK(inside_all >= 180);
  CHECK(inside_all <= 198);
}

TEST_CASE("Covariances 4 times too wide: mean z^2 0.25, ANEES below, SBC ranks in the middle",
          "[consistency]") {
  Draws d;
  d.stated_scale = 4.0;
  const MethodConsistency m = only(consistency_stats(draw_records(d)));
  for (std::size_t i = 0; i < 9; ++i) {
    const TermStats& t = m.terms[i];
    INFO("term " << consistency_term_names()[i]);
    CHECK(t.mean_z2 == Approx(0.25).margin(0.02));
    CHECK(t.sbc_p < 1e-3);
    const auto& h = t.sbc_histogram;
    CHECK(h[4] + h[5] > 3 * (h[0] + h[9]));
  }
  CHECK(m.angles.anees < m.angles.interval_lo);
  CHECK(m.all.anees < m.all.interval_lo);
  CHECK_FALSE(m.all.inside);
  CHECK(m.all.anees == Approx(9.0 / 4).margin(0.1));
}

TEST_CASE("Covariances 4 times too narrow: ANEES above, SBC ranks at the edges", "[consistency]") {
  Draws d;
  d.stated_scale = 0.25;
  const MethodConsistency m = only(consistency_stats(draw_records(d)));
  for (std::size_t i = 0; i < 9; ++i) {
    const TermStats& t = m.terms[i];
    INFO("term " << consistency_term_names()[i]);
    CHECK(t.mean_z2 == Approx(4.0).margin(0.3));
    CHECK(t.within_1 < 0.45);
    CHECK(t.sbc_p < 1e-3);
    const auto& h = t.sbc_histogram;
    CHECK(h[0] + h[9] > 3 * (h[4] + h[5]));
  }
  CHECK(m.angles.anees > m.angles.interval_hi);
  CHECK(m.all.anees > m.all.interval_hi);
  CHECK_FALSE(m.angles.inside);
}

TEST_CASE("A biased error shows as mean z near the bias", "[consistency]") {
  Draws d;
  d.bias_sigmas[1] = 0.5;   // pitch
  d.bias_sigmas[3] = -1.0;  // k_x
  const MethodConsistency m = only(consistency_stats(draw_records(d)));
  CHECK(m.terms[1].mean_z == Approx(0.5).margin(0.06));
  CHECK(m.terms[1].mean_z2 == Approx(1.25).margin(0.1));
  CHECK(m.terms[3].mean_z == Approx(-1.0).margin(0.06));
  CHECK(m.terms[3].mean_z2 == Approx(2.0).margin(0.15));
  CHECK(std::abs(m.terms[0].mean_z) < 0.06);
  CHECK(m.all.anees > m.all.interval_hi);
}

TEST_CASE("Baseline-like: terms not estimated are left out, NEES all has dof 6", "[consistency]") {
  Draws d;
  d.method = "baseline";
  d.estimated = {true, true, true, true, true, true, false, false, false};
  auto records = draw_records(d);
  for (auto& r : records) {  // what a method does not estimate is never read
    r.error.segment<3>(6).setConstant(NAN);
    r.covariance.middleRows<3>(6).setConstant(NAN);
    r.covariance.middleCols<3>(6).setConstant(NAN);
  }
  const MethodConsistency m = only(consistency_stats(records));
  for (std::size_t i = 0; i < 6; ++i) CHECK(m.terms[i].count == d.count);
  for (std::size_t i = 6; i < 9; ++i) {
    CHECK(m.terms[i].count == 0);
    CHECK(m.terms[i].skipped == 0);
    CHECK(std::isnan(m.terms[i].mean_z2));
    CHECK(m.terms[i].z.empty());
  }
  CHECK(m.angles.dof == 3);
  CHECK(m.all.dof == 6);
  CHECK(m.all.dof_total == 6 * d.count);
  CHECK(m.all.count == d.count);
  CHECK(m.all.singular == 0);
  CHECK(m.all.inside);
  CHECK(m.all.anees == Approx(6.0).margin(0.2));

  // Records of one method that estimate different counts: the interval is that of their sum.
  const auto full = draw_records(Draws{});
  for (std::size_t k = 0; k < records.size(); k += 2) {
    records[k] = full[k];
    records[k].method = "baseline";
  }
  const MethodConsistency mixed = only(consistency_stats(records));
  CHECK(mixed.all.dof == 9);
  CHECK(mixed.all.dof_total == 9 * d.count / 2 + 6 * d.count / 2);
  CHECK(mixed.all.interval_lo ==
        Approx(chi2_quantile(0.025, 7.5 * d.count) / d.count).epsilon(1e-12));
  CHECK(mixed.all.inside);
  CHECK(mixed.terms[6].count == d.count / 2);
  CHECK_THAT(consistency_markdown({mixed}, {}), Contains("fewer in some; 30000 in all"));
}

TEST_CASE("Singular covariances and zero sigmas are left out and counted", "[consistency]") {
  Draws d;
  d.count = 400;
  auto records = draw_records(d);
  for (std::size_t k = 0; k < 10; ++k) {  // roll and pitch perfectly correlated
    TermMatrix& C = records[k].covariance;
    C.row(1) = C.row(0);
    C.col(1) = C.col(0);
  }
  records[20].covariance.row(5).setZero();  // k_z stated exactly
  records[20].covariance.col(5).setZero();
  const MethodConsistency m = only(consistency_stats(records));
  CHECK(m.angles.singular == 10);
  CHECK(m.angles.count == 390);
  CHECK(m.all.singular == 11);
  CHECK(m.all.count == 389);
  CHECK(m.terms[5].skipped == 1);
  CHECK(m.terms[5].count == 399);
  CHECK(m.terms[0].count == 400);
}

TEST_CASE("SBC ranks do not depend on the order of the records; the seed changes them",
          "[consistency]") {
  Draws a, b;
  a.count = b.count = 500;
  b.method = "baseline";
  b.seed = 12;
  std::vector<ConsistencyRecord> records = draw_records(a);
  for (const auto& r : draw_records(b)) records.push_back(r);
  const auto stats = consistency_stats(records);
  auto shuffled = records;
  std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937_64(3));
  const auto again = consistency_stats(shuffled);
  REQUIRE(stats.size() == 2);
  REQUIRE(again.size() == 2);
  const std::size_t same = again[0].method == stats[0].method ? 0 : 1;
  for (std::size_t i = 0; i < 9; ++i) {
    CHECK(again[same].terms[i].sbc_histogram == stats[0].terms[i].sbc_histogram);
    CHECK(again[1 - same].terms[i].sbc_histogram == stats[1].terms[i].sbc_histogram);
    CHECK(again[same].terms[i].mean_z2 == Approx(stats[0].terms[i].mean_z2).epsilon(1e-12));
  }
  ConsistencyOptions other;
  other.seed = 2;
  const auto reseeded = consistency_stats(records, other);
  int differ = 0;
  for (std::size_t i = 0; i < 9; ++i)
    differ += reseeded[0].terms[i].sbc_histogram != stats[0].terms[i].sbc_histogram ? 1 : 0;
  CHECK(differ >= 8);
}

TEST_CASE("Methods in order of first appearance; SBC options are checked", "[consistency]") {
  Draws a, b;
  a.count = b.count = 20;
  a.method = "resalign";
  b.method = "baseline";
  std::vector<ConsistencyRecord> records;
  const auto ra = draw_records(a), rb = draw_records(b);
  for (std::size_t k = 0; k < 20; ++k) {
    records.push_back(rb[k]);
    records.push_back(ra[k]);
  }
  const auto stats = consistency_stats(records);
  REQUIRE(stats.size() == 2);
  CHECK(stats[0].method == "baseline");
  CHECK(stats[1].method == "resalign");
  CHECK(stats[1].records == 20);
  ConsistencyOptions o;
  o.sbc_bins = 1;
  CHECK_THROWS_WITH(consistency_stats(records, o), Contains("sbc_bins"));
  o.sbc_bins = 10;
  o.sbc_samples = 0;
  CHECK_THROWS_WITH(consistency_stats(records, o), Contains("sbc_samples"));
  // 7 ranks in 3 bins hold 3, 2 and 2 of them: compared with their own shares, not 1/3 each.
  o.sbc_samples = 6;
  o.sbc_bins = 3;
  Draws many;
  many.count = 3000;
  const auto uneven = consistency_stats(draw_records(many), o);
  CHECK(uneven[0].terms[0].sbc_histogram[0] > uneven[0].terms[0].sbc_histogram[1] * 1.3);
  CHECK(uneven[0].terms[0].sbc_p > 1e-3);
}

TEST_CASE("Sharpness: RMS error of pitch and yaw against the RMS Cramer-Rao bound",
          "[consistency]") {
  Draws d;
  d.true_covariance = Mat9::Identity() * 1e-4;
  d.true_covariance(1, 1) = std::pow(0.12, 2);
  d.true_covariance(2, 2) = std::pow(0.3, 2);
  auto records = draw_records(d);
  for (std::size_t k = 0; k < records.size(); k += 2) records[k].crb_pitch_yaw_deg = {0.1, 0.2};
  const MethodConsistency m = only(consistency_stats(records));
  REQUIRE(m.sharpness.has_value());
  CHECK(m.sharpness->count == d.count / 2);
  CHECK(m.sharpness->rms_crb_deg[0] == Approx(0.1));
  CHECK(m.sharpness->rms_crb_deg[1] == Approx(0.2));
  CHECK(m.sharpness->ratio[0] == Approx(1.2).margin(0.05));
  CHECK(m.sharpness->ratio[1] == Approx(1.5).margin(0.06));
  CHECK(m.sharpness->median_sigma_deg[0] == Approx(0.12));
  CHECK(m.sharpness->median_sigma_deg[1] == Approx(0.3));
}

TEST_CASE("consistency_json has the documented keys", "[consistency]") {
  Draws d, b;
  d.count = b.count = 300;
  b.method = "baseline";
  b.estimated = {true, true, true, true, true, true, false, false, false};
  auto records = draw_records(d);
  for (auto& r : records) r.crb_pitch_yaw_deg = {0.1, 0.2};
  for (auto r : draw_records(b)) {
    r.prior_sigma.setZero();
    records.push_back(r);
  }
  const nlohmann::ordered_json meta{{"title", "t"}, {"draws", 150}};
  const auto j = consistency_json(consistency_stats(records), meta);
  CHECK(j.at("meta") == meta);
  const auto& methods = j.at("methods");
  REQUIRE(methods.size() == 2);
  CHECK(methods.begin().key() == "full");
  for (const auto& [name, m] : methods.items()) {
    INFO("method " << name);
    CHECK(m.at("records") == 300);
    CHECK(m.at("sbc_samples") == 99);
    REQUIRE(m.at("terms").size() == kConsistencyTerms);  // the 9 and the installation's 4
    for (const char* term : consistency_term_names()) {
      const auto& t = m.at("terms").at(term);
      for (const char* key :
           {"unit", "count", "skipped", "mean_z", "mean_z2", "within_1", "within_2", "within_3",
            "rms_error", "median_sigma", "median_sigma_over_prior", "sbc", "z_histogram"})
        CHECK(t.contains(key));
      CHECK(t.at("sbc").at("histogram").size() == 10);
      const auto& h = t.at("z_histogram");
      REQUIRE(h.at("counts").size() == 40);
      CHECK(h.at("bin_width") == 0.25);
      std::size_t total =
          h.at("underflow").get<std::size_t>() + h.at("overflow").get<std::size_t>();
      for (const auto& c : h.at("counts")) total += c.get<std::size_t>();
      CHECK(total == t.at("count").get<std::size_t>());
    }
    for (const char* group : {"angles", "all"})
      for (const char* key : {"dof", "dof_total", "count", "singular", "anees", "interval_lo",
                              "interval_hi", "inside"})
        CHECK(m.at("nees").at(group).contains(key));
  }
  CHECK(methods.at("full").at("terms").at("yaw").at("unit") == "deg");
  CHECK(methods.at("full").at("terms").at("k_x").at("median_sigma_over_prior") ==
        Approx(0.5).epsilon(1e-12));
  CHECK(methods.at("full").at("sharpness").at("ratio").size() == 2);
  CHECK(methods.at("baseline").at("sharpness").is_null());
  CHECK(methods.at("baseline").at("terms").at("k_x").at("median_sigma_over_prior").is_null());
  CHECK(methods.at("baseline").at("terms").at("b_x").at("mean_z").is_null());
  CHECK(methods.at("baseline").at("terms").at("b_x").at("count") == 0);
  CHECK(methods.at("baseline").at("nees").at("all").at("dof") == 6);
  CHECK(nlohmann::ordered_json::parse(j.dump()) == j);
}

TEST_CASE("consistency_markdown: header, aligned tables, values off target in bold",
          "[consistency]") {
  Draws good, narrow;
  good.count = narrow.count = 500;
  narrow.method = "narrow";
  narrow.stated_scale = 0.25;
  auto records = draw_records(good);
  for (const auto& r : draw_records(narrow)) records.push_back(r);
  const nlohmann::ordered_json meta{{"title", "Consistency, profile P"},
                                    {"profile", "configs/profile.toml"},
                                    {"draws", 250},
                                    {"command", "dvl_consistency --draws 250"}};
  const std::string md = consistency_markdown(consistency_stats(records), meta);
  CHECK_THAT(md, Contains("# Consistency, profile P\n"));
  CHECK_THAT(md, Contains("- profile: configs/profile.toml\n"));
  CHECK_THAT(md, Contains("- draws: 250\n"));
  CHECK_THAT(md, Contains("- command: `dvl_consistency --draws 250`\n"));
  CHECK_THAT(md, Contains("## full (500 records)"));
  CHECK_THAT(md, Contains("## narrow (500 records)"));
  CHECK_THAT(md, Contains("A-KIT families are judged by"));
  CHECK_THAT(md, Contains("deg"));
  CHECK_THAT(md, Contains(" %"));
  CHECK_THAT(md, Contains("mm/s"));
  const std::size_t split = md.find("## narrow");
  const std::string full = md.substr(0, split), bad = md.substr(split);
  CHECK_THAT(full, Contains("- NEES angles: ANEES"));
  CHECK_THAT(full, Contains(": inside"));
  CHECK(full.find("**") == std::string::npos);
  CHECK_THAT(bad, Contains("**outside**"));
  CHECK_THAT(bad, Contains("| **4."));  // mean z^2 near 4, bold
  CHECK_THAT(bad, Contains("- Sharpness: no record carries a Cramer-Rao bound"));
  // Every line of a table has the same length (the columns line up in the source).
  std::istringstream lines(md);
  std::string line;
  std::size_t width = 0, table_lines = 0;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] != '|') {
      width = 0;
      continue;
    }
    ++table_lines;
    if (width == 0) width = line.size();
    CHECK(line.size() == width);
  }
  CHECK(table_lines == 2 * (2 + kConsistencyTerms));  // header, rule, a row per term
}
