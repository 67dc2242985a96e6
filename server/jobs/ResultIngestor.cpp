#include "ResultIngestor.hpp"

#include <boost/json.hpp>
#include <chrono>
#include <charconv>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

namespace granular::server {

namespace fs = std::filesystem;
namespace json = boost::json;
using schema::Contact;
using schema::ContactKind;
using schema::Particle;
using schema::WallKind;

namespace {

constexpr std::size_t kReadBuffer = 1 << 20;
constexpr std::size_t kMaxResultBytes = 64 << 20;

/// A CSV file read line by line; fields addressed by header name.
class CsvReader {
 public:
  explicit CsvReader(const fs::path& path) : m_in(path, std::ios::binary) {
    m_buffer.resize(kReadBuffer);
    m_in.rdbuf()->pubsetbuf(m_buffer.data(), static_cast<std::streamsize>(m_buffer.size()));
    std::string header;
    if (!m_in || !std::getline(m_in, header)) throw std::runtime_error(path.string() + " is empty");
    split(header);
    for (std::size_t k = 0; k < m_fields.size(); ++k) m_columns[std::string(m_fields[k])] = k;
  }

  /// Index of a column, or -1.
  int column(const std::string& name) const {
    const auto it = m_columns.find(name);
    return it == m_columns.end() ? -1 : static_cast<int>(it->second);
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
    throw std::runtime_error("line " + std::to_string(m_lineNumber + 1) + ": bad value '" +
                             std::string(field(column)) + "' in column " +
                             std::to_string(column + 1));
  }

  std::vector<char> m_buffer;
  std::ifstream m_in;
  std::string m_line;
  std::vector<std::string_view> m_fields;
  std::map<std::string, std::size_t> m_columns;
  std::size_t m_lineNumber = 0;
};

std::string readFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.filename().string());
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

int require(const CsvReader& csv, const char* name, const char* file) {
  const int c = csv.column(name);
  if (c < 0) throw std::runtime_error(std::string(file) + " has no column " + name);
  return c;
}

void ingestParticles(schema::ResultIngest& ingest, const fs::path& path, IngestOutcome& out) {
  CsvReader csv(path);
  const char* f = "particles.csv";
  const int id = require(csv, "id", f);
  const int pos[3] = {require(csv, "x", f), require(csv, "y", f), require(csv, "z", f)};
  const int vel[3] = {require(csv, "vx", f), require(csv, "vy", f), require(csv, "vz", f)};
  const int spin[3] = {require(csv, "wx", f), require(csv, "wy", f), require(csv, "wz", f)};
  const int radius = require(csv, "radius", f);
  const int frozen = require(csv, "frozen", f);
  Particle p;
  while (csv.next()) {
    p.id = csv.integer(id);
    for (int k = 0; k < 3; ++k) {
      p.position[k] = csv.number(pos[k]);
      p.velocity[k] = csv.number(vel[k]);
      p.spin[k] = csv.number(spin[k]);
    }
    p.radius = csv.number(radius);
    const std::string_view fr = csv.field(frozen);
    p.frozen = fr == "1" || fr == "true";
    ingest.addParticle(p);
    ++out.particles;
  }
}

void ingestContacts(schema::ResultIngest& ingest, const fs::path& path, IngestOutcome& out) {
  CsvReader csv(path);
  const char* f = "contacts.csv";
  const int i = require(csv, "i", f);
  const int j = require(csv, "j", f);
  const int kind = require(csv, "kind", f);
  const int fn[3] = {require(csv, "fnx", f), require(csv, "fny", f), require(csv, "fnz", f)};
  const int ft[3] = {require(csv, "ftx", f), require(csv, "fty", f), require(csv, "ftz", f)};
  const int cp[3] = {require(csv, "cx", f), require(csv, "cy", f), require(csv, "cz", f)};
  const int overlap = require(csv, "overlap", f);
  const int nrm[3] = {csv.column("nx"), csv.column("ny"), csv.column("nz")};
  const int wall = csv.column("wall");
  Contact c;
  while (csv.next()) {
    c.i = csv.integer(i);
    c.j = csv.field(j).empty() ? -1 : csv.integer(j);
    const std::string_view k = csv.field(kind);
    if (k == "pp") {
      c.kind = ContactKind::ParticleParticle;
    } else if (k == "pf") {
      c.kind = ContactKind::ParticleFrozen;
    } else if (k == "pw") {
      c.kind = ContactKind::ParticleWall;
    } else {
      throw std::runtime_error("contacts.csv: unknown kind '" + std::string(k) + "'");
    }
    const std::string_view w = csv.field(wall);
    c.wall = w == "base" ? WallKind::Base : w == "cylinder" ? WallKind::Cylinder : WallKind::None;
    for (int a = 0; a < 3; ++a) {
      c.normalForce[a] = csv.number(fn[a]);
      c.tangentialForce[a] = csv.number(ft[a]);
      c.point[a] = csv.number(cp[a]);
      c.normal[a] = nrm[a] >= 0 ? csv.number(nrm[a]) : 0.0;
    }
    c.overlap = csv.number(overlap);
    ingest.addContact(c);
    ++out.contacts;
  }
}

}  // namespace

IngestOutcome ingestJobDirectory(schema::Store& store, const std::string& jobId,
                                 const fs::path& dir) {
  IngestOutcome out;
  const auto start = std::chrono::steady_clock::now();
  try {
    const fs::path resultPath = dir / "result.json";
    if (fs::file_size(resultPath) > kMaxResultBytes) throw std::runtime_error("result.json too large");
    boost::system::error_code ec;
    json::value result = json::parse(readFile(resultPath), ec);
    if (ec || !result.is_object()) throw std::runtime_error("result.json is not a JSON object");
    const json::object& obj = result.get_object();
    const json::value* state = obj.if_contains("state");
    if (state == nullptr || !state->is_string()) throw std::runtime_error("result.json has no state");
    if (state->get_string() != "succeeded") {
      out.workerFailed = true;
      const json::value* error = obj.if_contains("error");
      out.error = error != nullptr ? json::serialize(*error)
                                   : json::serialize(json::object{
                                         {"code", "run_failed"},
                                         {"message", "the worker reported state " +
                                                         std::string(state->get_string())}});
      return out;
    }
    auto block = [&](const char* name) {
      const json::value* v = obj.if_contains(name);
      return v != nullptr ? json::serialize(*v) : std::string("{}");
    };
    auto ingest = store.beginIngest(jobId);
    if (fs::exists(dir / "particles.csv")) ingestParticles(*ingest, dir / "particles.csv", out);
    if (fs::exists(dir / "contacts.csv")) ingestContacts(*ingest, dir / "contacts.csv", out);
    if (const json::value* stats = obj.if_contains("statistics"); stats && stats->is_object()) {
      for (const auto& [name, value] : stats->get_object()) {
        ingest->addStatistic(std::string(name), json::serialize(value));
      }
    }
    if (fs::is_directory(dir / "plots")) {
      for (const auto& entry : fs::directory_iterator(dir / "plots")) {
        if (entry.path().extension() == ".svg") {
          ingest->addPlot(entry.path().stem().string(), readFile(entry.path()));
        }
      }
    }
    if (!ingest->commit("succeeded", block("params"), block("packing"), block("run"))) {
      out.stale = true;
      return out;
    }
    out.ok = true;
  } catch (const std::exception& e) {
    out.ok = false;
    out.error = e.what();
  }
  out.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace granular::server
