#include "granular/analysis/statistics/ForceProfile.hpp"

#include <algorithm>
#include <cmath>

#include "../Geometry.hpp"
#include "../PlotKit.hpp"

namespace granular::analysis {

ForceProfileStatistic::ForceProfileStatistic(const AnalysisConfig& config)
    : Statistic(config), m_slabWidth(config.slabWidth) {
  requirePositive("slabWidth", m_slabWidth);
}

std::optional<schema::ForceProfile> ForceProfileStatistic::compute(
    const PackingContext& context) const {
  const NormalisedForces& pp = context.pp;
  schema::ForceProfile out;
  out.slabWidth = m_slabWidth;
  out.meanForce = pp.meanFn;
  if (pp.contact.empty()) return out;
  // f_n and slab of every pp/pf contact
  std::vector<double> f(pp.contact.size());
  std::vector<long> slab(pp.contact.size());
  for (std::size_t k = 0; k < pp.contact.size(); ++k) {
    const schema::Contact& c = context.packing.contacts[pp.contact[k]];
    f[k] = pp.meanFn > 0.0 ? norm(c.normalForce) / pp.meanFn : 0.0;
    slab[k] = static_cast<long>(std::floor((c.point[2] - context.region.zBase) / m_slabWidth));
  }
  const auto [lo, hi] = std::minmax_element(slab.begin(), slab.end());
  const auto slabs = static_cast<std::size_t>(*hi - *lo + 1);
  std::vector<double> sum(slabs, 0.0), squares(slabs, 0.0);
  out.counts.assign(slabs, 0);
  for (std::size_t k = 0; k < f.size(); ++k) {
    const auto s = static_cast<std::size_t>(slab[k] - *lo);
    sum[s] += f[k];
    ++out.counts[s];
  }
  for (std::size_t s = 0; s < slabs; ++s) {
    out.z.push_back(context.region.zBase +
                    (static_cast<double>(*lo + static_cast<long>(s)) + 0.5) * m_slabWidth);
    out.fMean.push_back(out.counts[s] ? sum[s] / static_cast<double>(out.counts[s])
                                      : schema::kNotANumber);
  }
  for (std::size_t k = 0; k < f.size(); ++k) {
    const auto s = static_cast<std::size_t>(slab[k] - *lo);
    squares[s] += (f[k] - out.fMean[s]) * (f[k] - out.fMean[s]);
  }
  for (std::size_t s = 0; s < slabs; ++s) {
    const double n = static_cast<double>(out.counts[s]);
    out.fStderr.push_back(out.counts[s] >= 2 ? std::sqrt(squares[s] / (n - 1.0) / n)
                                             : schema::kNotANumber);
  }
  return out;
}

void ForceProfileStatistic::plot(const Result& profile, const PlotContext&,
                                 std::vector<Picture>& out) {
  Figure fig(540, 720);
  const auto [zlo, zhi] = range({&profile.z});
  const auto [flo, fhi] = range({&profile.fMean});
  axes(fig, 0.0, std::max(1.0, fhi + 0.1 * (fhi - flo)), zlo, zhi, false,
       "mean normal force <f#dn#u>, f#dn#u = F#dn#u/<F#dn#u> (all pp/pf contacts)", "height z [d]",
       "mean contact force per depth slab");
  polyline(fig, profile.fMean, profile.z, kBlue, 1, 2.0);
  std::vector<PLFLT> y, left, right;
  for (std::size_t k = 0; k < profile.z.size(); ++k) {
    if (!std::isfinite(profile.fMean[k]) || !std::isfinite(profile.fStderr[k])) continue;
    y.push_back(profile.z[k]);
    left.push_back(profile.fMean[k] - profile.fStderr[k]);
    right.push_back(profile.fMean[k] + profile.fStderr[k]);
  }
  fig->col0(kBlue);
  if (!y.empty()) fig->errx(static_cast<PLINT>(y.size()), left.data(), right.data(), y.data());
  legend(fig,
         {LegendEntry{"slabs of " + format("%.3g", profile.slabWidth) +
                          " d, <F#dn#u> = " + format("%.3g", profile.meanForce) + " mg",
                      kBlue, true, 1, 2.0}},
         PL_POSITION_TOP | PL_POSITION_RIGHT | PL_POSITION_INSIDE);
  out.push_back({kName, fig.svg()});
}

const StatisticEntry& forceProfileStatistic() {
  static const StatisticEntry entry = entryOf<ForceProfileStatistic>();
  return entry;
}

SampleField ForceProfileStatistic::sample(const Result& profile) {
  SampleField o = SampleField::object();
  o.add("z", SampleField::numbers(profile.z));
  o.add("f_mean", SampleField::numbers(profile.fMean).along("z"));
  o.add("f_stderr", SampleField::numbers(profile.fStderr));
  o.add("counts", SampleField::counts(profile.counts));
  o.add("slab_width", SampleField::number(profile.slabWidth));
  o.add("mean_force", SampleField::number(profile.meanForce));
  return o;
}

}  // namespace granular::analysis
