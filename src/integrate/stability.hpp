// Time-step bound: the central-difference scheme is stable iff omega_max * dt < 2 (whatever the
// mass-proportional damping), so the critical step is 2 / omega_max, with omega_max^2 the largest
// eigenvalue of M^-1/2 K M^-1/2.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

namespace numfrac {

struct LanczosResult {
  double largest = 0.0;  // largest eigenvalue estimate (converges from below)
  int iterations = 0;
  bool converged = false;
};

// How the vectors are spread: this process holds n of global_size entries; start(k) is entry k's start
// value; dot(a, b) is the whole vectors' dot product (a sum over processes). Defaults: one process, the
// start hashed from k, a plain sum.
struct LanczosSpace {
  std::size_t global_size = 0;  // 0: n
  std::function<double(std::size_t)> start;
  std::function<double(const std::vector<double>&, const std::vector<double>&)> dot;
};

// Lanczos iteration on a symmetric operator y = A x of size n, from a fixed pseudo-random start vector
// (deterministic), without reorthogonalisation (its ghost copies do not move the largest Ritz value). Stops
// when the largest Ritz value changes by less than tolerance (relative) over 5 iterations.
LanczosResult lanczos_largest(std::size_t n,
                              const std::function<void(const std::vector<double>&, std::vector<double>&)>& apply,
                              int max_iterations = 60, double tolerance = 1e-5, const LanczosSpace& space = {});

}  // namespace numfrac
