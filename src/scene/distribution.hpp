// Distributions of particle radii and of per-particle property factors, sampled by the inverse CDF from a
// uniform u in [0, 1) (counter-based draws, so a particle's value depends only on the seed and its index).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace numfrac {

// Standard normal quantile (Acklam's rational approximation refined by one Halley step: relative error
// below 1e-15 in (0, 1)).
inline double normal_quantile(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  p = std::clamp(p, 1e-300, 1.0 - 1e-16);
  double x;
  if (p < 0.02425) {
    const double q = std::sqrt(-2.0 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
  } else if (p <= 1.0 - 0.02425) {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
  } else {
    const double q = std::sqrt(-2.0 * std::log1p(-p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
  }
  const double e = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
  const double u = e * std::sqrt(2.0 * M_PI) * std::exp(0.5 * x * x);
  return x - u / (1.0 + 0.5 * x * u);
}

inline double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

struct DistributionSpec {
  // constant: value. uniform: [min, max]. lognormal: median, sigma (of ln), truncated to [min, max] (0 and
  // infinity when absent). table: values with their number fractions. weibull: modulus m, scaled so that the
  // mean is `value` (for strength factors: mean 1).
  enum class Kind { constant, uniform, lognormal, table, weibull };
  Kind kind = Kind::constant;
  double value = 1.0;
  double min = 0.0, max = 0.0;
  double median = 1.0, sigma = 0.0;
  double modulus = 0.0;
  std::vector<double> values, fractions;  // table: fractions sum to 1

  bool is_constant() const { return kind == Kind::constant; }

  double sample(double u) const {
    switch (kind) {
      case Kind::constant: return value;
      case Kind::uniform: return min + u * (max - min);
      case Kind::lognormal: {
        const double lo = min > 0.0 ? normal_cdf(std::log(min / median) / sigma) : 0.0;
        const double hi = std::isfinite(max) && max > 0.0 ? normal_cdf(std::log(max / median) / sigma) : 1.0;
        return median * std::exp(sigma * normal_quantile(lo + u * (hi - lo)));
      }
      case Kind::table: {
        double cumulative = 0.0;
        for (std::size_t k = 0; k < values.size(); ++k) {
          cumulative += fractions[k];
          if (u < cumulative) return values[k];
        }
        return values.back();
      }
      case Kind::weibull: {
        const double scale = value / std::tgamma(1.0 + 1.0 / modulus);
        return scale * std::pow(-std::log1p(-u), 1.0 / modulus);
      }
    }
    return value;
  }
};

}  // namespace numfrac
