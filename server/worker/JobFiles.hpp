#pragma once
/// What a job reads and writes in its directory: the analysis options, the particle and
/// contact tables as CSV (their columns: schema/PackingTables.hpp), and atomic file replacement.

#include <boost/json/value.hpp>
#include <string>

#include "granular/analysis/AnalysisConfig.hpp"
#include "granular/schema/Packing.hpp"

namespace granular::server {

/// Parses a study's "analysis" block: fcut, slab_width, bulk_margin_base, bulk_margin_top,
/// bulk_margin_wall, force_bin_width, r_max, slice_thickness (numbers) and fit_method
/// ("poisson" or "chi2"). Unknown keys, wrong types and bad values throw schema::ConfigError
/// naming "analysis.<key>".
analysis::AnalysisConfig analysisConfigFromJson(const boost::json::value& value);

/// Writes the particle table (schema::kParticleColumns) to PATH atomically.
void writeParticlesCsv(const schema::Packing& packing, const std::string& path);

/// Writes the contact table (schema::kContactColumns) to PATH atomically. Numbers round-trip
/// exactly.
void writeContactsCsv(const schema::Packing& packing, const std::string& path);

/// Writes `text` to PATH.tmp, flushes it to disk and renames it over PATH.
void writeFileAtomically(const std::string& path, const std::string& text);

}  // namespace granular::server
