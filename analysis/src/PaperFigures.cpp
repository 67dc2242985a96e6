// The paper's figures redrawn from a study's series: seed means with standard-error bars
// (analysis::aggregate over each point's seeds), the paper's axes and one curve per mu, N, law
// or scene. Drawn in memory under plplotMutex(), as every picture.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "PlotKit.hpp"
#include "granular/analysis/Aggregate.hpp"
#include "granular/analysis/ForceLaw.hpp"
#include "granular/analysis/Reproduction.hpp"

namespace granular::analysis {

namespace {

using schema::kNotANumber;

const std::vector<PaperFigure> kFigures = {
    {"fig1",
     1,
     "P(f_n), mu = 0.5: (a) Hertz 20x20 against Hooke 40x40; (b) periodic against cylinder",
     {kSeriesHertz, kSeriesFlat, kSeriesSize, kSeriesCylinder}},
    {"fig2",
     2,
     "P(f_n), Hooke, N = 128000, mu = 0.5, flat 40x40 base: full and partial, Eq. (1) fits",
     {kSeriesFlat}},
    {"fig3", 3, "P(f_t), mu = 0.5, by system size; Eq. (1) fit for the largest", {kSeriesSize}},
    {"fig4", 4, "P(f_n) at small forces for mu = 0, 0.1, 0.5", {kSeriesFriction}},
    {"fig5", 5, "P(f_t) at small forces for mu = 0.1, 0.5", {kSeriesFriction}},
    {"fig6",
     6,
     "force-force correlation F(r): mu = 0 and mu = 0.5 (normal), mu = 0.5 (tangential)",
     {kSeriesFriction}},
    {"fig7", 7, "contact angle distribution P(theta) for mu = 0, 0.1, 0.5", {kSeriesFriction}},
    {"fig8", 8, "P(theta), mu = 0.5: all contacts and f_n > f_cut = 2", {kSeriesFriction}},
    {"fig9", 9, "strong and weak networks against f_cut, mu = 0.5", {kSeriesFriction}},
    {"fig11", 11, "coordination z of the sub-network f_n > f_cut, by mu", {kSeriesFriction}},
    {"fig12", 12, "g(r) of the contact points: mu = 0 and mu = 0.5", {kSeriesFriction}},
    {"fig13",
     13,
     "force networks of the flat 40x40 base, N = 128000, mu = 0.5: F > 2 F̄ and f > 2",
     {kSeriesFlat}},
};

/// One curve of a panel: the seed mean and its standard errors.
struct Curve {
  std::string label;
  std::vector<double> x, y, se;
  PLINT colour = kBlue;
  PLINT style = 1;  ///< line style; 0: no line
  double width = 2.0;
  PLINT symbol = 0;  ///< PLplot symbol, 0: none (17 filled circle, 4 open circle)
};

/// One set of axes and its curves.
struct Panel {
  std::string title, xlabel, ylabel;
  double xmin = 0.0, xmax = 1.0, ymin = 0.0, ymax = 1.0;  ///< y in log10 when logY
  bool logY = false;
  std::vector<Curve> curves;
  std::vector<std::string> missing;  ///< points without data, said under the axes
  PLINT legendPosition = PL_POSITION_TOP | PL_POSITION_RIGHT | PL_POSITION_INSIDE;
};

void drawPanel(Figure& fig, const Panel& panel) {
  axes(fig, panel.xmin, panel.xmax, panel.ymin, panel.ymax, panel.logY, panel.xlabel, panel.ylabel,
       panel.title);
  std::vector<LegendEntry> entries;
  for (const Curve& c : panel.curves) {
    std::vector<double> x, y;
    std::vector<PLFLT> ex, lo, hi, px, py;
    for (std::size_t k = 0; k < c.x.size(); ++k) {
      const double v = c.y[k];
      const double e = k < c.se.size() ? c.se[k] : kNotANumber;
      if (c.x[k] < panel.xmin || c.x[k] > panel.xmax) continue;
      if (panel.logY) {
        x.push_back(c.x[k]);
        y.push_back(v > 0.0 ? std::log10(v) : kNotANumber);
        if (!(v > 0.0)) continue;
        if (std::isfinite(e)) {
          ex.push_back(c.x[k]);
          lo.push_back(std::log10(std::max(v - e, 0.1 * v)));
          hi.push_back(std::log10(v + e));
        }
      } else {
        x.push_back(c.x[k]);
        y.push_back(v);
        if (std::isfinite(v) && std::isfinite(e)) {
          ex.push_back(c.x[k]);
          lo.push_back(v - e);
          hi.push_back(v + e);
        }
      }
      if (std::isfinite(y.back())) {
        px.push_back(x.back());
        py.push_back(y.back());
      }
    }
    if (c.style > 0) polyline(fig, x, y, c.colour, c.style, c.width);
    fig->col0(c.colour);
    if (c.symbol > 0 && !px.empty())
      fig->poin(static_cast<PLINT>(px.size()), px.data(), py.data(), c.symbol);
    if (!ex.empty()) fig->erry(static_cast<PLINT>(ex.size()), ex.data(), lo.data(), hi.data());
    LegendEntry entry{c.label, c.colour, c.style > 0, std::max<PLINT>(c.style, 1), c.width};
    entry.symbol = c.symbol > 0;
    entries.push_back(entry);
  }
  fig->schr(0.0, 0.75);
  legend(fig, entries, panel.legendPosition);
  if (!panel.missing.empty()) {
    std::string text = "no data yet: ";
    for (std::size_t k = 0; k < panel.missing.size(); ++k)
      text += (k ? "; " : "") + panel.missing[k];
    fig->col0(kRed);
    fig->mtex("b", 5.2, 0.0, 0.0, text.c_str());
  }
  fig->schr(0.0, 0.85);
  fig->col0(kBlack);
}

const std::vector<SeriesPoint>* seriesOf(const ReproductionData& d, const char* name) {
  const auto it = d.series.find(name);
  return it == d.series.end() ? nullptr : &it->second;
}

/// The point of series with key = value (any point when key is empty: the one of the largest n).
const SeriesPoint* findPoint(const ReproductionData& d, const char* series, const char* key,
                             double value) {
  const auto* points = seriesOf(d, series);
  if (points == nullptr || points->empty()) return nullptr;
  if (key == nullptr) {
    const SeriesPoint* best = &points->front();
    for (const SeriesPoint& p : *points) {
      const auto a = p.values.find("n"), b = best->values.find("n");
      if (a != p.values.end() && b != best->values.end() && a->second > b->second) best = &p;
    }
    return best;
  }
  for (const SeriesPoint& p : *points) {
    const auto v = p.values.find(key);
    if (v != p.values.end() && std::abs(v->second - value) <= 1e-9 * std::max(1.0, value))
      return &p;
  }
  return nullptr;
}

/// The seed aggregate's curve `key` of a point as a Curve; nullopt (and a line in missing)
/// without samples.
std::optional<Curve> curveOf(const SeriesPoint* p, const std::string& key, const std::string& label,
                             std::vector<std::string>& missing, double yScale = 1.0) {
  if (p == nullptr || p->samples.empty()) {
    missing.push_back(label);
    return std::nullopt;
  }
  const schema::StatisticsAggregate a = aggregate(p->samples);
  const auto it = a.curves.find(key);
  if (it == a.curves.end()) {
    missing.push_back(label + " (no " + key + ")");
    return std::nullopt;
  }
  Curve c;
  c.label = label + " (" + std::to_string(p->samples.size()) + " seeds)";
  c.x = it->second.x;
  for (std::size_t k = 0; k < it->second.mean.size(); ++k) {
    c.y.push_back(it->second.mean[k] * yScale);
    c.se.push_back(it->second.standardError[k] * yScale);
  }
  return c;
}

/// The Eq. (1) curve of the seed-mean fit of a distribution (its name, e.g. "pfn").
std::optional<Curve> fitCurveOf(const SeriesPoint* p, const std::string& name, double fMax,
                                double yScale) {
  if (p == nullptr || p->samples.empty()) return std::nullopt;
  const schema::StatisticsAggregate agg = aggregate(p->samples);
  auto scalar = [&](const std::string& k) {
    const auto it = agg.scalars.find(name + ".fit." + k);
    return it == agg.scalars.end() ? kNotANumber : it->second.mean;
  };
  const double a = scalar("a"), b = scalar("b"), beta = scalar("beta");
  if (!std::isfinite(a) || !std::isfinite(b) || !std::isfinite(beta)) return std::nullopt;
  Curve c;
  c.label = "Eq. (1): a = " + format("%.3g", a) + ", b = " + format("%.3g", b) +
            ", #gb = " + format("%.3g", beta);
  for (int k = 0; k <= 300; ++k) {
    const double f = fMax * k / 300.0;
    c.x.push_back(f);
    c.y.push_back(forceLawDensity(f, a, b, beta) * yScale);
  }
  c.colour = kBlack;
  c.width = 1.5;
  return c;
}

std::string muLabel(double mu) { return "#gm = " + format("%.3g", mu); }

void add(Panel& panel, std::optional<Curve> c, PLINT colour, PLINT style, PLINT symbol = 0,
         double width = 2.0) {
  if (!c) return;
  c->colour = colour;
  c->style = style;
  c->symbol = symbol;
  c->width = width;
  panel.curves.push_back(std::move(*c));
}

Panel logForcePanel(const std::string& title, const std::string& xlabel) {
  Panel p;
  p.title = title;
  p.xlabel = xlabel;
  p.ylabel = "P(f)";
  p.xmin = 0.0;
  p.xmax = 6.0;
  p.ymin = -4.0;
  p.ymax = 0.5;
  p.logY = true;
  p.legendPosition = PL_POSITION_BOTTOM | PL_POSITION_LEFT | PL_POSITION_INSIDE;
  return p;
}

const double kMus[] = {0.0, 0.1, 0.5};

std::string fig1(const ReproductionData& d) {
  Figure fig(1300, 540, 2);
  Panel a = logForcePanel("(a) Hertz 20d#[0x00d7]20d against Hooke 40d#[0x00d7]40d",
                          "normal force f#dn#u");
  const SeriesPoint* hertz = findPoint(d, kSeriesHertz, nullptr, 0.0);
  const SeriesPoint* flat = findPoint(d, kSeriesFlat, nullptr, 0.0);
  add(a, curveOf(hertz, "pfn.p", hertz ? hertz->scene : "hertz", a.missing), kRed, 0, 17);
  add(a, curveOf(flat, "pfn.p", flat ? flat->scene : "flat", a.missing), kBlue, 1);
  drawPanel(fig, a);
  Panel b = logForcePanel("(b) periodic against cylinder D = 20d", "normal force f#dn#u");
  const SeriesPoint* periodic = findPoint(d, kSeriesSize, nullptr, 0.0);
  const SeriesPoint* cylinder = findPoint(d, kSeriesCylinder, nullptr, 0.0);
  const std::string pl = periodic ? periodic->scene : "size";
  const std::string cl = cylinder ? cylinder->scene : "cylinder";
  add(b, curveOf(periodic, "pfn.p", "bulk, " + pl, b.missing), kBlue, 1);
  add(b, curveOf(periodic, "pfn_base.p", "base, " + pl, b.missing), kGreen, 0, 4);
  add(b, curveOf(cylinder, "pfn.p", "bulk, " + cl, b.missing), kRed, 2);
  add(b, curveOf(cylinder, "pfn_wall.p", "side wall, " + cl, b.missing), kOrange, 0, 5);
  drawPanel(fig, b);
  return fig.svg();
}

std::string fig2(const ReproductionData& d) {
  Figure fig(760, 560);
  Panel p = logForcePanel("P(f#dn#u): full (filled) and partial (open, shifted #[0x00d7]10)",
                          "normal force f#dn#u");
  p.ymax = 1.5;
  const SeriesPoint* flat = findPoint(d, kSeriesFlat, nullptr, 0.0);
  const std::string l = flat ? flat->scene : "flat";
  add(p, curveOf(flat, "pfn.p", "full, " + l, p.missing), kBlue, 0, 17);
  add(p, fitCurveOf(flat, "pfn", p.xmax, 1.0), kBlue, 1, 0, 1.5);
  add(p, curveOf(flat, "pfn_partial.p", "partial (F#dn#u > mg), #[0x00d7]10", p.missing, 10.0),
      kRed, 0, 4);
  add(p, fitCurveOf(flat, "pfn_partial", p.xmax, 10.0), kRed, 1, 0, 1.5);
  drawPanel(fig, p);
  return fig.svg();
}

std::string fig3(const ReproductionData& d) {
  Figure fig(760, 560);
  Panel p = logForcePanel("P(f#dt#u), #gm = 0.5, by system size", "tangential force f#dt#u");
  const auto* points = seriesOf(d, kSeriesSize);
  if (points) {
    std::size_t k = 0;
    for (const SeriesPoint& pt : *points) {
      add(p, curveOf(&pt, "pft.p", pt.label, p.missing),
          kSeriesColours[k % std::size(kSeriesColours)], 0, k % 2 ? 4 : 17);
      ++k;
    }
  }
  const SeriesPoint* largest = findPoint(d, kSeriesSize, nullptr, 0.0);
  add(p, fitCurveOf(largest, "pft", p.xmax, 1.0), kBlack, 1, 0, 1.5);
  drawPanel(fig, p);
  return fig.svg();
}

Panel byMu(const ReproductionData& d, const std::string& key, Panel p, bool frictional) {
  std::size_t k = 0;
  for (double mu : kMus) {
    if (frictional && mu == 0.0) continue;
    const SeriesPoint* pt = findPoint(d, kSeriesFriction, "mu", mu);
    add(p, curveOf(pt, key, muLabel(mu), p.missing), kSeriesColours[k % std::size(kSeriesColours)],
        1 + static_cast<PLINT>(k));
    ++k;
  }
  return p;
}

Panel linear(const std::string& title, const std::string& xlabel, const std::string& ylabel,
             double xmin, double xmax) {
  Panel p;
  p.title = title;
  p.xlabel = xlabel;
  p.ylabel = ylabel;
  p.xmin = xmin;
  p.xmax = xmax;
  return p;
}

/// The y range of a panel's curves inside its x range (from 0 unless negative), padded.
void fitY(Panel& p, double floor = 0.0) {
  double hi = -INFINITY, lo = floor;
  for (const Curve& c : p.curves) {
    for (std::size_t k = 0; k < c.x.size(); ++k) {
      if (c.x[k] < p.xmin || c.x[k] > p.xmax || !std::isfinite(c.y[k])) continue;
      const double e = std::isfinite(c.se[k]) ? c.se[k] : 0.0;
      hi = std::max(hi, c.y[k] + e);
      lo = std::min(lo, c.y[k] - e);
    }
  }
  p.ymin = lo;
  p.ymax = std::isfinite(hi) && hi > lo ? hi + 0.08 * (hi - lo) : lo + 1.0;
}

std::string smallForces(const ReproductionData& d, const std::string& key, bool frictional,
                        const std::string& symbol) {
  Figure fig(760, 560);
  Panel p = byMu(d, key,
                 linear("P(" + symbol + ") at small forces, by #gm", "force " + symbol,
                        "P(" + symbol + ")", 0.0, 1.5),
                 frictional);
  fitY(p);
  drawPanel(fig, p);
  return fig.svg();
}

std::string fig6(const ReproductionData& d) {
  Figure fig(760, 560);
  Panel p = linear("spatial force-force correlation, bulk", "r [d]", "F(r)", 0.0, 5.0);
  const SeriesPoint* mu0 = findPoint(d, kSeriesFriction, "mu", 0.0);
  const SeriesPoint* mu5 = findPoint(d, kSeriesFriction, "mu", 0.5);
  add(p, curveOf(mu0, "force_correlation.normal", "f#dn#u, #gm = 0", p.missing), kBlue, 0, 4);
  add(p, curveOf(mu5, "force_correlation.normal", "f#dn#u, #gm = 0.5", p.missing), kRed, 1);
  add(p, curveOf(mu5, "force_correlation.tangential", "f#dt#u, #gm = 0.5", p.missing), kGreen, 3);
  fitY(p);
  drawPanel(fig, p);
  return fig.svg();
}

std::string fig7(const ReproductionData& d) {
  Figure fig(760, 560);
  Panel p = byMu(d, "contact_angles.all",
                 linear("contact angles, bulk", "#gh [deg]", "P(#gh) [1/deg]", 0.0, 90.0), false);
  p.legendPosition = PL_POSITION_TOP | PL_POSITION_LEFT | PL_POSITION_INSIDE;
  fitY(p);
  drawPanel(fig, p);
  return fig.svg();
}

std::string fig8(const ReproductionData& d) {
  Figure fig(760, 560);
  Panel p = linear("contact angles, #gm = 0.5", "#gh [deg]", "P(#gh) [1/deg]", 0.0, 90.0);
  p.legendPosition = PL_POSITION_TOP | PL_POSITION_LEFT | PL_POSITION_INSIDE;
  const SeriesPoint* mu5 = findPoint(d, kSeriesFriction, "mu", 0.5);
  add(p, curveOf(mu5, "contact_angles.all", "all contacts", p.missing), kBlue, 1);
  add(p, curveOf(mu5, "contact_angles.strong", "f#dn#u > f#dcut#u", p.missing), kRed, 2);
  fitY(p);
  drawPanel(fig, p);
  return fig.svg();
}

std::string fig9(const ReproductionData& d) {
  Figure fig(760, 560);
  Panel p = linear("strong and weak networks, #gm = 0.5", "f#dcut#u", "fraction", 0.0, 5.0);
  p.ymin = 0.0;
  p.ymax = 1.05;
  p.legendPosition = PL_POSITION_RIGHT | PL_POSITION_INSIDE;
  const SeriesPoint* mu5 = findPoint(d, kSeriesFriction, "mu", 0.5);
  add(p, curveOf(mu5, "networks.force_above", "force share f#dn#u > f#dcut#u", p.missing), kBlue, 1,
      0, 3.5);
  add(p, curveOf(mu5, "networks.contacts_above", "contacts f#dn#u > f#dcut#u", p.missing), kBlue, 1,
      0, 1.0);
  add(p, curveOf(mu5, "networks.force_below", "force share f#dn#u < f#dcut#u", p.missing), kRed, 2,
      0, 3.5);
  add(p, curveOf(mu5, "networks.contacts_below", "contacts f#dn#u < f#dcut#u", p.missing), kRed, 2,
      0, 1.0);
  drawPanel(fig, p);
  // the arrow: from the f_cut that half the contacts exceed up to the force share they carry
  if (p.curves.size() >= 2) {
    const Curve& force = p.curves[0];
    const Curve& contacts = p.curves[1];
    for (std::size_t k = 1; k < contacts.x.size(); ++k) {
      if (!(contacts.y[k - 1] >= 0.5 && contacts.y[k] <= 0.5 && contacts.y[k - 1] > contacts.y[k]))
        continue;
      const double t = (contacts.y[k - 1] - 0.5) / (contacts.y[k - 1] - contacts.y[k]);
      const double x = contacts.x[k - 1] + t * (contacts.x[k] - contacts.x[k - 1]);
      const double share = force.y[k - 1] + t * (force.y[k] - force.y[k - 1]);
      polyline(fig, {x, x}, {0.5, share}, kBlack, 1, 1.5);
      const PLFLT ax[] = {x}, ay[] = {share};
      fig->col0(kBlack);
      fig->poin(1, ax, ay, 30);
      fig->schr(0.0, 0.7);
      fig->ptex(
          2.3, 0.27, 1.0, 0.0, 0.0,
          ("arrow: 50 % of the contacts, " + format("%.0f", 100.0 * share) + " % of the force")
              .c_str());
      fig->schr(0.0, 0.85);
      break;
    }
  }
  return fig.svg();
}

std::string fig11(const ReproductionData& d) {
  Figure fig(760, 560);
  Panel p =
      byMu(d, "networks.coordination",
           linear("coordination of the sub-network f#dn#u > f#dcut#u", "f#dcut#u", "z", 0.0, 5.0),
           false);
  fitY(p);
  drawPanel(fig, p);
  return fig.svg();
}

std::string fig12(const ReproductionData& d) {
  Figure fig(760, 560);
  Panel p = linear("g(r) of the contact points, bulk", "r [d]", "g(r)", 0.0, 5.0);
  const SeriesPoint* mu0 = findPoint(d, kSeriesFriction, "mu", 0.0);
  const SeriesPoint* mu5 = findPoint(d, kSeriesFriction, "mu", 0.5);
  add(p, curveOf(mu0, "contact_rdf.g", "#gm = 0", p.missing), kBlue, 0, 4);
  add(p, curveOf(mu5, "contact_rdf.g", "#gm = 0.5", p.missing), kRed, 1);
  fitY(p);
  drawPanel(fig, p);
  return fig.svg();
}

/// The width and height of an SVG's root element in user units (0 when absent).
std::pair<double, double> svgSize(const std::string& svg) {
  const std::string root = svg.substr(0, svg.find('>', svg.find("<svg")));
  auto attribute = [&](const char* name) {
    const std::string key = std::string(" ") + name + "=\"";
    const auto at = root.find(key);
    if (at == std::string::npos) return 0.0;
    return std::atof(root.c_str() + at + key.size());
  };
  return {attribute("width"), attribute("height")};
}

std::string fig13(const ReproductionData& d) {
  if (d.networkAbsoluteSvg.empty() || d.networkNormalisedSvg.empty()) {
    Figure fig(760, 300);
    Panel p = linear("force networks", "x [d]", "z [d]", 0.0, 1.0);
    p.missing.push_back("no succeeded job in the series flat");
    drawPanel(fig, p);
    return fig.svg();
  }
  const std::string left = embeddableSvg(d.networkAbsoluteSvg, "absolute");
  const std::string right = embeddableSvg(d.networkNormalisedSvg, "normalised");
  const auto [w1, h1] = svgSize(left);
  const auto [w2, h2] = svgSize(right);
  const double width = w1 + w2, height = std::max(h1, h2) + 30.0;
  std::string out =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" "
      "width=\"" +
      format("%.0f", width) + "\" height=\"" + format("%.0f", height) + "\" viewBox=\"0 0 " +
      format("%.0f", width) + " " + format("%.0f", height) +
      "\">\n<text x=\"10\" y=\"20\" font-family=\"sans-serif\" font-size=\"16\">"
      "Fig. 13, job " +
      d.networkJob + ": (left) F > 2 F&#772;, (right) f > 2</text>\n";
  out += "<g transform=\"translate(0,30)\">" + left + "</g>\n";
  out += "<g transform=\"translate(" + format("%.0f", w1) + ",30)\">" + right + "</g>\n</svg>\n";
  return out;
}

}  // namespace

std::string embeddableSvg(const std::string& svg, const std::string& idPrefix) {
  const auto start = svg.find("<svg");
  if (start == std::string::npos) return std::string();
  std::string out = svg.substr(start);
  // the root's width and height in user units
  const auto rootEnd = out.find('>');
  for (const char* name : {" width=\"", " height=\""}) {
    const auto at = out.find(name);
    if (at == std::string::npos || at > rootEnd) continue;
    const auto close = out.find('"', at + std::char_traits<char>::length(name));
    if (close != std::string::npos && close >= 2 && out.compare(close - 2, 2, "pt") == 0)
      out.erase(close - 2, 2);
  }
  // the ids, and the references to them, made unique in the document
  for (const std::string& from :
       {std::string("id=\""), std::string("url(#"), std::string("href=\"#")}) {
    const std::string to = from + idPrefix + "-";
    std::size_t at = out.find(from);
    while (at != std::string::npos) {
      // "id=" as an attribute of its own, not the end of another attribute's name
      const bool attribute =
          from != "id=\"" || (at > 0 && std::isspace(static_cast<unsigned char>(out[at - 1])));
      if (attribute) out.replace(at, from.size(), to);
      at = out.find(from, at + (attribute ? to.size() : from.size()));
    }
  }
  return out;
}

const std::vector<PaperFigure>& paperFigures() { return kFigures; }

const PaperFigure* paperFigure(const std::string& name) {
  for (const PaperFigure& f : kFigures)
    if (name == f.name) return &f;
  return nullptr;
}

bool hasSeriesFor(const PaperFigure& figure, const std::vector<std::string>& seriesNames) {
  return std::all_of(figure.series.begin(), figure.series.end(), [&](const char* s) {
    return std::find(seriesNames.begin(), seriesNames.end(), s) != seriesNames.end();
  });
}

std::string drawPaperFigure(const std::string& name, const ReproductionData& data) {
  if (paperFigure(name) == nullptr) throw std::invalid_argument("no paper figure " + name);
  if (name == "fig13") return fig13(data);
  const std::lock_guard<std::mutex> lock(plplotMutex());
  if (name == "fig1") return fig1(data);
  if (name == "fig2") return fig2(data);
  if (name == "fig3") return fig3(data);
  if (name == "fig4") return smallForces(data, "pfn.p", false, "f#dn#u");
  if (name == "fig5") return smallForces(data, "pft.p", true, "f#dt#u");
  if (name == "fig6") return fig6(data);
  if (name == "fig7") return fig7(data);
  if (name == "fig8") return fig8(data);
  if (name == "fig9") return fig9(data);
  if (name == "fig11") return fig11(data);
  return fig12(data);
}

}  // namespace granular::analysis
