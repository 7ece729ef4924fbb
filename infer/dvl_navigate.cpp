// dvl_navigate: what an initialization buys in navigation. Dead-reckons each trajectory (an id of
// --data, a TrajectoryN folder, or a log read as a trajectory) with its DVL as each method
// corrects it (--estimate NAME=estimate.json, dvl_infer's; and `recorded`, the DVL as logged) and
// the log's attitude, and reports the drift in % of the distance travelled against the log's
// position and against the integral of its reference velocity (eval/navigation.hpp): at the end,
// the largest, and at the end of each straight leg. Writes navigation.json and navigation.md
// (scripts/plot_navigation.py draws the tracks).
#include <spdlog/spdlog.h>

#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "dvlinit/app/bindings.hpp"
#include "dvlinit/app/cli_config.hpp"
#include "dvlinit/app/tool.hpp"
#include "dvlinit/app/trajectories.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/output_set.hpp"
#include "dvlinit/core/protocol.hpp"
#include "dvlinit/eval/navigation.hpp"

using namespace dvlinit;

namespace {

struct Options {
  std::string trajectories = "1-10", out;
  std::vector<std::string> estimates;
  LogFlags log;
};

struct Method {
  std::string name;
  Mat3 A = Mat3::Identity();
  Vec3 c = Vec3::Zero();
  std::string source;
};

/// NAME=FILE: estimate.json's correction (v_b = A v + c), for logs in FRD (the A-KIT layout).
Method read_method(const std::string& spec) {
  const auto eq = spec.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("--estimate: '" + spec + "': expected NAME=estimate.json");
  Method m{spec.substr(0, eq), Mat3::Identity(), Vec3::Zero(), spec.substr(eq + 1)};
  std::ifstream in(m.source);
  if (!in) throw DataError(m.source, 0, 0, "expected an estimate.json of dvl_infer, none exists");
  nlohmann::json j;
  try {
    in >> j;
    if (j.value("body_frame", "frd") != "frd" || j.value("dvl_axes", "frd") != "frd")
      throw DataError(m.source, 0, 0,
                      "body_frame, dvl_axes: expected frd (a trajectory's DVL and body are FRD), "
                      "got " +
                          j.value("body_frame", "") + ", " + j.value("dvl_axes", "") +
                          "; use the internal_frd terms of an estimate made in another frame");
    const auto& corr = j.at("correction");
    for (int r = 0; r < 3; ++r) {
      m.c[r] = corr.at("c").at(r).get<double>();
      for (int k = 0; k < 3; ++k) m.A(r, k) = corr.at("A").at(r).at(k).get<double>();
    }
  } catch (const nlohmann::json::exception& e) {
    throw DataError(
        m.source, 0, 0,
        std::string("correction: expected A (3 x 3) and c (3) of numbers: ") + e.what());
  }
  return m;
}

nlohmann::ordered_json drift_json(const eval::Drift& d) {
  nlohmann::ordered_json legs = nlohmann::ordered_json::array();
  for (const auto& p : d.leg_ends)
    legs.push_back(
        {{"t_s", p.t_s}, {"distance_m", p.distance_m}, {"error_m", p.error_m}, {"pct", p.pct}});
  return {{"distance_m", d.distance_m},
          {"final_pct", d.final_pct},
          {"largest_pct", d.largest_pct},
          {"leg_ends", legs}};
}

/// Every step-th row of a track (about 100 points), for the plot.
nlohmann::ordered_json track_json(const Series3& p) {
  const Eigen::Index step = std::max<Eigen::Index>(1, p.rows() / 100);
  nlohmann::ordered_json north = nlohmann::ordered_json::array(), east = north;
  auto cm = [](double x) { return std::round(100 * x) / 100; };  // to the centimetre
  for (Eigen::Index i = 0; i < p.rows(); i += step)
    north.push_back(cm(p(i, 0))), east.push_back(cm(p(i, 1)));
  return {{"north_m", north}, {"east_m", east}};
}

std::string pct(double v) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(2);
  s << v;
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  ConfigBinder cfg(
      "dvl_navigate: dead-reckoning drift per method, against the log's position "
      "and the integral of its reference velocity");
  Options o;
  cfg.bind("trajectories", o.trajectories,
           "trajectories: ids of --data (1-10), TrajectoryN folders or logs of any format");
  cfg.bind("estimate", o.estimates,
           "a method's estimate, NAME=estimate.json (dvl_infer's), comma-separated or repeated; "
           "the recorded DVL is always the row `recorded`");
  cfg.bind("out", o.out, "output folder: navigation.json, navigation.md");
  bind_log_flags(cfg, o.log, "data folder for trajectory ids");
  return run_tool(cfg, argc, argv, [&] {
    cfg.apply();
    if (o.out.empty()) throw ConfigError("--out: expected an output folder");
    std::vector<Method> methods{{"recorded", Mat3::Identity(), Vec3::Zero(), "the DVL as logged"}};
    for (const auto& e : o.estimates) methods.push_back(read_method(e));
    TrajectoryList list(o.log.options());
    const std::vector<int> ids = list.ids(o.trajectories, "--trajectories");
    nlohmann::ordered_json j;
    j["protocol"] = kProtocol;
    j["methods"] = nlohmann::ordered_json::object();
    for (const auto& m : methods) j["methods"][m.name] = m.source;
    std::ostringstream md;
    md << "# Dead-reckoning drift [% of distance]\n\nThe DVL as each method corrects it, turned by "
          "the log's attitude and integrated, against the log's position (pos) and the integral "
          "of its reference velocity (vel): at the end, the largest over the run, and the median "
          "of the straight legs' ends.\n\n| trajectory | distance [m] | method | final pos | "
          "largest pos | legs pos | final vel | largest vel | legs vel |\n|---|---|---|---|---|---|"
          "---|---|---|\n";
    for (const int id : ids) {
      const Trajectory& t = list.get(id).trajectory;
      const bool has_position = !t.pos_llh.isZero();
      nlohmann::ordered_json e{
          {"trajectory", id}, {"source", t.source}, {"has_position", has_position}};
      for (const auto& m : methods) {
        const eval::DeadReckoning r = eval::dead_reckon(t, m.A, m.c);
        if (&m == &methods.front()) {  // the references are every method's: written once
          e["reference_position"] = track_json(r.reference_position_n);
          e["reference_velocity_integral"] = track_json(r.reference_velocity_integral_n);
        }
        auto median_leg = [](const eval::Drift& d) {
          std::vector<double> v;
          for (const auto& p : d.leg_ends) v.push_back(p.pct);
          if (v.empty()) return std::string("-");
          std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
          return pct(v[v.size() / 2]);
        };
        e["methods"][m.name] = {
            {"against_position", has_position ? drift_json(r.against_position) : nullptr},
            {"against_velocity_integral", drift_json(r.against_velocity_integral)},
            {"track", track_json(r.position_n)}};
        md << "| " << id << " | " << pct(r.against_velocity_integral.distance_m) << " | " << m.name
           << " | " << (has_position ? pct(r.against_position.final_pct) : "-") << " | "
           << (has_position ? pct(r.against_position.largest_pct) : "-") << " | "
           << (has_position ? median_leg(r.against_position) : "-") << " | "
           << pct(r.against_velocity_integral.final_pct) << " | "
           << pct(r.against_velocity_integral.largest_pct) << " | "
           << median_leg(r.against_velocity_integral) << " |\n";
      }

      j["trajectories"].push_back(e);
    }
    j["logs"] = list.logs_json();
    OutputSet outputs;
    outputs.add(std::filesystem::path(o.out) / "navigation.json",
                [&](std::ostream& f) { f << j.dump(1) << "\n"; });
    outputs.add(std::filesystem::path(o.out) / "navigation.md",
                [&](std::ostream& f) { f << md.str(); });
    outputs.commit();
    std::printf("%s", md.str().c_str());
    spdlog::info("wrote {}/navigation.json and navigation.md", o.out);
  });
}
