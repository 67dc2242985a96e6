#include "granular/analysis/ForceLaw.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unsupported/Eigen/NonLinearOptimization>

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

namespace {

/// Weighted residuals r_k = (p_k - <model>_k) / sigma_k of seed Eq. 1 averaged over each bin
/// by Simpson's rule, and their analytic Jacobian, in the form Eigen's LevenbergMarquardt takes.
struct ForceLawResiduals {
  Eigen::VectorXd lo, hi, p, sigma;

  int inputs() const { return 3; }
  int values() const { return static_cast<int>(p.size()); }

  /// Bin average of the model and of its three partial derivatives.
  void binAverage(const Eigen::VectorXd& x, int k, double& m, Eigen::Vector3d& dm) const {
    const double nodes[3] = {lo[k], 0.5 * (lo[k] + hi[k]), hi[k]};
    const double weights[3] = {1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0};
    m = 0.0;
    dm.setZero();
    for (int q = 0; q < 3; ++q) {
      const double f = nodes[q];
      const double gauss = std::exp(-f * f);
      const double tail = std::exp(-x[2] * f);
      const double shape = (1.0 - x[1] * gauss) * tail;
      m += weights[q] * x[0] * shape;
      dm[0] += weights[q] * shape;
      dm[1] += weights[q] * (-x[0] * gauss * tail);
      dm[2] += weights[q] * (-f * x[0] * shape);
    }
  }

  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& fvec) const {
    Eigen::Vector3d dm;
    for (int k = 0; k < values(); ++k) {
      double m = 0.0;
      binAverage(x, k, m, dm);
      fvec[k] = (p[k] - m) / sigma[k];
    }
    return 0;
  }

  int df(const Eigen::VectorXd& x, Eigen::MatrixXd& fjac) const {
    Eigen::Vector3d dm;
    for (int k = 0; k < values(); ++k) {
      double m = 0.0;
      binAverage(x, k, m, dm);
      fjac.row(k) = -dm.transpose() / sigma[k];
    }
    return 0;
  }
};

}  // namespace

std::optional<schema::ForceLawFit> fitForceLaw(const schema::ForceDistribution& histogram,
                                               double fitMin, double fitMax, int minCount) {
  std::vector<std::size_t> used;
  for (std::size_t k = 0; k < histogram.f.size(); ++k) {
    const double lo = histogram.f[k] - 0.5 * histogram.binWidth;
    const double hi = histogram.f[k] + 0.5 * histogram.binWidth;
    if (lo >= fitMin - 1e-12 && hi <= fitMax + 1e-12 &&
        histogram.counts[k] >= static_cast<std::size_t>(minCount) && histogram.pStderr[k] > 0.0)
      used.push_back(k);
  }
  if (used.size() < 4) return std::nullopt;

  ForceLawResiduals residuals;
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
  Eigen::LevenbergMarquardt<ForceLawResiduals> solver(residuals);
  solver.parameters.maxfev = 2000;
  solver.parameters.xtol = 1e-12;
  solver.parameters.ftol = 1e-12;
  const auto status = solver.minimize(x);

  schema::ForceLawFit fit;
  fit.solverStatus = static_cast<int>(status);
  fit.evaluations = static_cast<std::size_t>(solver.nfev);
  fit.converged = status != Eigen::LevenbergMarquardtSpace::ImproperInputParameters &&
                  status != Eigen::LevenbergMarquardtSpace::TooManyFunctionEvaluation &&
                  status != Eigen::LevenbergMarquardtSpace::UserAsked && x.allFinite();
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
  return fit;
}

}  // namespace granular::analysis
