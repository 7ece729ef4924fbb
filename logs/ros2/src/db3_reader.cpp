/// rosbag2 SQLite files (.db3) as a Source (source.hpp): the tables `topics(id, name, type,
/// serialization_format, offered_qos_profiles)` and `messages(id, topic_id, timestamp, data)`
/// (timestamp: ns since the epoch; data: the CDR bytes), and, from Iron on, the table
/// `message_definitions(topic_type, encoding, encoded_message_definition, ...)` whose text is
/// the definition a topic's messages were written with. Opened read-only; every SQLite error is
/// a DataError naming the file.
#include <sqlite3.h>

#include <map>

#include "dvlinit/core/errors.hpp"
#include "source.hpp"

namespace dvlinit::logs::ros2::detail {

namespace {

class Db {
 public:
  explicit Db(const std::filesystem::path& file) : file_(file.string()) {
    if (sqlite3_open_v2(file_.c_str(), &db_, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX, nullptr) !=
        SQLITE_OK) {
      const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
      sqlite3_close(db_);  // the destructor does not run when the constructor throws
      throw DataError(file_, 0, 0, "cannot open the SQLite file (SQLite: " + why + ")");
    }
  }
  ~Db() { sqlite3_close(db_); }
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  [[noreturn]] void fail(const std::string& what) const {
    throw DataError(file_, 0, 0,
                    what + " (SQLite: " + (db_ ? sqlite3_errmsg(db_) : "out of memory") + ")");
  }
  sqlite3* get() const { return db_; }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
  sqlite3* db_ = nullptr;
};

/// A prepared statement; step() is true while there is a row.
class Stmt {
 public:
  Stmt(const Db& db, const std::string& sql) : db_(db) {
    if (sqlite3_prepare_v2(db.get(), sql.c_str(), -1, &s_, nullptr) != SQLITE_OK)
      db.fail("cannot query the rosbag2 tables (" + sql + ")");
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  bool step() {
    const int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) db_.fail("cannot read the rosbag2 tables");
    return false;
  }
  std::int64_t i64(int c) const { return sqlite3_column_int64(s_, c); }
  std::string text(int c) const {
    const auto* p = sqlite3_column_text(s_, c);
    return p ? std::string(reinterpret_cast<const char*>(p),
                           static_cast<std::size_t>(sqlite3_column_bytes(s_, c)))
             : std::string();
  }
  const std::uint8_t* blob(int c, std::size_t& n) const {
    const void* p = sqlite3_column_blob(s_, c);
    n = static_cast<std::size_t>(sqlite3_column_bytes(s_, c));
    return static_cast<const std::uint8_t*>(p);
  }

 private:
  const Db& db_;
  sqlite3_stmt* s_ = nullptr;
};

class Db3Source : public Source {
 public:
  explicit Db3Source(const std::filesystem::path& file) : db_(file) {
    std::map<std::string, bool> tables;
    {
      Stmt s(db_, "SELECT name FROM sqlite_master WHERE type = 'table'");
      while (s.step()) tables[s.text(0)] = true;
    }
    for (const char* t : {"topics", "messages"})
      if (!tables.count(t))
        throw DataError(
            db_.file(), 0, 0,
            std::string("expected a rosbag2 database with a table ") + t + ", found none");
    read_topics(tables.count("message_definitions") > 0);
  }

  const std::string& file() const override { return db_.file(); }
  const std::vector<SourceTopic>& topics() const override { return topics_; }
  const std::vector<std::string>& warnings() const override { return warnings_; }

  void read(const std::vector<std::size_t>& wanted, const MessageVisit& visit) const override {
    if (wanted.empty()) return;
    std::string ids;
    std::map<std::int64_t, std::size_t> index;
    for (const std::size_t i : wanted) {
      ids += (ids.empty() ? "" : ",") + std::to_string(ids_[i]);
      index[ids_[i]] = i;
    }
    Stmt s(db_, "SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN (" + ids +
                    ") ORDER BY timestamp, id");
    while (s.step()) {
      std::size_t n = 0;
      const std::uint8_t* p = s.blob(2, n);
      static const std::uint8_t none = 0;
      visit(index.at(s.i64(0)), static_cast<std::uint64_t>(s.i64(1)), p ? p : &none, n);
    }
  }

 private:
  void read_topics(bool have_definitions) {
    std::map<std::string, std::pair<std::string, std::string>> defs;  // type -> (encoding, text)
    if (have_definitions) {
      Stmt d(db_,
             "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions");
      while (d.step())
        if (!d.text(2).empty()) defs[d.text(0)] = {d.text(1), d.text(2)};
    }
    std::map<std::int64_t, std::uint64_t> counts;
    {
      Stmt c(db_, "SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id");
      while (c.step()) counts[c.i64(0)] = static_cast<std::uint64_t>(c.i64(1));
    }
    Stmt t(db_, "SELECT id, name, type, serialization_format FROM topics ORDER BY id");
    while (t.step()) {
      SourceTopic st;
      st.name = t.text(1);
      st.type = t.text(2);
      st.encoding = t.text(3);
      st.messages = counts.count(t.i64(0)) ? counts[t.i64(0)] : 0;
      const auto it = defs.find(st.type);
      if (it != defs.end()) {
        st.definition_encoding = it->second.first;
        st.definition = it->second.second;
      }
      ids_.push_back(t.i64(0));
      topics_.push_back(std::move(st));
    }
  }

  Db db_;
  std::vector<SourceTopic> topics_;
  std::vector<std::int64_t> ids_;
  std::vector<std::string> warnings_;
};

}  // namespace

std::unique_ptr<Source> open_db3_source(const std::filesystem::path& file) {
  return std::make_unique<Db3Source>(file);
}

}  // namespace dvlinit::logs::ros2::detail
