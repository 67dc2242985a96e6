// Checkpoint/restore of the whole state, so that a restored run continues bitwise
// identically: the neighbour list and its springs are saved too (a rebuild at another step
// would reorder the force sums).

#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <type_traits>

#include <fcntl.h>
#include <unistd.h>

#include "State.hpp"
#include "granular/schema/AtomicFile.hpp"

namespace granular::engine {
namespace {

constexpr char kMagic[8] = {'G', 'R', 'N', 'C', 'K', 'P', 'T', '2'};
constexpr std::uint32_t kVersion = 5;  // 3: the settle monitor's rattlers; 4: chunks of mobile
                                       // rows; 5: the energy criterion's run

class Writer {
 public:
  template <class T>
  void pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const char*>(&v);
    m_bytes.insert(m_bytes.end(), p, p + sizeof(T));
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    pod(static_cast<std::uint64_t>(v.size()));
    const auto* p = reinterpret_cast<const char*>(v.data());
    m_bytes.insert(m_bytes.end(), p, p + v.size() * sizeof(T));
  }
  void str(const std::string& s) {
    pod(static_cast<std::uint64_t>(s.size()));
    m_bytes.insert(m_bytes.end(), s.begin(), s.end());
  }
  const std::vector<char>& bytes() const { return m_bytes; }

 private:
  std::vector<char> m_bytes;
};

class Reader {
 public:
  explicit Reader(std::vector<char> bytes) : m_bytes(std::move(bytes)) {}
  template <class T>
  void pod(T& v) {
    need(sizeof(T));
    std::memcpy(&v, m_bytes.data() + m_at, sizeof(T));
    m_at += sizeof(T);
  }
  template <class T>
  void vec(std::vector<T>& v) {
    std::uint64_t n = 0;
    pod(n);
    if (n > (m_bytes.size() - m_at) / sizeof(T))
      throw std::runtime_error("checkpoint is truncated");
    v.resize(n);
    std::memcpy(v.data(), m_bytes.data() + m_at, n * sizeof(T));
    m_at += n * sizeof(T);
  }
  void str(std::string& s) {
    std::uint64_t n = 0;
    pod(n);
    need(n);
    s.assign(m_bytes.data() + m_at, n);
    m_at += n;
  }
  bool atEnd() const { return m_at == m_bytes.size(); }

 private:
  void need(std::size_t n) const {
    if (m_bytes.size() - m_at < n) throw std::runtime_error("checkpoint is truncated");
  }
  std::vector<char> m_bytes;
  std::size_t m_at = 0;
};

template <class IO, class S, class R>
void fields(IO& io, S& s, R& rngState) {
  io.pod(s.spec.scene);
  io.pod(s.spec.lx);
  io.pod(s.spec.ly);
  io.pod(s.spec.cylinderDiameter);
  io.pod(s.spec.periodicZ);
  io.pod(s.spec.lz);
  io.pod(s.spec.baseWall);
  io.pod(s.spec.law);
  io.pod(s.spec.mu);
  io.pod(s.spec.kn);
  io.pod(s.spec.kt);
  io.pod(s.spec.gammaN);
  io.pod(s.spec.gammaT);
  io.pod(s.spec.dt);
  io.pod(s.spec.gravity);
  io.pod(s.spec.n);
  io.pod(s.spec.seed);
  io.pod(s.spec.threads);
  io.pod(s.spec.fill);
  io.pod(s.spec.settle);
  io.pod(s.spec.skin);
  io.pod(s.spec.overlapBound);
  io.pod(s.spec.checkInterval);
  io.pod(s.spec.sortEvery);
  io.pod(s.nMobile);
  io.pod(s.nTotal);
  io.pod(s.roughBaseTop);
  io.pod(s.maxRadius);
  io.vec(s.pos);
  io.vec(s.vel);
  io.vec(s.spin);
  io.vec(s.force);
  io.vec(s.torque);
  io.vec(s.radius);
  io.vec(s.mass);
  io.vec(s.invMass);
  io.vec(s.invInertia);
  io.vec(s.tag);
  io.vec(s.index);
  io.vec(s.list.start);
  io.vec(s.list.j);
  io.vec(s.list.shift);
  io.vec(s.list.spring);
  io.vec(s.referencePos);
  io.vec(s.chunk);
  io.vec(s.baseSpring);
  io.vec(s.cylinderSpring);
  io.pod(s.step);
  io.pod(s.time);
  io.pod(s.builds);
  io.pod(rngState);
  io.pod(s.settle.keBelowSince);
  io.pod(s.settle.peBelowSince);
  io.pod(s.settle.snapshotStep);
  io.vec(s.settle.snapshot);
  io.pod(s.settle.snapshotContacts);
  io.pod(s.settle.snapshotHash);
  io.pod(s.settle.windowMaxKe);
  io.vec(s.settle.rattler);
  io.pod(s.energyBound);
  io.pod(s.maxOverlap);
  io.pod(s.maxOverlapI);
  io.pod(s.maxOverlapJ);
  io.pod(s.maxCoulombRatio);
  io.pod(s.lastStepMaxOverlap);
  io.pod(s.wallSeconds);
  io.pod(s.timedSteps);
}

}  // namespace

void Simulation::checkpoint(const std::string& path, const std::string& fingerprint) const {
  const State& s = *m_state;
  Writer w;
  for (char c : kMagic) w.pod(c);
  w.pod(kVersion);
  w.str(fingerprint);
  auto rngState = s.rng.state();
  fields(w, s, rngState);
  schema::writeFileAtomically(path, std::string_view(w.bytes().data(), w.bytes().size()));
}

Simulation Simulation::restore(const std::string& path, const std::string& fingerprint) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open checkpoint " + path);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Reader r(std::move(bytes));
  char magic[8];
  for (char& c : magic) r.pod(c);
  if (std::memcmp(magic, kMagic, sizeof kMagic) != 0) {
    throw std::runtime_error(path + " is not a granular checkpoint");
  }
  std::uint32_t version = 0;
  r.pod(version);
  if (version != kVersion) throw std::runtime_error(path + ": unsupported checkpoint version");
  std::string stored;
  r.str(stored);
  if (stored != fingerprint) throw std::runtime_error(path + " belongs to another job");
  auto state = std::make_unique<State>();
  std::array<std::uint64_t, 4> rngState{};
  fields(r, *state, rngState);
  if (!r.atEnd()) throw std::runtime_error(path + " has trailing bytes");
  state->rng.setState(rngState);
  state->setupGeometry();
  state->ensureThreadScratch();
  // a list from an older version may have frozen rows (and no row costs): built anew
  bool frozenRows = false;
  for (std::size_t i = state->nMobile; i < state->nTotal; ++i) {
    frozenRows = frozenRows || state->list.start[i] != state->list.start[i + 1];
  }
  if (frozenRows || state->chunk.size() != static_cast<std::size_t>(state->threadCount()) + 1) {
    state->buildNeighbours();
  } else {
    state->rebuildRowCosts();
    state->computeFusedSchedule();
  }
  state->end = RunEnd::Running;
  return Simulation(std::move(state));
}

}  // namespace granular::engine
