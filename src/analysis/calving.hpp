// `numfrac calving RUN_DIR`: the statistics of a calving run's catalogue (icebergs.csv, calving.csv written by
// the Calving part, src/run/parts/calving.hpp): the iceberg size distribution with maximum-likelihood fits of a
// power law and of a power law with an exponential cut-off, and the figures (docs/calving.md).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace numfrac {

// p(v) = (tau - 1) / v_min (v / v_min)^-tau for v >= v_min (a continuous power law). The maximum-likelihood
// estimate tau = 1 + n / sum ln(v_i / v_min) has the standard error (tau - 1) / sqrt(n) (Clauset, Shalizi and
// Newman 2009, eq. 3.2 and 3.3).
struct PowerLawMle {
  std::int64_t samples = 0;  // n: the sizes >= v_min
  double v_min = 0.0;
  double exponent = 0.0;     // tau
  double uncertainty = 0.0;  // one standard error of tau
};
PowerLawMle fit_power_law_mle(const std::vector<double>& sizes, double v_min);

// p(v) ~ v^-tau exp(-v / v_c) for v >= v_min: tau and 1/v_c maximise the likelihood (the normalising integral by
// quadrature in log v), the standard errors from the inverse of the observed information (the numerical Hessian
// of the log-likelihood at the maximum). tau may be below 1 where the cut-off makes the integral finite.
struct CutoffFit {
  std::int64_t samples = 0;
  double v_min = 0.0;
  double exponent = 0.0, exponent_uncertainty = 0.0;            // tau
  double cutoff = 0.0, cutoff_uncertainty = 0.0;                // v_c (infinity: no cut-off found)
  double log_likelihood = 0.0, power_law_log_likelihood = 0.0;  // at the maxima of both models
  bool converged = false;
};
CutoffFit fit_power_law_cutoff(const std::vector<double>& sizes, double v_min);

// Reads RUN_DIR/icebergs.csv and calving.csv, writes RUN_DIR/calving_sizes.csv (logarithmic bins of iceberg
// volume), calving_fit.csv (both fits) and the figures calving_sizes.png and calving_history.png; prints a
// summary. Returns the exit status (a figure that cannot be drawn is a warning).
int calving_command(const std::string& run_dir, int bins_per_decade);

}  // namespace numfrac
