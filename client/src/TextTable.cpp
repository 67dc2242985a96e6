#include "granular/client/TextTable.hpp"

#include <algorithm>

namespace granular::client {

std::size_t displayWidth(const std::string& text) {
  std::size_t width = 0;
  for (const char ch : text) {
    if ((static_cast<unsigned char>(ch) & 0xC0) != 0x80) ++width;
  }
  return width;
}

void TextTable::addRow(std::vector<std::string> row) {
  row.resize(m_header.size());
  m_rows.push_back(std::move(row));
}

void TextTable::print(std::FILE* out) const {
  std::vector<std::size_t> widths(m_header.size(), 0);
  auto measure = [&widths](const std::vector<std::string>& row) {
    for (std::size_t k = 0; k < row.size(); ++k) {
      widths[k] = std::max(widths[k], displayWidth(row[k]));
    }
  };
  measure(m_header);
  for (const auto& row : m_rows) measure(row);
  auto printRow = [&](const std::vector<std::string>& row) {
    std::string line;
    for (std::size_t k = 0; k < row.size(); ++k) {
      line += row[k];
      if (k + 1 < row.size()) line.append(widths[k] - displayWidth(row[k]) + 2, ' ');
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    std::fprintf(out, "%s\n", line.c_str());
  };
  printRow(m_header);
  for (const auto& row : m_rows) printRow(row);
}

}  // namespace granular::client
