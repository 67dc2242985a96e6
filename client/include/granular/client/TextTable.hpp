#pragma once
/// Plain-text tables for `-o table`: left-aligned columns separated by two spaces.

#include <cstdio>
#include <string>
#include <vector>

namespace granular::client {

/// A table of text cells with a header row.
class TextTable {
 public:
  explicit TextTable(std::vector<std::string> header) : m_header(std::move(header)) {}

  /// Appends a row; missing cells are empty, extra ones are dropped.
  void addRow(std::vector<std::string> row);

  /// Number of data rows.
  std::size_t size() const { return m_rows.size(); }

  /// Writes the header and the rows, columns padded to their widest cell.
  void print(std::FILE* out) const;

 private:
  std::vector<std::string> m_header;
  std::vector<std::vector<std::string>> m_rows;
};

/// Display width of UTF-8 text (code points; good enough for our cells).
std::size_t displayWidth(const std::string& text);

}  // namespace granular::client
