// granular-settle-trace: pours a scene and prints, every --every steps, how far it is from
// rest, so that the settle criteria can be chosen from measurements rather than guessed:
//   granular-settle-trace --scene periodic-rough --n 20000 --box 20 --mu 0.5 --max-time 120
// One JSON line per interval: the kinetic energy per particle (all, and of the load-bearing
// particles), the potential energy per particle above the base, the rattler fraction, the
// fraction of load-bearing contacts made or broken since the last line, the displacement of
// the load-bearing particles since the last line (max, 99.9th percentile, rms), the mean and
// largest net force on them [m g], the kinetic energy per particle of the column's vertical
// quarter-wave mode and of everything else, and the criterion the engine itself would have
// applied.

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <unordered_set>
#include <vector>

#include "granular/engine/Simulation.hpp"

using namespace granular;

namespace {

struct Snapshot {
  std::vector<schema::Vec3> position;
  std::unordered_set<std::uint64_t> contacts;  ///< i * 2^32 + (j + 1) of load-bearing pairs
};

double wrap(double d, double l) { return l > 0.0 ? d - l * std::round(d / l) : d; }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"granular-settle-trace: how a pour comes to rest, interval by interval"};
  std::string scene = "periodic-rough", law = "hooke";
  std::int64_t n = 20000, every = 10000;
  double box = 20.0, mu = 0.5, fill = 0.3, maxTime = 120.0, diameter = 20.0;
  std::uint64_t seed = 1;
  int threads = 2;
  app.add_option("--scene", scene, "periodic-rough | periodic-flat | cylinder");
  app.add_option("--law", law, "hooke | hertz");
  app.add_option("--n", n, "mobile particles");
  app.add_option("--box", box, "base side L [d]");
  app.add_option("--diameter", diameter, "cylinder diameter [d]");
  app.add_option("--mu", mu, "friction");
  app.add_option("--fill", fill, "volume fraction of the dilute column");
  app.add_option("--seed", seed, "seed");
  app.add_option("--threads", threads, "engine threads");
  app.add_option("--every", every, "steps between lines");
  app.add_option("--max-time", maxTime, "stop after this time [tau]");
  CLI11_PARSE(app, argc, argv);

  schema::JobSpec job;
  if (!schema::parseSceneKind(scene, job.scene)) {
    std::fprintf(stderr, "granular-settle-trace: unknown scene %s\n", scene.c_str());
    return 2;
  }
  job.n = n;
  job.box = {box, box};
  job.diameter = diameter;
  job.law = law == "hertz" ? schema::ContactLaw::Hertz : schema::ContactLaw::Hooke;
  job.mu = mu;
  job.fill = fill;
  job.seed = seed;
  job.threads = threads;
  job.settle.maxTime = 1e7;  // the trace decides when to stop
  engine::SceneSpec spec = engine::sceneSpecFromJob(job.resolved());
  engine::Simulation sim = engine::Simulation::pour(spec);
  const std::size_t mobile = sim.mobileCount();
  const double lx = spec.scene == schema::SceneKind::Cylinder ? 0.0 : spec.lx;
  const double ly = spec.scene == schema::SceneKind::Cylinder ? 0.0 : spec.ly;

  Snapshot last;
  bool settledSeen = false;
  while (sim.time() < maxTime - 0.5 * spec.dt) {
    const engine::RunEnd end = sim.run({}, every);
    if (!settledSeen && engine::isSettled(end)) {
      settledSeen = true;
      std::printf("{\"engine_settled\":\"%s\",\"t\":%.3f}\n", engine::runEndName(end), sim.time());
    }
    if (end != engine::RunEnd::Running && end != engine::RunEnd::StepLimit) {
      sim.step(every);  // the engine's own criterion fired: keep tracing past it
    }
    const schema::Packing p = sim.packing();
    const double base =
        p.cell.scene == schema::SceneKind::PeriodicRough ? p.cell.roughBaseTop : p.cell.baseZ;
    std::vector<int> z(mobile, 0);
    for (const auto& c : p.contacts) {
      ++z[static_cast<std::size_t>(c.i)];
      if (c.kind == schema::ContactKind::ParticleParticle) ++z[static_cast<std::size_t>(c.j)];
    }
    std::vector<char> rattler(mobile, 0);
    for (bool changed = true; changed;) {  // fewer than 3 contacts, iterated
      changed = false;
      for (std::size_t i = 0; i < mobile; ++i) {
        if (!rattler[i] && z[i] < 3) rattler[i] = 1, changed = true;
      }
      if (!changed) break;
      std::fill(z.begin(), z.end(), 0);
      for (const auto& c : p.contacts) {
        const auto i = static_cast<std::size_t>(c.i);
        const bool pp = c.kind == schema::ContactKind::ParticleParticle;
        if (rattler[i] || (pp && rattler[static_cast<std::size_t>(c.j)])) continue;
        ++z[i];
        if (pp) ++z[static_cast<std::size_t>(c.j)];
      }
    }
    double keAll = 0.0, keLoad = 0.0, pe = 0.0, fSum = 0.0, fMax = 0.0;
    std::size_t load = 0;
    // The column's vertical quarter-wave mode (fixed at the base, free at the top): the
    // projection of v_z on sin(pi (z - base) / 2H), H the pile's height. A pile that rings in it
    // carries kinetic energy while its contacts stay put.
    double height = 0.0;
    for (std::size_t i = 0; i < mobile; ++i) {
      height = std::max(height, p.particles[i].position[2] - base);
    }
    double modeVs = 0.0, modeSs = 0.0;
    for (std::size_t i = 0; i < mobile; ++i) {
      const auto& q = p.particles[i];
      const double shape = std::sin(std::numbers::pi * (q.position[2] - base) /
                                    (2.0 * std::max(height, 1.0)));
      modeVs += q.mass * q.velocity[2] * shape;
      modeSs += q.mass * shape * shape;
      const double inertia = 0.4 * q.mass * q.radius * q.radius;
      double e = 0.0;
      for (int k = 0; k < 3; ++k) {
        e += 0.5 * q.mass * q.velocity[k] * q.velocity[k] + 0.5 * inertia * q.spin[k] * q.spin[k];
      }
      keAll += e;
      pe += q.mass * p.gravity * (q.position[2] - base);
      if (rattler[i]) continue;
      ++load;
      keLoad += e;
      const engine::V3 f = sim.force(static_cast<std::int64_t>(i));
      const double net = std::sqrt(f.x * f.x + f.y * f.y + f.z * f.z) / (q.mass * p.gravity);
      fSum += net;
      fMax = std::max(fMax, net);
    }
    Snapshot now;
    now.position.reserve(mobile);
    for (std::size_t i = 0; i < mobile; ++i) now.position.push_back(p.particles[i].position);
    for (const auto& c : p.contacts) {
      const auto i = static_cast<std::size_t>(c.i);
      const bool pp = c.kind == schema::ContactKind::ParticleParticle;
      if (rattler[i] || (pp && rattler[static_cast<std::size_t>(c.j)])) continue;
      const std::int64_t j = pp ? c.j : (c.kind == schema::ContactKind::ParticleWall ? -2 : c.j);
      now.contacts.insert((static_cast<std::uint64_t>(c.i) << 32) +
                          static_cast<std::uint64_t>(j + 2));
    }
    double changed = -1.0, dMax = -1.0, d999 = -1.0, dRms = -1.0;
    if (!last.position.empty()) {
      std::size_t diff = 0;
      for (const auto k : now.contacts) diff += last.contacts.count(k) ? 0 : 1;
      for (const auto k : last.contacts) diff += now.contacts.count(k) ? 0 : 1;
      changed = static_cast<double>(diff) /
                static_cast<double>(std::max<std::size_t>(1, now.contacts.size()));
      std::vector<double> d;
      d.reserve(load);
      double s2 = 0.0;
      for (std::size_t i = 0; i < mobile; ++i) {
        if (rattler[i]) continue;
        const double dx = wrap(now.position[i][0] - last.position[i][0], lx);
        const double dy = wrap(now.position[i][1] - last.position[i][1], ly);
        const double dz = now.position[i][2] - last.position[i][2];
        const double r2 = dx * dx + dy * dy + dz * dz;
        d.push_back(std::sqrt(r2));
        s2 += r2;
      }
      if (!d.empty()) {
        std::sort(d.begin(), d.end());
        dMax = d.back();
        d999 = d[static_cast<std::size_t>(0.999 * static_cast<double>(d.size() - 1))];
        dRms = std::sqrt(s2 / static_cast<double>(d.size()));
      }
    }
    const double nm = static_cast<double>(mobile);
    const double keMode = modeSs > 0.0 ? 0.5 * modeVs * modeVs / modeSs : 0.0;
    std::printf(
        "{\"t\":%.3f,\"step\":%lld,\"ke\":%.4g,\"ke_load\":%.4g,\"pe\":%.5g,\"ke_over_pe\":%.4g,"
        "\"rattlers\":%.4f,\"contacts\":%zu,\"z\":%.4f,\"changed\":%.4g,\"disp_max\":%.4g,"
        "\"disp_p999\":%.4g,\"disp_rms\":%.4g,\"fnet_mean\":%.4g,\"fnet_max\":%.4g,"
        "\"ke_mode\":%.4g,\"ke_rest\":%.4g}\n",
        sim.time(), static_cast<long long>(sim.stepCount()), keAll / nm,
        load ? keLoad / static_cast<double>(load) : 0.0, pe / nm, keAll / std::max(pe, 1e-300),
        1.0 - static_cast<double>(load) / nm, now.contacts.size(),
        load ? 2.0 * static_cast<double>(now.contacts.size()) / static_cast<double>(load) : 0.0,
        changed, dMax, d999, dRms, load ? fSum / static_cast<double>(load) : 0.0, fMax,
        keMode / nm, (keAll - keMode) / nm);
    std::fflush(stdout);
    last = std::move(now);
  }
  return 0;
}
