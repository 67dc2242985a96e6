// granular-scene-bench: makes the benchmark scene and times granular on it, so that
// tests/bench/side_by_side.py can run LAMMPS on the identical state.
//   granular-scene-bench pour --n N --box L --mu MU --out FILE.data [--seed S] [--threads T]
//       pours on a rough L x L base until settled (default criteria) and writes a LAMMPS
//       data file (type 1 mobile, type 2 frozen)
//   granular-scene-bench run FILE.data --box L --mu MU --steps K [--threads T] [--law hooke|hertz]
//   [--fused 0|1] [--hash]
//       reads the data file, runs K steps, prints one JSON line with particle_steps_per_s
//   granular-scene-bench simplifications FILE.data --box L --steps K [--threads T] [--repeat R]
//       the same state under each model simplification: Hertz or Hooke, with
//       friction and tangential damping, without the damping, without friction; one JSON line
//       per variant with the kernel that ran (Simulation::model) and the speed-up over the full
//       model (median of R alternating repeats)

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>

#include "granular/engine/LammpsIO.hpp"
#include "granular/engine/Simulation.hpp"

using namespace granular;

namespace {

engine::SceneSpec benchSpec(double box, double mu, int threads, const std::string& law) {
  engine::SceneSpec spec;
  spec.scene = schema::SceneKind::PeriodicRough;
  spec.lx = spec.ly = box;
  spec.mu = mu;
  spec.threads = threads;
  spec.law = law == "hertz" ? schema::ContactLaw::Hertz : schema::ContactLaw::Hooke;
  spec.gammaT = spec.law == schema::ContactLaw::Hooke ? 0.0 : spec.gammaN;
  return spec;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"granular-scene-bench: the benchmark scene, and granular's speed on it"};
  app.require_subcommand(1);
  std::int64_t n = 8000, steps = 10000;
  double box = 20.0, mu = 0.5, maxTime = 200.0;
  int threads = 1, fused = 1;
  bool wantHash = false;
  std::uint64_t seed = 1;
  std::string out, data, law = "hooke";
  auto* pour = app.add_subcommand("pour", "pour and settle the scene, write a LAMMPS data file");
  pour->add_option("--n", n, "mobile particles");
  pour->add_option("--box", box, "base side L [d]");
  pour->add_option("--mu", mu, "friction");
  pour->add_option("--seed", seed, "seed");
  pour->add_option("--threads", threads, "engine threads");
  pour->add_option("--max-time", maxTime, "time limit of the pour [tau]");
  pour->add_option("--out", out, "data file to write")->required();
  auto* run = app.add_subcommand("run", "time granular on a data file");
  run->add_option("data", data, "LAMMPS data file")->required();
  run->add_option("--box", box, "base side L [d]");
  run->add_option("--mu", mu, "friction");
  run->add_option("--steps", steps, "steps to time");
  run->add_option("--threads", threads, "engine threads");
  run->add_option("--law", law, "hooke | hertz");
  double skin = 0.15;
  run->add_option("--skin", skin, "Verlet skin [d]");
  double boxY = 0.0;
  run->add_option("--box-y", boxY, "base side in y [d], if not --box (a rectangular base)");
  run->add_option("--fused", fused, "1: fused steps (the default), 0: pass by pass");
  run->add_flag("--hash", wantHash, "print a hash of the final state (state_hash)");
  int repeat = 3;
  auto* simplify =
      app.add_subcommand("simplifications", "time each model simplification on a data file");
  simplify->add_option("data", data, "LAMMPS data file")->required();
  simplify->add_option("--box", box, "base side L [d]");
  simplify->add_option("--steps", steps, "steps to time per variant");
  simplify->add_option("--threads", threads, "engine threads");
  simplify->add_option("--repeat", repeat, "alternating repeats (the median is printed)");
  CLI11_PARSE(app, argc, argv);

  if (*simplify) {
    std::ifstream in(data);
    if (!in) {
      std::cerr << "granular-scene-bench: cannot read " << data << "\n";
      return 2;
    }
    const engine::LammpsState state = engine::readLammpsData(in);
    struct Variant {
      const char* law;
      double mu;
      bool tangentialDamping;
    };
    // the full model of each law first, then what each simplification drops
    const Variant variants[] = {{"hertz", 0.5, true}, {"hertz", 0.5, false}, {"hertz", 0.0, false},
                                {"hooke", 0.5, true}, {"hooke", 0.5, false}, {"hooke", 0.0, false}};
    std::vector<std::vector<double>> speeds(std::size(variants));
    std::vector<std::string> kernels(std::size(variants));
    for (int r = 0; r < repeat; ++r) {
      for (std::size_t v = 0; v < std::size(variants); ++v) {
        engine::SceneSpec spec = benchSpec(box, variants[v].mu, threads, variants[v].law);
        spec.gammaT = variants[v].tangentialDamping ? spec.gammaN : 0.0;
        engine::Simulation sim(spec, state.mobile, state.frozen);
        const engine::ModelDescription m = sim.model();
        kernels[v] = std::string(variants[v].law) + (m.friction ? "/friction" : "/frictionless") +
                     (m.tangentialDamping ? "/tangential-damping" : "");
        const auto t0 = std::chrono::steady_clock::now();
        sim.step(steps);
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        speeds[v].push_back(static_cast<double>(sim.mobileCount()) * static_cast<double>(steps) /
                            seconds);
      }
    }
    auto median = [](std::vector<double> x) {
      std::sort(x.begin(), x.end());
      return x[x.size() / 2];
    };
    for (std::size_t v = 0; v < std::size(variants); ++v) {
      const double full = median(speeds[v < 3 ? 0 : 3]);
      std::printf(
          "{\"kernel\":\"%s\",\"threads\":%d,\"steps\":%lld,\"particle_steps_per_s\":%.6g,"
          "\"speedup_over_full_model\":%.4f}\n",
          kernels[v].c_str(), threads, static_cast<long long>(steps), median(speeds[v]),
          median(speeds[v]) / full);
    }
    return 0;
  }

  if (*pour) {
    engine::SceneSpec spec = benchSpec(box, mu, threads, law);
    spec.n = n;
    spec.seed = seed;
    spec.settle.maxTime = maxTime;
    engine::Simulation sim = engine::Simulation::pour(spec);
    const engine::RunEnd end = sim.run();
    const schema::Packing packing = sim.packing();
    double top = 0.0;
    for (const auto& p : packing.particles) top = std::max(top, p.position[2]);
    std::ofstream file(out);
    engine::writeLammpsData(packing, file, 0.0, top + 10.0);
    std::printf("{\"steps\":%lld,\"end\":\"%s\",\"particle_steps_per_s\":%.6g,\"contacts\":%zu}\n",
                static_cast<long long>(sim.stepCount()), engine::runEndName(end),
                sim.metrics().particleStepsPerSecond, packing.contacts.size());
    return 0;
  }
  std::ifstream file(data);
  if (!file) {
    std::cerr << "granular-scene-bench: cannot read " << data << "\n";
    return 2;
  }
  const engine::LammpsState state = engine::readLammpsData(file);
  engine::SceneSpec spec = benchSpec(box, mu, threads, law);
  if (boxY > 0.0) spec.ly = boxY;
  spec.skin = skin;
  spec.fusedSteps = fused != 0;
  engine::Simulation sim(spec, state.mobile, state.frozen);
  const auto t0 = std::chrono::steady_clock::now();
  sim.step(steps);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // --hash: FNV-1a over the bits of every particle's position, velocity and spin (equal
  // hashes: the same final state to the last bit, to compare engine variants); off by default
  // (the packing it reads holds the contacts too, which would count in a memory measurement)
  std::uint64_t hash = 0;
  if (wantHash) {
    hash = 1469598103934665603ull;
    for (const schema::Particle& p : sim.packing().particles) {
      for (const auto* v : {&p.position, &p.velocity, &p.spin}) {
        for (const double x : *v) {
          std::uint64_t bits = 0;
          std::memcpy(&bits, &x, sizeof bits);
          for (int b = 0; b < 8; ++b) hash = (hash ^ ((bits >> (8 * b)) & 0xff)) * 1099511628211ull;
        }
      }
    }
  }
  std::printf(
      "{\"particles\":%zu,\"steps\":%lld,\"threads\":%d,\"wall_s\":%.6f,"
      "\"particle_steps_per_s\":%.6g,\"neighbour_builds\":%lld,\"fused_steps\":%lld,\"state_hash\":"
      "\"%016llx\"}\n",
      sim.mobileCount(), static_cast<long long>(steps), threads, seconds,
      static_cast<double>(sim.mobileCount()) * static_cast<double>(steps) / seconds,
      static_cast<long long>(sim.metrics().neighbourBuilds),
      static_cast<long long>(sim.metrics().fusedSteps), static_cast<unsigned long long>(hash));
  return 0;
}
