// LAMMPS interchange (engine/LammpsIO over schema/LammpsFormat): a data file read back gives the
// particles written, bit for bit; the dump frames declare the cell's box, the counts and the
// columns, and number the contact kinds for OVITO. (That LAMMPS itself reads the files is
// checked against lmp by tests/client/test_granctl.py, on the files the HTTP API serves.)
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "granular/engine/LammpsIO.hpp"
#include "granular/schema/LammpsFormat.hpp"

namespace {

using namespace granular;

/// Three mobile particles and two frozen ones in a periodic rough cell, with awkward doubles
/// (shortest round-trip text must carry every bit), and one contact of each kind.
schema::Packing smallPacking() {
  schema::Packing p;
  p.cell.scene = schema::SceneKind::PeriodicRough;
  p.cell.lx = 5.0;
  p.cell.ly = 4.25;
  p.cell.baseZ = 0.0;
  for (int k = 0; k < 5; ++k) {
    schema::Particle q;
    q.id = k;
    q.position = {0.1 + k * 0.7, 1.0 / 3.0 + k, k < 3 ? 1.5 + std::sqrt(2.0) * k : 0.5};
    q.velocity = {1e-17 * k, -0.25 + k, std::nextafter(0.1, 1.0)};
    q.spin = {-3.0 * k, 1.0 / 7.0, 6.02214076e23};
    q.radius = k < 3 ? 0.5 : 0.5 + 1.0 / 9.0;
    q.frozen = k >= 3;
    p.particles.push_back(q);
  }
  schema::Contact pp;
  pp.i = 0;
  pp.j = 1;
  pp.normalForce = {0.1, -0.2, 1.0 / 3.0};
  pp.overlap = 1.25e-3;
  schema::Contact pf = pp;
  pf.j = 3;
  pf.kind = schema::ContactKind::ParticleFrozen;
  schema::Contact base = pp;
  base.j = -1;
  base.kind = schema::ContactKind::ParticleWall;
  base.wall = schema::WallKind::Base;
  schema::Contact side = base;
  side.wall = schema::WallKind::Cylinder;
  p.contacts = {pp, pf, base, side};
  return p;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

TEST(LammpsIO, DataFileRoundTripsEveryBit) {
  const schema::Packing p = smallPacking();
  std::ostringstream out;
  engine::writeLammpsData(p, out, 0.0, 9.5);
  std::istringstream in(out.str());
  const engine::LammpsState s = engine::readLammpsData(in);
  ASSERT_EQ(s.mobile.size(), 3u);
  ASSERT_EQ(s.frozen.size(), 2u);
  EXPECT_EQ(s.xhi, 5.0);
  EXPECT_EQ(s.yhi, 4.25);
  EXPECT_EQ(s.zhi, 9.5);
  for (const auto& q : p.particles) {
    const engine::ParticleState& r = q.frozen ? s.frozen[q.id - 3] : s.mobile[q.id];
    EXPECT_EQ(r.position.x, q.position[0]);
    EXPECT_EQ(r.position.y, q.position[1]);
    EXPECT_EQ(r.position.z, q.position[2]);
    EXPECT_EQ(r.velocity.x, q.velocity[0]);
    EXPECT_EQ(r.velocity.z, q.velocity[2]);
    EXPECT_EQ(r.spin.x, q.spin[0]);
    EXPECT_EQ(r.spin.z, q.spin[2]);
    EXPECT_EQ(r.radius, q.radius);
    EXPECT_NEAR(r.mass, q.mass, 1e-15) << "density from mass and diameter, and back";
  }
}

TEST(LammpsIO, DumpFramesDeclareTheBoxCountsAndColumns) {
  const schema::Packing p = smallPacking();
  std::ostringstream atoms, contacts;
  engine::writeLammpsAtomsDump(p, 1234, atoms);
  engine::writeLammpsContactsDump(p, 1234, contacts);
  const double top = 1.5 + std::sqrt(2.0) * 2 + 0.5;  // the highest particle's top
  const auto a = lines(atoms.str());
  ASSERT_EQ(a.size(), 9u + 5u);
  EXPECT_EQ(a[1], "1234");
  EXPECT_EQ(a[2], "ITEM: NUMBER OF ATOMS");
  EXPECT_EQ(a[3], "5");
  EXPECT_EQ(a[4], "ITEM: BOX BOUNDS pp pp fm");
  EXPECT_EQ(a[5], "0 5");
  EXPECT_EQ(a[6], "0 4.25");
  EXPECT_EQ(std::stod(a[7].substr(2)), top);
  EXPECT_EQ(a[8], "ITEM: ATOMS id type x y z vx vy vz omegax omegay omegaz radius");
  EXPECT_EQ(a[9].substr(0, 4), "1 1 ");   // id + 1, type 1 mobile
  EXPECT_EQ(a[13].substr(0, 4), "5 2 ");  // type 2 frozen
  std::istringstream row(a[10]);
  double id, type, x, y, z;
  row >> id >> type >> x >> y >> z;
  EXPECT_EQ(y, p.particles[1].position[1]);
  EXPECT_EQ(z, p.particles[1].position[2]);

  const auto c = lines(contacts.str());
  ASSERT_EQ(c.size(), 9u + 4u);
  EXPECT_EQ(c[2], "ITEM: NUMBER OF ENTRIES");
  EXPECT_EQ(c[3], "4");
  EXPECT_EQ(c[8], "ITEM: ENTRIES i j kind fnx fny fnz ftx fty ftz cx cy cz overlap");
  // i j kind as numbers: 1 pp, 2 pf, 3 the base plane, 4 the cylinder (walls: j = 0)
  EXPECT_EQ(c[9].substr(0, 6), "1 2 1 ");
  EXPECT_EQ(c[10].substr(0, 6), "1 4 2 ");
  EXPECT_EQ(c[11].substr(0, 6), "1 0 3 ");
  EXPECT_EQ(c[12].substr(0, 6), "1 0 4 ");
  EXPECT_EQ(c[9].substr(c[9].rfind(' ') + 1), "0.00125");
}

TEST(LammpsIO, CylinderBoxIsItsSquareAndNotPeriodic) {
  schema::Cell cell;
  cell.scene = schema::SceneKind::Cylinder;
  cell.cylinderDiameter = 6.0;
  const schema::LammpsBox box = schema::lammpsBox(cell, 0.0, 7.0);
  EXPECT_FALSE(box.periodic);
  EXPECT_EQ(box.lo, (schema::Vec3{-3.0, -3.0, 0.0}));
  EXPECT_EQ(box.hi, (schema::Vec3{3.0, 3.0, 7.0}));
  std::string header;
  schema::appendLammpsDumpHeader(header, box, 0, false, 0);
  EXPECT_NE(header.find("ITEM: BOX BOUNDS fm fm fm\n-3 3\n-3 3\n0 7\n"), std::string::npos);
}

}  // namespace
