/// The reproduction of the paper: the verdict rule, the table of the paper's claims, claims
/// evaluated on synthetic series with known answers, and the figures drawn from them.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <string>

#include "granular/analysis/Reproduction.hpp"

using namespace granular;
using namespace granular::analysis;

namespace {

Measurement measured(double mean, double se, std::size_t seeds = 2) {
  Measurement m;
  m.mean = mean;
  m.standardError = se;
  m.seeds = seeds;
  return m;
}

const ClaimResult& resultOf(const std::vector<ClaimResult>& results, const std::string& id) {
  for (const ClaimResult& r : results)
    if (r.claim->id == id) return r;
  throw std::runtime_error("no claim " + id);
}

/// A friction-series point at mu whose seeds have the given phi_bulk.
SeriesPoint frictionPoint(double mu, const std::vector<double>& phis) {
  SeriesPoint p;
  p.values["mu"] = mu;
  p.label = "friction: mu = " + std::to_string(mu);
  for (double phi : phis) {
    schema::Statistics s;
    s.packing.phiBulk = phi;
    p.samples.push_back(s);
  }
  p.jobs = phis.size();
  return p;
}

/// Networks whose contacts_above crosses 1/2 between f_cut = 0 and 1 at 5/6, the force share
/// there being 1 - (5/6)(1 - forceAt1).
schema::ForceNetworks networks(double forceAt1) {
  schema::ForceNetworks n;
  n.fcut = {2.5, 0.0, 1.0};  // in grid order, not sorted
  n.contactsAbove = {0.0, 1.0, 0.4};
  n.contactsBelow = {1.0, 0.0, 0.6};
  n.forceAbove = {0.0, 1.0, forceAt1};
  n.forceBelow = {1.0, 0.0, 1.0 - forceAt1};
  n.largestCluster = {2, 100, 20};
  n.clusters = {5, 1, 5};
  n.coordination = {1.0, 4.0, 2.0};
  n.meanClusterSize = {2.0, 100.0, 10.0};
  n.particles = {10, 100, 50};
  return n;
}

/// Text as PLplot's svg device writes it: every character a hexadecimal character reference.
std::string svgText(const std::string& text) {
  std::string out;
  char buffer[16];
  for (unsigned char c : text) {
    std::snprintf(buffer, sizeof buffer, "&#x%x;", c);
    out += buffer;
  }
  return out;
}

}  // namespace

TEST(Reproduction, ValueClaimsAgreeWithinTwoStandardErrorsOrTheTolerance) {
  // 1.21 +- 0.03 against 1.4: 6.33 standard errors off
  Judgement j = judgeClaim(ClaimKind::Value, 1.4, NAN, 0.005, measured(1.21, 0.03));
  EXPECT_EQ(j.verdict, Verdict::Differs);
  EXPECT_NEAR(j.deviationSe, (1.21 - 1.4) / 0.03, 1e-12);
  EXPECT_DOUBLE_EQ(j.margin, 0.06);
  EXPECT_EQ(judgeClaim(ClaimKind::Value, 1.4, NAN, 0.005, measured(1.35, 0.03)).verdict,
            Verdict::Agrees);
  // a stated tolerance wider than 2 SE decides: beta = 1.5 +- 0.1
  EXPECT_EQ(judgeClaim(ClaimKind::Value, 1.5, NAN, 0.1, measured(1.58, 0.01)).verdict,
            Verdict::Agrees);
  EXPECT_EQ(judgeClaim(ClaimKind::Value, 1.5, NAN, 0.1, measured(1.62, 0.01)).verdict,
            Verdict::Differs);
  // a standard error of 0: the tolerance alone; the deviation in SE is undefined
  const Judgement exact = judgeClaim(ClaimKind::Value, 1.0, NAN, 0.5, measured(1.2, 0.0));
  EXPECT_EQ(exact.verdict, Verdict::Agrees);
  EXPECT_TRUE(
      std::isnan(judgeClaim(ClaimKind::Value, 1.0, NAN, 0.0, measured(1.2, 0.0)).deviationSe));
}

TEST(Reproduction, BoundsAndRanges) {
  EXPECT_EQ(judgeClaim(ClaimKind::Greater, 0.0, NAN, 0.0, measured(0.3, 0.1)).verdict,
            Verdict::Agrees);
  // below the bound, but within 2 SE of it: consistent with the claim
  EXPECT_EQ(judgeClaim(ClaimKind::Greater, 0.0, NAN, 0.0, measured(-0.15, 0.1)).verdict,
            Verdict::Agrees);
  const Judgement below = judgeClaim(ClaimKind::Greater, 0.0, NAN, 0.0, measured(-0.5, 0.1));
  EXPECT_EQ(below.verdict, Verdict::Differs);
  EXPECT_NEAR(below.deviationSe, -5.0, 1e-12);
  EXPECT_DOUBLE_EQ(judgeClaim(ClaimKind::Greater, 0.0, NAN, 0.0, measured(0.5, 0.1)).deviationSe,
                   0.0);
  EXPECT_EQ(judgeClaim(ClaimKind::Less, 3.0, NAN, 0.0, measured(2.5, 0.1)).verdict,
            Verdict::Agrees);
  const Judgement above = judgeClaim(ClaimKind::Less, 3.0, NAN, 0.0, measured(3.5, 0.1));
  EXPECT_EQ(above.verdict, Verdict::Differs);
  EXPECT_NEAR(above.deviationSe, 5.0, 1e-12);
  EXPECT_EQ(judgeClaim(ClaimKind::Range, 1e5, 1e6, 0.0, measured(3e5, 1e3)).verdict,
            Verdict::Agrees);
  const Judgement small = judgeClaim(ClaimKind::Range, 1e5, 1e6, 0.0, measured(683, 13));
  EXPECT_EQ(small.verdict, Verdict::Differs);
  EXPECT_NEAR(small.deviationSe, (683 - 1e5) / 13.0, 1e-6);
}

TEST(Reproduction, NothingIsJudgedWithoutAStandardError) {
  Measurement reasoned = measured(1.0, 0.1);
  reasoned.reason = "too few seeds";
  EXPECT_EQ(judgeClaim(ClaimKind::Value, 1.0, NAN, 0.0, reasoned).verdict, Verdict::NotComputed);
  EXPECT_EQ(judgeClaim(ClaimKind::Value, 1.0, NAN, 0.0, measured(1.0, NAN)).verdict,
            Verdict::NotComputed);
  EXPECT_EQ(judgeClaim(ClaimKind::Value, 1.0, NAN, 0.0, measured(NAN, 0.1)).verdict,
            Verdict::NotComputed);
  EXPECT_STREQ(verdictName(Verdict::NotComputed), "not_computed");
}

TEST(Reproduction, TheTableCoversEveryFigure) {
  std::set<std::string> ids;
  std::set<int> figures;
  for (const PaperClaim& c : paperClaims()) {
    EXPECT_TRUE(ids.insert(c.id).second) << c.id;
    figures.insert(c.figure);
    EXPECT_NE(c.ours, nullptr) << c.id;
    EXPECT_GT(std::string(c.source).size(), 5u) << c.id;
    EXPECT_GT(std::string(c.words).size(), 5u) << c.id;
    EXPECT_GT(std::string(c.measure).size(), 5u) << c.id;
    EXPECT_TRUE(std::isfinite(c.value)) << c.id;
    if (c.kind == ClaimKind::Range) {
      EXPECT_GT(c.upper, c.value) << c.id;
    }
  }
  for (int f : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13}) {
    EXPECT_TRUE(figures.contains(f)) << "Fig. " << f << " has no claim";
    EXPECT_NE(paperFigure("fig" + std::to_string(f)), nullptr);
  }
  EXPECT_FALSE(figures.contains(10));  // a schematic
  EXPECT_EQ(paperFigure("fig10"), nullptr);
  // the paper's numbers, as the paper prints them
  for (const PaperClaim& c : paperClaims()) {
    const std::string id = c.id;
    if (id == "fig2.full.beta") {
      EXPECT_EQ(c.value, 1.35);
    } else if (id == "fig2.partial.beta") {
      EXPECT_EQ(c.value, 1.55);
    } else if (id == "fig3.beta") {
      EXPECT_EQ(c.value, 1.4);
    } else if (id == "fig2.mueth.beta") {
      EXPECT_EQ(c.tolerance, 0.1);
    }
  }
}

TEST(Reproduction, ClaimsOfAStudyWithoutTheSeriesAreNotComputed) {
  ReproductionData empty;
  for (const ClaimResult& r : evaluateClaims(empty)) {
    EXPECT_EQ(r.judgement.verdict, Verdict::NotComputed) << r.claim->id;
    EXPECT_FALSE(r.ours.reason.empty()) << r.claim->id;
    EXPECT_EQ(r.sentence.rfind("not computed: ", 0), 0u) << r.sentence;
  }
  EXPECT_NE(resultOf(evaluateClaims(empty), "fig2.full.beta").ours.reason.find("series \"flat\""),
            std::string::npos);
}

TEST(Reproduction, ClaimsOnSyntheticSeriesHaveTheirKnownAnswers) {
  ReproductionData d;
  auto& friction = d.series[kSeriesFriction];
  friction.push_back(frictionPoint(0.0, {0.60, 0.61}));  // 0.605 +- 0.005: agrees with 0.60
  friction.push_back(frictionPoint(0.1, {0.70, 0.71}));  // 0.705 +- 0.005: 21 SE off
  friction.push_back(frictionPoint(0.5, {0.58}));        // one seed
  for (double f : {0.76, 0.77}) {
    schema::Statistics s;
    s.networks = networks(f);
    friction[2].samples.push_back(s);
  }
  const auto results = evaluateClaims(d);
  EXPECT_EQ(resultOf(results, "sec2.phi.mu0").judgement.verdict, Verdict::Agrees);
  const ClaimResult& off = resultOf(results, "sec2.phi.mu0.1");
  EXPECT_EQ(off.judgement.verdict, Verdict::Differs);
  EXPECT_NEAR(off.ours.mean, 0.705, 1e-12);
  EXPECT_NEAR(off.ours.standardError, 0.005, 1e-12);
  EXPECT_NEAR(off.judgement.deviationSe, 21.0, 1e-9);
  EXPECT_NE(off.sentence.find("differs by 21 standard errors"), std::string::npos) << off.sentence;
  // the mu = 0.5 point: phi in one seed only (the network samples have none)
  const ClaimResult& few = resultOf(results, "sec2.phi.mu0.5");
  EXPECT_EQ(few.judgement.verdict, Verdict::NotComputed);
  EXPECT_NE(few.ours.reason.find("too few seeds"), std::string::npos) << few.ours.reason;
  // 50 % of the contacts: 1 - (5/6)(1 - 0.76) = 0.8 and 1 - (5/6)(0.23) = 0.80833
  const ClaimResult& share = resultOf(results, "fig9.share.mu0.5");
  EXPECT_NEAR(share.ours.mean, 0.5 * (0.8 + (1.0 - 5.0 / 6.0 * 0.23)), 1e-12);
  EXPECT_EQ(share.judgement.verdict, Verdict::Agrees);
  EXPECT_NEAR(resultOf(results, "fig11.z1.mu0.5").ours.mean, 1.0, 1e-12);
  EXPECT_NEAR(resultOf(results, "fig11.pairs").ours.mean, 2.0, 1e-12);
  // sorted by f_cut, z falls 4, 2, 1: its largest rise is -1
  EXPECT_NEAR(resultOf(results, "fig11.monotonic").ours.mean, -1.0, 1e-12);
  // a difference across points takes the reason of the point that lacks the statistic
  EXPECT_NE(resultOf(results, "fig12.peak").ours.reason.find("statistic null"), std::string::npos);
}

TEST(Reproduction, FailedAndPendingPointsSayWhy) {
  ReproductionData d;
  SeriesPoint failed = frictionPoint(0.0, {});
  failed.jobs = 2;
  failed.failed = 2;
  SeriesPoint pending = frictionPoint(0.1, {});
  pending.jobs = 2;
  pending.pending = 1;
  pending.failed = 0;
  d.series[kSeriesFriction] = {failed, pending};
  const auto results = evaluateClaims(d);
  EXPECT_NE(resultOf(results, "sec2.phi.mu0").ours.reason.find("job failed"), std::string::npos);
  EXPECT_NE(resultOf(results, "sec2.phi.mu0.1").ours.reason.find("has not run yet"),
            std::string::npos);
  EXPECT_NE(resultOf(results, "sec2.phi.mu0.5").ours.reason.find("no point mu = 0.5"),
            std::string::npos);
}

TEST(Reproduction, FiguresAreDrawnAndListedBySeries) {
  ReproductionData d;
  d.series[kSeriesFriction].push_back(frictionPoint(0.5, {0.6, 0.6}));
  for (schema::Statistics& s : d.series[kSeriesFriction][0].samples) s.networks = networks(0.76);
  const std::string svg = drawPaperFigure("fig11", d);
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  // the points without data are said under the plot
  EXPECT_NE(drawPaperFigure("fig7", d).find(svgText("no data yet")), std::string::npos);
  EXPECT_THROW(drawPaperFigure("fig10", d), std::invalid_argument);
  EXPECT_NE(drawPaperFigure("fig13", d).find("<svg"), std::string::npos);
  // two pictures in one document keep their ids apart
  const std::string a = embeddableSvg(svg, "a");
  EXPECT_EQ(a.rfind("<svg", 0), 0u);
  EXPECT_EQ(a.find("url(#text-clipping"), std::string::npos);
  EXPECT_NE(a.find("url(#a-text-clipping"), std::string::npos);
  EXPECT_NE(a.find(" id=\"a-text-clipping"), std::string::npos);
  EXPECT_EQ(embeddableSvg(R"(<?xml version="1.0"?><svg width="10pt" height="5pt" grid="x"><g )"
                          R"(clipid="q" id="k"/></svg>)",
                          "p"),
            R"(<svg width="10" height="5" grid="x"><g clipid="q" id="p-k"/></svg>)");
  EXPECT_TRUE(hasSeriesFor(*paperFigure("fig4"), {"friction"}));
  EXPECT_FALSE(hasSeriesFor(*paperFigure("fig1"), {"friction", "hertz", "flat", "size"}));
  EXPECT_TRUE(
      hasSeriesFor(*paperFigure("fig1"), {"friction", "hertz", "flat", "size", "cylinder"}));
}
