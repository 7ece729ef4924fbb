/// ETC values, the strict TOML table loader and the training sampler.
///
/// The loader reads each [[etc]] entry key by key; every check is done where the
/// key is read, so the message can name the file, the entry, the key and the
/// TOML line. The same value checks back Etc::is_valid, so a table that loads is
/// exactly a table whose entries are valid.
#include "dvlinit/noise/etc.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <set>

#include "dvlinit/core/csv.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/read_file.hpp"
#include "dvlinit/core/toml_reader.hpp"

namespace dvlinit::noise {

namespace {

// Value checks shared by the loader and Etc::is_valid; empty string means valid.
std::string check_finite(double v) {
  return std::isfinite(v) ? "" : "expected a finite number, got " + format_double(v);
}
std::string check_angle(double deg) {
  if (!std::isfinite(deg)) return check_finite(deg);
  // PROTOCOL section 1: angles live in (-180, 180]; -180 is written as 180.
  if (deg > -180.0 && deg <= 180.0) return "";
  return "expected an angle in (-180, 180] deg, got " + format_double(deg);
}
std::string check_scale(double pct) {
  if (!std::isfinite(pct)) return check_finite(pct);
  // 1 + k must stay positive or the DVL axis is inverted or dead.
  return pct > -100.0 ? "" : "expected a scale factor > -100 %, got " + format_double(pct);
}
std::string check_std(double s) {
  if (!std::isfinite(s)) return check_finite(s);
  return s >= 0.0 ? "" : "expected a standard deviation >= 0, got " + format_double(s);
}

template <class Vec, class Check>
std::string check_each(const Vec& v, Check check) {
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    const std::string e = check(v[i]);
    if (!e.empty()) return "[" + std::to_string(i) + "]: " + e;
  }
  return "";
}

const TomlTableReader::Expectations& entry_keys() {
  static const TomlTableReader::Expectations keys{{"name", "a string"},
                                                  {"euler_deg", "an array of 3 numbers"},
                                                  {"scale_pct", "an array of 3 numbers"},
                                                  {"bias_beam", "an array of 4 numbers"},
                                                  {"dvl_std", "a number >= 0"},
                                                  {"gnss_std", "a number >= 0"}};
  return keys;
}

}  // namespace

Mat3 Etc::T_d_to_b() const { return euler_deg_to_matrix(euler_deg); }

Vec3 Etc::k() const { return scale_pct / 100.0; }

bool Etc::is_valid(std::string* why) const {
  std::string e;
  if (name.empty())
    e = "name: expected a non-empty name";
  else if (auto s = check_each(euler_deg, check_angle); !s.empty())
    e = "euler_deg" + s;
  else if (auto s2 = check_each(scale_pct, check_scale); !s2.empty())
    e = "scale_pct" + s2;
  else if (auto s3 = check_each(bias_beam, check_finite); !s3.empty())
    e = "bias_beam" + s3;
  else if (auto s4 = check_std(dvl_std); !s4.empty())
    e = "dvl_std: " + s4;
  else if (auto s5 = check_std(gnss_std); !s5.empty())
    e = "gnss_std: " + s5;
  if (!e.empty() && why) *why = "ETC '" + name + "': " + e;
  return e.empty();
}

std::vector<Etc> parse_etc_table(const std::string& toml_text, const std::string& file) {
  const toml::table root = parse_toml(toml_text, file);
  for (const auto& [k, v] : root) {
    if (k.str() != "etc")
      throw ConfigError(file + ": key '" + std::string(k.str()) + "'" + toml_line_of(v) +
                        ": unknown top-level key; expected only [[etc]] entries");
  }
  const toml::node* etc_node = root.get("etc");
  if (!etc_node)
    throw ConfigError(file +
                      ": empty ETC table; expected at least one [[etc]] entry with keys "
                      "name, euler_deg, scale_pct, bias_beam, dvl_std, gnss_std");
  const toml::array* entries = etc_node->as_array();
  if (entries && entries->empty())
    throw ConfigError(file + ": empty ETC table; expected at least one [[etc]] entry");
  if (!entries || !entries->is_array_of_tables())
    throw ConfigError(file + ": key 'etc'" + toml_line_of(*etc_node) +
                      ": expected [[etc]] entries (an array of tables)");

  std::vector<Etc> etcs;
  std::map<std::string, std::size_t> first_entry;
  for (std::size_t i = 0; i < entries->size(); ++i) {
    const toml::table& t = *(*entries)[i].as_table();
    // The name goes into every later message, so read it leniently first.
    const auto raw_name = t["name"].value_exact<std::string>();
    const std::string where = file + ": [[etc]] entry " + std::to_string(i + 1) +
                              (raw_name ? " '" + *raw_name + "'" : " (unnamed)");
    const TomlTableReader r(t, where, entry_keys());
    r.reject_unknown_keys();
    Etc e;
    e.name = r.string("name");
    e.euler_deg = r.array<3>("euler_deg", check_angle);
    e.scale_pct = r.array<3>("scale_pct", check_scale);
    e.bias_beam = r.array<4>("bias_beam", check_finite);
    e.dvl_std = r.number("dvl_std", check_std);
    e.gnss_std = r.number("gnss_std", check_std);
    const auto [it, fresh] = first_entry.emplace(e.name, i + 1);
    if (!fresh)
      r.fail("name", t.get("name"),
             "duplicate name; entry " + std::to_string(it->second) + " has the same name");
    std::string why;
    if (!e.is_valid(&why)) throw ConfigError(where + ": " + why);  // guard: checks above cover it
    etcs.push_back(std::move(e));
  }
  return etcs;
}

std::vector<Etc> load_etc_table(const std::filesystem::path& file) {
  const auto text = read_whole_file(file);
  if (!text) {
    std::error_code ec;
    throw ConfigError(file.string() +
                      (std::filesystem::exists(file, ec)
                           ? ": cannot open the ETC table for reading"
                           : ": expected an ETC table (TOML, [[etc]] entries), none exists"));
  }
  return parse_etc_table(*text, file.string());
}

std::string format_etc_table(const std::vector<Etc>& etcs) {
  std::string out;
  for (const Etc& e : etcs) {
    out += "[[etc]]\n";
    out += "name = " + toml_string(e.name) + "\n";
    out += "euler_deg = " + toml_array(e.euler_deg) + "\n";
    out += "scale_pct = " + toml_array(e.scale_pct) + "\n";
    out += "bias_beam = " + toml_array(e.bias_beam) + "\n";
    out += "dvl_std = " + format_double(e.dvl_std) + "\n";
    out += "gnss_std = " + format_double(e.gnss_std) + "\n\n";
  }
  return out;
}

// ---------------------------------------------------------------------------

Validity EtcRanges::check() const {
  Validity bad;
  auto range = [&](const char* key, const std::vector<double>& r,
                   std::string (*value_check)(double)) {
    if (bad) return;
    if (r.size() != 2) {
      bad = InvalidValue{key, "expected [lo, hi], got " + std::to_string(r.size()) + " values"};
    } else if (!std::isfinite(r[0]) || !std::isfinite(r[1]) || r[0] > r[1]) {
      bad = InvalidValue{key, "expected finite lo <= hi, got [" + format_double(r[0]) + ", " +
                                  format_double(r[1]) + "]"};
    } else if (std::string e = value_check(r[0]).empty() ? value_check(r[1]) : value_check(r[0]);
               !e.empty()) {
      bad = InvalidValue{key, std::move(e)};
    }
  };
  range("etc_ranges.euler_deg", euler_deg, check_angle);
  range("etc_ranges.scale_pct", scale_pct, check_scale);
  range("etc_ranges.bias_beam", bias_beam, check_finite);
  range("etc_ranges.dvl_std", dvl_std, check_std);
  range("etc_ranges.gnss_std", gnss_std, check_std);
  if (!bad && !(std::isfinite(exclusion_deg) && exclusion_deg >= 0.0))
    bad = InvalidValue{"etc_ranges.exclusion_deg",
                       "expected a finite number >= 0, got " + format_double(exclusion_deg)};
  return bad;
}

EtcSampler::EtcSampler(EtcRanges ranges, std::vector<Etc> excluded, std::uint64_t seed)
    : ranges_(std::move(ranges)), excluded_(std::move(excluded)), rng_(seed) {
  if (const Validity bad = ranges_.check())
    throw ConfigError("ETC sampler ranges: " + bad->message());
}

bool EtcSampler::is_excluded(const Etc& etc) const {
  for (const Etc& x : excluded_) {
    bool near = true;
    for (int a = 0; a < 3; ++a)
      near = near && std::abs(wrap_deg(etc.euler_deg[a] - x.euler_deg[a])) < ranges_.exclusion_deg;
    if (near) return true;
  }
  return false;
}

Etc EtcSampler::draw(const std::string& name) {
  // Gives up after this many consecutive rejections: the ranges are (nearly)
  // inside the exclusion zone and the loop would never end.
  constexpr std::size_t kMaxRejections = 100000;
  auto uniform = [this](const std::vector<double>& r) {
    return std::uniform_real_distribution<double>(r[0], r[1])(rng_);
  };
  for (std::size_t tries = 0; tries < kMaxRejections; ++tries) {
    // Draw order (part of reproducibility): 3 angles, 3 scales, 4 beam biases, dvl_std, gnss_std.
    Etc e;
    e.name = name;
    for (int i = 0; i < 3; ++i) e.euler_deg[i] = uniform(ranges_.euler_deg);
    for (int i = 0; i < 3; ++i) e.scale_pct[i] = uniform(ranges_.scale_pct);
    for (int i = 0; i < 4; ++i) e.bias_beam[i] = uniform(ranges_.bias_beam);
    e.dvl_std = uniform(ranges_.dvl_std);
    e.gnss_std = uniform(ranges_.gnss_std);
    if (!is_excluded(e)) return e;
    ++rejected_;
  }
  throw ConfigError("ETC sampler: " + std::to_string(kMaxRejections) +
                    " draws in a row were within etc_ranges.exclusion_deg = " +
                    format_double(ranges_.exclusion_deg) +
                    " deg of an evaluation ETC; the ranges are covered by the exclusion zone");
}

}  // namespace dvlinit::noise
