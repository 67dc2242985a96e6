#include "JobFiles.hpp"

#include "granular/schema/AtomicFile.hpp"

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
    if (key == "fit_method") {
      const auto method =
          v.is_string() ? analysis::fitMethodFromName(std::string(v.get_string())) : std::nullopt;
      if (!method)
        throw schema::ConfigError(
            field, field + " = " + json::serialize(v) + " must be \"poisson\" or \"chi2\"");
      config.fitMethod = *method;
      continue;
    }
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

/// A CSV table written through a 1 MiB buffer into an AtomicFile.
class CsvWriter {
 public:
  explicit CsvWriter(const std::string& path) : m_file(path) { m_buffer.reserve(1 << 20); }
  void text(const std::string& s) { m_buffer += s; }
  /// The buffer to append one whole line to (newline included); then endLine().
  std::string& line() { return m_buffer; }
  void endLine() {
    if (m_buffer.size() > (1 << 20)) flush();
  }
  void commit() {
    flush();
    m_file.commit();
  }

 private:
  void flush() {
    m_file.write(m_buffer);
    m_buffer.clear();
  }
  schema::AtomicFile m_file;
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
  schema::writeFileAtomically(path, text);
}

}  // namespace granular::server
