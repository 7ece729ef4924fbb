/// Log (log.hpp): finding the storage files of a path, merging their topics, and reading
/// velocity and /tf_static topics through them.
#include "dvlinit/logs/ros2/log.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <set>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/logs/ros2/mcap.hpp"
#include "log_internal.hpp"

namespace dvlinit::logs::ros2 {

namespace fs = std::filesystem;
using detail::Source;
using detail::SourceTopic;

namespace {

class McapSource : public Source {
 public:
  explicit McapSource(const fs::path& file) : r_(McapReader::open(file)) {
    warnings_ = r_.warnings();
    std::map<std::string, std::size_t> by_name;
    bool all_counted = true;
    for (const auto& [id, c] : r_.channels()) {
      auto [it, added] = by_name.emplace(c.topic, topics_.size());
      if (added) {
        SourceTopic t;
        t.name = c.topic;
        t.type = c.schema_name;
        t.encoding = c.message_encoding;
        if (!c.schema_encoding.empty()) {
          t.definition = c.schema_data;
          t.definition_encoding = c.schema_encoding;
        }
        topics_.push_back(std::move(t));
        channels_.emplace_back();
      }
      const SourceTopic& first = topics_[it->second];
      if (first.type != c.schema_name || first.encoding != c.message_encoding ||
          first.definition.value_or("") != (c.schema_encoding.empty() ? "" : c.schema_data))
        throw DataError(r_.file(), 0, 0,
                        "topic " + c.topic + " has channels of different types or definitions (" +
                            first.type + ", " + c.schema_name + "); expected one per topic");
      topics_[it->second].messages += c.messages;
      all_counted = all_counted && c.counted;
      channels_[it->second].push_back(id);
      topic_of_[id] = it->second;
    }
    if (!all_counted) count_messages();
  }

  const std::string& file() const override { return r_.file(); }
  const std::vector<SourceTopic>& topics() const override { return topics_; }
  const std::vector<std::string>& warnings() const override { return warnings_; }

  void read(const std::vector<std::size_t>& wanted,
            const detail::MessageVisit& visit) const override {
    std::vector<std::uint16_t> ids;
    for (const std::size_t t : wanted)
      ids.insert(ids.end(), channels_[t].begin(), channels_[t].end());
    if (ids.empty()) return;
    r_.read_messages(ids, [&](const McapMessage& m) {
      visit(topic_of_.at(m.channel_id), m.log_time_ns, m.data, m.size);
    });
  }

 private:
  /// A summary without Statistics: the messages are counted by reading them.
  void count_messages() {
    for (auto& t : topics_) t.messages = 0;
    r_.read_messages({}, [&](const McapMessage& m) {
      const auto it = topic_of_.find(m.channel_id);
      if (it != topic_of_.end()) ++topics_[it->second].messages;
    });
  }

  McapReader r_;
  std::vector<SourceTopic> topics_;
  std::vector<std::vector<std::uint16_t>> channels_;
  std::map<std::uint16_t, std::size_t> topic_of_;
  std::vector<std::string> warnings_;
};

bool starts_with(const fs::path& file, const char* magic, std::size_t n) {
  std::ifstream in(file, std::ios::binary);
  std::string head(n, '\0');
  in.read(head.data(), static_cast<std::streamsize>(n));
  return static_cast<std::size_t>(in.gcount()) == n && std::memcmp(head.data(), magic, n) == 0;
}

std::unique_ptr<Source> open_file(const fs::path& file, Storage& storage) {
  if (is_mcap(file)) {
    storage = Storage::mcap;
    return std::make_unique<McapSource>(file);
  }
  if (is_sqlite(file)) {
    storage = Storage::sqlite3;
    return detail::open_db3_source(file);
  }
  throw DataError(file.string(), 0, 0,
                  "expected a ROS 2 log: an MCAP file (magic \\x89MCAP0\\r\\n), a rosbag2 .db3 "
                  "file (\"SQLite format 3\") or a rosbag2 folder; found none of them");
}

/// The storage files of a rosbag2 folder: metadata.yaml's relative_file_paths, or (without it)
/// the folder's .mcap and .db3 files by name.
std::vector<fs::path> folder_files(const fs::path& dir, std::vector<std::string>& warnings) {
  const fs::path meta = dir / "metadata.yaml";
  std::vector<fs::path> files;
  if (!fs::exists(meta)) {
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file() &&
          (e.path().extension() == ".mcap" || e.path().extension() == ".db3"))
        files.push_back(e.path());
    std::sort(files.begin(), files.end());
    if (files.empty())
      throw DataError(dir.string(), 0, 0,
                      "expected a rosbag2 folder (metadata.yaml and .mcap or .db3 files), found "
                      "neither");
    warnings.push_back(dir.string() + ": no metadata.yaml; read the folder's " +
                       std::to_string(files.size()) + " storage files in name order");
    return files;
  }
  try {
    const YAML::Node info = YAML::LoadFile(meta.string())["rosbag2_bagfile_information"];
    if (!info || !info["relative_file_paths"] || !info["relative_file_paths"].IsSequence())
      throw DataError(meta.string(), 0, 0,
                      "expected rosbag2_bagfile_information with a list relative_file_paths");
    for (const auto& p : info["relative_file_paths"]) {
      fs::path f = dir / p.as<std::string>();
      // Early rosbag2 wrote the paths with the folder's own name in front.
      if (!fs::exists(f) && fs::exists(dir / fs::path(p.as<std::string>()).filename()))
        f = dir / fs::path(p.as<std::string>()).filename();
      if (!fs::exists(f))
        throw DataError(
            meta.string(), 0, 0,
            "relative_file_paths names " + p.as<std::string>() + ", which is not in the folder");
      files.push_back(f);
    }
  } catch (const YAML::Exception& e) {
    throw DataError(meta.string(), e.mark.line + 1, e.mark.column + 1,
                    std::string("expected rosbag2 metadata (YAML): ") + e.what());
  }
  if (files.empty())
    throw DataError(meta.string(), 0, 0, "relative_file_paths lists no storage file");
  return files;
}

}  // namespace

Log Log::open(const fs::path& path) {
  auto impl = std::make_shared<Impl>();
  impl->path = path;
  std::error_code ec;
  if (!fs::exists(path, ec))
    throw DataError(path.string(), 0, 0, "expected a ROS 2 log (file or folder), none exists");
  std::vector<fs::path> files{path};
  if (fs::is_directory(path)) files = folder_files(path, impl->warnings);
  std::set<Storage> kinds;
  for (const fs::path& f : files) {
    Storage s = Storage::mcap;
    impl->sources.push_back(open_file(f, s));
    kinds.insert(s);
    const auto& w = impl->sources.back()->warnings();
    impl->warnings.insert(impl->warnings.end(), w.begin(), w.end());
  }
  impl->storage = *kinds.begin();
  if (kinds.size() > 1)
    throw DataError(path.string(), 0, 0, "expected storage files of one kind, found MCAP and .db3");
  impl->merge_topics();
  return Log(impl);
}

const fs::path& Log::path() const { return impl_->path; }
Storage Log::storage() const { return impl_->storage; }

std::vector<fs::path> Log::files() const {
  std::vector<fs::path> out;
  for (const auto& s : impl_->sources) out.emplace_back(s->file());
  return out;
}

std::vector<TopicInfo> Log::topics() const {
  std::vector<TopicInfo> out;
  for (const auto& [name, t] : impl_->topics) out.push_back({name, t.type, t.messages});
  return out;
}

const std::vector<std::string>& Log::warnings() const { return impl_->warnings; }

std::vector<VelocitySample> Log::read_velocities(const std::string& topic) const {
  return std::move(read_velocities(std::vector<std::string>{topic})[topic]);
}

bool is_sqlite(const fs::path& file) { return starts_with(file, "SQLite format 3\0", 16); }

}  // namespace dvlinit::logs::ros2
