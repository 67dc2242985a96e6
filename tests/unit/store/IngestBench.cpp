/// Ingest benchmark: a 128 000-particle packing with 400 000 contacts, written as
/// the worker writes it (result.json, particles.csv, contacts.csv) and ingested the way the
/// daemon does (CSV parse + one transaction). Prints the time and the bytes on disk per contact;
/// no timed assertion (speed is read from benchmarks, never asserted).

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "granular/schema/JobResultJson.hpp"
#include "granular/schema/Store.hpp"
#include "jobs/ResultIngestor.hpp"

namespace fs = std::filesystem;
using namespace granular;

namespace {

constexpr int kParticles = 128000;
constexpr int kContacts = 400000;

void writeTables(const fs::path& dir, bool withContacts) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  fs::create_directories(dir);
  {
    std::ofstream out(dir / "particles.csv");
    out.precision(17);
    out << "id,x,y,z,vx,vy,vz,wx,wy,wz,radius,frozen\n";
    for (int k = 0; k < kParticles; ++k) {
      out << k << ',' << 20 + 20 * u(rng) << ',' << 20 + 20 * u(rng) << ',' << 40 + 40 * u(rng);
      for (int c = 0; c < 6; ++c) out << ',' << 1e-6 * u(rng);
      out << ",0.5," << (k >= kParticles - 1000 ? 1 : 0) << '\n';
    }
  }
  {
    std::ofstream out(dir / "contacts.csv");
    out.precision(17);
    out << "i,j,kind,fnx,fny,fnz,ftx,fty,ftz,cx,cy,cz,overlap,nx,ny,nz,wall\n";
    for (int k = 0; withContacts && k < kContacts; ++k) {
      const bool wall = k % 50 == 0;
      out << k % kParticles << ',';
      if (!wall) out << (k * 7 + 1) % kParticles;
      out << (wall ? ",pw" : ",pp");
      for (int c = 0; c < 3; ++c) out << ',' << 10 * u(rng);
      for (int c = 0; c < 3; ++c) out << ',' << u(rng);
      for (int c = 0; c < 3; ++c) out << ',' << 20 + 20 * u(rng);
      out << ',' << 1e-4 * (1 + u(rng));
      for (int c = 0; c < 3; ++c) out << ',' << u(rng);
      out << (wall ? ",base\n" : ",\n");
    }
  }
  // a result as the worker writes it, with no statistics
  schema::JobResult result;
  result.succeeded = true;
  result.params = schema::JobSpec{}.resolved();
  result.packing.scalars.n = kParticles;
  result.run.engineVersion = "bench";
  std::ofstream(dir / "result.json") << schema::jobResultText(result);
}

std::uintmax_t ingestInto(const fs::path& root, const char* name, bool withContacts,
                          double& seconds) {
  const fs::path db = root / (std::string(name) + ".sqlite");
  const fs::path dir = root / name;
  writeTables(dir, withContacts);
  {
    schema::Store store(db.string());
    schema::StudyRecord study;
    study.id = "bench";
    study.name = "bench";
    study.spec = "{}";
    schema::NewJob job;
    job.id = "job";
    job.hash = "job-hash";
    job.params = "{}";
    job.analysis = "{}";
    job.engineVersion = "bench";
    job.sweep = "{}";
    store.insertStudy(study, {job});
    store.markRunning("job", "local", 1);
    const auto outcome = server::ingestJobDirectory(store, "job", dir);
    if (!outcome.ok) {
      std::fprintf(stderr, "ingest failed: %s\n", outcome.error.c_str());
      std::exit(1);
    }
    seconds = outcome.seconds;
    std::printf("%s: ingested %lld particles and %lld contacts in %.3f s\n", name,
                static_cast<long long>(outcome.particles), static_cast<long long>(outcome.contacts),
                outcome.seconds);
  }  // closing the last connection checkpoints the WAL into the database file
  return fs::file_size(db);
}

}  // namespace

int main() {
  const fs::path root =
      fs::temp_directory_path() / ("granular-ingest-" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root);
  double particlesOnly = 0.0;
  double full = 0.0;
  const auto sizeWithout = ingestInto(root, "particles-only", false, particlesOnly);
  const auto sizeWith = ingestInto(root, "full", true, full);
  const double perContact =
      static_cast<double>(sizeWith - sizeWithout) / static_cast<double>(kContacts);
  std::printf("INGEST: %d particles + %d contacts in %.3f s (%.0f contacts/s incl. CSV parsing)\n",
              kParticles, kContacts, full, kContacts / (full - particlesOnly));
  std::printf("DISK: database %.1f MB, %.1f bytes per contact (%.1f bytes per particle)\n",
              static_cast<double>(sizeWith) / 1e6, perContact,
              static_cast<double>(sizeWithout) / kParticles);
  fs::remove_all(root);
  return 0;
}
