#include "granular/analysis/statistics/ContactNetwork.hpp"

#include <cmath>

#include "../Geometry.hpp"
#include "../PlotKit.hpp"
#include "granular/analysis/Networks.hpp"

namespace granular::analysis {

ContactAnglesStatistic::ContactAnglesStatistic(const AnalysisConfig& config)
    : Statistic(config), m_fcut(config.fcut), m_binWidthDeg(config.angleBinWidthDeg) {
  requireNonNegative("fcut", m_fcut);
  requirePositive("angleBinWidthDeg", m_binWidthDeg);
  const double angleBins = 90.0 / m_binWidthDeg;
  if (std::abs(angleBins - std::round(angleBins)) > 1e-9)
    rejectConfig("angleBinWidthDeg", m_binWidthDeg, "a divisor of 90");
}

std::optional<schema::ContactAngles> ContactAnglesStatistic::compute(
    const PackingContext& context) const {
  const NormalisedForces& pp = context.pp;
  const schema::Packing& packing = context.packing;
  std::vector<schema::Vec3> directions;
  std::vector<double> fn;
  for (std::size_t k = 0; k < pp.contact.size(); ++k) {
    if (!pp.bulk[k]) continue;
    const std::size_t c = pp.contact[k];
    schema::Vec3 n = packing.contacts[c].normal;
    if (!(norm(n) > 0.0)) {
      const schema::Vec3& a = packing.particles[context.endI[c]].position;
      const schema::Vec3& b = packing.particles[context.endJ[c]].position;
      n = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    }
    directions.push_back(n);
    fn.push_back(pp.fn[k]);
  }
  return contactAngles(directions, fn, m_fcut, m_binWidthDeg);
}

void ContactAnglesStatistic::plot(const Result& a, const PlotContext&, std::vector<Picture>& out) {
  out.push_back({kName, plotAngles(a)});
}

NetworksStatistic::NetworksStatistic(const AnalysisConfig& config)
    : Statistic(config), m_fcutGrid(config.fcutGrid) {
  if (m_fcutGrid.empty()) rejectConfig("fcutGrid.size", 0, ">= 1");
  for (double f : m_fcutGrid) requireNonNegative("fcutGrid[]", f);
}

std::optional<schema::ForceNetworks> NetworksStatistic::compute(
    const PackingContext& context) const {
  const NormalisedForces& pp = context.pp;
  std::vector<Bond> bonds;
  for (std::size_t k = 0; k < pp.contact.size(); ++k) {
    if (!pp.bulk[k]) continue;
    const std::size_t c = pp.contact[k];
    bonds.push_back(Bond{context.endI[c], context.endJ[c], pp.fn[k]});
  }
  return forceNetworks(bonds, context.packing.particles.size(), m_fcutGrid);
}

void NetworksStatistic::plot(const Result& n, const PlotContext&, std::vector<Picture>& out) {
  out.push_back({kName, plotNetworks(n)});
}

const StatisticEntry& contactAnglesStatistic() {
  static const StatisticEntry entry = entryOf<ContactAnglesStatistic>();
  return entry;
}
const StatisticEntry& networksStatistic() {
  static const StatisticEntry entry = entryOf<NetworksStatistic>();
  return entry;
}

SampleField ContactAnglesStatistic::sample(const Result& a) {
  SampleField o = SampleField::object();
  o.add("theta_deg", SampleField::numbers(a.thetaDeg));
  o.add("all", SampleField::numbers(a.all).along("theta_deg"));
  o.add("strong", SampleField::numbers(a.strong).along("theta_deg"));
  o.add("fcut", SampleField::number(a.fcut));
  o.add("bin_width_deg", SampleField::number(a.binWidthDeg));
  o.add("all_count", SampleField::count(a.allCount));
  o.add("strong_count", SampleField::count(a.strongCount));
  return o;
}

SampleField NetworksStatistic::sample(const Result& n) {
  SampleField o = SampleField::object();
  o.add("fcut", SampleField::numbers(n.fcut));
  o.add("contacts_above", SampleField::numbers(n.contactsAbove).along("fcut"));
  o.add("force_above", SampleField::numbers(n.forceAbove).along("fcut"));
  o.add("coordination", SampleField::numbers(n.coordination).along("fcut"));
  o.add("mean_cluster_size", SampleField::numbers(n.meanClusterSize).along("fcut"));
  o.add("contacts_below", SampleField::numbers(n.contactsBelow).along("fcut"));
  o.add("force_below", SampleField::numbers(n.forceBelow).along("fcut"));
  o.add("largest_cluster", SampleField::counts(n.largestCluster).along("fcut"));
  o.add("clusters", SampleField::counts(n.clusters));
  o.add("particles", SampleField::counts(n.particles));
  return o;
}

}  // namespace granular::analysis
