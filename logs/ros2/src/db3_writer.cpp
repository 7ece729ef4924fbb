/// write_db3 (write.hpp): a rosbag2 folder assembled in a hidden temporary folder beside the
/// target (SQLite needs a real path and its journal), each file flushed to disk, then renamed
/// into place (an existing target is swapped out with renameat2(RENAME_EXCHANGE) and removed).
#include <fcntl.h>
#include <sqlite3.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "dvlinit/core/atomic_file.hpp"
#include "dvlinit/logs/ros2/write.hpp"

namespace dvlinit::logs::ros2 {

namespace fs = std::filesystem;

namespace {

const char* kTables =
    "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);"
    "CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, "
    "metadata TEXT NOT NULL);"
    "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, "
    "serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL, "
    "type_description_hash TEXT NOT NULL);"
    "CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, "
    "encoding TEXT NOT NULL, encoded_message_definition TEXT NOT NULL, "
    "type_description_hash TEXT NOT NULL);"
    "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, "
    "timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
    "CREATE INDEX timestamp_idx ON messages (timestamp ASC);"
    "CREATE TABLE dvlinit_metadata(name TEXT PRIMARY KEY, value TEXT NOT NULL);"
    "INSERT INTO schema VALUES (4, 'dvlinit');";

/// A temporary folder that removes itself unless released.
struct TempDir {
  fs::path path;
  bool keep = false;
  ~TempDir() {
    std::error_code ec;
    if (!keep) fs::remove_all(path, ec);
  }
};

class Sql {
 public:
  Sql(const fs::path& file, const fs::path& target) : target_(target) {
    if (sqlite3_open(file.c_str(), &db_) != SQLITE_OK) fail("cannot create the .db3 file");
  }
  ~Sql() { sqlite3_close(db_); }
  void exec(const std::string& sql) {
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, nullptr) != SQLITE_OK)
      fail("writing the .db3 file failed");
  }
  /// Runs one INSERT with text (T), integer (I) and blob (B) parameters.
  void insert(const char* sql, const std::vector<std::pair<char, const void*>>& args,
              const std::vector<std::size_t>& sizes = {}) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_, sql, -1, &s, nullptr) != SQLITE_OK) fail("writing the .db3 file");
    for (std::size_t i = 0; i < args.size(); ++i) {
      const int c = static_cast<int>(i + 1);
      const auto& [kind, p] = args[i];
      if (kind == 'T')
        sqlite3_bind_text(s, c, static_cast<const std::string*>(p)->c_str(), -1, SQLITE_TRANSIENT);
      if (kind == 'I') sqlite3_bind_int64(s, c, *static_cast<const std::int64_t*>(p));
      if (kind == 'B') sqlite3_bind_blob(s, c, p, static_cast<int>(sizes.at(i)), SQLITE_TRANSIENT);
    }
    const int rc = sqlite3_step(s);
    sqlite3_finalize(s);
    if (rc != SQLITE_DONE) fail("writing the .db3 file failed");
  }
  [[noreturn]] void fail(const std::string& what) {
    throw std::runtime_error(target_.string() + ": " + what +
                             " (SQLite: " + (db_ ? sqlite3_errmsg(db_) : "out of memory") + ")");
  }

 private:
  fs::path target_;
  sqlite3* db_ = nullptr;
};

void write_database(const fs::path& file, const fs::path& target, const TwistLog& log) {
  Sql db(file, target);
  db.exec(kTables);
  db.exec("BEGIN");
  const MessageType type = MessageType::twist_with_covariance_stamped;
  const std::string type_s = type_name(type), cdr = "cdr", empty, def = definition_text(type);
  const std::string ros2msg = "ros2msg", name = "dvlinit_estimate";
  db.insert("INSERT INTO topics VALUES (1, ?, ?, ?, ?, ?)",
            {{'T', &log.topic}, {'T', &type_s}, {'T', &cdr}, {'T', &empty}, {'T', &empty}});
  db.insert("INSERT INTO message_definitions VALUES (1, ?, ?, ?, ?)",
            {{'T', &type_s}, {'T', &ros2msg}, {'T', &def}, {'T', &empty}});
  for (const TwistOut& m : log.messages) {
    const std::vector<std::uint8_t> bytes = encode_twist_with_covariance(m);
    db.insert("INSERT INTO messages(topic_id, timestamp, data) VALUES (1, ?, ?)",
              {{'I', &m.stamp_ns}, {'B', bytes.data()}}, {0, bytes.size()});
  }
  db.insert("INSERT INTO dvlinit_metadata VALUES (?, ?)",
            {{'T', &name}, {'T', &log.estimate_json}});
  db.exec("COMMIT");
}

std::string metadata_yaml(const std::string& db_name, const TwistLog& log) {
  std::int64_t first = 0, last = 0;
  for (std::size_t i = 0; i < log.messages.size(); ++i) {
    const std::int64_t t = log.messages[i].stamp_ns;
    first = i == 0 ? t : std::min(first, t);
    last = i == 0 ? t : std::max(last, t);
  }
  const auto n = static_cast<std::int64_t>(log.messages.size());
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "rosbag2_bagfile_information" << YAML::Value
    << YAML::BeginMap;
  y << YAML::Key << "version" << YAML::Value << 5;
  y << YAML::Key << "storage_identifier" << YAML::Value << "sqlite3";
  y << YAML::Key << "duration" << YAML::Value << YAML::BeginMap << YAML::Key << "nanoseconds"
    << YAML::Value << last - first << YAML::EndMap;
  y << YAML::Key << "starting_time" << YAML::Value << YAML::BeginMap << YAML::Key
    << "nanoseconds_since_epoch" << YAML::Value << first << YAML::EndMap;
  y << YAML::Key << "message_count" << YAML::Value << n;
  y << YAML::Key << "topics_with_message_count" << YAML::Value << YAML::BeginSeq << YAML::BeginMap;
  y << YAML::Key << "topic_metadata" << YAML::Value << YAML::BeginMap;
  y << YAML::Key << "name" << YAML::Value << log.topic;
  y << YAML::Key << "type" << YAML::Value << type_name(MessageType::twist_with_covariance_stamped);
  y << YAML::Key << "serialization_format" << YAML::Value << "cdr";
  y << YAML::Key << "offered_qos_profiles" << YAML::Value << "" << YAML::EndMap;
  y << YAML::Key << "message_count" << YAML::Value << n << YAML::EndMap << YAML::EndSeq;
  y << YAML::Key << "compression_format" << YAML::Value << "";
  y << YAML::Key << "compression_mode" << YAML::Value << "";
  y << YAML::Key << "relative_file_paths" << YAML::Value << YAML::BeginSeq << db_name
    << YAML::EndSeq;
  y << YAML::Key << "files" << YAML::Value << YAML::BeginSeq << YAML::BeginMap;
  y << YAML::Key << "path" << YAML::Value << db_name;
  y << YAML::Key << "starting_time" << YAML::Value << YAML::BeginMap << YAML::Key
    << "nanoseconds_since_epoch" << YAML::Value << first << YAML::EndMap;
  y << YAML::Key << "duration" << YAML::Value << YAML::BeginMap << YAML::Key << "nanoseconds"
    << YAML::Value << last - first << YAML::EndMap;
  y << YAML::Key << "message_count" << YAML::Value << n << YAML::EndMap << YAML::EndSeq;
  y << YAML::EndMap << YAML::EndMap;
  return std::string(y.c_str()) + "\n";
}

void fsync_file(const fs::path& file, const fs::path& target) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0 || ::fsync(fd) != 0) {
    if (fd >= 0) ::close(fd);
    throw std::runtime_error(target.string() + ": flushing " + file.filename().string() +
                             " to disk failed (" + std::strerror(errno) + ")");
  }
  ::close(fd);
}

/// Puts the finished folder in place of target (swapping out an existing one).
void publish(const fs::path& tmp, const fs::path& target) {
  if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, target.c_str(), RENAME_NOREPLACE) == 0) return;
  if (errno == EEXIST &&
      ::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, target.c_str(), RENAME_EXCHANGE) == 0)
    return;  // tmp now holds the previous folder, removed by the caller's TempDir
  throw std::runtime_error(target.string() + ": renaming the finished rosbag2 folder into place " +
                           "failed (" + std::strerror(errno) + ")");
}

}  // namespace

void write_db3(const fs::path& folder, const TwistLog& log) {
  const fs::path target = folder.has_filename() ? folder : folder.parent_path();
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string name = target.filename().string();
  TempDir tmp{parent / ("." + name + ".tmp." + std::to_string(::getpid()))};
  std::error_code ec;
  fs::remove_all(tmp.path, ec);
  if (!fs::create_directory(tmp.path, ec))
    throw std::runtime_error(target.string() + ": cannot create the temporary folder " +
                             tmp.path.string() + " (" + ec.message() + ")");
  const std::string db_name = name + "_0.db3";
  write_database(tmp.path / db_name, target, log);
  write_text_atomic(tmp.path / "metadata.yaml", metadata_yaml(db_name, log));
  fsync_file(tmp.path / db_name, target);
  fsync_dir(tmp.path);
  publish(tmp.path, target);
  fsync_dir(parent);
}

}  // namespace dvlinit::logs::ros2
