#include "granular/analysis/ForceLaw.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unsupported/Eigen/NonLinearOptimization>
#include <utility>

namespace granular::analysis {

double forceLawDensity(double f, double a, double b, double beta) {
  return a * (1.0 - b * std::exp(-f * f)) * std::exp(-beta * f);
}

schema::ForceDistribution forceHistogram(const std::vector<double>& values, double binWidth,
                                         double fMax) {
  if (!(binWidth > 0.0) || !(fMax > 0.0))
    throw std::invalid_argument("forceHistogram: binWidth and fMax must be > 0");
  const auto binCount = static_cast<std::size_t>(std::ceil(fMax / binWidth - 1e-9));
  schema::ForceDistribution h;
  h.binWidth = binWidth;
  h.samples = values.size();
  h.counts.assign(binCount, 0);
  double sum = 0.0;
  for (double v : values) {
    if (!(v >= 0.0))
      throw std::invalid_argument("forceHistogram: value " + std::to_string(v) + " must be >= 0");
    sum += v;
    const auto k = static_cast<std::size_t>(v / binWidth);
    if (k < binCount) {
      ++h.counts[k];
    } else {
      ++h.overflow;
    }
  }
  h.meanNormalised = values.empty() ? schema::kNotANumber : sum / values.size();
  const double n = static_cast<double>(values.size());
  for (std::size_t k = 0; k < binCount; ++k) {
    h.f.push_back((k + 0.5) * binWidth);
    const double c = static_cast<double>(h.counts[k]);
    h.p.push_back(n > 0 ? c / (n * binWidth) : 0.0);
    h.pStderr.push_back(n > 0 ? std::sqrt(c * (1.0 - c / n)) / (n * binWidth) : 0.0);
  }
  return h;
}

const char* fitMethodName(FitMethod method) {
  return method == FitMethod::Poisson ? "poisson" : "chi2";
}

std::optional<FitMethod> fitMethodFromName(std::string_view name) {
  if (name == "poisson") return FitMethod::Poisson;
  if (name == "chi2") return FitMethod::ChiSquare;
  return std::nullopt;
}

namespace {

/// Bin average of seed Eq. 1 over [lo, hi] by Simpson's rule, and of its partial derivatives
/// in (a, b, beta).
void binAverage(double lo, double hi, double a, double b, double beta, double& m,
                Eigen::Vector3d& dm) {
  const double nodes[3] = {lo, 0.5 * (lo + hi), hi};
  const double weights[3] = {1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0};
  m = 0.0;
  dm.setZero();
  for (int q = 0; q < 3; ++q) {
    const double f = nodes[q];
    const double gauss = std::exp(-f * f);
    const double tail = std::exp(-beta * f);
    const double shape = (1.0 - b * gauss) * tail;
    m += weights[q] * a * shape;
    dm[0] += weights[q] * shape;
    dm[1] += weights[q] * (-a * gauss * tail);
    dm[2] += weights[q] * (-f * a * shape);
  }
}

/// Weighted residuals r_k = (p_k - <model>_k) / sigma_k and their analytic Jacobian, in the
/// form Eigen's LevenbergMarquardt takes; parameters (a, b, beta).
struct ChiSquareResiduals {
  Eigen::VectorXd lo, hi, p, sigma;

  int inputs() const { return 3; }
  int values() const { return static_cast<int>(p.size()); }

  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& fvec) const {
    Eigen::Vector3d dm;
    for (int k = 0; k < values(); ++k) {
      double m = 0.0;
      binAverage(lo[k], hi[k], x[0], x[1], x[2], m, dm);
      fvec[k] = (p[k] - m) / sigma[k];
    }
    return 0;
  }

  int df(const Eigen::VectorXd& x, Eigen::MatrixXd& fjac) const {
    Eigen::Vector3d dm;
    for (int k = 0; k < values(); ++k) {
      double m = 0.0;
      binAverage(lo[k], hi[k], x[0], x[1], x[2], m, dm);
      fjac.row(k) = -dm.transpose() / sigma[k];
    }
    return 0;
  }
};

/// (a, b, beta) of the solver's parameters u = (ln a, ln(1 - b), ln beta).
Eigen::Vector3d lawOf(const Eigen::VectorXd& u) {
  return {std::exp(u[0]), 1.0 - std::exp(u[1]), std::exp(u[2])};
}

/// Signed Poisson deviance residuals of the expected counts mu_k = N Δf <P>_k and their
/// analytic Jacobian in u = (ln a, ln(1 - b), ln beta).
struct PoissonResiduals {
  Eigen::VectorXd lo, hi, n;
  double scale = 0.0;  ///< N Δf: expected count per unit of bin-averaged density

  int inputs() const { return 3; }
  int values() const { return static_cast<int>(n.size()); }

  /// Expected count of bin k and its gradient in (a, b, beta).
  double expected(const Eigen::Vector3d& law, int k, Eigen::Vector3d& grad) const {
    double m = 0.0;
    binAverage(lo[k], hi[k], law[0], law[1], law[2], m, grad);
    grad *= scale;
    return scale * m;
  }

  /// The deviance term 2 [mu - n + n ln(n / mu)] (0 ln 0 = 0).
  static double devianceTerm(double n, double mu) {
    const double term = mu - n + (n > 0.0 ? n * std::log(n / mu) : 0.0);
    return 2.0 * std::max(term, 0.0);
  }

  int operator()(const Eigen::VectorXd& u, Eigen::VectorXd& fvec) const {
    const Eigen::Vector3d law = lawOf(u);
    Eigen::Vector3d grad;
    for (int k = 0; k < values(); ++k) {
      const double mu = expected(law, k, grad);
      if (!(mu > 0.0) || !std::isfinite(mu)) {
        fvec[k] = 1e150;  // outside the model's domain: the solver steps back
        continue;
      }
      const double r = std::sqrt(devianceTerm(n[k], mu));
      fvec[k] = n[k] >= mu ? r : -r;
    }
    return 0;
  }

  int df(const Eigen::VectorXd& u, Eigen::MatrixXd& fjac) const {
    const Eigen::Vector3d law = lawOf(u);
    // d(a, b, beta) / du
    const Eigen::Vector3d chain(law[0], -(1.0 - law[1]), law[2]);
    Eigen::Vector3d grad;
    for (int k = 0; k < values(); ++k) {
      const double mu = expected(law, k, grad);
      if (!(mu > 0.0) || !std::isfinite(mu)) {
        fjac.row(k).setZero();
        continue;
      }
      // dr/dmu = (1 - n/mu) / r; near r = 0 its limit -1/sqrt(n)
      const double d = devianceTerm(n[k], mu);
      const double r = std::sqrt(d) * (n[k] >= mu ? 1.0 : -1.0);
      const double drdmu = std::abs(r) > 1e-8 * std::sqrt(std::max(mu, 1.0))
                               ? (1.0 - n[k] / mu) / r
                               : -1.0 / std::sqrt(std::max(mu, n[k]));
      fjac.row(k) = (drdmu * grad.cwiseProduct(chain)).transpose();
    }
    return 0;
  }
};

bool solverConverged(Eigen::LevenbergMarquardtSpace::Status status, const Eigen::VectorXd& x) {
  return status != Eigen::LevenbergMarquardtSpace::ImproperInputParameters &&
         status != Eigen::LevenbergMarquardtSpace::TooManyFunctionEvaluation &&
         status != Eigen::LevenbergMarquardtSpace::UserAsked && x.allFinite();
}

/// Bins [first, last] of the histogram lying inside [fitMin, fitMax]; first > last if none.
std::pair<std::size_t, std::size_t> rangeBins(const schema::ForceDistribution& h,
                                              const ForceLawFitOptions& options) {
  std::size_t first = h.f.size(), last = 0;
  for (std::size_t k = 0; k < h.f.size(); ++k) {
    const double lo = h.f[k] - 0.5 * h.binWidth;
    const double hi = h.f[k] + 0.5 * h.binWidth;
    if (lo < options.fitMin - 1e-12 || hi > options.fitMax + 1e-12) continue;
    first = std::min(first, k);
    last = k;
  }
  if (options.fromFirstPopulatedBin) {
    while (first <= last && first < h.counts.size() && h.counts[first] == 0) ++first;
  }
  return {first, last};
}

ForceLawFitAttempt skip(std::string why) {
  return ForceLawFitAttempt{std::nullopt, std::move(why)};
}

ForceLawFitAttempt fitChiSquare(const schema::ForceDistribution& histogram,
                                const ForceLawFitOptions& options, std::size_t first,
                                std::size_t last) {
  std::vector<std::size_t> used;
  for (std::size_t k = first; k <= last && k < histogram.f.size(); ++k) {
    if (histogram.counts[k] >= static_cast<std::size_t>(options.minCount) &&
        histogram.pStderr[k] > 0.0)
      used.push_back(k);
  }
  if (used.size() < 4)
    return skip(std::to_string(used.size()) + " bins hold >= " + std::to_string(options.minCount) +
                " samples, at least 4 needed");

  ChiSquareResiduals residuals;
  const auto m = static_cast<Eigen::Index>(used.size());
  residuals.lo.resize(m);
  residuals.hi.resize(m);
  residuals.p.resize(m);
  residuals.sigma.resize(m);
  for (Eigen::Index r = 0; r < m; ++r) {
    const std::size_t k = used[static_cast<std::size_t>(r)];
    residuals.lo[r] = histogram.f[k] - 0.5 * histogram.binWidth;
    residuals.hi[r] = histogram.f[k] + 0.5 * histogram.binWidth;
    residuals.p[r] = histogram.p[k];
    residuals.sigma[r] = histogram.pStderr[k];
  }

  // start from the paper's bulk values (seed III.A); the problem is smooth and well posed
  Eigen::VectorXd x(3);
  x << 2.5, 0.6, 1.4;
  Eigen::LevenbergMarquardt<ChiSquareResiduals> solver(residuals);
  solver.parameters.maxfev = 2000;
  solver.parameters.xtol = 1e-12;
  solver.parameters.ftol = 1e-12;
  const auto status = solver.minimize(x);

  schema::ForceLawFit fit;
  fit.method = fitMethodName(FitMethod::ChiSquare);
  fit.solverStatus = static_cast<int>(status);
  fit.evaluations = static_cast<std::size_t>(solver.nfev);
  fit.converged = solverConverged(status, x);
  fit.a = x[0];
  fit.b = x[1];
  fit.beta = x[2];
  fit.bins = used.size();
  fit.degreesOfFreedom = used.size() - 3;
  fit.fMin = residuals.lo[0];
  fit.fMax = residuals.hi[m - 1];

  // covariance s^2 (J^T J)^{-1} from the weighted Jacobian at the optimum
  Eigen::VectorXd fvec(m);
  residuals(x, fvec);
  const double chiSquare = fvec.squaredNorm();
  fit.reducedChiSquare = chiSquare / static_cast<double>(fit.degreesOfFreedom);
  Eigen::MatrixXd jac(m, 3);
  residuals.df(x, jac);
  const Eigen::Matrix3d normal = jac.transpose() * jac;
  Eigen::FullPivLU<Eigen::Matrix3d> lu(normal);
  if (lu.isInvertible()) {
    const Eigen::Matrix3d covariance = fit.reducedChiSquare * lu.inverse();
    fit.aStderr = std::sqrt(covariance(0, 0));
    fit.bStderr = std::sqrt(covariance(1, 1));
    fit.betaStderr = std::sqrt(covariance(2, 2));
  }
  return ForceLawFitAttempt{fit, {}};
}

ForceLawFitAttempt fitPoisson(const schema::ForceDistribution& histogram, std::size_t first,
                              std::size_t last) {
  const auto m = static_cast<Eigen::Index>(last - first + 1);
  if (m < 4) return skip(std::to_string(m) + " bins in the fit range, at least 4 needed");
  PoissonResiduals residuals;
  residuals.scale = static_cast<double>(histogram.samples) * histogram.binWidth;
  residuals.lo.resize(m);
  residuals.hi.resize(m);
  residuals.n.resize(m);
  for (Eigen::Index r = 0; r < m; ++r) {
    const std::size_t k = first + static_cast<std::size_t>(r);
    residuals.lo[r] = histogram.f[k] - 0.5 * histogram.binWidth;
    residuals.hi[r] = histogram.f[k] + 0.5 * histogram.binWidth;
    residuals.n[r] = static_cast<double>(histogram.counts[k]);
  }

  // start from the paper's bulk b and beta (seed III.A), a so that the expected and the
  // observed counts in the range agree
  const double b0 = 0.6, beta0 = 1.4;
  double shape = 0.0;
  Eigen::Vector3d grad;
  for (Eigen::Index k = 0; k < m; ++k) {
    double mk = 0.0;
    binAverage(residuals.lo[k], residuals.hi[k], 1.0, b0, beta0, mk, grad);
    shape += mk;
  }
  Eigen::VectorXd u(3);
  u << std::log(residuals.n.sum() / (residuals.scale * shape)), std::log(1.0 - b0), std::log(beta0);
  Eigen::LevenbergMarquardt<PoissonResiduals> solver(residuals);
  solver.parameters.maxfev = 2000;
  solver.parameters.xtol = 1e-12;
  solver.parameters.ftol = 1e-12;
  const auto status = solver.minimize(u);
  const Eigen::Vector3d law = lawOf(u);

  schema::ForceLawFit fit;
  fit.method = fitMethodName(FitMethod::Poisson);
  fit.solverStatus = static_cast<int>(status);
  fit.evaluations = static_cast<std::size_t>(solver.nfev);
  fit.converged = solverConverged(status, u) && law.allFinite();
  fit.a = law[0];
  fit.b = law[1];
  fit.beta = law[2];
  fit.bins = static_cast<std::size_t>(m);
  fit.degreesOfFreedom = fit.bins - 3;
  fit.fMin = residuals.lo[0];
  fit.fMax = residuals.hi[m - 1];

  // deviance and the Fisher matrix sum grad mu grad mu^T / mu in (a, b, beta)
  double deviance = 0.0;
  Eigen::Matrix3d fisher = Eigen::Matrix3d::Zero();
  for (Eigen::Index k = 0; k < m; ++k) {
    const double mu = residuals.expected(law, static_cast<int>(k), grad);
    if (!(mu > 0.0)) continue;
    deviance += PoissonResiduals::devianceTerm(residuals.n[k], mu);
    fisher += grad * grad.transpose() / mu;
  }
  fit.deviancePerDof = deviance / static_cast<double>(fit.degreesOfFreedom);
  Eigen::FullPivLU<Eigen::Matrix3d> lu(fisher);
  if (lu.isInvertible()) {
    const Eigen::Matrix3d covariance = std::max(1.0, fit.deviancePerDof) * lu.inverse();
    fit.aStderr = std::sqrt(covariance(0, 0));
    fit.bStderr = std::sqrt(covariance(1, 1));
    fit.betaStderr = std::sqrt(covariance(2, 2));
  }
  return ForceLawFitAttempt{fit, {}};
}

}  // namespace

ForceLawFitAttempt fitForceLaw(const schema::ForceDistribution& histogram,
                               const ForceLawFitOptions& options) {
  const auto [first, last] = rangeBins(histogram, options);
  std::size_t inRange = 0;
  for (std::size_t k = first; k <= last && k < histogram.counts.size(); ++k)
    inRange += histogram.counts[k];
  if (inRange < options.minSamples)
    return skip(std::to_string(inRange) + " samples in the fit range, at least " +
                std::to_string(options.minSamples) + " needed");
  return options.method == FitMethod::Poisson ? fitPoisson(histogram, first, last)
                                              : fitChiSquare(histogram, options, first, last);
}

}  // namespace granular::analysis
