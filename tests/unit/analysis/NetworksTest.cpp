// Acceptance 5: hand-built networks have exact fractions, sub-network coordination and clusters.

#include <gtest/gtest.h>

#include <cmath>

#include "SyntheticPackings.hpp"
#include "granular/analysis/Analysis.hpp"
#include "granular/analysis/Networks.hpp"

namespace granular::analysis {
namespace {

// a chain 0-1-2-3 with f = 3, 2.5, 1 and a separate pair 4-5 with f = 4; sum f = 10.5.
// The grid is deliberately unsorted: results follow the grid's order.
const std::vector<Bond> kChainAndPair{{0, 1, 3.0}, {1, 2, 2.5}, {2, 3, 1.0}, {4, 5, 4.0}};
const std::vector<double> kGrid{2.0, 0.0, 5.0, 2.5, 3.5, 2.8};

TEST(ForceNetworks, ChainAndPairFractionsAreExact) {
  const schema::ForceNetworks n = forceNetworks(kChainAndPair, 6, kGrid);
  ASSERT_EQ(n.fcut, kGrid);
  const std::vector<double> contacts{0.75, 1.0, 0.0, 0.5, 0.25, 0.5};
  const std::vector<double> force{9.5 / 10.5, 1.0, 0.0, 7.0 / 10.5, 4.0 / 10.5, 7.0 / 10.5};
  for (std::size_t k = 0; k < kGrid.size(); ++k) {
    EXPECT_DOUBLE_EQ(n.contactsAbove[k], contacts[k]) << "fcut " << kGrid[k];
    EXPECT_DOUBLE_EQ(n.contactsBelow[k], 1.0 - contacts[k]) << "fcut " << kGrid[k];
    EXPECT_DOUBLE_EQ(n.forceAbove[k], force[k]) << "fcut " << kGrid[k];
    EXPECT_DOUBLE_EQ(n.forceBelow[k], 1.0 - force[k]) << "fcut " << kGrid[k];
  }
}

TEST(ForceNetworks, ChainAndPairCoordinationAndClustersAreExact) {
  const schema::ForceNetworks n = forceNetworks(kChainAndPair, 6, kGrid);
  // fcut = 0: 6 particles, 4 bonds, clusters {0,1,2,3} and {4,5}
  EXPECT_DOUBLE_EQ(n.coordination[1], 8.0 / 6.0);
  EXPECT_EQ(n.particles[1], 6u);
  EXPECT_EQ(n.clusters[1], 2u);
  EXPECT_DOUBLE_EQ(n.meanClusterSize[1], 3.0);
  EXPECT_EQ(n.largestCluster[1], 4u);
  // fcut = 2: bonds 3, 2.5, 4 -> {0,1,2} and {4,5}
  EXPECT_DOUBLE_EQ(n.coordination[0], 6.0 / 5.0);
  EXPECT_EQ(n.clusters[0], 2u);
  EXPECT_DOUBLE_EQ(n.meanClusterSize[0], 2.5);
  EXPECT_EQ(n.largestCluster[0], 3u);
  // fcut = 2.5 (strictly above: the 2.5 bond is out) and 2.8: two isolated pairs -> exactly 1
  for (std::size_t k : {3u, 5u}) {
    EXPECT_EQ(n.coordination[k], 1.0) << "fcut " << kGrid[k];
    EXPECT_EQ(n.meanClusterSize[k], 2.0);
    EXPECT_EQ(n.largestCluster[k], 2u);
    EXPECT_EQ(n.clusters[k], 2u);
  }
  // fcut = 3.5: one pair
  EXPECT_EQ(n.coordination[4], 1.0);
  EXPECT_EQ(n.clusters[4], 1u);
  // fcut = 5: empty network
  EXPECT_TRUE(std::isnan(n.coordination[2]));
  EXPECT_EQ(n.particles[2], 0u);
  EXPECT_EQ(n.clusters[2], 0u);
  EXPECT_EQ(n.largestCluster[2], 0u);
}

TEST(ForceNetworks, StarAndTriangle) {
  // star: centre 0 with four bonds; triangle 5-6-7 (a cycle must not merge twice)
  const std::vector<Bond> bonds{{0, 1, 3}, {0, 2, 3}, {0, 3, 3}, {0, 4, 3},
                                {5, 6, 3}, {6, 7, 3}, {7, 5, 3}};
  const schema::ForceNetworks n = forceNetworks(bonds, 8, {1.0});
  EXPECT_DOUBLE_EQ(n.coordination[0], 14.0 / 8.0);
  EXPECT_EQ(n.clusters[0], 2u);
  EXPECT_EQ(n.largestCluster[0], 5u);
  EXPECT_DOUBLE_EQ(n.meanClusterSize[0], 4.0);
  const schema::ForceNetworks triangle = forceNetworks({bonds.begin() + 4, bonds.end()}, 8, {1.0});
  EXPECT_DOUBLE_EQ(triangle.coordination[0], 2.0);
  EXPECT_EQ(triangle.largestCluster[0], 3u);
}

TEST(ForceNetworks, RejectsBondsBeyondTheParticles) {
  EXPECT_THROW(forceNetworks({{0, 9, 1.0}}, 5, {0.0}), std::invalid_argument);
}

TEST(ForceNetworks, AnalyseBuildsTheNetworkFromTheBulkContacts) {
  // cylinder: global normalisation, so f = F / mean(F) is known exactly. Bulk contacts:
  // pairs with F = 3, 3 and a chain of three particles with F = 1.5, 1.5; mean 2.25.
  schema::Packing p = testing::cubicLattice(20, 20, 20, true, 20.0);
  auto id = [&](int i, int j, int k) {
    for (std::size_t q = 0; q < p.particles.size(); ++q) {
      const schema::Vec3& r = p.particles[q].position;
      if (std::abs(r[0] - (i + 0.5)) < 1e-9 && std::abs(r[1] - (j + 0.5)) < 1e-9 &&
          std::abs(r[2] - (k + 0.5)) < 1e-9)
        return q;
    }
    return std::size_t(0);
  };
  testing::addPairContact(p, id(0, 0, 10), id(0, 0, 9), 3.0, 0.0);
  testing::addPairContact(p, id(2, 0, 10), id(2, 0, 9), 3.0, 0.0);
  testing::addPairContact(p, id(-3, 0, 10), id(-2, 0, 10), 1.5, 0.0);
  testing::addPairContact(p, id(-2, 0, 10), id(-1, 0, 10), 1.5, 0.0);
  AnalysisConfig config;
  config.compute = StatisticsSelection::fromNames({"networks"});
  config.fcutGrid = {0.0, 1.0};
  const schema::Statistics stats = analyse(p, config);
  ASSERT_TRUE(stats.networks);
  const schema::ForceNetworks& n = *stats.networks;
  EXPECT_DOUBLE_EQ(n.contactsAbove[1], 0.5);  // f = 4/3, 4/3, 2/3, 2/3
  EXPECT_DOUBLE_EQ(n.forceAbove[1], 6.0 / 9.0);
  EXPECT_EQ(n.coordination[1], 1.0);
  EXPECT_DOUBLE_EQ(n.coordination[0], 8.0 / 7.0);
  EXPECT_EQ(n.largestCluster[0], 3u);
}

}  // namespace
}  // namespace granular::analysis
