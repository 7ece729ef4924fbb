// The report of the consistency statistics (consistency.hpp): consistency.json (the numbers, and
// per term the z values binned for scripts/plot_consistency.py) and consistency.md (the tables,
// with the values outside the targets in bold).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/eval/consistency.hpp"
#include "dvlinit/eval/consistency_run.hpp"

namespace dvlinit::eval {

namespace {

using json = nlohmann::ordered_json;

/// The z histogram of the JSON: bins of kZBinWidth over [-kZRange, kZRange), and the z below and
/// at or above it.
constexpr double kZRange = 5.0;
constexpr double kZBinWidth = 0.25;

/// Targets of a simulated family with a profile (the bold marks of the Markdown).
constexpr double kMeanZ2Lo = 0.8, kMeanZ2Hi = 1.25, kMeanZMax = 0.25;
/// The target of the sharpness ratio (rms error / rms CRB).
constexpr double kSharpnessRatioMax = 1.5;

const char* term_unit(std::size_t term) {
  return term < 3 ? "deg" : term < 6 ? "fraction" : term < 9 ? "m/s" : term == 9 ? "s" : "m";
}

/// A finite number, or null (NaN: no value).
json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json z_histogram_json(const std::vector<double>& z) {
  const auto bins = static_cast<std::size_t>(std::lround(2 * kZRange / kZBinWidth));
  std::vector<std::size_t> counts(bins, 0);
  std::size_t under = 0, over = 0;
  for (double v : z) {
    if (v < -kZRange) {
      ++under;
    } else if (v >= kZRange) {
      ++over;
    } else {
      const auto b = static_cast<std::size_t>(std::floor((v + kZRange) / kZBinWidth));
      ++counts[std::min(b, bins - 1)];
    }
  }
  return {{"lo", -kZRange},   {"hi", kZRange},      {"bin_width", kZBinWidth},
          {"counts", counts}, {"underflow", under}, {"overflow", over}};
}

json term_json(const TermStats& t, std::size_t term) {
  return {{"unit", term_unit(term)},
          {"count", t.count},
          {"skipped", t.skipped},
          {"mean_z", number(t.mean_z)},
          {"mean_z2", number(t.mean_z2)},
          {"within_1", number(t.within_1)},
          {"within_2", number(t.within_2)},
          {"within_3", number(t.within_3)},
          {"rms_error", number(t.rms_error)},
          {"median_sigma", number(t.median_sigma)},
          {"median_sigma_over_prior", number(t.median_sigma_over_prior)},
          {"sbc",
           {{"histogram", t.sbc_histogram}, {"chi2", number(t.sbc_chi2)}, {"p", number(t.sbc_p)}}},
          {"z_histogram", z_histogram_json(t.z)}};
}

json nees_json(const NeesStats& s) {
  return {{"dof", s.dof},
          {"dof_total", s.dof_total},
          {"count", s.count},
          {"singular", s.singular},
          {"anees", number(s.anees)},
          {"interval_lo", number(s.interval_lo)},
          {"interval_hi", number(s.interval_hi)},
          {"inside", s.inside}};
}

json pair_json(const std::array<double, 2>& v) { return {number(v[0]), number(v[1])}; }

json sharpness_json(const std::optional<SharpnessStats>& s) {
  if (!s) return nullptr;
  return {{"count", s->count},
          {"rms_error_deg", pair_json(s->rms_error_deg)},
          {"rms_crb_deg", pair_json(s->rms_crb_deg)},
          {"ratio", pair_json(s->ratio)},
          {"median_sigma_deg", pair_json(s->median_sigma_deg)}};
}

std::string fixed(double v, int digits) {
  if (!std::isfinite(v)) return "-";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string significant(double v, int digits) {
  if (!std::isfinite(v)) return "-";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

std::string bold_if(bool mark, const std::string& cell) { return mark ? "**" + cell + "**" : cell; }

/// A Markdown table padded so that its columns line up in the source too; `right` marks the
/// right-aligned (numeric) columns.
std::string aligned_table(const std::vector<std::string>& header, const std::vector<bool>& right,
                          const std::vector<std::vector<std::string>>& rows) {
  std::vector<std::size_t> width(header.size(), 3);
  for (std::size_t c = 0; c < header.size(); ++c) width[c] = std::max(width[c], header[c].size());
  for (const auto& row : rows)
    for (std::size_t c = 0; c < row.size(); ++c) width[c] = std::max(width[c], row[c].size());
  const auto line = [&](const std::vector<std::string>& cells) {
    std::string s = "|";
    for (std::size_t c = 0; c < cells.size(); ++c) {
      const std::string pad(width[c] - cells[c].size(), ' ');
      s += " " + (right[c] ? pad + cells[c] : cells[c] + pad) + " |";
    }
    return s + "\n";
  };
  std::string out = line(header) + "|";
  for (std::size_t c = 0; c < header.size(); ++c)
    out += right[c] ? std::string(width[c] + 1, '-') + ":|" : std::string(width[c] + 2, '-') + "|";
  out += "\n";
  for (const auto& row : rows) out += line(row);
  return out;
}

/// 3 significant digits in fixed notation (0.0123, 1.50, 123), exponents only below 1e-4.
std::string three_digits(double v) {
  if (!std::isfinite(v)) return "-";
  if (v == 0.0) return "0";
  const double magnitude = std::floor(std::log10(std::abs(v)));
  if (magnitude < -4) return significant(v, 3);
  return fixed(v, static_cast<int>(std::max(0.0, 2.0 - magnitude)));
}

/// The median sigma in the unit a reader thinks in: deg, % (of scale), mm/s.
std::string readable_sigma(double sigma, std::size_t term) {
  if (!std::isfinite(sigma)) return "-";
  if (term < 3) return three_digits(sigma) + " deg";
  if (term < 6) return three_digits(100.0 * sigma) + " %";
  if (term < 9) return three_digits(1000.0 * sigma) + " mm/s";
  if (term == 9) return three_digits(sigma) + " s";
  return three_digits(sigma) + " m";
}

std::string percent(double fraction) {
  return std::isfinite(fraction) ? fixed(100.0 * fraction, 1) + " %" : "-";
}

std::vector<std::string> term_row(const TermStats& t, std::size_t term) {
  const char* name = consistency_term_names()[term];
  if (t.count == 0)
    return {name, "0", "-", "-", "-", "-", "-", t.skipped ? "(skipped)" : "(fixed)", "-", "-"};
  const bool z_off = std::abs(t.mean_z) > kMeanZMax;
  const bool z2_off = !(t.mean_z2 >= kMeanZ2Lo && t.mean_z2 <= kMeanZ2Hi);
  return {name,
          std::to_string(t.count),
          bold_if(z_off, fixed(t.mean_z, 3)),
          bold_if(z2_off, fixed(t.mean_z2, 3)),
          percent(t.within_1),
          percent(t.within_2),
          percent(t.within_3),
          readable_sigma(t.median_sigma, term),
          fixed(t.median_sigma_over_prior, 3),
          significant(t.sbc_p, 3)};
}

std::string nees_line(const NeesStats& s) {
  std::string out = "- NEES " + s.group + ": ";
  if (s.count == 0) {
    out += "no record estimates the group";
  } else {
    out += "ANEES " + fixed(s.anees, 3) + " over " + std::to_string(s.count) + " records (dof " +
           std::to_string(s.dof) +
           (s.dof_total != s.count * static_cast<std::size_t>(s.dof)
                ? ", fewer in some; " + std::to_string(s.dof_total) + " in all"
                : "") +
           "), 95 % interval [" + fixed(s.interval_lo, 3) + ", " + fixed(s.interval_hi, 3) +
           "]: " + (s.inside ? "inside" : "**outside**");
  }
  if (s.singular > 0)
    out +=
        "; " + std::to_string(s.singular) + " records left out (covariance not positive definite)";
  return out + "\n";
}

std::string sharpness_line(const std::optional<SharpnessStats>& s) {
  if (!s) return "- Sharpness: no record carries a Cramer-Rao bound\n";
  std::string out = "- Sharpness over " + std::to_string(s->count) + " records with a CRB: ";
  const char* names[2] = {"pitch", "yaw"};
  for (std::size_t a = 0; a < 2; ++a) {
    const bool off = !(s->ratio[a] <= kSharpnessRatioMax);
    out += std::string(a ? "; " : "") + names[a] + " RMS error " +
           three_digits(s->rms_error_deg[a]) + " deg / RMS CRB " + three_digits(s->rms_crb_deg[a]) +
           " deg = " + bold_if(off, fixed(s->ratio[a], 2)) + ", median sigma " +
           three_digits(s->median_sigma_deg[a]) + " deg";
  }
  return out + " (target: ratio <= " + fixed(kSharpnessRatioMax, 1) + ")\n";
}

std::string method_markdown(const MethodConsistency& m) {
  std::ostringstream out;
  out << "## " << m.method << " (" << m.records << " records)\n\n";
  std::vector<std::vector<std::string>> rows;
  for (std::size_t i = 0; i < kConsistencyTerms; ++i) rows.push_back(term_row(m.terms[i], i));
  out << aligned_table({"term", "n", "mean z", "mean z^2", "in 1 sigma", "in 2 sigma", "in 3 sigma",
                        "median sigma", "sigma/prior", "SBC p"},
                       {false, true, true, true, true, true, true, true, true, true}, rows);
  out << "\nBold: outside the targets of a simulated family with a profile (|mean z| <= "
      << kMeanZMax << ", mean z^2 in [" << kMeanZ2Lo << ", " << kMeanZ2Hi
      << "]); A-KIT families are judged by |mean z| <= 0.5 and mean z^2 in [0.5, 2.0].\n\n";
  out << nees_line(m.angles) << nees_line(m.all) << sharpness_line(m.sharpness) << "\n";
  return out.str();
}

/// A meta value as text: strings as they are, anything else as compact JSON.
std::string meta_text(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

}  // namespace

nlohmann::ordered_json consistency_json(const std::vector<MethodConsistency>& stats,
                                        const nlohmann::ordered_json& meta) {
  json methods = json::object();
  for (const MethodConsistency& m : stats) {
    json terms = json::object();
    for (std::size_t i = 0; i < kConsistencyTerms; ++i)
      terms[consistency_term_names()[i]] = term_json(m.terms[i], i);
    methods[m.method] = {{"records", m.records},
                         {"sbc_samples", m.sbc_samples},
                         {"terms", std::move(terms)},
                         {"nees", {{"angles", nees_json(m.angles)}, {"all", nees_json(m.all)}}},
                         {"sharpness", sharpness_json(m.sharpness)}};
  }
  return {{"meta", meta}, {"methods", std::move(methods)}};
}

std::string consistency_markdown(const std::vector<MethodConsistency>& stats,
                                 const nlohmann::ordered_json& meta) {
  std::ostringstream out;
  const bool has_meta = meta.is_object();
  out << "# "
      << (has_meta && meta.contains("title") ? meta_text(meta["title"])
                                             : "Consistency of the stated uncertainty")
      << "\n\n";
  bool listed = false;
  for (const char* key : {"profile", "draws", "command"}) {
    if (!has_meta || !meta.contains(key)) continue;
    const std::string text = meta_text(meta[key]);
    out << "- " << key << ": " << (std::string(key) == "command" ? "`" + text + "`" : text) << "\n";
    listed = true;
  }
  if (listed) out << "\n";
  if (!stats.empty())
    out << "Per method and term: n, the records that estimate it; mean z and mean z^2 of z = "
           "error / sigma (0 and 1 for right sigmas); the fractions within 1, 2, 3 sigma (68.3, "
           "95.4, 99.7 % for a Gaussian); the median stated sigma and sigma / prior sigma (near 1: "
           "the data did not move the term); SBC p, the p-value of the histogram of the truth's "
           "rank among "
        << stats.front().sbc_samples
        << " posterior draws against uniform. NEES: the mean of e^T C^-1 e over the group, "
           "with the 95 % interval of a chi-square of its dof.\n\n";
  for (const MethodConsistency& m : stats) out << method_markdown(m);
  return out.str();
}

namespace {

/// Bounds of the summary's bold marks: the widest target of the issue (A-KIT, pooled).
constexpr double kSummaryZ2Lo = 0.5, kSummaryZ2Hi = 2.0;

json anees_summary(const NeesStats& s) {
  return {{"dof", s.dof},
          {"anees", number(s.count ? s.anees : std::nan(""))},
          {"interval_lo", number(s.interval_lo)},
          {"interval_hi", number(s.interval_hi)},
          {"inside", s.inside}};
}

std::string anees_cell(const NeesStats& s) {
  if (s.count == 0) return "-";
  return bold_if(!s.inside, fixed(s.anees / std::max(1, s.dof), 2)) + " [" +
         fixed(s.interval_lo / std::max(1, s.dof), 2) + ", " +
         fixed(s.interval_hi / std::max(1, s.dof), 2) + "]";
}

}  // namespace

std::string consistency_summary_markdown(const std::vector<MethodConsistency>& stats,
                                         const nlohmann::ordered_json& meta) {
  std::ostringstream out;
  out << "## Consistency of the sigmas\n\n";
  if (meta.is_object() && meta.contains("draws"))
    out << meta_text(meta["draws"]) << " true terms drawn from the ranges of the profile "
        << (meta.contains("drawn_from") ? meta_text(meta["drawn_from"]) : "?") << ", "
        << (meta.contains("repeats") ? meta_text(meta["repeats"]) : "?")
        << " noise realisations each, on the calibration window (consistency.json, "
           "consistency.md). Mean z^2 per term (1 for right sigmas; bold outside ["
        << kSummaryZ2Lo << ", " << kSummaryZ2Hi
        << "]) and ANEES / dof with its 95 % interval (bold outside).\n\n";
  std::vector<std::string> header{"method"};
  std::vector<bool> right{false};
  for (const char* n : consistency_term_names()) {
    header.emplace_back(n);
    right.push_back(true);
  }
  header.insert(header.end(), {"ANEES angles", "ANEES all"});
  right.insert(right.end(), {true, true});
  std::vector<std::vector<std::string>> rows;
  for (const MethodConsistency& m : stats) {
    std::vector<std::string> row{m.method};
    for (const TermStats& t : m.terms)
      row.push_back(t.count == 0
                        ? "-"
                        : bold_if(!(t.mean_z2 >= kSummaryZ2Lo && t.mean_z2 <= kSummaryZ2Hi),
                                  fixed(t.mean_z2, 2)));
    row.push_back(anees_cell(m.angles));
    row.push_back(anees_cell(m.all));
    rows.push_back(std::move(row));
  }
  out << aligned_table(header, right, rows) << "\n";
  return out.str();
}

nlohmann::ordered_json consistency_summary_json(const std::vector<MethodConsistency>& stats,
                                                const nlohmann::ordered_json& meta) {
  json methods = json::object();
  for (const MethodConsistency& m : stats) {
    json z = json::array(), z2 = json::array(), ratio = json::array();
    for (const TermStats& t : m.terms) {
      const bool any = t.count > 0;
      z.push_back(number(any ? t.mean_z : std::nan("")));
      z2.push_back(number(any ? t.mean_z2 : std::nan("")));
      ratio.push_back(number(any ? t.median_sigma_over_prior : std::nan("")));
    }
    methods[m.method] = {{"records", m.records},
                         {"mean_z", std::move(z)},
                         {"mean_z2", std::move(z2)},
                         {"sigma_over_prior", std::move(ratio)},
                         {"anees_angles", anees_summary(m.angles)},
                         {"anees_all", anees_summary(m.all)}};
  }
  return {{"meta", meta}, {"terms", consistency_term_names()}, {"methods", std::move(methods)}};
}

std::string consistency_records_csv(const std::vector<ConsistencyRecord>& records) {
  const auto& names = consistency_term_names();
  std::ostringstream f;
  f << "method,draw,repeat,window,crb_pitch_deg,crb_yaw_deg";
  for (const char* n : names) f << ",err_" << n;
  for (std::size_t i = 0; i < kConsistencyTerms; ++i)
    for (std::size_t j = i; j < kConsistencyTerms; ++j) f << ",cov_" << names[i] << "_" << names[j];
  f << "\n";
  const double nan = std::nan("");
  for (const auto& r : records) {
    f << r.method << ',' << r.draw << ',' << r.repeat << ',' << r.window << ','
      << format_double(r.crb_pitch_yaw_deg ? (*r.crb_pitch_yaw_deg)[0] : nan) << ','
      << format_double(r.crb_pitch_yaw_deg ? (*r.crb_pitch_yaw_deg)[1] : nan);
    for (std::size_t i = 0; i < kConsistencyTerms; ++i)
      f << ',' << format_double(r.estimated[i] ? r.error[static_cast<Eigen::Index>(i)] : nan);
    for (std::size_t i = 0; i < kConsistencyTerms; ++i)
      for (std::size_t j = i; j < kConsistencyTerms; ++j)
        f << ','
          << format_double(
                 r.estimated[i] && r.estimated[j]
                     ? r.covariance(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j))
                     : nan);
    f << '\n';
  }
  return f.str();
}

nlohmann::ordered_json lengths_json(
    const std::vector<std::pair<double, ConsistencyCheck>>& by_length) {
  using json = nlohmann::ordered_json;
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json out = json::array();
  for (const auto& [w, check] : by_length) {
    json methods = json::object();
    for (const MethodConsistency& m : check.stats) {
      json terms = json::object();
      for (std::size_t i = 0; i < kConsistencyTerms; ++i) {
        const TermStats& t = m.terms[i];
        if (t.count == 0) continue;
        terms[consistency_term_names()[i]] = {
            {"count", t.count},
            {"mean_z", num(t.mean_z)},
            {"mean_z2", num(t.mean_z2)},
            {"median_sigma", num(t.median_sigma)},
            {"rms_error", num(t.rms_error)},
            {"median_sigma_over_prior", num(t.median_sigma_over_prior)}};
      }
      json j{{"terms", terms},
             {"anees_all",
              {{"dof", m.all.dof},
               {"anees", num(m.all.anees)},
               {"interval", {num(m.all.interval_lo), num(m.all.interval_hi)}},
               {"inside", m.all.inside}}}};
      if (m.sharpness)
        j["rms_over_crb"] = {{"pitch", num(m.sharpness->ratio[0])},
                             {"yaw", num(m.sharpness->ratio[1])}};
      methods[m.method] = j;
    }
    out.push_back({{"window_s", w}, {"methods", methods}});
  }
  return out;
}

std::string lengths_markdown(const std::vector<std::pair<double, ConsistencyCheck>>& by_length,
                             const std::string& title) {
  std::ostringstream f;
  f << "# Consistency against the window length: " << title << "\n\n"
    << "Mean (error / sigma)^2 per term (1 for right sigmas; mean z in brackets) and the RMS "
       "error, per calibration window length; terms a method does not estimate are left out. "
       "ANEES of all its terms against its 95 % interval; pitch and yaw RMS error over the "
       "Cramer-Rao bound.\n";
  std::vector<std::string> methods;
  for (const auto& [w, check] : by_length)
    for (const MethodConsistency& m : check.stats)
      if (std::find(methods.begin(), methods.end(), m.method) == methods.end())
        methods.push_back(m.method);
  for (const std::string& name : methods) {
    f << "\n## " << name << "\n\n| term |";
    for (const auto& [w, check] : by_length) f << " " << format_double(w) << " s |";
    f << "\n|---|";
    for (std::size_t k = 0; k < by_length.size(); ++k) f << "---|";
    f << "\n";
    auto of = [&](const ConsistencyCheck& c) -> const MethodConsistency* {
      for (const MethodConsistency& m : c.stats)
        if (m.method == name) return &m;
      return nullptr;
    };
    for (std::size_t i = 0; i < kConsistencyTerms; ++i) {
      bool any = false;
      for (const auto& [w, check] : by_length)
        if (const auto* m = of(check)) any |= m->terms[i].count > 0;
      if (!any) continue;
      f << "| " << consistency_term_names()[i] << " |";
      for (const auto& [w, check] : by_length) {
        const auto* m = of(check);
        if (!m || m->terms[i].count == 0) {
          f << " - |";
          continue;
        }
        const TermStats& t = m->terms[i];
        f << " " << fixed(t.mean_z2, 2) << " (" << fixed(t.mean_z, 2) << "), RMS "
          << three_digits(i < 3   ? t.rms_error
                          : i < 6 ? 100 * t.rms_error
                          : i < 9 ? 1000 * t.rms_error
                                  : t.rms_error)
          << (i < 3    ? " deg"
              : i < 6  ? " %"
              : i < 9  ? " mm/s"
              : i == 9 ? " s"
                       : " m")
          << " |";
      }
      f << "\n";
    }
    f << "| ANEES (all) |";
    for (const auto& [w, check] : by_length) {
      const auto* m = of(check);
      if (!m || m->all.count == 0) {
        f << " - |";
        continue;
      }
      f << " " << fixed(m->all.anees, 2) << " in [" << fixed(m->all.interval_lo, 2) << ", "
        << fixed(m->all.interval_hi, 2) << "]" << (m->all.inside ? "" : " (outside)") << " |";
    }
    f << "\n| pitch, yaw RMS / CRB |";
    for (const auto& [w, check] : by_length) {
      const auto* m = of(check);
      if (!m || !m->sharpness) {
        f << " - |";
        continue;
      }
      f << " " << fixed(m->sharpness->ratio[0], 2) << ", " << fixed(m->sharpness->ratio[1], 2)
        << " |";
    }
    f << "\n";
  }
  return f.str();
}

}  // namespace dvlinit::eval
