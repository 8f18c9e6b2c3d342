#include "fast/devices/allan.h"

#include <cmath>

#include "fast/core/error.h"

namespace fast::devices {

double OverlappingAllanDeviation(std::span<const double> y, double T, int m) {
  const size_t n = y.size();
  FAST_CHECK(m >= 1 && 2 * static_cast<size_t>(m) <= n, "averaging factor out of range");
  std::vector<double> theta(n + 1, 0.0);
  for (size_t k = 0; k < n; ++k) theta[k + 1] = theta[k] + T * y[k];
  const size_t M = static_cast<size_t>(m);
  double sum = 0;
  for (size_t k = 0; k + 2 * M <= n; ++k) {
    const double d = theta[k + 2 * M] - 2 * theta[k + M] + theta[k];
    sum += d * d;
  }
  const double tau = m * T;
  return std::sqrt(sum / (2 * tau * tau * static_cast<double>(n + 1 - 2 * M)));
}

double GaussMarkovAllanVariance(double sigma, double tc, double tau) {
  const double e = std::exp(-tau / tc);
  const double r = sigma * tc / tau;
  return r * r * (2 * tau / tc - 3 + 4 * e - e * e);
}

}  // namespace fast::devices
