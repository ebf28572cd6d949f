// Deterministic parallel reductions: the range is cut into fixed blocks (independent of the thread count),
// each block is summed in index order, and the block sums are added in block order. The result is
// bit-identical for any number of threads. Threads take the blocks one at a time (a thread slowed by another
// process on its core takes fewer): which thread sums a block does not change its sum.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

namespace numfrac {

// Small enough that 1e4 particles give every thread of a node several blocks; large enough to amortise.
inline constexpr std::size_t kReductionBlock = 1024;

// f(k, acc) adds item k's contributions into acc (std::array<double, K>).
template <std::size_t K, class F>
std::array<double, K> deterministic_sum(std::size_t n, F&& f) {
  const std::size_t blocks = (n + kReductionBlock - 1) / kReductionBlock;
  std::vector<std::array<double, K>> partial(blocks);
#pragma omp parallel for schedule(dynamic)
  for (std::size_t b = 0; b < blocks; ++b) {
    std::array<double, K> acc{};
    const std::size_t end = (b + 1) * kReductionBlock < n ? (b + 1) * kReductionBlock : n;
    for (std::size_t k = b * kReductionBlock; k < end; ++k) f(k, acc);
    partial[b] = acc;
  }
  std::array<double, K> total{};
  for (const auto& p : partial)
    for (std::size_t c = 0; c < K; ++c) total[c] += p[c];
  return total;
}

// As deterministic_sum, with a custom merge of block results: merge(total, block) in block order.
template <std::size_t K, class F, class Merge>
std::array<double, K> deterministic_reduce(std::size_t n, F&& f, Merge&& merge) {
  const std::size_t blocks = (n + kReductionBlock - 1) / kReductionBlock;
  std::vector<std::array<double, K>> partial(blocks);
#pragma omp parallel for schedule(dynamic)
  for (std::size_t b = 0; b < blocks; ++b) {
    std::array<double, K> acc{};
    const std::size_t end = (b + 1) * kReductionBlock < n ? (b + 1) * kReductionBlock : n;
    for (std::size_t k = b * kReductionBlock; k < end; ++k) f(k, acc);
    partial[b] = acc;
  }
  std::array<double, K> total{};
  for (const auto& p : partial) merge(total, p);
  return total;
}

}  // namespace numfrac
