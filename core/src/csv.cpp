#include "dvlinit/core/csv.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "dvlinit/core/errors.hpp"
#include "dvlinit/core/read_file.hpp"

namespace dvlinit {

namespace {

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return std::string(s.substr(b, e - b + 1));
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    out.push_back(line.substr(start, comma == std::string_view::npos ? comma : comma - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + v[i];
  return s;
}

/// The lines of a text, one at a time, numbered from 1, without their "\n" or "\r\n".
class Lines {
 public:
  explicit Lines(std::string_view text) : rest_(text) {}
  bool next() {
    if (rest_.empty()) return false;
    const auto nl = rest_.find('\n');
    line = rest_.substr(0, nl);
    rest_ = nl == std::string_view::npos ? std::string_view{} : rest_.substr(nl + 1);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    ++number;
    return true;
  }
  /// Whether every line after this one is blank.
  bool rest_blank() const { return rest_.find_first_not_of(" \t\r\n") == std::string_view::npos; }

  std::string_view line;
  long number = 0;

 private:
  std::string_view rest_;
};

std::vector<std::string> trimmed_fields(std::string_view line) {
  std::vector<std::string> out;
  for (auto f : split(line)) out.push_back(trim(f));
  return out;
}

/// A trimmed cell read as a double ("+" allowed, as from_chars does not).
enum class Cell { number, not_a_number, out_of_range };
Cell read_cell(const std::string& f, double& v) {
  const char* first = f.data();
  const char* last = f.data() + f.size();
  if (!f.empty() && *first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, last, v);
  if (ec == std::errc::result_out_of_range && ptr == last) return Cell::out_of_range;
  if (f.empty() || ec != std::errc() || ptr != last) return Cell::not_a_number;
  return Cell::number;
}

/// The number of text's last line when it holds something and has no final newline, else 0
/// (lines is the text's reader, past its last line).
long unterminated(std::string_view text, const Lines& lines) {
  const auto nl = text.rfind('\n');
  const std::string_view tail = nl == std::string_view::npos ? text : text.substr(nl + 1);
  return trim(tail).empty() ? 0 : lines.number;
}

std::string read_text(const std::filesystem::path& file) {
  if (auto text = read_whole_file(file)) return std::move(*text);
  throw DataError(file.string(), 0, 0,
                  std::filesystem::exists(file) ? "cannot open the file for reading"
                                                : "expected a file, none exists");
}

}  // namespace

DataError::DataError(std::string file, long line, long column, const std::string& what)
    : std::runtime_error(file + (line > 0 ? ":" + std::to_string(line) : "") +
                         (column > 0 ? ":" + std::to_string(column) : "") + ": " + what),
      file_(std::move(file)),
      line_(line),
      column_(column) {}

int CsvTable::find(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  return -1;
}

std::string CsvTable::end_warning() const {
  if (unterminated_line == 0) return {};
  return file + ":" + std::to_string(unterminated_line) +
         ": the last row has no final newline: if the file was cut off, that row may have been "
         "cut inside its last number, which still reads as a number; check it";
}

CsvTable parse_csv(const std::string& text, const std::string& file,
                   const std::vector<std::string>& expected_header) {
  CsvTable table;
  table.file = file;
  Lines lines(text);
  if (!lines.next())
    throw DataError(
        file, 1, 0,
        "header: expected a header line" +
            (expected_header.empty() ? std::string() : " '" + join(expected_header) + "'") +
            ", the file is empty");
  table.header = trimmed_fields(lines.line);
  if (!expected_header.empty() && table.header != expected_header)
    throw DataError(
        file, lines.number, 0,
        "header: expected '" + join(expected_header) + "', got '" + std::string(lines.line) + "'");
  if (table.header.empty() || (table.header.size() == 1 && table.header[0].empty()))
    throw DataError(file, lines.number, 0, "header: expected column names, got an empty line");
  table.columns.resize(table.header.size());
  while (lines.next()) {
    if (trim(lines.line).empty()) {
      if (lines.rest_blank()) break;  // trailing blank lines
      throw DataError(file, lines.number, 0, "expected a row of numbers, got an empty line");
    }
    const auto fields = split(lines.line);
    if (fields.size() != table.header.size())
      throw DataError(file, lines.number, 0,
                      "expected " + std::to_string(table.header.size()) + " columns, got " +
                          std::to_string(fields.size()));
    for (std::size_t c = 0; c < fields.size(); ++c) {
      const std::string f = trim(fields[c]);
      const auto bad = [&](const std::string& what, const std::string& note = "") {
        return DataError(file, lines.number, static_cast<long>(c + 1),
                         "column '" + table.header[c] + "': " + what + ", got '" + f + "'" + note);
      };
      double v = 0.0;
      const Cell cell = read_cell(f, v);
      if (cell == Cell::out_of_range)
        throw bad("expected a finite number", " (out of the range of a double)");
      if (cell == Cell::not_a_number) throw bad("expected a number");
      if (!std::isfinite(v)) throw bad("expected a finite number");
      table.columns[c].push_back(v);
    }
  }
  if (table.rows() > 0) table.unterminated_line = unterminated(text, lines);
  return table;
}

CsvTable parse_csv_columns(const std::string& text, const std::string& file,
                           const std::vector<std::string>& columns) {
  CsvTable table;
  table.file = file;
  Lines lines(text);
  if (!lines.next())
    throw DataError(file, 1, 0, "header: expected a header line, the file is empty");
  const std::vector<std::string> header = trimmed_fields(lines.line);
  std::vector<std::size_t> index;  // field index of each wanted column
  for (const auto& want : columns) {
    const auto it = std::find(header.begin(), header.end(), want);
    if (it == header.end())
      throw DataError(
          file, 1, 0,
          "header: expected a column '" + want + "', the file has '" + join(header) + "'");
    index.push_back(static_cast<std::size_t>(it - header.begin()));
  }
  table.header = columns;
  table.columns.resize(columns.size());
  while (lines.next()) {
    if (trim(lines.line).empty()) continue;  // blank lines carry no sample
    const auto fields = split(lines.line);
    if (fields.size() != header.size())
      throw DataError(file, lines.number, 0,
                      "expected " + std::to_string(header.size()) + " columns, got " +
                          std::to_string(fields.size()));
    for (std::size_t c = 0; c < index.size(); ++c) {
      const std::string f = trim(fields[index[c]]);
      double v = std::nan("");
      if (!f.empty() && (read_cell(f, v) != Cell::number || !std::isfinite(v)))
        throw DataError(file, lines.number, static_cast<long>(index[c] + 1),
                        "column '" + columns[c] +
                            "': expected a finite number or an empty cell, got '" + f + "'");
      table.columns[c].push_back(v);
    }
  }
  if (table.rows() > 0) table.unterminated_line = unterminated(text, lines);
  return table;
}

CsvTable read_csv_columns(const std::filesystem::path& file,
                          const std::vector<std::string>& columns) {
  return parse_csv_columns(read_text(file), file.string(), columns);
}

CsvTable read_csv(const std::filesystem::path& file,
                  const std::vector<std::string>& expected_header) {
  return parse_csv(read_text(file), file.string(), expected_header);
}

std::string format_double(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace dvlinit
