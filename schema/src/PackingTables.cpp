#include "granular/schema/PackingTables.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "granular/schema/NumberText.hpp"

namespace granular::schema {

namespace {

template <std::size_t N>
std::string csvHeader(const std::array<const char*, N>& columns) {
  std::string h;
  for (std::size_t k = 0; k < N; ++k) {
    if (k > 0) h += ',';
    h += columns[k];
  }
  return h + '\n';
}

/// JSON number: shortest round-trip form; non-finite values as null.
void appendJsonNumber(std::string& out, double v) {
  if (std::isfinite(v)) {
    appendShortest(out, v);
  } else {
    out += "null";
  }
}

/// CSV number: shortest round-trip form; non-finite values as "nan"/"inf"/"-inf".
void appendCsvNumber(std::string& out, double v) {
  if (std::isnan(v)) {
    out += "nan";
  } else if (std::isinf(v)) {
    out += v > 0 ? "inf" : "-inf";
  } else {
    appendShortest(out, v);
  }
}

/// The numeric columns of a particle after its id, in column order (x ... radius).
std::array<double, 10> particleNumbers(const Particle& p) {
  return {p.position[0], p.position[1], p.position[2], p.velocity[0], p.velocity[1],
          p.velocity[2], p.spin[0],     p.spin[1],     p.spin[2],     p.radius};
}

/// The numeric columns of a contact after its kind, in column order (fnx ... nz).
std::array<double, 13> contactNumbers(const Contact& c) {
  return {c.normalForce[0],     c.normalForce[1],
          c.normalForce[2],     c.tangentialForce[0],
          c.tangentialForce[1], c.tangentialForce[2],
          c.point[0],           c.point[1],
          c.point[2],           c.overlap,
          c.normal[0],          c.normal[1],
          c.normal[2]};
}

constexpr std::size_t kReadBuffer = 1 << 20;

/// A CSV stream read line by line; fields addressed by header name.
class CsvReader {
 public:
  CsvReader(std::istream& in, const std::string& name) : m_in(in), m_name(name) {
    std::string header;
    if (!m_in || !std::getline(m_in, header)) throw std::runtime_error(name + " is empty");
    if (!header.empty() && header.back() == '\r') header.pop_back();
    split(header);
    for (std::size_t k = 0; k < m_fields.size(); ++k) m_columns[std::string(m_fields[k])] = k;
    m_line.reserve(256);
  }

  /// Index of a column, or -1.
  int column(const std::string& name) const {
    const auto it = m_columns.find(name);
    return it == m_columns.end() ? -1 : static_cast<int>(it->second);
  }

  /// Index of a column that must be present.
  int require(const char* name) const {
    const int c = column(name);
    if (c < 0) throw std::runtime_error(m_name + " has no column " + name);
    return c;
  }

  /// Reads the next record; false at the end.
  bool next() {
    while (std::getline(m_in, m_line)) {
      ++m_lineNumber;
      if (!m_line.empty() && m_line.back() == '\r') m_line.pop_back();
      if (m_line.empty()) continue;
      split(m_line);
      return true;
    }
    return false;
  }

  std::string_view field(int column) const {
    if (column < 0 || static_cast<std::size_t>(column) >= m_fields.size()) return {};
    return m_fields[static_cast<std::size_t>(column)];
  }

  double number(int column) const {
    const std::string_view f = field(column);
    double v = 0.0;
    const auto r = std::from_chars(f.data(), f.data() + f.size(), v);
    if (r.ec != std::errc() || r.ptr != f.data() + f.size()) fail(column);
    return v;
  }

  std::int64_t integer(int column) const {
    const std::string_view f = field(column);
    std::int64_t v = 0;
    const auto r = std::from_chars(f.data(), f.data() + f.size(), v);
    if (r.ec != std::errc() || r.ptr != f.data() + f.size()) fail(column);
    return v;
  }

  /// Throws naming the file and the line.
  [[noreturn]] void failLine(const std::string& what) const {
    throw std::runtime_error(m_name + ": line " + std::to_string(m_lineNumber + 1) + ": " + what);
  }

 private:
  void split(const std::string& line) {
    m_fields.clear();
    std::size_t start = 0;
    for (;;) {
      const auto comma = line.find(',', start);
      if (comma == std::string::npos) {
        m_fields.emplace_back(line.data() + start, line.size() - start);
        break;
      }
      m_fields.emplace_back(line.data() + start, comma - start);
      start = comma + 1;
    }
  }
  [[noreturn]] void fail(int column) const {
    failLine("bad value '" + std::string(field(column)) + "' in column " +
             std::to_string(column + 1));
  }

  std::istream& m_in;
  std::string m_name;
  std::string m_line;
  std::vector<std::string_view> m_fields;
  std::map<std::string, std::size_t> m_columns;
  std::size_t m_lineNumber = 0;
};

}  // namespace

std::string particleCsvHeader() { return csvHeader(kParticleColumns); }
std::string contactCsvHeader() { return csvHeader(kContactColumns); }

void appendParticleCsv(std::string& out, const Particle& p) {
  appendInteger(out, p.id);
  for (double v : particleNumbers(p)) {
    out += ',';
    appendCsvNumber(out, v);
  }
  out += p.frozen ? ",1\n" : ",0\n";
}

void appendContactCsv(std::string& out, const Contact& c) {
  appendInteger(out, c.i);
  out += ',';
  if (c.kind != ContactKind::ParticleWall) appendInteger(out, c.j);
  out += ',';
  out += contactKindName(c.kind);
  for (double v : contactNumbers(c)) {
    out += ',';
    appendCsvNumber(out, v);
  }
  out += ',';
  out += wallKindName(c.wall);
  out += '\n';
}

void appendParticleJson(std::string& out, const Particle& p) {
  out += "{\"id\":";
  appendInteger(out, p.id);
  const auto values = particleNumbers(p);
  for (std::size_t k = 0; k < values.size(); ++k) {
    out += ",\"";
    out += kParticleColumns[1 + k];
    out += "\":";
    appendJsonNumber(out, values[k]);
  }
  out += p.frozen ? ",\"frozen\":true}" : ",\"frozen\":false}";
}

void appendContactJson(std::string& out, const Contact& c) {
  out += "{\"i\":";
  appendInteger(out, c.i);
  out += ",\"j\":";
  if (c.kind != ContactKind::ParticleWall) {
    appendInteger(out, c.j);
  } else {
    out += "null";
  }
  out += ",\"kind\":\"";
  out += contactKindName(c.kind);
  out += '"';
  const auto values = contactNumbers(c);
  for (std::size_t k = 0; k < values.size(); ++k) {
    out += ",\"";
    out += kContactColumns[3 + k];
    out += "\":";
    appendJsonNumber(out, values[k]);
  }
  const char* wall = wallKindName(c.wall);
  out += ",\"wall\":";
  if (*wall != '\0') {
    out += '"';
    out += wall;
    out += '"';
  } else {
    out += "null";
  }
  out += '}';
}

void readParticlesCsv(std::istream& in, const std::string& name,
                      const std::function<void(const Particle&)>& row) {
  CsvReader csv(in, name);
  int col[kParticleColumns.size()];
  for (std::size_t k = 0; k < kParticleColumns.size(); ++k)
    col[k] = csv.require(kParticleColumns[k]);
  Particle p;
  while (csv.next()) {
    p.id = csv.integer(col[0]);
    for (int k = 0; k < 3; ++k) {
      p.position[k] = csv.number(col[1 + k]);
      p.velocity[k] = csv.number(col[4 + k]);
      p.spin[k] = csv.number(col[7 + k]);
    }
    p.radius = csv.number(col[10]);
    const std::string_view frozen = csv.field(col[11]);
    p.frozen = frozen == "1" || frozen == "true";
    row(p);
  }
}

void readContactsCsv(std::istream& in, const std::string& name,
                     const std::function<void(const Contact&)>& row) {
  CsvReader csv(in, name);
  // i ... overlap are required; nx, ny, nz, wall (the last four) may be missing
  constexpr std::size_t kRequired = 13;
  int col[kContactColumns.size()];
  for (std::size_t k = 0; k < kContactColumns.size(); ++k) {
    col[k] = k < kRequired ? csv.require(kContactColumns[k]) : csv.column(kContactColumns[k]);
  }
  Contact c;
  while (csv.next()) {
    c.i = csv.integer(col[0]);
    c.j = csv.field(col[1]).empty() ? -1 : csv.integer(col[1]);
    const std::string_view kind = csv.field(col[2]);
    if (kind == "pp") {
      c.kind = ContactKind::ParticleParticle;
    } else if (kind == "pf") {
      c.kind = ContactKind::ParticleFrozen;
    } else if (kind == "pw") {
      c.kind = ContactKind::ParticleWall;
    } else {
      csv.failLine("unknown kind '" + std::string(kind) + "'");
    }
    for (int a = 0; a < 3; ++a) {
      c.normalForce[a] = csv.number(col[3 + a]);
      c.tangentialForce[a] = csv.number(col[6 + a]);
      c.point[a] = csv.number(col[9 + a]);
      c.normal[a] = col[13 + a] >= 0 ? csv.number(col[13 + a]) : 0.0;
    }
    c.overlap = csv.number(col[12]);
    const std::string_view wall = csv.field(col[16]);
    c.wall = wall == "base"       ? WallKind::Base
             : wall == "cylinder" ? WallKind::Cylinder
                                  : WallKind::None;
    row(c);
  }
}

}  // namespace granular::schema
