#pragma once
/// P(f) histograms and the fit of the empirical law P(f) = a (1 - b e^{-f^2}) e^{-beta f}
/// (Mueth, Jaeger & Nagel, PRE 57, 3164 (1998); seed Eq. 1).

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

/// Levenberg–Marquardt fit (Eigen unsupported LevenbergMarquardt, analytic Jacobian) of
/// seed Eq. 1 to the bins of a histogram inside [fitMin, fitMax] holding >= minCount samples.
/// The model is averaged over each bin (Simpson's rule) and the residuals weighted by the
/// binomial standard error pStderr; standard errors are sqrt(diag(s^2 (J^T J)^{-1})) with J
/// the weighted Jacobian at the optimum and s^2 the reduced chi-square.
/// Returns std::nullopt when fewer than 4 bins qualify.
std::optional<schema::ForceLawFit> fitForceLaw(const schema::ForceDistribution& histogram,
                                               double fitMin, double fitMax, int minCount);

}  // namespace granular::analysis
