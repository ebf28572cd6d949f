#include "integrate/stability.hpp"

#include <cmath>
#include <cstdint>

#include <Eigen/Eigenvalues>

#include "model/hash_random.hpp"

namespace numfrac {
LanczosResult lanczos_largest(std::size_t n,
                              const std::function<void(const std::vector<double>&, std::vector<double>&)>& apply,
                              int max_iterations, double tolerance, const LanczosSpace& space) {
  LanczosResult out;
  const std::size_t global_n = space.global_size ? space.global_size : n;
  if (global_n == 0) {
    out.converged = true;
    return out;
  }
  auto dot = [&](const std::vector<double>& a, const std::vector<double>& b) {
    if (space.dot) return space.dot(a, b);
    double s = 0.0;
    for (std::size_t k = 0; k < a.size(); ++k) s += a[k] * b[k];
    return s;
  };
  auto norm_of = [&](const std::vector<double>& a) { return std::sqrt(dot(a, a)); };
  std::vector<double> v(n), v_prev(n, 0.0), w(n);
  // Counter-based: the same start for any thread count (and, keyed by global ids, any rank count).
  for (std::size_t k = 0; k < n; ++k) v[k] = space.start ? space.start(k) : hashed_uniform(k);
  const double v_norm = norm_of(v);
  for (double& x : v) x /= v_norm;
  std::vector<double> alpha, beta;
  std::vector<double> history;
  const int limit = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(max_iterations), global_n));
  for (int it = 0; it < limit; ++it) {
    apply(v, w);
    const double a = dot(w, v);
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
    if (history.size() > 5 &&
        std::fabs(out.largest - history[history.size() - 6]) <= tolerance * std::fabs(out.largest)) {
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
