#pragma once
/// One storage file of a log (an MCAP file or a .db3 file) as Log (log.cpp) sees it: its topics
/// with their types and definitions, and a pass over the messages of some of them.
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace dvlinit::logs::ros2::detail {

struct SourceTopic {
  std::string name, type;
  std::string encoding;                   ///< serialization ("cdr")
  std::optional<std::string> definition;  ///< ros2msg text, when the file carries one
  std::string definition_encoding;        ///< "ros2msg", "ros2idl", ...
  std::uint64_t messages = 0;
  bool counted = true;  ///< messages is known without reading them
};

/// (topic index in topics(), log time [ns], bytes, size).
using MessageVisit =
    std::function<void(std::size_t, std::uint64_t, const std::uint8_t*, std::size_t)>;

class Source {
 public:
  virtual ~Source() = default;
  virtual const std::string& file() const = 0;
  virtual const std::vector<SourceTopic>& topics() const = 0;
  /// Calls visit for each message of the topics (indexes into topics()).
  virtual void read(const std::vector<std::size_t>& topics, const MessageVisit& visit) const = 0;
  virtual const std::vector<std::string>& warnings() const = 0;
};

}  // namespace dvlinit::logs::ros2::detail

#include <filesystem>
#include <memory>

namespace dvlinit::logs::ros2::detail {

/// An MCAP file (mcap.hpp) as a Source.
std::unique_ptr<Source> open_mcap_source(const std::filesystem::path& file);
/// A rosbag2 SQLite file as a Source; DataError naming it when it is not one.
std::unique_ptr<Source> open_db3_source(const std::filesystem::path& file);

}  // namespace dvlinit::logs::ros2::detail
