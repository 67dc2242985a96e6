#pragma once
/// The particle and contact tables of a packing, as the job directory (particles.csv,
/// contacts.csv) and the HTTP API (?format=csv|json) carry them: one column list per table,
/// the row writers (CSV and JSON, numbers in their shortest round-trip form) and the CSV reader.
///
///   particles: id,x,y,z,vx,vy,vz,wx,wy,wz,radius,frozen            (frozen 0/1; JSON bool)
///   contacts:  i,j,kind,fnx,fny,fnz,ftx,fty,ftz,cx,cy,cz,overlap,nx,ny,nz,wall
///              (j empty for wall contacts, JSON null; kind pp|pf|pw; wall ""|base|cylinder)
///
/// Non-finite numbers are written as nan/inf/-inf in CSV and as null in JSON.

#include <array>
#include <functional>
#include <istream>
#include <string>

#include "granular/schema/Packing.hpp"

namespace granular::schema {

/// The particle table's columns, in order.
inline constexpr std::array<const char*, 12> kParticleColumns = {
    "id", "x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz", "radius", "frozen"};

/// The contact table's columns, in order.
inline constexpr std::array<const char*, 17> kContactColumns = {
    "i",  "j",  "kind", "fnx",     "fny", "fnz", "ftx", "fty", "ftz",
    "cx", "cy", "cz",   "overlap", "nx",  "ny",  "nz",  "wall"};

/// The CSV header line of the particle table, newline included.
std::string particleCsvHeader();
/// The CSV header line of the contact table, newline included.
std::string contactCsvHeader();

/// Appends one particle as a CSV line (newline included).
void appendParticleCsv(std::string& out, const Particle& p);
/// Appends one contact as a CSV line (newline included).
void appendContactCsv(std::string& out, const Contact& c);
/// Appends one particle as a JSON object keyed by the column names.
void appendParticleJson(std::string& out, const Particle& p);
/// Appends one contact as a JSON object keyed by the column names.
void appendContactJson(std::string& out, const Contact& c);

/// Reads a particle table from CSV: the header names the columns (any order; every column of
/// kParticleColumns required), then one particle per line; `row` is called for each. Throws
/// std::runtime_error naming the file (`name`), the line and the column on a bad value.
void readParticlesCsv(std::istream& in, const std::string& name,
                      const std::function<void(const Particle&)>& row);

/// Reads a contact table from CSV like readParticlesCsv. nx, ny, nz and wall may be missing
/// (tables written before they existed): the normal is then zero and the wall none.
void readContactsCsv(std::istream& in, const std::string& name,
                     const std::function<void(const Contact&)>& row);

}  // namespace granular::schema
