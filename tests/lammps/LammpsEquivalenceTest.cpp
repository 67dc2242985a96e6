// Physics equivalence with LAMMPS: from the identical state (a LAMMPS data file
// written by us), 1000 steps in LAMMPS (pair gran/{hooke,hertz}/history, fix nve/sphere,
// fix wall/gran, fix freeze) and in granular give the same contacts and forces.
// Skipped when no `lmp` is on PATH (CI installs LAMMPS: deploy/install-deps.sh).
//
// The parameter mapping is the LAMMPS backend's (lammps::lammpsModelCommands, documented in
// backends/lammps/include/granular/lammps/LammpsModel.hpp), so this test also checks the
// physics of every "engine": "lammps" job.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "granular/engine/LammpsIO.hpp"
#include "granular/engine/Simulation.hpp"
#include "granular/lammps/LammpsModel.hpp"

namespace granular::test {
namespace {

namespace fs = std::filesystem;
using engine::SceneSpec;
using engine::Simulation;

bool haveLammps() { return std::system("command -v lmp > /dev/null 2>&1") == 0; }

struct Case {
  schema::ContactLaw law;
  double mu;
  schema::SceneKind scene;
};

std::string caseName(const Case& c) {
  // gtest names: letters, digits and underscores only
  std::ostringstream s;
  s << (c.law == schema::ContactLaw::Hooke ? "hooke" : "hertz") << "_mu" << (c.mu > 0 ? "05" : "0")
    << "_" << (c.scene == schema::SceneKind::PeriodicRough ? "rough" : "flat");
  return s.str();
}

SceneSpec specOf(const Case& c) {
  SceneSpec spec;
  spec.scene = c.scene;
  spec.lx = spec.ly = 6.0;
  spec.n = 300;
  spec.law = c.law;
  spec.mu = c.mu;
  spec.gammaT = c.law == schema::ContactLaw::Hooke ? 0.0 : spec.gammaN;
  spec.seed = 11;
  spec.fill = 0.35;
  if (const char* g = std::getenv("GRANULAR_LAMMPS_GAMMA")) spec.gammaN = std::atof(g);
  return spec;
}

/// Steps of the comparison (GRANULAR_LAMMPS_STEPS overrides 1000, for diagnosis).
int comparisonSteps() {
  const char* v = std::getenv("GRANULAR_LAMMPS_STEPS");
  return v ? std::atoi(v) : 1000;
}

/// Time limit of the pour before the comparison starts [tau] (GRANULAR_LAMMPS_SETTLE overrides).
double settleTime() {
  const char* v = std::getenv("GRANULAR_LAMMPS_SETTLE");
  return v ? std::atof(v) : 40.0;
}

std::string lammpsInput(const SceneSpec& s, bool hasFrozen) {
  std::ostringstream in;
  in << "units lj\natom_style sphere\nboundary p p f\ncomm_modify vel yes\n"
     << "read_data state.data\n"
     << "group mobile type 1\n"
     << (hasFrozen ? "group frozen type 2\n" : "")
     // the physics mapping of the LAMMPS backend (backends/lammps): what this test checks
     << lammps::lammpsModelCommands(s, hasFrozen, false) << "dump atoms all custom "
     << comparisonSteps() << " atoms.dump id fx fy fz\n"
     << "dump_modify atoms format float %.17g sort id\n"
     << "run " << comparisonSteps()
     << "\n"
     // per-contact forces: after `run 0` re-communicates the ghost atoms' velocities (at the
     // end of a step LAMMPS ghosts still carry the half-step velocities) and re-evaluates
     // the pairs without advancing the springs, as granular's packing() does
     << "undump atoms\n"
     << "compute pl all pair/local force p1 p2 p3 p4\n"
     << "compute pr all property/local patom1 patom2\n"
     << "dump pairs all local 1 pairs.dump c_pr[1] c_pr[2] c_pl[1] c_pl[2] c_pl[3] c_pl[4]\n"
     << "dump_modify pairs format float %.17g\n"
     << "run 0\n";
  return in.str();
}

/// Reads the last frame's rows of a LAMMPS dump (after its ITEM: ATOMS/ENTRIES line).
std::vector<std::vector<double>> lastFrame(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::string line;
  bool body = false;
  while (std::getline(in, line)) {
    if (line.rfind("ITEM: TIMESTEP", 0) == 0) {
      rows.clear();
      body = false;
      continue;
    }
    if (line.rfind("ITEM: ATOMS", 0) == 0 || line.rfind("ITEM: ENTRIES", 0) == 0) {
      body = true;
      continue;
    }
    if (line.rfind("ITEM:", 0) == 0) {
      body = false;
      continue;
    }
    if (!body) continue;
    std::istringstream s(line);
    std::vector<double> row;
    double v;
    while (s >> v) row.push_back(v);
    rows.push_back(row);
  }
  return rows;
}

double norm(const schema::Vec3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

class LammpsEquivalence : public ::testing::TestWithParam<Case> {};

TEST_P(LammpsEquivalence, SameContactsAndForcesAfter1000Steps) {
  if (!haveLammps()) GTEST_SKIP() << "lmp not installed";
  const Case c = GetParam();
  const SceneSpec spec = specOf(c);
  const fs::path dir = fs::temp_directory_path() /
                       ("granular-lammps-" + caseName(c) + "-" + std::to_string(::getpid()));
  fs::create_directories(dir);

  // a pile that has come nearly to rest (mean KE < 1e-7 m g d, or 40 tau): a still-moving
  // pile amplifies the last-bit differences of summation order over 1000 steps
  SceneSpec pourSpec = spec;
  pourSpec.settle.keRatio = 1e-7;
  pourSpec.settle.maxTime = settleTime();
  Simulation pour = Simulation::pour(pourSpec);
  pour.run();
  const schema::Packing start = pour.packing();
  double top = 0.0;
  for (const auto& p : start.particles) top = std::max(top, p.position[2]);
  {
    std::ofstream data(dir / "state.data");
    data.precision(17);
    engine::writeLammpsData(start, data, 0.0, top + 20.0);
    std::ofstream input(dir / "in.lmp");
    input << lammpsInput(spec, pour.frozenCount() > 0);
  }
  const std::string cmd =
      "cd '" + dir.string() + "' && lmp -in in.lmp -log log.lammps -screen none";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "LAMMPS failed; see " << dir / "log.lammps";

  // granular from the same data file
  std::ifstream data(dir / "state.data");
  const engine::LammpsState state = engine::readLammpsData(data);
  ASSERT_EQ(state.mobile.size() + state.frozen.size(), start.particles.size());
  Simulation sim(spec, state.mobile, state.frozen);
  sim.step(comparisonSteps());
  const schema::Packing ours = sim.packing();

  std::map<std::pair<std::int64_t, std::int64_t>, const schema::Contact*> byPair;
  for (const auto& k : ours.contacts) {
    if (k.kind != schema::ContactKind::ParticleWall) byPair[{k.i, k.j}] = &k;
  }
  int compared = 0;
  double worstN = 0.0, worstT = 0.0;
  for (const auto& row : lastFrame(dir / "pairs.dump")) {
    ASSERT_GE(row.size(), 6u);
    const double fn = std::fabs(row[2]);
    if (fn == 0.0) continue;  // a neighbour that is not touching
    auto a = static_cast<std::int64_t>(row[0]) - 1, b = static_cast<std::int64_t>(row[1]) - 1;
    schema::Vec3 ft{row[3], row[4], row[5]};  // on atom a
    if (static_cast<std::size_t>(a) >= sim.mobileCount() ||
        (b < a && static_cast<std::size_t>(b) < sim.mobileCount())) {
      std::swap(a, b);
      ft = {-ft[0], -ft[1], -ft[2]};
    }
    const auto it = byPair.find({a, b});
    ASSERT_NE(it, byPair.end()) << "LAMMPS contact " << a << "-" << b << " is not ours";
    const schema::Contact& k = *it->second;
    const double relN = std::fabs(norm(k.normalForce) - fn) / fn;
    worstN = std::max(worstN, relN);
    EXPECT_LT(relN, 1e-6) << a << "-" << b;
    if (c.mu > 0.0) {
      const double scale = std::max(norm(ft), 1e-6 * fn);
      const schema::Vec3 d{k.tangentialForce[0] - ft[0], k.tangentialForce[1] - ft[1],
                           k.tangentialForce[2] - ft[2]};
      worstT = std::max(worstT, norm(d) / scale);
      EXPECT_LT(norm(d) / scale, 1e-6) << a << "-" << b;
    }
    ++compared;
  }
  // total force per particle covers the wall contacts and gravity
  double worstF = 0.0;
  for (const auto& row : lastFrame(dir / "atoms.dump")) {
    const auto id = static_cast<std::int64_t>(row[0]) - 1;
    if (static_cast<std::size_t>(id) >= sim.mobileCount()) continue;
    const engine::V3 f = sim.force(id);
    const double scale = std::max({std::fabs(row[3]), std::hypot(row[1], row[2], row[3]), 1.0});
    worstF = std::max(worstF, std::hypot(f.x - row[1], f.y - row[2], f.z - row[3]) / scale);
  }
  std::printf(
      "%s: %d pair contacts compared; worst relative |F_n| %.2e, F_t %.2e, total force %.2e\n",
      caseName(c).c_str(), compared, worstN, worstT, worstF);
  EXPECT_GT(compared, 50);
  EXPECT_LT(worstF, 1e-6);
  fs::remove_all(dir);
}

std::vector<Case> cases() {
  std::vector<Case> out;
  for (auto law : {schema::ContactLaw::Hooke, schema::ContactLaw::Hertz})
    for (double mu : {0.0, 0.5})
      for (auto scene : {schema::SceneKind::PeriodicFlat, schema::SceneKind::PeriodicRough})
        out.push_back(Case{law, mu, scene});
  return out;
}

INSTANTIATE_TEST_SUITE_P(Scenes, LammpsEquivalence, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<Case>& param) {
                           return caseName(param.param);
                         });

}  // namespace
}  // namespace granular::test
