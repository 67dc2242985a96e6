#pragma once
/// Typed results of the statistics of a packing and of a study (mean and standard error over
/// seeds, curves side by side across a swept parameter). Plain value types; the analysis/
/// module fills them, schema/StatisticsJson.hpp maps them to the names of the job results.
/// Forces are in units of m g, lengths in d, angles in degrees; "f" is a normalised force.

#include <any>
#include <cstddef>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace granular::schema {

/// Quiet NaN: the value of a statistic that could not be computed (JSON null).
inline constexpr double kNotANumber = std::numeric_limits<double>::quiet_NaN();

/// Fit of P(f) = a (1 - b e^{-f^2}) e^{-beta f} (Mueth, Jaeger & Nagel 1998; seed Eq. 1) to a
/// histogram by Levenberg–Marquardt: binned Poisson maximum likelihood over every bin of the
/// range ("poisson"), or least squares with per-bin binomial weights over the bins holding
/// enough samples ("chi2"); analysis::fitForceLaw states both.
struct ForceLawFit {
  std::string method;                     ///< "poisson" or "chi2"
  bool converged = false;                 ///< the solver stopped on a tolerance, not a limit
  double a = kNotANumber;                 ///< amplitude
  double b = kNotANumber;                 ///< depth of the small-force dip
  double beta = kNotANumber;              ///< exponential decay rate of the tail
  double aStderr = kNotANumber;           ///< standard error of a
  double bStderr = kNotANumber;           ///< standard error of b
  double betaStderr = kNotANumber;        ///< standard error of beta
  double deviancePerDof = kNotANumber;    ///< poisson: deviance / (bins - 3); NaN for chi2
  double reducedChiSquare = kNotANumber;  ///< chi2: chi^2 / (bins - 3); NaN for poisson
  std::size_t degreesOfFreedom = 0;       ///< bins used - 3
  std::size_t bins = 0;                   ///< histogram bins used in the fit
  double fMin = kNotANumber;              ///< lower edge of the first bin used
  double fMax = kNotANumber;              ///< upper edge of the last bin used
  int solverStatus = 0;                   ///< Eigen LevenbergMarquardt status code
  std::size_t evaluations = 0;            ///< model evaluations used by the solver
};

/// What the partial set (F_n < m g dropped) left out of the bulk pp/pf contacts.
struct PartialCut {
  std::size_t excluded = 0;               ///< bulk contacts with F_n < m g
  double excludedFraction = kNotANumber;  ///< excluded / all bulk pp/pf contacts
  double bulkMeanForce = kNotANumber;     ///< mean F_n of all bulk pp/pf contacts [m g]
};

/// Probability density P(f) of a normalised contact force on linear bins:
/// p_k = n_k / (N Δf), N every sample of the set (those beyond the last bin included).
struct ForceDistribution {
  std::vector<double> f;                ///< bin centres
  std::vector<double> p;                ///< density [1/f]
  std::vector<double> pStderr;          ///< binomial standard error of p
  std::vector<std::size_t> counts;      ///< samples per bin
  double binWidth = 0.0;                ///< Δf
  std::size_t samples = 0;              ///< N, size of the set
  std::size_t overflow = 0;             ///< samples beyond the last bin
  double meanForce = kNotANumber;       ///< mean un-normalised force of the set [m g]
  double meanNormalised = kNotANumber;  ///< mean of f over the set (1 up to slab rounding)
  std::string normalisation;            ///< "depth" (slab means) or "global" (one mean)
  std::optional<ForceLawFit> fit;       ///< empty when the fit was skipped
  std::string fitSkipped;               ///< why there is no fit (empty when there is one)
  std::optional<PartialCut> partial;    ///< the partial set only
};

/// Force–force spatial correlation of contact points (seed Eq. 4):
/// F(r) = sum_{i<j} delta(|r_ij| - r) f_i f_j / sum_{i<j} delta(|r_ij| - r).
struct ForceCorrelation {
  std::vector<double> r;           ///< bin centres [d]
  std::vector<double> normal;      ///< F(r) of the normal forces f_n
  std::vector<double> tangential;  ///< F(r) of the tangential forces f_t
  std::vector<std::size_t> pairs;  ///< unordered pairs per bin
  double binWidth = 0.0;           ///< Δr [d]
};

/// Radial distribution function g(r) of contact points in the bulk (seed Fig. 12),
/// edge-corrected: each reference point's shell volume is weighted by the fraction of the
/// shell that lies inside the bulk region.
struct ContactRdf {
  std::vector<double> r;         ///< bin centres [d]
  std::vector<double> g;         ///< g(r)
  double binWidth = 0.0;         ///< Δr [d]
  std::size_t points = 0;        ///< contact points in the bulk
  double density = kNotANumber;  ///< their number density [1/d^3]
  std::string method;            ///< "edge-corrected"
};

/// P(theta) of the angle between the line of centres and the vertical (seed Figs. 7, 8):
/// 0 = vertical, 90 = horizontal; a density per degree, sum p Δθ = 1.
struct ContactAngles {
  std::vector<double> thetaDeg;  ///< bin centres [deg]
  std::vector<double> all;       ///< P(theta) of every bulk pp/pf contact [1/deg]
  std::vector<double> strong;    ///< P(theta) of those with f_n > fcut [1/deg]
  double fcut = 0.0;             ///< the strong threshold on f_n
  double binWidthDeg = 0.0;      ///< Δθ [deg]
  std::size_t allCount = 0;      ///< contacts in "all"
  std::size_t strongCount = 0;   ///< contacts in "strong"
};

/// Strong/weak networks and the sub-network f_n > fcut as a function of fcut (seed Figs. 9, 11).
struct ForceNetworks {
  std::vector<double> fcut;                 ///< thresholds on f_n
  std::vector<double> contactsAbove;        ///< fraction of contacts with f_n > fcut
  std::vector<double> contactsBelow;        ///< 1 - contactsAbove
  std::vector<double> forceAbove;           ///< their share of sum f_n
  std::vector<double> forceBelow;           ///< 1 - forceAbove
  std::vector<double> coordination;         ///< bonds f_n > fcut per particle having one
  std::vector<double> meanClusterSize;      ///< particles per connected component
  std::vector<std::size_t> largestCluster;  ///< particles in the largest component
  std::vector<std::size_t> clusters;        ///< number of components
  std::vector<std::size_t> particles;       ///< particles with at least one such bond
};

/// Packing fraction profile phi(z): volume of the spheres inside each horizontal slab
/// (exact sphere-slab intersection) over the slab volume.
struct PhiProfile {
  std::vector<double> z;    ///< bin centres [d]
  std::vector<double> phi;  ///< packing fraction
  double binWidth = 0.0;    ///< Δz [d]
};

/// How the run that poured a packing ended (the worker's fields of the job results' "packing"
/// block, between bulk_contacts and mean_overlap).
struct RunFacts {
  bool settled = false;         ///< the run ended on a settling criterion
  std::string settleCriterion;  ///< the name of the way the run ended (engine::runEndName)
  double time = kNotANumber;    ///< simulated time at the end of the run
  std::size_t frozen = 0;       ///< frozen base particles
};

/// Scalars of one packing (the fields of the job results' "packing" block analysis computes,
/// and the run facts the worker adds).
struct PackingScalars {
  std::size_t n = 0;                     ///< mobile particles
  double phiBulk = kNotANumber;          ///< packing fraction of the bulk region
  double zMean = kNotANumber;            ///< mean contacts per bulk mobile particle
  double zMeanNoRattlers = kNotANumber;  ///< the same without rattlers
  double rattlerFraction = kNotANumber;  ///< fraction of bulk mobile particles rattling
  double height = kNotANumber;           ///< free surface above the base [d]
  std::size_t contacts = 0;              ///< all contacts (pp, pf, pw)
  std::size_t wallContacts = 0;          ///< pw contacts
  double coulombFraction = kNotANumber;  ///< contacts with |F_t| >= 0.99 mu |F_n|
  double bulkZMin = kNotANumber;         ///< bulk region, lower bound [d]
  double bulkZMax = kNotANumber;         ///< bulk region, upper bound [d]
  std::size_t bulkParticles = 0;         ///< mobile particles centred in the bulk
  std::size_t bulkContacts = 0;          ///< pp/pf contacts with their point in the bulk
  double meanOverlap = 0.0;              ///< mean overlap of the pp/pf contacts (0 if none) [d]
  double maxOverlap = 0.0;               ///< largest overlap of the pp/pf contacts [d]
  std::optional<RunFacts> run;           ///< absent unless read from a worker's results
};

/// Every statistic of one packing; absent members were not asked for (or do not apply).
/// The statistics of the first set have named members; a statistic added since keeps its result
/// in extensions, reached through extension<Result>(its name) (its own header names the
/// accessor).
struct Statistics {
  PackingScalars packing;
  std::optional<ForceDistribution> pfn;         ///< bulk P(f_n)
  std::optional<ForceDistribution> pfnPartial;  ///< bulk P(f_n), F_n < m g dropped
  std::optional<ForceDistribution> pft;         ///< bulk P(f_t)
  std::optional<ForceDistribution> pfnBase;     ///< P(f_n) on the base
  std::optional<ForceDistribution> pfnWall;     ///< P(f_n) on the cylinder wall
  std::optional<ForceCorrelation> forceCorrelation;
  std::optional<ContactRdf> contactRdf;
  std::optional<ContactAngles> contactAngles;
  std::optional<ForceNetworks> networks;
  std::optional<PhiProfile> phiProfile;
  /// Results of the other registered statistics by name, each a std::optional<its Result>.
  std::map<std::string, std::any> extensions;

  /// The slot of the statistic name, whose result type is Result (created empty).
  template <class Result>
  std::optional<Result>& extension(const std::string& name) {
    std::any& slot = extensions[name];
    if (!slot.has_value()) slot = std::optional<Result>{};
    return std::any_cast<std::optional<Result>&>(slot);
  }
  /// The slot of the statistic name (empty when it was never set).
  template <class Result>
  const std::optional<Result>& extension(const std::string& name) const {
    static const std::optional<Result> kAbsent;
    const auto it = extensions.find(name);
    return it == extensions.end() ? kAbsent
                                  : std::any_cast<const std::optional<Result>&>(it->second);
  }
};

/// Mean and standard error (sample standard deviation / sqrt(n)) of one scalar over seeds.
struct AggregatedScalar {
  double mean = kNotANumber;
  double standardError = kNotANumber;  ///< NaN when fewer than two samples
  std::size_t samples = 0;
};

/// Mean and standard error of one curve over seeds, pointwise on a common grid x.
struct AggregatedCurve {
  std::string xName;                  ///< JSON name of the abscissa ("f", "r", "fcut", ...)
  std::vector<double> x;              ///< the common grid
  std::vector<double> mean;           ///< pointwise mean
  std::vector<double> standardError;  ///< pointwise standard error
  std::vector<std::size_t> samples;   ///< samples that cover each point
};

/// Statistics aggregated over the seeds of one parameter point. Keys are dotted JSON paths:
/// scalars "packing.phi_bulk", "pfn.fit.beta"; curves "pfn.p", "networks.coordination".
struct StatisticsAggregate {
  std::size_t samples = 0;
  std::map<std::string, AggregatedScalar> scalars;
  std::map<std::string, AggregatedCurve> curves;
};

/// One field of the seed aggregate of the job results (see analysis::aggregateSeeds): a number
/// aggregated over the samples, a number array aggregated pointwise, a text all samples share,
/// a list or an object of fields, or null (the samples disagree, or a value is missing).
struct AggregatedField {
  struct Member;
  /// What the field holds.
  enum class Kind { Null, Scalar, Series, Text, List, Object };
  Kind kind = Kind::Null;
  std::size_t samples = 0;              ///< Scalar, Series: n
  double mean = kNotANumber;            ///< Scalar (NaN: not finite)
  std::optional<double> standardError;  ///< Scalar; absent for n < 2 or a non-finite mean
  std::vector<double> means;            ///< Series, pointwise (NaN: not finite)
  std::vector<std::optional<double>> standardErrors;  ///< Series, pointwise
  std::string text;                                   ///< Text
  std::vector<AggregatedField> items;                 ///< List
  std::vector<Member> members;                        ///< Object, in order
};

/// One member of an Object field (a struct, not a std::pair: a pair of an incomplete type is
/// refused by clang's standard-library checks).
struct AggregatedField::Member {
  std::string key;
  AggregatedField value;
};

/// The seed aggregate of one parameter point as GET /v1/studies/{id}/results serves it.
struct SeedAggregate {
  AggregatedField packing;     ///< the "packing" block (Null without samples)
  AggregatedField statistics;  ///< the "statistics" block, statistics by name (Null without)
};

/// Aggregates side by side across one swept parameter (e.g. P(f_n) for mu = 0, 0.1, 0.5).
struct ParameterSweep {
  std::string parameter;                        ///< swept job field, e.g. "mu"
  std::vector<double> values;                   ///< ascending
  std::vector<StatisticsAggregate> aggregates;  ///< one per value
};

}  // namespace granular::schema
