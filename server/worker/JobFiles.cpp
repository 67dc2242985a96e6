#include "JobFiles.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <boost/json.hpp>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "granular/schema/ConfigError.hpp"
#include "granular/schema/PackingTables.hpp"

namespace granular::server {
namespace json = boost::json;

analysis::AnalysisConfig analysisConfigFromJson(const json::value& value) {
  analysis::AnalysisConfig config;
  if (value.is_null()) return config;
  if (!value.is_object()) throw schema::ConfigError("analysis", "analysis must be an object");
  for (const auto& [key, v] : value.get_object()) {
    const std::string field = "analysis." + std::string(key);
    if (!v.is_number()) throw schema::ConfigError(field, field + " must be a number");
    const double d = v.to_number<double>();
    if (!std::isfinite(d)) throw schema::ConfigError(field, field + " must be finite");
    if (key == "fcut") {
      config.fcut = d;
    } else if (key == "slab_width") {
      config.slabWidth = d;
    } else if (key == "bulk_margin_base") {
      config.bulkMarginBase = d;
    } else if (key == "bulk_margin_top") {
      config.bulkMarginTop = d;
    } else if (key == "bulk_margin_wall") {
      config.bulkMarginWall = d;
    } else if (key == "force_bin_width") {
      config.forceBinWidth = d;
    } else if (key == "r_max") {
      config.rMax = d;
    } else if (key == "slice_thickness") {
      config.sliceThickness = d;
    } else {
      throw schema::ConfigError(field, "unknown field " + field);
    }
  }
  try {
    config.validate();
  } catch (const std::invalid_argument& e) {
    throw schema::ConfigError("analysis", e.what());
  }
  return config;
}

namespace {

class CsvWriter {
 public:
  explicit CsvWriter(const std::string& path) : m_path(path), m_tmp(path + ".tmp") {
    m_file = std::fopen(m_tmp.c_str(), "wb");
    if (!m_file) throw std::runtime_error("cannot write " + m_tmp);
    m_buffer.reserve(1 << 20);
  }
  ~CsvWriter() {
    if (m_file) {
      std::fclose(m_file);
      std::remove(m_tmp.c_str());
    }
  }
  void text(const std::string& s) { m_buffer += s; }
  /// The buffer to append one whole line to (newline included); then endLine().
  std::string& line() { return m_buffer; }
  void endLine() {
    if (m_buffer.size() > (1 << 20)) flush();
  }
  void commit() {
    flush();
    if (std::fflush(m_file) != 0 || ::fsync(fileno(m_file)) != 0) {
      throw std::runtime_error("cannot flush " + m_tmp);
    }
    std::fclose(m_file);
    m_file = nullptr;
    if (std::rename(m_tmp.c_str(), m_path.c_str()) != 0) {
      throw std::runtime_error("cannot rename " + m_tmp);
    }
  }

 private:
  void flush() {
    if (!m_buffer.empty() && std::fwrite(m_buffer.data(), 1, m_buffer.size(), m_file) != m_buffer.size()) {
      throw std::runtime_error("short write to " + m_tmp);
    }
    m_buffer.clear();
  }
  std::string m_path, m_tmp;
  std::FILE* m_file = nullptr;
  std::string m_buffer;
};

}  // namespace

void writeParticlesCsv(const schema::Packing& packing, const std::string& path) {
  CsvWriter w(path);
  w.text(schema::particleCsvHeader());
  for (const schema::Particle& p : packing.particles) {
    schema::appendParticleCsv(w.line(), p);
    w.endLine();
  }
  w.commit();
}

void writeContactsCsv(const schema::Packing& packing, const std::string& path) {
  CsvWriter w(path);
  w.text(schema::contactCsvHeader());
  for (const schema::Contact& c : packing.contacts) {
    schema::appendContactCsv(w.line(), c);
    w.endLine();
  }
  w.commit();
}

void writeFileAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot write " + tmp);
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n <= 0) {
      ::close(fd);
      throw std::runtime_error("short write to " + tmp);
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) throw std::runtime_error("cannot flush " + tmp);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw std::runtime_error("cannot rename " + tmp);
}

}  // namespace granular::server
