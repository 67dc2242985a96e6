#pragma once
/// P(f) histograms and the fit of the empirical law P(f) = a (1 - b e^{-f^2}) e^{-beta f}
/// (Mueth, Jaeger & Nagel, PRE 57, 3164 (1998); seed Eq. 1).

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "granular/schema/Statistics.hpp"

namespace granular::analysis {

/// The law a (1 - b e^{-f^2}) e^{-beta f} (seed Eq. 1).
double forceLawDensity(double f, double a, double b, double beta);

/// Density histogram of normalised forces on bins [k Δf, (k+1) Δf), k < ceil(fMax / Δf):
/// p_k = n_k / (N Δf) with N = values.size() (values >= fMax count in N and in overflow);
/// pStderr_k = sqrt(n_k (1 - n_k / N)) / (N Δf) (binomial). Negative values throw.
schema::ForceDistribution forceHistogram(const std::vector<double>& values, double binWidth,
                                         double fMax);

/// How seed Eq. 1 is fitted to a histogram.
enum class FitMethod {
  /// Binned Poisson maximum likelihood over every bin of the fit range, empty bins included.
  Poisson,
  /// Weighted least squares over the bins holding >= minCount samples (binomial weights).
  ChiSquare
};

/// "poisson" or "chi2".
const char* fitMethodName(FitMethod method);

/// The method named "poisson" or "chi2"; std::nullopt for any other name.
std::optional<FitMethod> fitMethodFromName(std::string_view name);

/// Parameters of fitForceLaw.
struct ForceLawFitOptions {
  FitMethod method = FitMethod::Poisson;
  double fitMin = 0.0;  ///< fit range: the bins lying inside [fitMin, fitMax] [f]
  double fitMax = 8.0;  ///< upper end of the fit range [f]
  /// Chi-square only: least samples a bin needs to enter the fit.
  int minCount = 10;
  /// Least samples inside the fit range for a fit to be tried at all (both methods).
  std::size_t minSamples = 100;
  /// Start the range at the first populated bin: for a set that holds no sample below a cut
  /// by construction (the partial set), whose empty bins below it are not Poisson zeros.
  bool fromFirstPopulatedBin = false;
};

/// A fit, or why there is none.
struct ForceLawFitAttempt {
  std::optional<schema::ForceLawFit> fit;
  std::string skipped;  ///< empty when fit holds a value
};

/// Fits seed Eq. 1 to a histogram (Eigen unsupported LevenbergMarquardt, analytic Jacobian).
/// The model is averaged over each bin by Simpson's rule (nodes at both edges and the centre).
///
/// Poisson (the default): the expected count of bin k is mu_k = N Δf <P>_k, N the set's sample
/// count (so the normalisation is that of p_k = n_k / (N Δf)), over every bin of the range,
/// empty bins included. The solver minimises the Poisson deviance
/// D = 2 sum_k [mu_k - n_k + n_k ln(n_k / mu_k)] through the signed deviance residuals
/// r_k = sign(n_k - mu_k) sqrt(2 [mu_k - n_k + n_k ln(n_k / mu_k)]), in the parameters
/// (ln a, ln(1 - b), ln beta), which keep a > 0, b < 1 and beta > 0. Standard errors are the
/// square roots of the diagonal of the inverse Fisher matrix sum_k grad mu_k grad mu_k^T / mu_k,
/// scaled by D / dof when that exceeds 1.
///
/// Chi-square: the bins holding >= minCount samples, residuals weighted by the binomial
/// standard error pStderr; standard errors sqrt(diag(s^2 (J^T J)^{-1})), J the weighted
/// Jacobian at the optimum and s^2 the reduced chi-square.
///
/// No fit (skipped says why) with fewer than minSamples samples in the range or fewer than 4
/// bins to fit.
ForceLawFitAttempt fitForceLaw(const schema::ForceDistribution& histogram,
                               const ForceLawFitOptions& options);

}  // namespace granular::analysis
