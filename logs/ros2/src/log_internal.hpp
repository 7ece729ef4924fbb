#pragma once
/// Log's state (log.hpp): its storage files and their topics merged by name.
#include <map>
#include <memory>

#include "dvlinit/logs/ros2/log.hpp"
#include "source.hpp"

namespace dvlinit::logs::ros2 {

/// A topic over every storage file that has it.
struct MergedTopic {
  std::string type, encoding;
  std::optional<std::string> definition;  ///< the first file's that carries one
  std::string definition_encoding, definition_file;
  std::uint64_t messages = 0;
  std::vector<std::pair<std::size_t, std::size_t>> parts;  ///< (source, topic index there)
};

struct Log::Impl {
  std::filesystem::path path;
  Storage storage = Storage::mcap;
  std::vector<std::unique_ptr<detail::Source>> sources;
  std::map<std::string, MergedTopic> topics;
  std::vector<std::string> warnings;
  /// Fills topics from the sources; DataError when a topic's type differs between files.
  void merge_topics();
};

}  // namespace dvlinit::logs::ros2
