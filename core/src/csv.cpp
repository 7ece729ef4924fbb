#include "dvlinit/core/csv.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "dvlinit/core/errors.hpp"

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

CsvTable parse_csv(const std::string& text, const std::string& file,
                   const std::vector<std::string>& expected_header) {
  CsvTable table;
  table.file = file;
  std::string_view rest(text);
  long line_no = 0;
  bool have_header = false;
  while (!rest.empty()) {
    const auto nl = rest.find('\n');
    std::string_view line = rest.substr(0, nl);
    rest = nl == std::string_view::npos ? std::string_view{} : rest.substr(nl + 1);
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (!have_header) {
      for (auto f : split(line)) table.header.push_back(trim(f));
      if (!expected_header.empty() && table.header != expected_header)
        throw DataError(
            file, line_no, 0,
            "header: expected '" + join(expected_header) + "', got '" + std::string(line) + "'");
      if (table.header.empty() || (table.header.size() == 1 && table.header[0].empty()))
        throw DataError(file, line_no, 0, "header: expected column names, got an empty line");
      table.columns.resize(table.header.size());
      have_header = true;
      continue;
    }
    if (trim(line).empty()) {
      if (rest.find_first_not_of(" \t\r\n") == std::string_view::npos) break;  // trailing blank
      throw DataError(file, line_no, 0, "expected a row of numbers, got an empty line");
    }
    const auto fields = split(line);
    if (fields.size() != table.header.size())
      throw DataError(file, line_no, 0,
                      "expected " + std::to_string(table.header.size()) + " columns, got " +
                          std::to_string(fields.size()));
    for (std::size_t c = 0; c < fields.size(); ++c) {
      const std::string f = trim(fields[c]);
      double v = 0.0;
      const char* first = f.data();
      const char* last = f.data() + f.size();
      if (!f.empty() && *first == '+') ++first;
      const auto [ptr, ec] = std::from_chars(first, last, v);
      if (ec == std::errc::result_out_of_range && ptr == last)
        throw DataError(file, line_no, static_cast<long>(c + 1),
                        "column '" + table.header[c] + "': expected a finite number, got '" + f +
                            "' (out of the range of a double)");
      if (f.empty() || ec != std::errc() || ptr != last)
        throw DataError(file, line_no, static_cast<long>(c + 1),
                        "column '" + table.header[c] + "': expected a number, got '" + f + "'");
      if (!std::isfinite(v))
        throw DataError(
            file, line_no, static_cast<long>(c + 1),
            "column '" + table.header[c] + "': expected a finite number, got '" + f + "'");
      table.columns[c].push_back(v);
    }
  }
  if (!have_header)
    throw DataError(
        file, 1, 0,
        "header: expected a header line" +
            (expected_header.empty() ? std::string() : " '" + join(expected_header) + "'") +
            ", the file is empty");
  return table;
}

CsvTable parse_csv_columns(const std::string& text, const std::string& file,
                           const std::vector<std::string>& columns) {
  CsvTable table;
  table.file = file;
  std::string_view rest(text);
  long line_no = 0;
  std::vector<std::size_t> index;  // field index of each wanted column
  std::size_t fields_per_row = 0;
  while (!rest.empty()) {
    const auto nl = rest.find('\n');
    std::string_view line = rest.substr(0, nl);
    rest = nl == std::string_view::npos ? std::string_view{} : rest.substr(nl + 1);
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line_no == 1) {
      std::vector<std::string> header;
      for (auto f : split(line)) header.push_back(trim(f));
      fields_per_row = header.size();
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
      continue;
    }
    if (trim(line).empty()) continue;  // blank lines carry no sample
    const auto fields = split(line);
    if (fields.size() != fields_per_row)
      throw DataError(file, line_no, 0,
                      "expected " + std::to_string(fields_per_row) + " columns, got " +
                          std::to_string(fields.size()));
    for (std::size_t c = 0; c < index.size(); ++c) {
      const std::string f = trim(fields[index[c]]);
      double v = std::nan("");
      if (!f.empty()) {
        const char* first = f.data();
        const char* last = f.data() + f.size();
        if (*first == '+') ++first;
        const auto [ptr, ec] = std::from_chars(first, last, v);
        if (ec != std::errc() || ptr != last || !std::isfinite(v))
          throw DataError(file, line_no, static_cast<long>(index[c] + 1),
                          "column '" + columns[c] +
                              "': expected a finite number or an empty cell, got '" + f + "'");
      }
      table.columns[c].push_back(v);
    }
  }
  if (line_no == 0)
    throw DataError(file, 1, 0, "header: expected a header line, the file is empty");
  return table;
}

CsvTable read_csv_columns(const std::filesystem::path& file,
                          const std::vector<std::string>& columns) {
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw DataError(file.string(), 0, 0,
                    std::filesystem::exists(file) ? "cannot open the file for reading"
                                                  : "expected a file, none exists");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_csv_columns(ss.str(), file.string(), columns);
}

CsvTable read_csv(const std::filesystem::path& file,
                  const std::vector<std::string>& expected_header) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    const bool exists = std::filesystem::exists(file);
    throw DataError(file.string(), 0, 0,
                    exists ? "cannot open the file for reading" : "expected a file, none exists");
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_csv(ss.str(), file.string(), expected_header);
}

std::string format_double(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace dvlinit
