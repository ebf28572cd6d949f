// Sums whose bits do not depend on how the terms are spread over ranks or ordered: every term is rounded to a
// fixed-point integer on a grid set by the largest term over all ranks (2^-96 of it), and integers add
// exactly in any order. Terms below that grid are lost (relative 1e-29 of the largest): far below what the
// results that use these sums (time-step bounds, mean stiffnesses) resolve. A sum with a non-finite term (on
// any rank) is NaN: an infinity has no place on the grid, and a NaN must not be dropped by the maximum.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "partition/communicator.hpp"

namespace numfrac {

namespace detail {

// Below this many terms a sum runs on the calling thread: an OpenMP region costs more than it saves, and
// per step tiny groups (a few particles) pay it once per summed quantity.
constexpr std::ptrdiff_t kReproducibleSumParallelTerms = 65536;

// A term's magnitude for the maximum, a NaN counted as infinite: std::max would drop it, and a maximum over
// ranks of a NaN is not defined, while one of an infinity is.
inline double magnitude_for_max(double t) {
  const double m = std::fabs(t);
  return m == m ? m : std::numeric_limits<double>::infinity();
}

// The largest magnitude of the terms; infinite if any term is not finite.
inline double largest_magnitude(const std::vector<double>& terms) {
  const auto n = static_cast<std::ptrdiff_t>(terms.size());
  double largest = 0.0;
  if (n <= kReproducibleSumParallelTerms) {
    for (const double t : terms) largest = std::max(largest, magnitude_for_max(t));
    return largest;
  }
#pragma omp parallel for schedule(static) reduction(max : largest)
  for (std::ptrdiff_t k = 0; k < n; ++k)
    largest = std::max(largest, magnitude_for_max(terms[static_cast<std::size_t>(k)]));
  return largest;
}

// The sum when its largest magnitude is not a positive finite number: zero for zero, NaN for a non-finite term.
inline double sum_without_grid(double largest) {
  return largest == 0.0 ? 0.0 : std::numeric_limits<double>::quiet_NaN();
}

inline bool on_grid(double largest) { return largest > 0.0 && largest < std::numeric_limits<double>::infinity(); }

// The grid of a sum whose largest term (over all ranks) is `largest` > 0: each term t becomes t 2^shift.
inline int grid_shift(double largest) {
  int exponent = 0;
  std::frexp(largest, &exponent);
  // Each term becomes at most 2^96 in magnitude: 2^31 terms per rank and 2^31 ranks stay below 2^127 / 4.
  return 96 - exponent;
}

// This process's terms on the grid 2^-shift as four signed 32-bit limbs (appended to `limbs`), which sum over
// ranks as 64-bit integers exactly.
inline void append_grid_limbs(const std::vector<double>& terms, int shift, std::vector<std::int64_t>& limbs) {
  const auto n = static_cast<std::ptrdiff_t>(terms.size());
  // t 2^shift < 2^96 in two exact pieces: the integer multiple of 2^48, and the rest rounded to an integer.
  // Multiplying by a power of two that is a normal double rounds exactly as ldexp does (both are correctly
  // rounded), and is several times faster; ldexp stays for the scales a double cannot hold. Integers add
  // exactly, so the threads' partial sums give the same total in any order.
  auto to_grid = [](double scaled) {
    const double high = std::trunc(scaled * 0x1p-48);
    const double rest = scaled - high * 0x1p48;  // exact: both are multiples of scaled's last bit
    return static_cast<__int128>(static_cast<std::int64_t>(high)) * (static_cast<__int128>(1) << 48) +
           static_cast<__int128>(std::llround(rest));
  };
  const bool normal_scale = shift > -1000 && shift < 1000;
  const double scale = normal_scale ? std::ldexp(1.0, shift) : 0.0;
  auto scaled = [&](std::ptrdiff_t k) {
    return normal_scale ? terms[static_cast<std::size_t>(k)] * scale
                        : std::ldexp(terms[static_cast<std::size_t>(k)], shift);
  };
  __int128 local = 0;
  if (n <= kReproducibleSumParallelTerms) {
    for (std::ptrdiff_t k = 0; k < n; ++k) local += to_grid(scaled(k));
  } else {
#pragma omp parallel
    {
      __int128 partial = 0;
#pragma omp for schedule(static) nowait
      for (std::ptrdiff_t k = 0; k < n; ++k) partial += to_grid(scaled(k));
#pragma omp critical(numfrac_reproducible_sum)
      local += partial;
    }
  }
  __int128 rest = local;
  for (int k = 0; k < 3; ++k) {
    const std::int64_t limb = static_cast<std::int64_t>(rest & 0xFFFFFFFF);
    limbs.push_back(limb);
    rest = (rest - limb) >> 32;
  }
  limbs.push_back(static_cast<std::int64_t>(rest));
}

// The double nearest the summed limbs limbs[0..3] times 2^-shift.
inline double from_grid_limbs(const std::int64_t* limbs, int shift) {
  __int128 total = 0;
  for (int k = 3; k >= 0; --k) total = total * (static_cast<__int128>(1) << 32) + limbs[k];
  // To double: the high and low 64 bits separately, each exactly representable to within one rounding.
  const bool negative = total < 0;
  const unsigned __int128 magnitude =
      negative ? static_cast<unsigned __int128>(-total) : static_cast<unsigned __int128>(total);
  const double value = std::ldexp(static_cast<double>(static_cast<std::uint64_t>(magnitude >> 64)), 64) +
                       static_cast<double>(static_cast<std::uint64_t>(magnitude));
  return std::ldexp(negative ? -value : value, -shift);
}

}  // namespace detail

// comm null: this process's terms only.
inline double reproducible_sum(const std::vector<double>& terms, const Communicator* comm) {
  double largest = detail::largest_magnitude(terms);
  largest = comm && comm->size() > 1 ? comm->max(largest) : largest;
  if (!detail::on_grid(largest)) return detail::sum_without_grid(largest);
  const int shift = detail::grid_shift(largest);
  std::vector<std::int64_t> limbs;
  limbs.reserve(4);
  detail::append_grid_limbs(terms, shift, limbs);
  if (comm && comm->size() > 1) comm->sum(limbs);
  return detail::from_grid_limbs(limbs.data(), shift);
}

// Several sums at once: sums[q] = reproducible_sum(terms[q], comm), bit for bit, with two collectives in all
// (the largest terms, then the limbs) instead of two per quantity. Every rank passes the same number of
// quantities. `sums` is resized to terms.size().
inline void reproducible_sums(const std::vector<std::vector<double>>& terms, const Communicator* comm,
                              std::vector<double>& sums) {
  const std::size_t q = terms.size();
  sums.assign(q, 0.0);
  if (q == 0) return;
  std::vector<double> largest(q);
  for (std::size_t k = 0; k < q; ++k) largest[k] = detail::largest_magnitude(terms[k]);
  if (comm && comm->size() > 1) {
    // Each rank's maxima, then the largest per quantity (as Communicator::max: exact, any order).
    const std::vector<double> every = comm->allgather(largest);
    for (std::size_t k = 0; k < q; ++k)
      for (std::size_t r = 0; r < every.size() / q; ++r) largest[k] = std::max(largest[k], every[r * q + k]);
  }
  std::vector<int> shift(q, 0);
  std::vector<std::int64_t> limbs;
  limbs.reserve(4 * q);
  for (std::size_t k = 0; k < q; ++k) {
    if (detail::on_grid(largest[k])) {
      shift[k] = detail::grid_shift(largest[k]);
      detail::append_grid_limbs(terms[k], shift[k], limbs);
    } else {
      limbs.insert(limbs.end(), 4, 0);  // every rank sends the same length
    }
  }
  if (comm && comm->size() > 1) comm->sum(limbs);
  for (std::size_t k = 0; k < q; ++k)
    sums[k] = detail::on_grid(largest[k]) ? detail::from_grid_limbs(limbs.data() + 4 * k, shift[k])
                                          : detail::sum_without_grid(largest[k]);
}

inline double reproducible_sum(const std::vector<double>& terms, const Communicator& comm) {
  return reproducible_sum(terms, &comm);
}
inline double reproducible_sum_local(const std::vector<double>& terms) { return reproducible_sum(terms, nullptr); }

}  // namespace numfrac
