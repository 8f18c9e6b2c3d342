// Overlapping Allan deviation (IEEE Std 952-1997, Annex C) of a rate sequence, for checking sensor
// noise models. Not for the step loop (it allocates).
#pragma once

#include <span>
#include <vector>

namespace fast::devices {

// Overlapping Allan deviation of rates y[k] sampled every T seconds, at averaging time m T:
//   AVAR(mT) = sum_k (theta[k+2m] - 2 theta[k+m] + theta[k])^2 / (2 (mT)^2 (n - 2m)),
// theta the running integral of y (theta[0] = 0, theta[k] = T sum_{j<k} y[j]). Requires 2m < n + 1.
double OverlappingAllanDeviation(std::span<const double> y, double T, int m);

// Analytic Allan variance of a first-order Gauss-Markov process (standard deviation sigma,
// correlation time tc) at averaging time tau:
//   (sigma tc / tau)^2 (2 tau / tc - 3 + 4 e^(-tau/tc) - e^(-2 tau/tc)).
double GaussMarkovAllanVariance(double sigma, double tc, double tau);

}  // namespace fast::devices
