#include "granular/analysis/Plots.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>

#include "PlotKit.hpp"
#include "granular/analysis/Analysis.hpp"
#include "granular/analysis/ForceLaw.hpp"
#include "granular/analysis/Statistic.hpp"

namespace granular::analysis {

std::mutex& plplotMutex() {
  static std::mutex mutex;
  return mutex;
}

std::string format(const char* pattern, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, pattern, value);
  return buffer;
}

/// Axes with a box, ticks and labels on a fresh (sub)page; logY draws a log10 y axis.
void axes(Figure& fig, double xmin, double xmax, double ymin, double ymax, bool logY,
          const std::string& xlabel, const std::string& ylabel, const std::string& title) {
  if (!(xmax > xmin)) xmax = xmin + 1.0;
  if (!(ymax > ymin)) ymax = ymin + 1.0;
  fig->col0(kBlack);
  fig->width(1.0);
  fig->env(xmin, xmax, ymin, ymax, 0, logY ? 20 : 0);
  fig->lab(xlabel.c_str(), ylabel.c_str(), title.c_str());
}

void legend(Figure& fig, const std::vector<LegendEntry>& entries, PLINT position) {
  const auto n = static_cast<PLINT>(entries.size());
  if (n == 0) return;
  std::vector<PLINT> opt(entries.size()), textColours(entries.size(), kBlack),
      lineColours(entries.size()), lineStyles(entries.size()), symbolColours(entries.size()),
      symbolNumbers(entries.size(), 1), boxColours(entries.size(), 0),
      boxPatterns(entries.size(), 0);
  std::vector<PLFLT> lineWidths(entries.size()), symbolScales(entries.size(), 1.0),
      boxScales(entries.size(), 1.0), boxLineWidths(entries.size(), 1.0);
  std::vector<const char*> text(entries.size()), symbols(entries.size(), "#(850)");
  for (std::size_t k = 0; k < entries.size(); ++k) {
    opt[k] = (entries[k].line ? PL_LEGEND_LINE : 0) | (entries[k].symbol ? PL_LEGEND_SYMBOL : 0);
    text[k] = entries[k].text.c_str();
    lineColours[k] = symbolColours[k] = entries[k].colour;
    lineStyles[k] = entries[k].style;
    lineWidths[k] = entries[k].width;
  }
  PLFLT legendWidth = 0.0, legendHeight = 0.0;
  fig->legend(&legendWidth, &legendHeight, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX, position,
              0.02, 0.02, 0.06, kWhite, kBlack, 1, 0, 0, n, opt.data(), 0.8, 0.75, 1.8, 0.0,
              textColours.data(), text.data(), boxColours.data(), boxPatterns.data(),
              boxScales.data(), boxLineWidths.data(), lineColours.data(), lineStyles.data(),
              lineWidths.data(), symbolColours.data(), symbolScales.data(), symbolNumbers.data(),
              symbols.data());
}

/// Draws (x, y) as a polyline, broken at non-finite values.
void polyline(Figure& fig, const std::vector<double>& x, const std::vector<double>& y, PLINT colour,
              PLINT style, double width) {
  fig->col0(colour);
  fig->lsty(style);
  fig->width(width);
  std::vector<PLFLT> px, py;
  auto flush = [&] {
    if (px.size() >= 2) fig->line(static_cast<PLINT>(px.size()), px.data(), py.data());
    px.clear();
    py.clear();
  };
  for (std::size_t k = 0; k < x.size() && k < y.size(); ++k) {
    if (std::isfinite(x[k]) && std::isfinite(y[k])) {
      px.push_back(x[k]);
      py.push_back(y[k]);
    } else {
      flush();
    }
  }
  flush();
  fig->lsty(1);
  fig->width(1.0);
}

/// Finite range of a set of series, padded.
std::pair<double, double> range(const std::vector<const std::vector<double>*>& series, double pad) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto* s : series) {
    for (double v : *s) {
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    }
  }
  if (!std::isfinite(lo)) return {0.0, 1.0};
  if (hi <= lo) hi = lo + 1.0;
  const double span = hi - lo;
  return {lo - pad * span, hi + pad * span};
}

/// P(f) on a log scale with binomial error bars and the fitted seed Eq. 1.
std::string plotDistribution(const schema::ForceDistribution& d, const std::string& xlabel,
                             const std::string& title) {
  Figure fig(720, 540);
  std::vector<PLFLT> x, logP, lo, hi;
  double fLast = 0.0;
  for (std::size_t k = 0; k < d.f.size(); ++k) {
    if (!(d.p[k] > 0.0)) continue;
    x.push_back(d.f[k]);
    logP.push_back(std::log10(d.p[k]));
    lo.push_back(std::log10(std::max(d.p[k] - d.pStderr[k], 0.1 * d.p[k])));
    hi.push_back(std::log10(d.p[k] + d.pStderr[k]));
    fLast = d.f[k] + 0.5 * d.binWidth;
  }
  double ymin = -4.0, ymax = 1.0;
  if (!logP.empty()) {
    ymin = std::floor(*std::min_element(lo.begin(), lo.end()));
    ymax = std::ceil(*std::max_element(hi.begin(), hi.end()) + 0.05);
  }
  axes(fig, 0.0, std::max(fLast, 1.0), ymin, ymax, true, xlabel, "probability density P(f)", title);
  std::vector<LegendEntry> entries;
  if (!x.empty()) {
    fig->col0(kBlue);
    fig->erry(static_cast<PLINT>(x.size()), x.data(), lo.data(), hi.data());
    fig->poin(static_cast<PLINT>(x.size()), x.data(), logP.data(), 17);
    LegendEntry data{"data (" + std::to_string(d.samples) + " contacts)", kBlue, false};
    data.symbol = true;
    entries.push_back(data);
  }
  if (d.fit && std::isfinite(d.fit->beta)) {
    std::vector<double> fx, fy;
    for (int k = 0; k <= 400; ++k) {
      const double f = std::max(fLast, 1.0) * k / 400.0;
      const double p = forceLawDensity(f, d.fit->a, d.fit->b, d.fit->beta);
      fx.push_back(f);
      fy.push_back(p > 0.0 && f >= d.fit->fMin && f <= d.fit->fMax ? std::log10(p)
                                                                   : schema::kNotANumber);
    }
    polyline(fig, fx, fy, kRed, 1, 2.0);
    entries.push_back(LegendEntry{
        "fit a(1-b e#u-f#u2#d#d)e#u-#gbf#d: a = " + format("%.3g", d.fit->a) +
            ", b = " + format("%.3g", d.fit->b) + ", #gb = " + format("%.3g", d.fit->beta),
        kRed});
    entries.push_back(LegendEntry{
        "fit range " + format("%.2g", d.fit->fMin) + " - " + format("%.3g", d.fit->fMax) +
            ", #gx#u2#d#dred#u = " + format("%.3g", d.fit->reducedChiSquare),
        kRed, false});
  }
  legend(fig, entries, PL_POSITION_TOP | PL_POSITION_RIGHT | PL_POSITION_INSIDE);
  return fig.svg();
}

std::string plotForceCorrelation(const schema::ForceCorrelation& fc) {
  Figure fig(720, 540);
  const auto [ymin, ymax] = range({&fc.normal, &fc.tangential});
  axes(fig, 0.0, fc.r.empty() ? 1.0 : fc.r.back() + 0.5 * fc.binWidth, ymin, ymax, false,
       "distance between contact points r [d]", "force-force correlation F(r)",
       "spatial force-force correlation (bulk)");
  polyline(fig, fc.r, fc.normal, kBlue, 1, 2.0);
  polyline(fig, fc.r, fc.tangential, kRed, 2, 2.0);
  legend(fig,
         {LegendEntry{"normal forces f#dn#u", kBlue, true, 1, 2.0},
          LegendEntry{"tangential forces f#dt#u", kRed, true, 2, 2.0}},
         PL_POSITION_TOP | PL_POSITION_RIGHT | PL_POSITION_INSIDE);
  return fig.svg();
}

std::string plotRdf(const schema::ContactRdf& rdf) {
  Figure fig(720, 540);
  const auto [ymin, ymax] = range({&rdf.g});
  const double xmax = rdf.r.empty() ? 1.0 : rdf.r.back() + 0.5 * rdf.binWidth;
  axes(fig, 0.0, xmax, std::min(ymin, 0.0), ymax, false, "distance between contact points r [d]",
       "radial distribution function g(r)", "g(r) of contact points (bulk, " + rdf.method + ")");
  polyline(fig, {0.0, xmax}, {1.0, 1.0}, kGrey, 2, 1.0);
  polyline(fig, rdf.r, rdf.g, kBlue, 1, 2.0);
  legend(fig,
         {LegendEntry{"g(r), " + std::to_string(rdf.points) + " contact points", kBlue},
          LegendEntry{"ideal gas g = 1", kGrey, true, 2, 1.0}},
         PL_POSITION_TOP | PL_POSITION_RIGHT | PL_POSITION_INSIDE);
  return fig.svg();
}

/// A histogram drawn as steps over bins of width w centred on x.
static void steps(Figure& fig, const std::vector<double>& x, const std::vector<double>& y, double w,
                  PLINT colour, PLINT style) {
  std::vector<double> sx, sy;
  for (std::size_t k = 0; k < x.size(); ++k) {
    sx.push_back(x[k] - 0.5 * w);
    sy.push_back(y[k]);
    sx.push_back(x[k] + 0.5 * w);
    sy.push_back(y[k]);
  }
  polyline(fig, sx, sy, colour, style, 2.0);
}

std::string plotAngles(const schema::ContactAngles& a) {
  Figure fig(720, 540);
  const auto [ymin, ymax] = range({&a.all, &a.strong});
  axes(fig, 0.0, 90.0, 0.0, std::max(ymax, 1e-6), false,
       "angle of the line of centres with the vertical #gh [deg]",
       "probability density P(#gh) [1/deg]", "contact angles (bulk)");
  (void)ymin;
  steps(fig, a.thetaDeg, a.all, a.binWidthDeg, kBlue, 1);
  steps(fig, a.thetaDeg, a.strong, a.binWidthDeg, kRed, 2);
  legend(fig,
         {LegendEntry{"all contacts (" + std::to_string(a.allCount) + ")", kBlue, true, 1},
          LegendEntry{
              "f#dn#u > " + format("%.3g", a.fcut) + " (" + std::to_string(a.strongCount) + ")",
              kRed, true, 2}},
         PL_POSITION_TOP | PL_POSITION_LEFT | PL_POSITION_INSIDE);
  return fig.svg();
}

std::string plotNetworks(const schema::ForceNetworks& n) {
  Figure fig(1200, 420, 3);
  const double xmin = n.fcut.empty() ? 0.0 : *std::min_element(n.fcut.begin(), n.fcut.end());
  const double xmax = n.fcut.empty() ? 1.0 : *std::max_element(n.fcut.begin(), n.fcut.end());
  // the arrays follow fcutGrid's order; draw them sorted by fcut
  std::vector<std::size_t> order(n.fcut.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return n.fcut[a] < n.fcut[b]; });
  auto sorted = [&](const auto& v) {
    std::vector<double> out;
    for (std::size_t k : order) out.push_back(static_cast<double>(v[k]));
    return out;
  };
  const std::vector<double> x = sorted(n.fcut);

  axes(fig, xmin, xmax, 0.0, 1.0, false, "force threshold f#dcut#u", "fraction",
       "strong and weak networks");
  polyline(fig, x, sorted(n.forceAbove), kBlue, 1, 3.0);
  polyline(fig, x, sorted(n.contactsAbove), kBlue, 1, 1.0);
  polyline(fig, x, sorted(n.forceBelow), kRed, 2, 3.0);
  polyline(fig, x, sorted(n.contactsBelow), kRed, 2, 1.0);
  legend(fig,
         {LegendEntry{"force share f#dn#u > f#dcut#u", kBlue, true, 1, 3.0},
          LegendEntry{"contacts f#dn#u > f#dcut#u", kBlue, true, 1, 1.0},
          LegendEntry{"force share f#dn#u < f#dcut#u", kRed, true, 2, 3.0},
          LegendEntry{"contacts f#dn#u < f#dcut#u", kRed, true, 2, 1.0}},
         PL_POSITION_RIGHT | PL_POSITION_INSIDE);

  const std::vector<double> z = sorted(n.coordination);
  const auto [zlo, zhi] = range({&z});
  axes(fig, xmin, xmax, 0.0, 1.3 * std::max(zhi, 1.5), false, "force threshold f#dcut#u",
       "coordination of the sub-network z", "sub-network f#dn#u > f#dcut#u");
  (void)zlo;
  polyline(fig, x, z, kBlue, 1, 2.0);
  polyline(fig, {xmin, xmax}, {1.0, 1.0}, kGrey, 2, 1.0);
  legend(fig,
         {LegendEntry{"bonds per network particle", kBlue, true, 1, 2.0},
          LegendEntry{"pairs only: z = 1", kGrey, true, 2, 1.0}},
         PL_POSITION_TOP | PL_POSITION_RIGHT | PL_POSITION_INSIDE);

  std::vector<double> meanSize = sorted(n.meanClusterSize), largest = sorted(n.largestCluster);
  for (double& v : meanSize) v = v > 0.0 ? std::log10(v) : schema::kNotANumber;
  for (double& v : largest) v = v > 0.0 ? std::log10(v) : schema::kNotANumber;
  const auto [clo, chi] = range({&meanSize, &largest}, 0.0);
  axes(fig, xmin, xmax, std::floor(std::min(clo, 0.0)), std::ceil(chi + 0.01) + 1.0, true,
       "force threshold f#dcut#u", "cluster size [particles]", "connected components");
  polyline(fig, x, meanSize, kBlue, 1, 2.0);
  polyline(fig, x, largest, kRed, 2, 2.0);
  legend(fig,
         {LegendEntry{"mean cluster size", kBlue, true, 1, 2.0},
          LegendEntry{"largest cluster", kRed, true, 2, 2.0}},
         PL_POSITION_TOP | PL_POSITION_RIGHT | PL_POSITION_INSIDE);
  return fig.svg();
}

std::string plotProfile(const schema::PhiProfile& profile, const schema::PackingScalars& scalars) {
  Figure fig(540, 720);
  const double zmin = profile.z.empty() ? 0.0 : profile.z.front() - 0.5 * profile.binWidth;
  const double zmax = profile.z.empty() ? 1.0 : profile.z.back() + 0.5 * profile.binWidth;
  const auto [plo, phi] = range({&profile.phi});
  (void)plo;
  axes(fig, 0.0, std::max(phi, 0.1), zmin, zmax, false, "packing fraction #gf", "height z [d]",
       "packing fraction profile");
  polyline(fig, profile.phi, profile.z, kBlue, 1, 1.5);
  std::vector<LegendEntry> entries{
      LegendEntry{"#gf(z), slabs of " + format("%.2g", profile.binWidth) + " d", kBlue}};
  if (std::isfinite(scalars.bulkZMin) && scalars.bulkZMax > scalars.bulkZMin) {
    polyline(fig, {0.0, std::max(phi, 0.1)}, {scalars.bulkZMin, scalars.bulkZMin}, kRed, 2, 1.0);
    polyline(fig, {0.0, std::max(phi, 0.1)}, {scalars.bulkZMax, scalars.bulkZMax}, kRed, 2, 1.0);
    entries.push_back(
        LegendEntry{"bulk, #gf#dbulk#u = " + format("%.4f", scalars.phiBulk), kRed, true, 2, 1.0});
  }
  legend(fig, entries, PL_POSITION_TOP | PL_POSITION_LEFT | PL_POSITION_INSIDE);
  return fig.svg();
}

namespace {

/// One bond of the force-network picture: centres projected on x-z and the value shown.
struct Segment {
  double x0, z0, x1, z1, value;
};

/// The bonds of the slice through the middle along y above the picture's threshold, the frame
/// and the top of the colour scale.
struct NetworkSlice {
  double xLo = 0.0, xHi = 0.0, zLo = 0.0, zHi = 0.0;
  std::vector<Segment> segments;
  double top = 0.0;  ///< the value drawn blue
};

NetworkSlice networkSlice(const schema::Packing& packing, const AnalysisConfig& config,
                          bool depthNormalised) {
  NetworkSlice slice;
  const BulkRegion region = bulkRegion(packing, config);
  const NormalisedForces pp =
      normalisedForces(packing, config, region, ContactSet::ParticleParticle);
  const bool periodic = region.periodic();
  slice.xLo = periodic ? region.x0 : -0.5 * packing.cell.cylinderDiameter;
  slice.xHi = periodic ? region.x0 + region.lx : 0.5 * packing.cell.cylinderDiameter;
  const double yMid = periodic ? region.y0 + 0.5 * region.ly : 0.0;
  slice.zHi = packing.cell.baseZ + 1.0;
  for (const schema::Particle& p : packing.particles)
    slice.zHi = std::max(slice.zHi, p.position[2] + p.radius);
  slice.zLo = packing.cell.baseZ;

  // index particles by id once (ids are 0..N-1 in order, else searched)
  std::vector<std::int64_t> ids;
  for (const schema::Particle& p : packing.particles) ids.push_back(p.id);
  const bool direct = [&] {
    for (std::size_t k = 0; k < ids.size(); ++k)
      if (ids[k] != static_cast<std::int64_t>(k)) return false;
    return true;
  }();
  auto particle = [&](std::int64_t id) -> const schema::Particle* {
    if (direct)
      return id >= 0 && static_cast<std::size_t>(id) < ids.size()
                 ? &packing.particles[static_cast<std::size_t>(id)]
                 : nullptr;
    auto it = std::find(ids.begin(), ids.end(), id);
    return it == ids.end() ? nullptr : &packing.particles[std::size_t(it - ids.begin())];
  };

  std::vector<Segment>& segments = slice.segments;
  const double cut = config.networkPictureCut;
  for (std::size_t k = 0; k < pp.contact.size(); ++k) {
    const schema::Contact& c = packing.contacts[pp.contact[k]];
    if (std::abs(c.point[1] - yMid) > 0.5 * config.sliceThickness) continue;
    const double absolute =
        std::sqrt(c.normalForce[0] * c.normalForce[0] + c.normalForce[1] * c.normalForce[1] +
                  c.normalForce[2] * c.normalForce[2]);
    const double shown = depthNormalised ? pp.fn[k] : (pp.meanFn > 0 ? absolute / pp.meanFn : 0.0);
    if (!(shown > cut)) continue;
    const schema::Particle* a = particle(c.i);
    const schema::Particle* b = particle(c.j);
    if (!a || !b) continue;
    double dx = b->position[0] - a->position[0];
    if (periodic) dx -= region.lx * std::nearbyint(dx / region.lx);
    segments.push_back(
        Segment{a->position[0], a->position[2], a->position[0] + dx, b->position[2], shown});
  }
  // the colour scale ends at the 95th percentile of the bonds drawn (larger ones are blue),
  // so that a few extreme forces do not wash the picture out
  std::vector<double> values;
  for (const Segment& s : segments) values.push_back(s.value);
  double& top = slice.top;
  top = cut + 1.0;
  if (!values.empty()) {
    const auto k = static_cast<std::size_t>(0.95 * static_cast<double>(values.size() - 1));
    std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
    top = std::max(values[k], cut + 1e-6 * std::max(1.0, cut));
  }

  return slice;
}

/// Fig. 13 of the seed: bonds of a slice through the middle along y, coloured red (threshold)
/// to blue (largest) by magnitude, with the cell frame.
std::string plotForceNetwork(const schema::Packing& packing, const AnalysisConfig& config,
                             bool depthNormalised) {
  NetworkSlice slice = networkSlice(packing, config, depthNormalised);
  std::vector<Segment>& segments = slice.segments;
  const double xLo = slice.xLo, xHi = slice.xHi, zLo = slice.zLo, zHi = slice.zHi;
  const double cut = config.networkPictureCut, top = slice.top;
  const double width = xHi - xLo, height = zHi - zLo;
  const PLINT pageHeight = 900;
  const auto pageWidth =
      static_cast<PLINT>(std::clamp(pageHeight * width / height * 1.05 + 260.0, 360.0, 1600.0));
  Figure fig(pageWidth, pageHeight);
  fig->adv(0);
  fig->vpor(0.12, 0.80, 0.09, 0.94);
  fig->wind(xLo - 0.5, xHi + 0.5, zLo - 0.5, zHi + 0.5);
  fig->col0(kBlack);
  fig->box("bcnst", 0.0, 0, "bcnstv", 0.0, 0);
  const std::string title =
      depthNormalised ? "force network, f#dn#u = F#dn#u/<F#dn#u>(z) > " + format("%.3g", cut)
                      : "force network, F#dn#u > " + format("%.3g", cut) + " <F#dn#u>";
  fig->lab(
      "x [d]", "height z [d]",
      (title + ", slice |y - y#dmid#u| < " + format("%.3g", 0.5 * config.sliceThickness) + " d")
          .c_str());
  // the cell frame
  fig->width(2.0);
  const PLFLT fx[] = {xLo, xHi, xHi, xLo, xLo};
  const PLFLT fz[] = {zLo, zLo, zHi, zHi, zLo};
  fig->line(5, fx, fz);
  // continuous red (the threshold) to blue (the largest force)
  const PLFLT stops[] = {0.0, 1.0}, red[] = {0.85, 0.12}, green[] = {0.12, 0.2},
              blue[] = {0.12, 0.85};
  fig->scmap1n(256);
  fig->scmap1l(true, 2, stops, red, green, blue, nullptr);
  fig->width(1.6);
  std::sort(segments.begin(), segments.end(),
            [](const Segment& a, const Segment& b) { return a.value < b.value; });
  for (const Segment& s : segments) {
    fig->col1(std::clamp((s.value - cut) / (top - cut), 0.0, 1.0));
    fig->join(s.x0, s.z0, s.x1, s.z1);
  }
  fig->col0(kBlack);
  fig->mtex("b", 4.2, 1.0, 1.0, (std::to_string(segments.size()) + " bonds").c_str());
  // colour bar
  fig->vpor(0.86, 0.89, 0.09, 0.94);
  fig->wind(0.0, 1.0, cut, top);
  constexpr int kBands = 64;
  for (int k = 0; k < kBands; ++k) {
    const double v0 = cut + (top - cut) * k / kBands, v1 = cut + (top - cut) * (k + 1) / kBands;
    const PLFLT bx[] = {0.0, 1.0, 1.0, 0.0}, by[] = {v0, v0, v1, v1};
    fig->col1((k + 0.5) / kBands);
    fig->fill(4, bx, by);
  }
  fig->col0(kBlack);
  fig->width(1.0);
  fig->box("bc", 0.0, 0, "bcmstv", 0.0, 0);
  fig->mtex("r", 4.5, 0.5, 0.5,
            depthNormalised ? "f#dn#u (depth-normalised)" : "F#dn#u / <F#dn#u>");
  return fig.svg();
}

/// Writes text to path through a temporary file in the same directory (created exclusively,
/// so never through a planted file) and a rename.
void writeAtomically(const std::filesystem::path& path, const std::string& text) {
  static std::atomic<unsigned> counter{0};
  const std::filesystem::path tmp =
      path.string() + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd < 0) throw std::runtime_error("renderPlots: cannot write " + tmp.string());
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n <= 0) break;
    done += static_cast<std::size_t>(n);
  }
  const bool closed = ::close(fd) == 0;
  if (done != text.size() || !closed || std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::filesystem::remove(tmp);
    throw std::runtime_error("renderPlots: cannot write " + path.string());
  }
}

}  // namespace

std::vector<Picture> drawPlots(const schema::Packing& packing, const schema::Statistics& stats,
                               const AnalysisConfig& config) {
  config.validate();
  const std::lock_guard<std::mutex> lock(plplotMutex());
  const PlotContext context{packing, stats, config};
  std::vector<Picture> pictures;
  for (const StatisticEntry* entry : statisticEntries()) entry->draw(context, pictures);
  pictures.push_back({"force_network", plotForceNetwork(packing, config, true)});
  pictures.push_back({"force_network_absolute", plotForceNetwork(packing, config, false)});
  return pictures;
}

std::vector<std::string> renderPlots(const schema::Packing& packing,
                                     const schema::Statistics& stats, const std::string& dir,
                                     const AnalysisConfig& config) {
  std::vector<Picture> pictures = drawPlots(packing, stats, config);
  std::filesystem::create_directories(dir);
  std::vector<std::string> written;
  for (const Picture& picture : pictures) {
    const std::filesystem::path path = std::filesystem::path(dir) / (picture.name + ".svg");
    writeAtomically(path, picture.svg);
    written.push_back(path.string());
  }
  return written;
}

std::string drawSmallForcePlot(const schema::ParameterSweep& sweep, double fMax) {
  const std::lock_guard<std::mutex> lock(plplotMutex());
  Figure fig(720, 540);
  double ymax = 0.0;
  for (const schema::StatisticsAggregate& a : sweep.aggregates) {
    auto it = a.curves.find("pfn.p");
    if (it == a.curves.end()) continue;
    for (std::size_t k = 0; k < it->second.x.size(); ++k) {
      if (it->second.x[k] <= fMax && std::isfinite(it->second.mean[k]))
        ymax = std::max(ymax, it->second.mean[k] + (std::isfinite(it->second.standardError[k])
                                                        ? it->second.standardError[k]
                                                        : 0.0));
    }
  }
  axes(fig, 0.0, fMax, 0.0, ymax > 0.0 ? 1.1 * ymax : 1.0, false,
       "normal force f#dn#u (depth-normalised)", "probability density P(f#dn#u)",
       "small-force region of P(f#dn#u) across " + sweep.parameter);
  std::vector<LegendEntry> entries;
  for (std::size_t v = 0; v < sweep.aggregates.size(); ++v) {
    auto it = sweep.aggregates[v].curves.find("pfn.p");
    if (it == sweep.aggregates[v].curves.end()) continue;
    const schema::AggregatedCurve& c = it->second;
    const PLINT colour = kSeriesColours[v % std::size(kSeriesColours)];
    std::vector<double> x, y;
    std::vector<PLFLT> ex, elo, ehi;
    for (std::size_t k = 0; k < c.x.size(); ++k) {
      if (c.x[k] > fMax) continue;
      x.push_back(c.x[k]);
      y.push_back(c.mean[k]);
      if (std::isfinite(c.mean[k]) && std::isfinite(c.standardError[k])) {
        ex.push_back(c.x[k]);
        elo.push_back(c.mean[k] - c.standardError[k]);
        ehi.push_back(c.mean[k] + c.standardError[k]);
      }
    }
    polyline(fig, x, y, colour, 1 + static_cast<PLINT>(v % 4), 2.0);
    fig->col0(colour);
    if (!ex.empty()) fig->erry(static_cast<PLINT>(ex.size()), ex.data(), elo.data(), ehi.data());
    entries.push_back(LegendEntry{sweep.parameter + " = " + format("%.3g", sweep.values[v]) + " (" +
                                      std::to_string(sweep.aggregates[v].samples) + " seeds)",
                                  colour, true, 1 + static_cast<PLINT>(v % 4), 2.0});
  }
  legend(fig, entries, PL_POSITION_TOP | PL_POSITION_RIGHT | PL_POSITION_INSIDE);
  return fig.svg();
}

std::vector<std::string> renderStudyPlots(const schema::ParameterSweep& sweep,
                                          const std::string& dir, double fMax) {
  const std::string svg = drawSmallForcePlot(sweep, fMax);
  std::filesystem::create_directories(dir);
  const std::filesystem::path path = std::filesystem::path(dir) / "pfn_small_force.svg";
  writeAtomically(path, svg);
  return {path.string()};
}

namespace {

/// One series ("dt" or "kn") of quantity q on the speed-accuracy chart: the errors joined
/// (solid for dt, dashed for kn), their markers, squares on the Pareto front.
void drawErrorSeries(Figure& fig, const std::vector<schema::SpeedAccuracyRun>& runs,
                     const std::string& series, const std::string& q, PLINT colour,
                     double errorFloor) {
  std::vector<double> x, y;
  std::vector<PLFLT> px, py, fx, fy;
  for (const auto& r : runs) {
    if (r.series != series) continue;
    const auto e = r.errors.find(q);
    if (e == r.errors.end() || !std::isfinite(e->second) || !std::isfinite(r.wallSeconds)) continue;
    x.push_back(std::log10(r.wallSeconds));
    y.push_back(std::log10(std::max(e->second, errorFloor)));
    px.push_back(x.back());
    py.push_back(y.back());
    const auto p = r.pareto.find(q);
    if (p != r.pareto.end() && p->second) {
      fx.push_back(x.back());
      fy.push_back(y.back());
    }
  }
  polyline(fig, x, y, colour, series == "dt" ? 1 : 2, 1.5);
  fig->col0(colour);
  if (!px.empty())
    fig->poin(static_cast<PLINT>(px.size()), px.data(), py.data(), series == "dt" ? 4 : 7);
  fig->col0(kBlack);
  if (!fx.empty()) fig->poin(static_cast<PLINT>(fx.size()), fx.data(), fy.data(), 6);
}

/// The runs without a result and why ("k_n/2 refused; ..."), empty when every run succeeded.
std::string runsWithoutResult(const std::vector<schema::SpeedAccuracyRun>& runs) {
  std::string missing;
  for (const auto& r : runs) {
    if (r.state == "succeeded") continue;
    if (!missing.empty()) missing += "; ";
    missing += r.series == "kn" ? "k#dn#u/" + format("%.3g", 1.0 / r.knFactor)
                                : "t#dcol#u/" + format("%.3g", r.stepsPerCollision);
    const bool refused = r.diagnostic.find("critical time step") != std::string::npos;
    missing += r.state == "failed" ? (refused ? " refused" : " stopped by a guard") : " " + r.state;
  }
  return missing;
}

}  // namespace

std::string renderSpeedAccuracyChart(const std::vector<schema::SpeedAccuracyRun>& runs,
                                     const std::string& title) {
  constexpr double kFloor = 1e-6;
  const std::lock_guard<std::mutex> lock(plplotMutex());
  Figure fig(900, 620);
  const auto& quantities = schema::speedAccuracyQuantities();
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY,
         reference = schema::kNotANumber;
  for (const auto& r : runs) {
    if (!std::isfinite(r.wallSeconds) || r.wallSeconds <= 0.0) continue;
    const double x = std::log10(r.wallSeconds);
    xmin = std::min(xmin, x);
    xmax = std::max(xmax, x);
    if (r.series == "reference") {
      reference = x;
      continue;
    }
    if (r.series == "seed") continue;
    for (const auto& [q, e] : r.errors) {
      if (!std::isfinite(e)) continue;
      const double y = std::log10(std::max(e, kFloor));
      ymin = std::min(ymin, y);
      ymax = std::max(ymax, y);
    }
  }
  if (!std::isfinite(xmin)) xmin = -1.0, xmax = 1.0;
  if (!std::isfinite(ymax)) ymin = -6.0, ymax = 0.0;
  xmin = std::floor(xmin - 0.05);
  xmax = std::ceil(xmax + 0.05);
  ymin = std::floor(ymin);
  ymax = std::ceil(ymax + 0.01);
  if (ymin == ymax) ymin -= 1.0;
  // the axes on the left two thirds, the legend to their right
  fig->col0(kBlack);
  fig->adv(0);
  fig->vpor(0.08, 0.62, 0.17, 0.92);
  fig->wind(xmin, xmax, ymin, ymax);
  fig->box("bcnstl", 0.0, 0, "bcnstvl", 0.0, 0);
  fig->lab("wall time of the run [s]", "error against the reference", title.c_str());
  if (std::isfinite(reference)) {
    const std::vector<double> rx{reference, reference}, ry{ymin, ymax};
    polyline(fig, rx, ry, kGrey, 2, 1.0);
  }
  std::vector<LegendEntry> entries;
  for (std::size_t qi = 0; qi < quantities.size(); ++qi) {
    const std::string& q = quantities[qi];
    const PLINT colour = kSeriesColours[qi % std::size(kSeriesColours)];
    for (const char* series : {"dt", "kn"}) drawErrorSeries(fig, runs, series, q, colour, kFloor);
    LegendEntry entry{q, colour, true, 1, 1.5};
    entries.push_back(entry);
  }
  // the seed run: the chaos of the pour, drawn as a horizontal dotted line per quantity
  for (const auto& r : runs) {
    if (r.series != "seed") continue;
    for (std::size_t qi = 0; qi < quantities.size(); ++qi) {
      const auto e = r.errors.find(quantities[qi]);
      if (e == r.errors.end() || !std::isfinite(e->second) || e->second <= 0.0) continue;
      const double y = std::log10(std::max(e->second, kFloor));
      if (y < ymin || y > ymax) continue;
      polyline(fig, {xmin, xmax}, {y, y}, kSeriesColours[qi % std::size(kSeriesColours)], 3, 1.0);
    }
  }
  entries.push_back(LegendEntry{"flat: another seed (chaos floor)", kBlack, true, 3, 1.0});
  entries.push_back(LegendEntry{"circles: dt series", kBlack, false});
  entries.push_back(LegendEntry{"triangles: k#dn#u series (dashed)", kBlack, false});
  entries.push_back(LegendEntry{"squares: on the Pareto front", kBlack, false});
  entries.push_back(LegendEntry{"exact zeros drawn at 1e-6", kBlack, false});
  entries.push_back(LegendEntry{"reference run (dashed)", kGrey, true, 2, 1.0});
  fig->schr(0.0, 0.75);
  legend(fig, entries, PL_POSITION_RIGHT | PL_POSITION_OUTSIDE);
  // runs with no result: where the engine refused or stopped them
  const std::string missing = runsWithoutResult(runs);
  if (!missing.empty()) {
    fig->col0(kRed);
    fig->mtex("b", 5.5, 0.0, 0.0, ("no result: " + missing).c_str());
  }
  return fig.svg();
}

std::string renderStabilityMap(const schema::StabilityMap& map) {
  const std::lock_guard<std::mutex> lock(plplotMutex());
  // one panel per law and one for the legend
  Figure fig(1500, 560, static_cast<PLINT>(map.laws.size() + 1));
  for (const schema::StabilityLaw& law : map.laws) {
    double xmax = 0.0, ymax = 0.0;
    for (const auto& p : law.points) {
      xmax = std::max(xmax, p.dtFraction);
      ymax = std::max(ymax, p.gammaDt);
    }
    const bool hooke = law.law == schema::ContactLaw::Hooke;
    fig->col0(kBlack);
    fig->env(0.0, xmax * 1.04, -0.01 * ymax, ymax * 1.08, 0, 0);
    const std::string title =
        std::string(hooke ? "Hooke" : "Hertz") + ", 2/#gw = " + format("%.3g", law.dtUnit) +
        " #gt" + (hooke ? "" : " (at #gd = " + format("%.3g", law.referenceOverlap) + ")");
    fig->lab("dt / (2/#gw)", "#gg#dn#u dt", title.c_str());
    // each probe, by what happened
    struct Class {
      PLINT colour;
      PLINT symbol;
      std::vector<PLFLT> x, y;
    };
    Class accurate{kGreen, 17, {}, {}}, fair{kBlue, 17, {}, {}}, poor{kOrange, 17, {}, {}},
        grows{kRed, 17, {}, {}}, stopped{kBlack, 5, {}, {}}, stuck{kGrey, 4, {}, {}},
        collision{kPurple, 2, {}, {}};
    for (const auto& p : law.points) {
      Class* c = &poor;
      if (p.stopped)
        c = &stopped;
      else if (p.collisionStopped)
        c = &collision;
      else if (!std::isfinite(p.restitution))
        c = &stuck;
      else if (std::isfinite(p.energyGrowth) && p.energyGrowth > map.energyThreshold)
        c = &grows;
      else if (std::isfinite(p.restitutionError) && p.restitutionError < 0.01)
        c = &accurate;
      else if (std::isfinite(p.restitutionError) && p.restitutionError < 0.10)
        c = &fair;
      c->x.push_back(p.dtFraction);
      c->y.push_back(p.gammaDt);
    }
    for (Class* c : {&accurate, &fair, &poor, &grows, &stopped, &stuck, &collision}) {
      fig->col0(c->colour);
      if (!c->x.empty())
        fig->poin(static_cast<PLINT>(c->x.size()), c->x.data(), c->y.data(), c->symbol);
    }
    auto line = [&](auto member, PLINT colour, PLINT style, double width) {
      std::vector<double> x, y;
      for (const auto& b : law.boundaries) {
        x.push_back(b.*member);
        y.push_back(b.gammaDt);
      }
      polyline(fig, x, y, colour, style, width);
    };
    line(&schema::StabilityBoundaries::restitution1, kGreen, 2, 2.0);
    line(&schema::StabilityBoundaries::restitution10, kBlue, 2, 2.0);
    line(&schema::StabilityBoundaries::refused, kGrey, 1, 5.0);
    line(&schema::StabilityBoundaries::analytic, kPurple, 3, 2.0);
    line(&schema::StabilityBoundaries::energyGrows, kRed, 1, 2.0);
    line(&schema::StabilityBoundaries::blowUp, kBlack, 2, 1.5);
  }
  {
    fig->adv(0);
    fig->vpor(0.0, 1.0, 0.0, 1.0);
    fig->wind(0.0, 1.0, 0.0, 1.0);
    std::vector<LegendEntry> entries{{"e error < 1 %", kGreen, false},
                                     {"e error 1-10 %", kBlue, false},
                                     {"e error > 10 %", kOrange, false},
                                     {"energy grows", kRed, false},
                                     {"held contact stopped by a guard (x)", kBlack, false},
                                     {"a collision stopped by a guard (+)", kPurple, false},
                                     {"no bounce (overdamped, o)", kGrey, false},
                                     {"e error = 1 %", kGreen, true, 2, 2.0},
                                     {"e error = 10 %", kBlue, true, 2, 2.0},
                                     {"energy starts to grow", kRed, true, 1, 2.0},
                                     {"guard stops the run", kBlack, true, 2, 1.5},
                                     {"engine refuses dt", kGrey, true, 1, 5.0},
                                     {"analytic sqrt(1 - #gg#deff#u dt/2)", kPurple, true, 3, 2.0}};
    for (std::size_t k = 0; k < 7; ++k) entries[k].symbol = true;
    fig->schr(0.0, 0.75);
    legend(fig, entries, PL_POSITION_TOP | PL_POSITION_LEFT | PL_POSITION_INSIDE);
    fig->col0(kBlack);
    fig->mtex("b", -4.0, 0.02, 0.0, "e: head-on collision vs the damped oscillator");
    fig->mtex("b", -2.5, 0.02, 0.0, "(Hertz: vs dt = 0.002 (2/#gw)), mean over 8 phases;");
    fig->mtex("b", -1.0, 0.02, 0.0,
              ("energy: a held contact over " + std::to_string(map.periods) + " periods").c_str());
  }
  return fig.svg();
}

void renderSpeedAccuracyChart(const std::vector<schema::SpeedAccuracyRun>& runs,
                              const std::string& path, const std::string& title) {
  writeAtomically(path, renderSpeedAccuracyChart(runs, title));
}

void renderStabilityMap(const schema::StabilityMap& map, const std::string& path) {
  writeAtomically(path, renderStabilityMap(map));
}

}  // namespace granular::analysis
