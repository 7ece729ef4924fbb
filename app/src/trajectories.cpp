#include "dvlinit/app/trajectories.hpp"

#include <cctype>
#include <filesystem>

#include "dvlinit/app/tool.hpp"
#include "dvlinit/core/errors.hpp"
#include "dvlinit/logs/akit.hpp"

namespace dvlinit {

bool TrajectoryList::is_id_entry(const std::string& item, const std::string& list,
                                 const std::string& what) {
  const auto dash = item.find('-');
  const std::string a = item.substr(0, dash),
                    b = dash == std::string::npos ? "0" : item.substr(dash + 1);
  auto digits = [](const std::string& s) {
    if (s.empty()) return false;
    for (const char c : s)
      if (!std::isdigit(static_cast<unsigned char>(c))) return false;
    return true;
  };
  if (digits(a) && digits(b)) return true;
  std::error_code ec;
  if (!std::filesystem::exists(item, ec))
    throw ConfigError(
        what + ": expected a list of trajectory ids such as 2,8,9,10 or 1-5, or logs, got '" +
        list + "': '" + item + "' is neither an id nor a file");
  return false;
}

TrajectoryList::TrajectoryList(logs::LogOptions options, double rate_hz)
    : options_(std::move(options)), rate_hz_(rate_hz) {}

namespace {

std::string canonical_text(const std::filesystem::path& p) {
  std::error_code ec;
  const auto c = std::filesystem::weakly_canonical(p, ec);
  return ec ? p.lexically_normal().string() : c.string();
}

}  // namespace

void TrajectoryList::add(int id, const std::string& spec, const std::string& place,
                         const std::string& what) {
  const auto [it, added] = places_.emplace(id, place);
  if (!added && it->second != place)
    throw ConfigError(what + ": two trajectories numbered " + std::to_string(id) + ": " +
                      it->second + " and " + place +
                      " (a trajectory keeps its number N of TrajectoryN; give one as a log file)");
  specs_.emplace(id, spec);
}

std::vector<int> TrajectoryList::ids(const std::string& list, const std::string& what) {
  std::vector<int> out;
  for (const std::string& item : split_list(list)) {
    if (is_id_entry(item, list, what)) {
      for (const int id : parse_id_list(item, what)) {
        if (id >= logs::kLogTrajectoryIdOffset)
          throw ConfigError(what + ": trajectory ids are below " +
                            std::to_string(logs::kLogTrajectoryIdOffset) +
                            " (the numbers of the logs), got " + std::to_string(id));
        if (options_.data_dir.empty())
          throw ConfigError(what + ": the trajectory id " + std::to_string(id) +
                            " needs --data DIR (the folder holding TrajectoryN)");
        add(id, std::to_string(id), canonical_text(logs::trajectory_dir(options_.data_dir, id)),
            what);
        uses_data_dir_ = true;
        out.push_back(id);
      }
      continue;
    }
    // A TrajectoryN folder keeps its number (the same trajectory as the id N of its data
    // folder, with the same noise); any other log is numbered after the offset.
    if (const int n = logs::trajectory_folder_id(item); n > 0 && n < logs::kLogTrajectoryIdOffset) {
      add(n, item, canonical_text(item), what);
      out.push_back(n);
      continue;
    }
    auto [it, added] = log_ids_.emplace(
        canonical_text(item), logs::kLogTrajectoryIdOffset + static_cast<int>(log_ids_.size()) + 1);
    if (added) add(it->second, item, it->first, what);
    out.push_back(it->second);
  }
  if (out.empty())
    throw ConfigError(what + ": expected trajectory ids of --data or logs, got '" + list + "'");
  return out;
}

int TrajectoryList::single_id(const std::string& entry, const std::string& what) {
  const std::vector<int> got = ids(entry, what);
  if (got.size() != 1)
    throw ConfigError(what + ": expected one trajectory (an id of --data or a log), got '" + entry +
                      "'");
  return got.front();
}

const logs::LogTrajectory& TrajectoryList::get(int id) {
  if (auto it = read_.find(id); it != read_.end()) return it->second;
  const auto spec = specs_.find(id);
  if (spec == specs_.end())
    throw std::logic_error("TrajectoryList::get: " + std::to_string(id) + " was never listed");
  return read_.emplace(id, logs::read_log_trajectory(spec->second, options_, id, rate_hz_))
      .first->second;
}

std::map<int, Trajectory> TrajectoryList::trajectories(const std::vector<int>& ids) {
  std::map<int, Trajectory> out;
  for (const int id : ids) out.try_emplace(id, get(id).trajectory);
  return out;
}

nlohmann::ordered_json TrajectoryList::logs_json() const {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const auto& [id, spec] : specs_)
    if (!TrajectoryList::is_plain_id(spec)) j[std::to_string(id)] = spec;
  return j;
}

}  // namespace dvlinit
