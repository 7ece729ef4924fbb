#pragma once
/// ROS 2 logs as dvlinit reads them: an MCAP file, a rosbag2 SQLite file (.db3) or a rosbag2
/// folder (metadata.yaml with one or more .mcap or .db3 files), recognized by content (magic
/// bytes), not by extension.
///
/// Data flow: Log::open finds the storage files and lists their topics (name, type, message
/// count, the message definition the file carries, if any). read_velocities(topics) checks each
/// topic (present, of a supported type, carried definition equal in layout to the one this
/// library decodes (msgdef.hpp), CDR encoding), then reads the messages of all the topics in one
/// pass over the storage (mcap.hpp / db3.hpp), decodes each by its type (messages.hpp) and
/// returns them in recording order (log time), their header stamps as written: stamps that go
/// backwards or repeat are kept and counted in a warning, for the caller to judge. Where a file
/// carries no definition (a Humble .db3), the known layout of the type name is used and a
/// warning says so. Every failure is a DataError naming the file (and topic, message).
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "dvlinit/logs/ros2/messages.hpp"

namespace dvlinit::logs::ros2 {

enum class Storage { mcap, sqlite3 };

/// A topic of the log.
struct TopicInfo {
  std::string name, type;      ///< type as the log spells it ("pkg/msg/Type")
  std::uint64_t messages = 0;  ///< message count over every storage file
};

/// A log opened for reading. Copies share the opened files; one Log is not for use from several
/// threads at once (read_* calls add to its warnings).
class Log {
 public:
  /// Opens an MCAP file, a .db3 file or a rosbag2 folder; DataError naming the path otherwise.
  static Log open(const std::filesystem::path& path);

  const std::filesystem::path& path() const;
  Storage storage() const;
  /// The storage files read (one for a single file; a folder's in metadata.yaml order).
  std::vector<std::filesystem::path> files() const;
  /// Every topic, sorted by name.
  std::vector<TopicInfo> topics() const;
  /// The messages of one velocity topic (see read_velocities below).
  std::vector<VelocitySample> read_velocities(const std::string& topic) const;
  /// The messages of several velocity topics, read in one pass; DataError for a topic not in
  /// the log (naming it and listing the log's topics with their types), of a type that is not a
  /// velocity type (listing the supported ones), with a definition of another layout (naming the
  /// topic, the type and the first differing field), without messages, or a message that does
  /// not decode.
  std::map<std::string, std::vector<VelocitySample>> read_velocities(
      const std::vector<std::string>& topics) const;
  /// The transforms of /tf_static (the last one per parent/child pair); empty when the log has
  /// no /tf_static.
  std::vector<StaticTransform> read_static_transforms() const;
  /// Warnings so far (file cut off, no definition carried, stamps out of order), for the
  /// caller to log; read_* calls may add to them.
  const std::vector<std::string>& warnings() const;

  struct Impl;

 private:
  explicit Log(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<Impl> impl_;
};

/// True when the file starts with the MCAP magic `\x89MCAP0\r\n`.
bool is_mcap(const std::filesystem::path& file);
/// True when the file starts with "SQLite format 3\0".
bool is_sqlite(const std::filesystem::path& file);

}  // namespace dvlinit::logs::ros2
