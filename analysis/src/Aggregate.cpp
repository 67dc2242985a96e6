#include "granular/analysis/Aggregate.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace granular::analysis {
namespace {

/// One curve of one sample: its abscissa name and values.
struct Curve {
  std::string xName;
  std::vector<double> x, y;
};

/// Scalars and curves of one sample under their dotted DESIGN §5 paths.
struct Flattened {
  std::map<std::string, double> scalars;
  std::map<std::string, Curve> curves;
};

template <typename T>
std::vector<double> asDouble(const std::vector<T>& v) {
  return std::vector<double>(v.begin(), v.end());
}

void addDistribution(Flattened& out, const std::string& name,
                     const std::optional<schema::ForceDistribution>& d) {
  if (!d) return;
  out.curves[name + ".p"] = Curve{"f", d->f, d->p};
  out.scalars[name + ".samples"] = static_cast<double>(d->samples);
  out.scalars[name + ".mean_force"] = d->meanForce;
  if (d->fit) {
    out.scalars[name + ".fit.a"] = d->fit->a;
    out.scalars[name + ".fit.b"] = d->fit->b;
    out.scalars[name + ".fit.beta"] = d->fit->beta;
    out.scalars[name + ".fit.reduced_chi_square"] = d->fit->reducedChiSquare;
  }
}

Flattened flatten(const schema::Statistics& s) {
  Flattened out;
  const schema::PackingScalars& p = s.packing;
  out.scalars["packing.n"] = static_cast<double>(p.n);
  out.scalars["packing.phi_bulk"] = p.phiBulk;
  out.scalars["packing.z_mean"] = p.zMean;
  out.scalars["packing.z_mean_no_rattlers"] = p.zMeanNoRattlers;
  out.scalars["packing.rattler_fraction"] = p.rattlerFraction;
  out.scalars["packing.height"] = p.height;
  out.scalars["packing.contacts"] = static_cast<double>(p.contacts);
  out.scalars["packing.wall_contacts"] = static_cast<double>(p.wallContacts);
  out.scalars["packing.coulomb_fraction"] = p.coulombFraction;
  out.scalars["packing.bulk_particles"] = static_cast<double>(p.bulkParticles);
  out.scalars["packing.bulk_contacts"] = static_cast<double>(p.bulkContacts);
  addDistribution(out, "pfn", s.pfn);
  addDistribution(out, "pfn_partial", s.pfnPartial);
  addDistribution(out, "pft", s.pft);
  addDistribution(out, "pfn_base", s.pfnBase);
  addDistribution(out, "pfn_wall", s.pfnWall);
  if (s.forceCorrelation) {
    out.curves["force_correlation.normal"] =
        Curve{"r", s.forceCorrelation->r, s.forceCorrelation->normal};
    out.curves["force_correlation.tangential"] =
        Curve{"r", s.forceCorrelation->r, s.forceCorrelation->tangential};
  }
  if (s.contactRdf) out.curves["contact_rdf.g"] = Curve{"r", s.contactRdf->r, s.contactRdf->g};
  if (s.contactAngles) {
    out.curves["contact_angles.all"] =
        Curve{"theta_deg", s.contactAngles->thetaDeg, s.contactAngles->all};
    out.curves["contact_angles.strong"] =
        Curve{"theta_deg", s.contactAngles->thetaDeg, s.contactAngles->strong};
  }
  if (s.networks) {
    const schema::ForceNetworks& n = *s.networks;
    out.curves["networks.contacts_above"] = Curve{"fcut", n.fcut, n.contactsAbove};
    out.curves["networks.contacts_below"] = Curve{"fcut", n.fcut, n.contactsBelow};
    out.curves["networks.force_above"] = Curve{"fcut", n.fcut, n.forceAbove};
    out.curves["networks.force_below"] = Curve{"fcut", n.fcut, n.forceBelow};
    out.curves["networks.coordination"] = Curve{"fcut", n.fcut, n.coordination};
    out.curves["networks.mean_cluster_size"] = Curve{"fcut", n.fcut, n.meanClusterSize};
    out.curves["networks.largest_cluster"] = Curve{"fcut", n.fcut, asDouble(n.largestCluster)};
  }
  if (s.phiProfile) out.curves["phi_profile.phi"] = Curve{"z", s.phiProfile->z, s.phiProfile->phi};
  return out;
}

/// Accumulates mean and standard error of values, NaN skipped.
schema::AggregatedScalar meanAndError(const std::vector<double>& values) {
  schema::AggregatedScalar out;
  std::vector<double> finite;
  for (double v : values) {
    if (std::isfinite(v)) finite.push_back(v);
  }
  out.samples = finite.size();
  if (finite.empty()) return out;
  const double n = static_cast<double>(finite.size());
  out.mean = std::accumulate(finite.begin(), finite.end(), 0.0) / n;
  if (finite.size() >= 2) {
    double ss = 0.0;
    for (double v : finite) ss += (v - out.mean) * (v - out.mean);
    out.standardError = std::sqrt(ss / (n - 1.0) / n);
  }
  return out;
}

}  // namespace

double interpolateLinear(const std::vector<double>& x, const std::vector<double>& y, double xi) {
  if (x.empty() || x.size() != y.size()) return schema::kNotANumber;
  if (x.size() == 1) return xi == x.front() ? y.front() : schema::kNotANumber;
  const double tolerance = 1e-9 * std::max(1.0, std::abs(x.back() - x.front()));
  if (xi < x.front() - tolerance || xi > x.back() + tolerance) return schema::kNotANumber;
  auto it = std::upper_bound(x.begin(), x.end(), xi);
  if (it == x.begin()) return y.front();
  if (it == x.end()) return y.back();
  const auto k = static_cast<std::size_t>(it - x.begin());
  const double t = (xi - x[k - 1]) / (x[k] - x[k - 1]);
  return y[k - 1] + t * (y[k] - y[k - 1]);
}

schema::StatisticsAggregate aggregate(const std::vector<schema::Statistics>& samples) {
  schema::StatisticsAggregate out;
  out.samples = samples.size();
  std::vector<Flattened> flat;
  flat.reserve(samples.size());
  for (const schema::Statistics& s : samples) flat.push_back(flatten(s));

  std::map<std::string, std::vector<double>> scalarValues;
  for (const Flattened& f : flat) {
    for (const auto& [name, value] : f.scalars) scalarValues[name].push_back(value);
  }
  for (const auto& [name, values] : scalarValues) out.scalars[name] = meanAndError(values);

  std::map<std::string, std::vector<const Curve*>> curves;
  for (const Flattened& f : flat) {
    for (const auto& [name, curve] : f.curves) curves[name].push_back(&curve);
  }
  for (const auto& [name, list] : curves) {
    // the common grid: the sample with the most points
    const Curve* grid = list.front();
    for (const Curve* c : list) {
      if (c->x.size() > grid->x.size()) grid = c;
    }
    schema::AggregatedCurve agg;
    agg.xName = grid->xName;
    agg.x = grid->x;
    for (std::size_t k = 0; k < grid->x.size(); ++k) {
      std::vector<double> values;
      for (const Curve* c : list) {
        values.push_back(c->x == grid->x ? c->y[k] : interpolateLinear(c->x, c->y, grid->x[k]));
      }
      const schema::AggregatedScalar point = meanAndError(values);
      agg.mean.push_back(point.mean);
      agg.standardError.push_back(point.standardError);
      agg.samples.push_back(point.samples);
    }
    out.curves[name] = std::move(agg);
  }
  return out;
}

schema::ParameterSweep sweep(
    const std::string& parameter,
    const std::vector<std::pair<double, std::vector<schema::Statistics>>>& groups) {
  std::vector<std::size_t> order(groups.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return groups[a].first < groups[b].first; });
  schema::ParameterSweep out;
  out.parameter = parameter;
  for (std::size_t k : order) {
    out.values.push_back(groups[k].first);
    out.aggregates.push_back(aggregate(groups[k].second));
  }
  return out;
}

}  // namespace granular::analysis
