// analyse() end to end on a simple cubic lattice with every nearest-neighbour contact: packing
// scalars with exact answers, rattlers, the Coulomb fraction, selection and validation.

#include <gtest/gtest.h>

#include <cmath>

#include "SyntheticPackings.hpp"
#include "granular/analysis/Analysis.hpp"

namespace granular::analysis {
namespace {

constexpr int kSide = 10;
constexpr int kLayers = 24;

std::size_t latticeIndex(int i, int j, int k) {
  return static_cast<std::size_t>((k * kSide + j) * kSide + i);
}

/// 10 x 10 x 24 lattice, every nearest-neighbour bond (periodic in x, y), the base contacts;
/// F_n = depth + 1, F_t = 0.5 F_n on even bonds (at the Coulomb limit for mu = 0.5) and
/// 0.3 F_n on odd ones.
schema::Packing lattice() {
  schema::Packing p = testing::cubicLattice(kSide, kSide, kLayers);
  int bond = 0;
  auto add = [&](std::size_t a, std::size_t b) {
    const double depth = kLayers - p.particles[b].position[2];
    const double fn = depth + 1.0;
    testing::addPairContact(p, a, b, fn, (bond++ % 2 == 0 ? 0.5 : 0.3) * fn);
  };
  for (int k = 0; k < kLayers; ++k) {
    for (int j = 0; j < kSide; ++j) {
      for (int i = 0; i < kSide; ++i) {
        add(latticeIndex((i + 1) % kSide, j, k), latticeIndex(i, j, k));
        add(latticeIndex(i, (j + 1) % kSide, k), latticeIndex(i, j, k));
        if (k + 1 < kLayers) add(latticeIndex(i, j, k + 1), latticeIndex(i, j, k));
        if (k == 0) testing::addBaseContact(p, latticeIndex(i, j, k), kLayers);
      }
    }
  }
  return p;
}

TEST(Analyse, LatticeScalars) {
  const schema::Packing p = lattice();
  const schema::Statistics s = analyse(p);
  EXPECT_EQ(s.packing.n, std::size_t(kSide * kSide * kLayers));
  EXPECT_NEAR(s.packing.height, kLayers, 0.3);
  EXPECT_NEAR(s.packing.bulkZMin, 5.0, 1e-12);
  EXPECT_NEAR(s.packing.bulkZMax, s.packing.height - 5.0, 1e-12);
  EXPECT_NEAR(s.packing.phiBulk, M_PI / 6.0, 0.01);
  EXPECT_DOUBLE_EQ(s.packing.zMean, 6.0);
  EXPECT_DOUBLE_EQ(s.packing.zMeanNoRattlers, 6.0);
  EXPECT_DOUBLE_EQ(s.packing.rattlerFraction, 0.0);
  EXPECT_EQ(s.packing.wallContacts, std::size_t(kSide * kSide));
  EXPECT_EQ(s.packing.contacts, p.contacts.size());
  // half the contacts have |F_t| = mu |F_n|; base contacts have F_t = 0
  const double pp = static_cast<double>(p.contacts.size() - kSide * kSide);
  EXPECT_NEAR(s.packing.coulombFraction, std::ceil(pp / 2.0) / p.contacts.size(), 1e-12);
  ASSERT_TRUE(s.phiProfile);
  ASSERT_TRUE(s.pfnBase);
  EXPECT_EQ(s.pfnBase->samples, std::size_t(kSide * kSide));
  EXPECT_FALSE(s.pfnWall.has_value());  // no cylinder wall in a periodic cell
  ASSERT_TRUE(s.pfn && s.pft && s.pfnPartial && s.forceCorrelation && s.contactRdf &&
              s.contactAngles && s.networks);
  EXPECT_EQ(s.pfn->normalisation, "depth");
  // the bulk mean of f is 1 up to the slab rounding; the networks start at all bulk bonds
  EXPECT_NEAR(s.pfn->meanNormalised, 1.0, 0.05);
  EXPECT_DOUBLE_EQ(s.networks->contactsAbove.front(), 1.0);
}

TEST(Analyse, RattlersAreRemovedIteratively) {
  schema::Packing p = lattice();
  // threshold 4: particle P in the middle of the bulk keeps 3 of its 6 contacts: it rattles, its
  // three remaining partners lose it, the three others lost it already
  const std::size_t target = latticeIndex(5, 5, 12);
  const auto id = static_cast<std::int64_t>(target);
  int removed = 0;
  std::erase_if(p.contacts, [&](const schema::Contact& c) {
    if ((c.i == id || c.j == id) && removed < 3) {
      ++removed;
      return true;
    }
    return false;
  });
  AnalysisConfig config;
  config.rattlerMinContacts = 4;
  const schema::Statistics s = analyse(p, config);
  const double bulk = static_cast<double>(s.packing.bulkParticles);
  EXPECT_DOUBLE_EQ(s.packing.zMean, 6.0 - 6.0 / bulk);
  EXPECT_DOUBLE_EQ(s.packing.zMeanNoRattlers, 6.0 - 6.0 / (bulk - 1.0));
  EXPECT_DOUBLE_EQ(s.packing.rattlerFraction, 1.0 / bulk);
}

TEST(Analyse, RattlerCascade) {
  schema::Packing p = lattice();
  // B keeps 3 contacts (rattler), A keeps 4 of which one to B: A rattles once B is gone
  const auto a = static_cast<std::int64_t>(latticeIndex(5, 5, 12));
  const auto b = static_cast<std::int64_t>(latticeIndex(6, 5, 12));
  auto touches = [](const schema::Contact& c, std::int64_t q) { return c.i == q || c.j == q; };
  int removedA = 0, removedB = 0;
  std::erase_if(p.contacts, [&](const schema::Contact& c) {
    if (touches(c, a) && touches(c, b)) return false;
    if (touches(c, a) && removedA < 2) return ++removedA > 0;
    if (touches(c, b) && removedB < 3) return ++removedB > 0;
    return false;
  });
  AnalysisConfig config;
  config.rattlerMinContacts = 4;
  const schema::Statistics s = analyse(p, config);
  EXPECT_DOUBLE_EQ(s.packing.rattlerFraction, 2.0 / s.packing.bulkParticles);
  // with the default threshold of 3, B (3 contacts) holds: no rattler at all
  EXPECT_DOUBLE_EQ(analyse(p).packing.rattlerFraction, 0.0);
  // one pass: only B rattles; A keeps 3 counted contacts
  AnalysisConfig onePass = config;
  onePass.rattlerIterate = false;
  const schema::Statistics o = analyse(p, onePass);
  EXPECT_DOUBLE_EQ(o.packing.rattlerFraction, 1.0 / o.packing.bulkParticles);
}

TEST(Analyse, OnlyTheSelectedStatisticsAreComputed) {
  AnalysisConfig config;
  config.compute = StatisticsSelection::fromNames({"pft", "phi_profile"});
  AnalysisTimings timings;
  const schema::Statistics s = analyse(lattice(), config, &timings);
  EXPECT_TRUE(s.pft && s.phiProfile);
  EXPECT_FALSE(s.pfn || s.pfnPartial || s.pfnBase || s.pfnWall || s.forceCorrelation ||
               s.contactRdf || s.contactAngles || s.networks);
  ASSERT_EQ(timings.seconds.size(), 3u);
  EXPECT_EQ(timings.seconds.back().first, "pft");
  EXPECT_THROW(StatisticsSelection::fromNames({"pfn", "nonsense"}), std::invalid_argument);
}

TEST(Analyse, ConfigValidationNamesTheParameter) {
  AnalysisConfig config;
  config.rMax = -1.0;
  try {
    config.validate();
    FAIL() << "rMax = -1 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rMax = -1"), std::string::npos) << e.what();
  }
  config = AnalysisConfig{};
  config.angleBinWidthDeg = 7.0;
  EXPECT_THROW(config.validate(), std::invalid_argument);
  config = AnalysisConfig{};
  config.fitMax = 0.0;
  EXPECT_THROW(config.validate(), std::invalid_argument);
  EXPECT_NO_THROW(AnalysisConfig{}.validate());
}

TEST(Analyse, RejectsInconsistentPackings) {
  schema::Packing p = lattice();
  p.contacts.front().j = 999999;
  EXPECT_THROW(analyse(p), std::invalid_argument);
  schema::Packing q = lattice();
  q.cell.lx = 0.0;
  EXPECT_THROW(analyse(q), std::invalid_argument);
  // rMax beyond half of the 10 d box
  AnalysisConfig config;
  config.rMax = 6.0;
  EXPECT_THROW(analyse(lattice(), config), std::invalid_argument);
}

}  // namespace
}  // namespace granular::analysis

namespace granular::analysis {
namespace {

TEST(Analyse, EmptyAndShallowPackingsGiveEmptyStatistics) {
  schema::Packing empty;
  empty.cell.lx = empty.cell.ly = 20.0;
  const schema::Statistics e = analyse(empty);
  EXPECT_TRUE(std::isnan(e.packing.phiBulk));
  EXPECT_TRUE(std::isnan(e.packing.zMean));
  ASSERT_TRUE(e.pfn);
  EXPECT_EQ(e.pfn->samples, 0u);
  EXPECT_FALSE(e.pfn->fit.has_value());
  // a pile 6 d tall has no bulk under 5 d margins
  schema::Packing shallow = testing::cubicLattice(12, 12, 6);
  for (std::size_t k = 0; k + 1 < shallow.particles.size(); ++k)
    testing::addPairContact(shallow, k + 1, k, 1.0, 0.1);
  const schema::Statistics s = analyse(shallow);
  EXPECT_EQ(s.packing.bulkParticles, 0u);
  EXPECT_EQ(s.pfn->samples, 0u);
  ASSERT_TRUE(s.contactRdf);
  EXPECT_EQ(s.contactRdf->points, 0u);
}

}  // namespace
}  // namespace granular::analysis
