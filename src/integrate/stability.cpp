#include "integrate/stability.hpp"

#include <cmath>
#include <cstdint>

#include <Eigen/Eigenvalues>

#include "model/hash_random.hpp"

namespace numfrac {
namespace {

double norm_of(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return std::sqrt(s);
}

}  // namespace

LanczosResult lanczos_largest(std::size_t n, const std::function<void(const std::vector<double>&, std::vector<double>&)>& apply,
                              int max_iterations, double tolerance) {
  LanczosResult out;
  if (n == 0) {
    out.converged = true;
    return out;
  }
  std::vector<double> v(n), v_prev(n, 0.0), w(n);
  for (std::size_t k = 0; k < n; ++k) v[k] = hashed_uniform(k);  // counter-based: the same start for any thread count
  const double v_norm = norm_of(v);
  for (double& x : v) x /= v_norm;
  std::vector<double> alpha, beta;
  std::vector<double> history;
  const int limit = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(max_iterations), n));
  for (int it = 0; it < limit; ++it) {
    apply(v, w);
    double a = 0.0;
    for (std::size_t k = 0; k < n; ++k) a += w[k] * v[k];
    const double b_prev = beta.empty() ? 0.0 : beta.back();
    for (std::size_t k = 0; k < n; ++k) w[k] -= a * v[k] + b_prev * v_prev[k];
    alpha.push_back(a);
    const double b = norm_of(w);
    out.iterations = it + 1;

    Eigen::VectorXd diag = Eigen::Map<Eigen::VectorXd>(alpha.data(), static_cast<Eigen::Index>(alpha.size()));
    Eigen::VectorXd sub(static_cast<Eigen::Index>(alpha.size()) - 1);
    for (Eigen::Index k = 0; k + 1 < diag.size(); ++k) sub[k] = beta[static_cast<std::size_t>(k)];
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver;
    solver.computeFromTridiagonal(diag, sub, Eigen::EigenvaluesOnly);
    out.largest = solver.eigenvalues().maxCoeff();
    // Converged when the largest Ritz value moved less than `tolerance` over the last 5 iterations.
    history.push_back(out.largest);
    if (history.size() > 5 && std::fabs(out.largest - history[history.size() - 6]) <= tolerance * std::fabs(out.largest)) {
      out.converged = true;
      break;
    }
    // An invariant subspace was found: the Ritz values are exact.
    if (b <= 1e-14 * std::fabs(out.largest)) {
      out.converged = true;
      break;
    }
    beta.push_back(b);
    v_prev = v;
    for (std::size_t k = 0; k < n; ++k) v[k] = w[k] / b;
  }
  return out;
}

}  // namespace numfrac
