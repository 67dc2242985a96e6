#include "ResultIngestor.hpp"

#include <boost/json.hpp>
#include <chrono>
#include <fstream>
#include <sstream>
#include <vector>

#include "common/DiskSpace.hpp"
#include "granular/schema/JobResultJson.hpp"
#include "granular/schema/PackingTables.hpp"

namespace granular::server {

namespace fs = std::filesystem;
namespace json = boost::json;
using schema::Contact;
using schema::Particle;

namespace {

constexpr std::size_t kReadBuffer = 1 << 20;
constexpr std::size_t kMaxResultBytes = 64 << 20;

std::string readFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.filename().string());
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

/// Reads a table file of the job directory through schema's CSV reader.
template <class Reader, class Row>
void readTable(const fs::path& path, Reader read, const Row& row) {
  std::vector<char> buffer(kReadBuffer);
  std::ifstream in;
  in.rdbuf()->pubsetbuf(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  in.open(path, std::ios::binary);
  read(in, path.filename().string(), row);
}

void ingestParticles(schema::ResultIngest& ingest, const fs::path& path, IngestOutcome& out) {
  readTable(path, schema::readParticlesCsv, [&](const Particle& p) {
    ingest.addParticle(p);
    ++out.particles;
  });
}

void ingestContacts(schema::ResultIngest& ingest, const fs::path& path, IngestOutcome& out) {
  readTable(path, schema::readContactsCsv, [&](const Contact& c) {
    ingest.addContact(c);
    ++out.contacts;
  });
}

/// True for the result.json of a succeeded `granular-worker probe` run (run.probe is set):
/// statistics of the engine, not of a packing (a failed probe reads as any failed result).
bool isProbeResult(const json::value& text) {
  const json::object* o = text.if_object();
  if (o == nullptr) return false;
  const json::value* state = o->if_contains("state");
  const json::value* run = o->if_contains("run");
  return state != nullptr && state->is_string() && state->get_string() == "succeeded" &&
         run != nullptr && run->is_object() && run->get_object().contains("probe") &&
         o->contains("params") && o->contains("packing") && o->contains("statistics") &&
         o->at("statistics").is_object();
}

}  // namespace

IngestOutcome ingestJobDirectory(schema::Store& store, const std::string& jobId,
                                 const fs::path& dir) {
  IngestOutcome out;
  const auto start = std::chrono::steady_clock::now();
  try {
    const fs::path resultPath = dir / "result.json";
    if (fs::file_size(resultPath) > kMaxResultBytes)
      throw std::runtime_error("result.json too large");
    boost::system::error_code ec;
    const json::value text = json::parse(readFile(resultPath), ec);
    if (ec) throw std::runtime_error("result.json is not a JSON object");
    json::object blocks;
    if (isProbeResult(text)) {
      // a speed-accuracy probe's restitutions and stability map: stored as the worker wrote them
      blocks = text.get_object();
    } else {
      const schema::JobResult result = schema::jobResultFromJson(text);
      if (!result.succeeded) {
        out.workerFailed = true;
        out.error = json::serialize(schema::toJson(result).at("error"));
        return out;
      }
      blocks = schema::toJson(result);
    }
    auto ingest = store.beginIngest(jobId);
    if (fs::exists(dir / "particles.csv")) ingestParticles(*ingest, dir / "particles.csv", out);
    if (fs::exists(dir / "contacts.csv")) ingestContacts(*ingest, dir / "contacts.csv", out);
    for (const auto& [name, value] : blocks.at("statistics").get_object()) {
      ingest->addStatistic(std::string(name), json::serialize(value));
    }
    if (fs::is_directory(dir / "plots")) {
      for (const auto& entry : fs::directory_iterator(dir / "plots")) {
        if (entry.path().extension() == ".svg") {
          ingest->addPlot(entry.path().stem().string(), readFile(entry.path()));
        }
      }
    }
    const json::value* warnings = blocks.if_contains("warnings");
    if (!ingest->commit("succeeded", json::serialize(blocks.at("params")),
                        json::serialize(blocks.at("packing")), json::serialize(blocks.at("run")),
                        warnings != nullptr ? json::serialize(*warnings) : "[]")) {
      out.stale = true;
      return out;
    }
    out.ok = true;
  } catch (const schema::StoreError& e) {
    out.ok = false;
    out.storeFailed = true;
    out.diskFull = e.diskFull();
    out.error = e.what();
  } catch (const std::exception& e) {
    out.ok = false;
    out.diskFull = isDiskFull(e);
    out.error = e.what();
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace granular::server
