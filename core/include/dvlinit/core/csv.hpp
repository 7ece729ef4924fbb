#pragma once
/// A strict numeric CSV reader: one header line, then rows of finite numbers.
/// Every failure is a DataError naming the file, the line, the column and what
/// was expected, so that a log straight from a sea trial says what is wrong.
#include <filesystem>
#include <string>
#include <vector>

namespace dvlinit {

/// A numeric table, column-major: columns[c][r].
struct CsvTable {
  std::string file;                          ///< path it was read from
  std::vector<std::string> header;           ///< column names, trimmed
  std::vector<std::vector<double>> columns;  ///< one vector per column
  /// The line of the last row when it has no final newline, else 0. A file cut off inside the
  /// last number of its last row ("-0.02875936340" cut to "-0.0287593634") still parses, so
  /// this is the only trace such a cut leaves; the log readers warn of it (end_warning).
  long unterminated_line = 0;
  std::size_t rows() const { return columns.empty() ? 0 : columns.front().size(); }
  /// Index of a column by name, or -1.
  int find(const std::string& name) const;
  /// "FILE:LINE: the last row has no final newline: ..." when unterminated_line is set, else "".
  std::string end_warning() const;
};

/// Reads a CSV file. If expected_header is non-empty the header must match it
/// exactly (after trimming spaces); otherwise any header is taken.
CsvTable read_csv(const std::filesystem::path& file,
                  const std::vector<std::string>& expected_header = {});
/// Parses CSV text (file is used for messages only).
CsvTable parse_csv(const std::string& text, const std::string& file,
                   const std::vector<std::string>& expected_header = {});

/// The named columns of a CSV file whose other columns may hold anything (text, blanks): a log
/// exported by another tool (`rostopic echo -p`, a vendor's logger). Only `columns` are parsed,
/// as numbers; an empty cell is NaN (a sensor that did not report in that row). A missing column
/// is a DataError listing the header; a cell that is neither empty nor a number names its line
/// and column. Fields are split at commas (no quoting).
CsvTable read_csv_columns(const std::filesystem::path& file,
                          const std::vector<std::string>& columns);
CsvTable parse_csv_columns(const std::string& text, const std::string& file,
                           const std::vector<std::string>& columns);

/// Formats a double so that it reads back to the same bits (%.17g).
std::string format_double(double v);

}  // namespace dvlinit
