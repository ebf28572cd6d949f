#include "analysis/calving.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <sstream>

#include "io/figure.hpp"
#include "io/text_output.hpp"
#include "model/errors.hpp"

namespace numfrac {
namespace {

// Mean log-likelihood per sample of the cut-off power law in the scaled size y = v / v_min >= 1, with
// lambda = v_min / v_c: -tau <ln y> - lambda <y> - ln Z, Z = integral over u = ln y >= 0 of exp((1 - tau) u -
// lambda e^u) du (Simpson's rule, to where lambda e^u = 60).
double cutoff_log_likelihood(double tau, double lambda, double mean_log, double mean_y) {
  if (!(lambda > 0.0)) return -HUGE_VAL;
  const double upper = std::max(std::log(60.0 / lambda), 0.0) + 1.0;
  const int steps = 2 * static_cast<int>(std::ceil(upper / 0.004));
  const double h = upper / steps;
  double z = 0.0;
  for (int k = 0; k <= steps; ++k) {
    const double u = k * h;
    const double f = std::exp((1.0 - tau) * u - lambda * std::exp(u));
    z += (k == 0 || k == steps ? 1.0 : (k % 2 ? 4.0 : 2.0)) * f;
  }
  z *= h / 3.0;
  return -tau * mean_log - lambda * mean_y - std::log(z);
}

// Nelder-Mead on f over (tau, ln lambda) from a start: the maximum (a fixed iteration budget).
std::array<double, 2> maximise(const std::function<double(double, double)>& f, std::array<double, 2> start,
                               bool* converged) {
  std::array<std::array<double, 2>, 3> x = {start, start, start};
  x[1][0] += 0.2;
  x[2][1] += 1.0;
  std::array<double, 3> y{};
  for (int k = 0; k < 3; ++k) y[k] = f(x[k][0], x[k][1]);
  *converged = false;
  for (int it = 0; it < 2000; ++it) {
    std::array<int, 3> order = {0, 1, 2};
    std::sort(order.begin(), order.end(), [&](int a, int b) { return y[a] > y[b]; });
    const int best = order[0], mid = order[1], worst = order[2];
    if (std::fabs(y[best] - y[worst]) < 1e-13 && std::fabs(x[best][0] - x[worst][0]) < 1e-7) {
      *converged = true;
      return x[best];
    }
    const std::array<double, 2> centre = {0.5 * (x[best][0] + x[mid][0]), 0.5 * (x[best][1] + x[mid][1])};
    auto along = [&](double t) {
      return std::array<double, 2>{centre[0] + t * (x[worst][0] - centre[0]),
                                   centre[1] + t * (x[worst][1] - centre[1])};
    };
    const std::array<double, 2> r = along(-1.0);
    const double yr = f(r[0], r[1]);
    if (yr > y[best]) {
      const std::array<double, 2> e = along(-2.0);
      const double ye = f(e[0], e[1]);
      if (ye > yr) x[worst] = e, y[worst] = ye;
      else x[worst] = r, y[worst] = yr;
    } else if (yr > y[mid]) {
      x[worst] = r, y[worst] = yr;
    } else {
      const std::array<double, 2> c = along(0.5);
      const double yc = f(c[0], c[1]);
      if (yc > y[worst]) {
        x[worst] = c, y[worst] = yc;
      } else {
        for (const int k : {mid, worst}) {
          x[k] = {0.5 * (x[k][0] + x[best][0]), 0.5 * (x[k][1] + x[best][1])};
          y[k] = f(x[k][0], x[k][1]);
        }
      }
    }
  }
  int best = 0;
  for (int k = 1; k < 3; ++k)
    if (y[k] > y[best]) best = k;
  return x[best];
}

// A CSV file numfrac wrote: the header must start with `columns`; every value a number.
std::vector<std::vector<double>> read_numbers(const std::string& path, const std::vector<std::string>& columns) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot read (give the output directory of a run with [calving])");
  std::string line;
  std::getline(in, line);
  std::string expected;
  for (std::size_t k = 0; k < columns.size(); ++k) expected += (k ? "," : "") + columns[k];
  if (line.rfind(expected, 0) != 0)
    throw InputError(path + ":1: expected the header " + expected + ", found '" + line + "'");
  std::vector<std::vector<double>> rows;
  for (int number = 2; std::getline(in, line); ++number) {
    std::vector<double> row;
    std::stringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ',')) {
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      if (end == cell.c_str() || *end != '\0' || !std::isfinite(v))
        throw InputError(path + ":" + std::to_string(number) + ": expected a number, found '" + cell + "'");
      row.push_back(v);
    }
    if (row.size() < columns.size())
      throw InputError(path + ":" + std::to_string(number) + ": expected " + std::to_string(columns.size()) +
                       " values, found " + std::to_string(row.size()));
    rows.push_back(std::move(row));
  }
  return rows;
}

std::string number_text(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

}  // namespace

PowerLawMle fit_power_law_mle(const std::vector<double>& sizes, double v_min) {
  PowerLawMle fit;
  fit.v_min = v_min;
  double sum_log = 0.0;
  for (const double v : sizes)
    if (v >= v_min) {
      ++fit.samples;
      sum_log += std::log(v / v_min);
    }
  if (fit.samples < 2 || !(sum_log > 0.0)) return fit;
  fit.exponent = 1.0 + double(fit.samples) / sum_log;
  fit.uncertainty = (fit.exponent - 1.0) / std::sqrt(double(fit.samples));
  return fit;
}

CutoffFit fit_power_law_cutoff(const std::vector<double>& sizes, double v_min) {
  CutoffFit fit;
  fit.v_min = v_min;
  double sum_log = 0.0, sum_y = 0.0;
  for (const double v : sizes)
    if (v >= v_min) {
      ++fit.samples;
      sum_log += std::log(v / v_min);
      sum_y += v / v_min;
    }
  if (fit.samples < 3 || !(sum_log > 0.0)) return fit;
  const double n = double(fit.samples), mean_log = sum_log / n, mean_y = sum_y / n;
  const PowerLawMle pure = fit_power_law_mle(sizes, v_min);
  // The pure power law's likelihood: ln(tau - 1) - tau <ln y> per sample.
  fit.power_law_log_likelihood = n * (std::log(pure.exponent - 1.0) - pure.exponent * mean_log);
  const auto f = [&](double tau, double log_lambda) {
    if (log_lambda < -40.0 || log_lambda > 8.0 || tau < -3.0 || tau > 10.0) return -HUGE_VAL;
    return cutoff_log_likelihood(tau, std::exp(log_lambda), mean_log, mean_y);
  };
  const std::array<double, 2> at = maximise(f, {pure.exponent, std::log(0.1 / mean_y)}, &fit.converged);
  // A maximum on the edge of the searched box (tau in [-3, 10], v_min/v_c in [e^-40, e^8]) is no maximum: too
  // few samples, or no cut-off in them.
  if (at[0] < -2.99 || at[0] > 9.99 || at[1] < -39.9 || at[1] > 7.9) fit.converged = false;
  const double tau = at[0], lambda = std::exp(at[1]);
  fit.exponent = tau;
  fit.log_likelihood = n * f(tau, at[1]);
  fit.cutoff = v_min / lambda;
  // Observed information in (tau, lambda): minus the Hessian of the total log-likelihood, by central differences.
  const double ht = 1e-3, hl = 1e-3 * lambda;
  auto L = [&](double t, double l) { return n * cutoff_log_likelihood(t, l, mean_log, mean_y); };
  const double l0 = L(tau, lambda);
  const double dtt = (L(tau + ht, lambda) - 2.0 * l0 + L(tau - ht, lambda)) / (ht * ht);
  const double dll = (L(tau, lambda + hl) - 2.0 * l0 + L(tau, lambda - hl)) / (hl * hl);
  const double dtl =
      (L(tau + ht, lambda + hl) - L(tau + ht, lambda - hl) - L(tau - ht, lambda + hl) + L(tau - ht, lambda - hl)) /
      (4.0 * ht * hl);
  const double det = dtt * dll - dtl * dtl;
  if (det > 0.0 && dtt < 0.0) {
    fit.exponent_uncertainty = std::sqrt(-dll / det);
    const double lambda_error = std::sqrt(-dtt / det);
    fit.cutoff_uncertainty = fit.cutoff * lambda_error / lambda;
  } else {
    fit.converged = false;
  }
  return fit;
}

int calving_command(const std::string& run_dir, int bins_per_decade) {
  const std::vector<std::string> iceberg_columns = {"step", "time", "id", "parent", "particles", "volume"};
  const std::vector<std::string> calving_columns = {
      "step", "time", "glacier_particles", "icebergs", "icebergs_calved", "calved_volume"};
  const std::vector<std::vector<double>> icebergs = read_numbers(run_dir + "/icebergs.csv", iceberg_columns);
  const std::vector<std::vector<double>> detections = read_numbers(run_dir + "/calving.csv", calving_columns);
  if (detections.empty())
    throw InputError(run_dir + "/calving.csv: holds no detection (the run ended before the first)");

  std::vector<double> volumes;
  for (const std::vector<double>& row : icebergs) volumes.push_back(row[5]);
  std::sort(volumes.begin(), volumes.end());
  // The fit range: every iceberg, from the smallest (min_particles particles) up.
  const double v_min = volumes.empty() ? 0.0 : volumes.front();
  const PowerLawMle pure = fit_power_law_mle(volumes, v_min);
  const CutoffFit cut = fit_power_law_cutoff(volumes, v_min);

  // Logarithmic bins of volume from v_min up: count and density (icebergs per m^3).
  std::string sizes = "volume_low,volume_high,count,density\n";
  if (!volumes.empty()) {
    const double ratio = std::pow(10.0, 1.0 / bins_per_decade);
    for (double low = v_min / std::pow(ratio, 0.01); low <= volumes.back(); low *= ratio) {
      const double high = low * ratio;
      const auto count = std::count_if(volumes.begin(), volumes.end(), [&](double v) { return v >= low && v < high; });
      sizes += number_text(low) + "," + number_text(high) + "," + std::to_string(count) + "," +
               number_text(double(count) / (high - low)) + "\n";
    }
  }
  write_file_atomically(run_dir + "/calving_sizes.csv", sizes);
  std::string fits = "model,samples,v_min,exponent,exponent_uncertainty,cutoff,cutoff_uncertainty,log_likelihood\n";
  if (pure.samples >= 2)
    fits += "power_law," + std::to_string(pure.samples) + "," + number_text(v_min) + "," + number_text(pure.exponent) +
            "," + number_text(pure.uncertainty) + ",inf,0," + number_text(cut.power_law_log_likelihood) + "\n";
  if (cut.converged)
    fits += "cutoff," + std::to_string(cut.samples) + "," + number_text(v_min) + "," + number_text(cut.exponent) + "," +
            number_text(cut.exponent_uncertainty) + "," + number_text(cut.cutoff) + "," +
            number_text(cut.cutoff_uncertainty) + "," + number_text(cut.log_likelihood) + "\n";
  write_file_atomically(run_dir + "/calving_fit.csv", fits);

  std::string why;
  bool drawn = true;
  for (const char* figure : {"calving_sizes", "calving_history"}) {
    if (std::string(figure) == "calving_sizes" && volumes.empty()) continue;
    if (!draw_figure(figure, run_dir, run_dir + "/" + figure + ".png", {}, &why)) {
      std::fprintf(stderr, "numfrac calving: warning: %s/%s.png not drawn: %s; the CSV files are written\n",
                   run_dir.c_str(), figure, why.c_str());
      drawn = false;
    }
  }

  const std::vector<double>& last = detections.back();
  std::printf("%zu detections to step %lld (t = %.6g s); %zu icebergs, calved volume %.6g m^3\n", detections.size(),
              static_cast<long long>(last[0]), last[1], icebergs.size(), last[5]);
  if (!icebergs.empty())
    std::printf("first iceberg at step %lld (t = %.6g s): id %lld, %lld particles, %.6g m^3\n",
                static_cast<long long>(icebergs.front()[0]), icebergs.front()[1],
                static_cast<long long>(icebergs.front()[2]), static_cast<long long>(icebergs.front()[4]),
                icebergs.front()[5]);
  if (pure.samples >= 2)
    std::printf(
        "power law p(v) ~ v^-tau above v_min = %.4g m^3 (maximum likelihood, %lld icebergs): tau = %.3f +- %.3f\n",
        v_min, static_cast<long long>(pure.samples), pure.exponent, pure.uncertainty);
  else std::printf("power law: too few icebergs to fit (need 2)\n");
  if (cut.converged)
    std::printf(
        "with exponential cut-off: tau = %.3f +- %.3f, v_c = %.4g +- %.3g m^3 (log-likelihood %.4g against %.4g)\n",
        cut.exponent, cut.exponent_uncertainty, cut.cutoff, cut.cutoff_uncertainty, cut.log_likelihood,
        cut.power_law_log_likelihood);
  std::printf("wrote %s/calving_sizes.csv, calving_fit.csv%s\n", run_dir.c_str(),
              drawn ? ", calving_sizes.png, calving_history.png" : "");
  return 0;
}

}  // namespace numfrac
