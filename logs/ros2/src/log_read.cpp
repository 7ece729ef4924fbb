/// Reading topics of a Log (log.hpp): the checks of a wanted topic (present, supported type, CDR,
/// carried definition of the same layout), one pass over the storage for every wanted topic,
/// then each topic's messages in recording order and the warnings about their stamps.
#include <algorithm>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/logs/ros2/cdr.hpp"
#include "dvlinit/logs/ros2/msgdef.hpp"
#include "log_internal.hpp"

namespace dvlinit::logs::ros2 {

using detail::Source;
using detail::SourceTopic;

namespace {

/// Adds a warning once (reading a topic twice does not repeat its warnings).
void add_warning(std::vector<std::string>& warnings, std::string w) {
  if (std::find(warnings.begin(), warnings.end(), w) == warnings.end())
    warnings.push_back(std::move(w));
}

std::string listing(const std::map<std::string, MergedTopic>& topics) {
  std::string s;
  for (const auto& [name, t] : topics) s += (s.empty() ? "" : ", ") + name + " (" + t.type + ")";
  return s.empty() ? std::string("no topics") : s;
}

/// The layout check of a carried definition (msgdef.hpp); a warning when there is none.
void check_definition(const Log::Impl& log, const std::string& name, const MergedTopic& t,
                      MessageType type, std::vector<std::string>& warnings) {
  const std::string file = log.path.string();
  if (!t.definition) {
    add_warning(warnings, file + ": topic " + name + " (" + t.type + "): the log carries no " +
                              "message definition; decoded with the known layout of " +
                              type_name(type));
    return;
  }
  if (t.definition_encoding != "ros2msg")
    throw DataError(t.definition_file, 0, 0,
                    "topic " + name + " (" + t.type + "): the definition is in '" +
                        t.definition_encoding + "', this reader checks ros2msg definitions only");
  MsgDefinition carried;
  try {
    carried = parse_msg_definition(t.type, *t.definition);
  } catch (const std::runtime_error& e) {
    throw DataError(t.definition_file, 0, 0, "topic " + name + ": " + e.what());
  }
  const MsgDefinition expected = parse_msg_definition(type_name(type), definition_text(type));
  const std::string diff = first_difference(expected, carried);
  if (!diff.empty())
    throw DataError(t.definition_file, 0, 0,
                    "topic " + name + " (" + t.type + "): the log's message definition is not " +
                        "the layout this reader decodes: " + diff);
}

/// The checked type of a wanted topic.
MessageType wanted_type(const Log::Impl& log, const std::string& name, bool velocity,
                        std::vector<std::string>& warnings) {
  const std::string file = log.path.string();
  const auto it = log.topics.find(name);
  if (it == log.topics.end())
    throw DataError(file, 0, 0,
                    "topic " + name + ": not in the log; the log has " + listing(log.topics));
  const MergedTopic& t = it->second;
  const auto type = message_type(t.type);
  if (!type || (velocity && *type == MessageType::tf_message) ||
      (!velocity && *type != MessageType::tf_message)) {
    std::string want = velocity ? "" : type_name(MessageType::tf_message);
    if (velocity)
      for (MessageType v : {MessageType::dvl, MessageType::twist_with_covariance_stamped,
                            MessageType::twist_stamped, MessageType::odometry})
        want += (want.empty() ? "" : ", ") + type_name(v);
    throw DataError(file, 0, 0,
                    "topic " + name + ": type '" + t.type +
                        "' is not supported here (supported: " + want + ")");
  }
  if (t.encoding != "cdr")
    throw DataError(file, 0, 0,
                    "topic " + name + ": messages encoded as '" + t.encoding + "', expected cdr");
  check_definition(log, name, t, *type, warnings);
  return *type;
}

struct Pending {
  std::string topic;
  MessageType type;
  std::vector<VelocitySample> samples;
  std::vector<std::vector<StaticTransform>> transforms;
};

/// One pass over every source for the wanted topics; decode errors name file, topic, message.
void read_pass(const Log::Impl& log, std::vector<Pending>& wanted) {
  for (std::size_t s = 0; s < log.sources.size(); ++s) {
    std::vector<std::size_t> indexes;
    std::map<std::size_t, Pending*> by_index;
    for (Pending& p : wanted)
      for (const auto& [source, index] : log.topics.at(p.topic).parts)
        if (source == s) indexes.push_back(index), by_index[index] = &p;
    const Source& src = *log.sources[s];
    // Room for the messages the file says it has, as far as its size makes that plausible.
    std::error_code ec;
    const std::uint64_t file_bytes = std::filesystem::file_size(src.file(), ec);
    for (Pending& p : wanted) {
      const std::uint64_t n =
          std::min<std::uint64_t>(log.topics.at(p.topic).messages, ec ? 0 : file_bytes / 8);
      if (p.type != MessageType::tf_message) p.samples.reserve(p.samples.size() + n);
    }
    src.read(indexes, [&](std::size_t index, std::uint64_t log_time, const std::uint8_t* data,
                          std::size_t size) {
      Pending& p = *by_index.at(index);
      try {
        if (p.type == MessageType::tf_message) {
          p.transforms.push_back(decode_tf_message(data, size));
        } else {
          p.samples.push_back(decode_velocity(p.type, data, size));
          p.samples.back().log_time_ns = log_time;
        }
      } catch (const CdrError& e) {
        const std::size_t n = p.samples.size() + p.transforms.size() + 1;
        throw DataError(src.file(), 0, 0,
                        "topic " + p.topic + " (" + type_name(p.type) + "), message " +
                            std::to_string(n) + " (log time " + std::to_string(log_time) +
                            " ns): " + e.what());
      }
    });
  }
}

/// Counts stamps that go backwards or repeat, as a warning.
void stamp_warnings(const std::string& file, const Pending& p, std::vector<std::string>& warnings) {
  std::size_t back = 0, same = 0;
  for (std::size_t i = 1; i < p.samples.size(); ++i) {
    back += p.samples[i].stamp_ns < p.samples[i - 1].stamp_ns;
    same += p.samples[i].stamp_ns == p.samples[i - 1].stamp_ns;
  }
  if (back > 0)
    add_warning(warnings,
                file + ": topic " + p.topic + ": " + std::to_string(back) +
                    " messages have a header stamp before the previous message's (kept in "
                    "recording order)");
  if (same > 0)
    add_warning(warnings, file + ": topic " + p.topic + ": " + std::to_string(same) +
                              " messages repeat the previous message's header stamp");
}

}  // namespace

void Log::Impl::merge_topics() {
  for (std::size_t s = 0; s < sources.size(); ++s) {
    const auto& list = sources[s]->topics();
    for (std::size_t i = 0; i < list.size(); ++i) {
      const SourceTopic& st = list[i];
      auto [it, added] = topics.emplace(st.name, MergedTopic{});
      MergedTopic& t = it->second;
      if (added) t.type = st.type, t.encoding = st.encoding;
      if (t.type != st.type)
        throw DataError(sources[s]->file(), 0, 0,
                        "topic " + st.name + " has type " + st.type + " here and " + t.type +
                            " in " + sources[0]->file());
      if (!t.definition && st.definition) {
        t.definition = st.definition;
        t.definition_encoding = st.definition_encoding;
        t.definition_file = sources[s]->file();
      }
      t.messages += st.messages;
      t.parts.emplace_back(s, i);
    }
  }
}

std::map<std::string, std::vector<VelocitySample>> Log::read_velocities(
    const std::vector<std::string>& topics) const {
  std::vector<Pending> wanted;
  for (const std::string& t : topics) {
    if (std::any_of(wanted.begin(), wanted.end(), [&](const Pending& p) { return p.topic == t; }))
      continue;
    wanted.push_back({t, wanted_type(*impl_, t, true, impl_->warnings), {}, {}});
  }
  read_pass(*impl_, wanted);
  std::map<std::string, std::vector<VelocitySample>> out;
  for (Pending& p : wanted) {
    if (p.samples.empty()) {
      // A file cut off may have lost them: the error says so (its warning would not be shown).
      std::string cut;
      for (const std::string& w : impl_->warnings)
        if (w.find(": cut off") != std::string::npos) cut += "; " + w;
      throw DataError(impl_->path.string(), 0, 0,
                      "topic " + p.topic + " (" + impl_->topics.at(p.topic).type +
                          "): expected messages, found none" + cut);
    }
    const auto by_log_time = [](const VelocitySample& a, const VelocitySample& b) {
      return a.log_time_ns < b.log_time_ns;
    };
    if (!std::is_sorted(p.samples.begin(), p.samples.end(), by_log_time))
      std::stable_sort(p.samples.begin(), p.samples.end(), by_log_time);
    stamp_warnings(impl_->path.string(), p, impl_->warnings);
    out[p.topic] = std::move(p.samples);
  }
  return out;
}

std::vector<StaticTransform> Log::read_static_transforms() const {
  const std::string topic = "/tf_static";
  if (!impl_->topics.count(topic)) return {};
  std::vector<Pending> wanted{{topic, wanted_type(*impl_, topic, false, impl_->warnings), {}, {}}};
  read_pass(*impl_, wanted);
  // The last transform per (parent, child), in the order of first appearance.
  std::vector<StaticTransform> out;
  for (const auto& message : wanted[0].transforms)
    for (const StaticTransform& tf : message) {
      auto it = std::find_if(out.begin(), out.end(), [&](const StaticTransform& o) {
        return o.parent == tf.parent && o.child == tf.child;
      });
      if (it == out.end())
        out.push_back(tf);
      else
        *it = tf;
    }
  return out;
}

}  // namespace dvlinit::logs::ros2
