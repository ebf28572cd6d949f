// Sums whose bits do not depend on how the terms are spread over ranks or ordered: every term is rounded to a
// fixed-point integer on a grid set by the largest term over all ranks (2^-96 of it), and integers add
// exactly in any order. Terms below that grid are lost (relative 1e-29 of the largest): far below what the
// results that use these sums (time-step bounds, mean stiffnesses) resolve.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "partition/communicator.hpp"

namespace numfrac {

// comm null: this process's terms only.
inline double reproducible_sum(const std::vector<double>& terms, const Communicator* comm) {
  const auto n = static_cast<std::ptrdiff_t>(terms.size());
  double largest = 0.0;
#pragma omp parallel for schedule(static) reduction(max : largest) if (n > 65536)
  for (std::ptrdiff_t k = 0; k < n; ++k) largest = std::max(largest, std::fabs(terms[static_cast<std::size_t>(k)]));
  largest = comm && comm->size() > 1 ? comm->max(largest) : largest;
  if (!(largest > 0.0)) return largest == 0.0 ? 0.0 : largest;  // zero, or NaN / infinity passed on
  int exponent = 0;
  std::frexp(largest, &exponent);
  // Each term becomes at most 2^96 in magnitude: 2^31 terms per rank and 2^31 ranks stay below 2^127 / 4.
  const int shift = 96 - exponent;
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
  __int128 local = 0;
#pragma omp parallel if (n > 65536)
  {
    __int128 partial = 0;
#pragma omp for schedule(static) nowait
    for (std::ptrdiff_t k = 0; k < n; ++k)
      partial += to_grid(normal_scale ? terms[static_cast<std::size_t>(k)] * scale
                                      : std::ldexp(terms[static_cast<std::size_t>(k)], shift));
#pragma omp critical(numfrac_reproducible_sum)
    local += partial;
  }
  // Four signed 32-bit limbs, summed over ranks as 64-bit integers (exact), then put back together.
  std::vector<std::int64_t> limbs(4);
  __int128 rest = local;
  for (int k = 0; k < 3; ++k) {
    const std::int64_t limb = static_cast<std::int64_t>(rest & 0xFFFFFFFF);
    limbs[static_cast<std::size_t>(k)] = limb;
    rest = (rest - limb) >> 32;
  }
  limbs[3] = static_cast<std::int64_t>(rest);
  if (comm && comm->size() > 1) comm->sum(limbs);
  __int128 total = 0;
  for (int k = 3; k >= 0; --k) total = total * (static_cast<__int128>(1) << 32) + limbs[static_cast<std::size_t>(k)];
  // To double: the high and low 64 bits separately, each exactly representable to within one rounding.
  const bool negative = total < 0;
  const unsigned __int128 magnitude =
      negative ? static_cast<unsigned __int128>(-total) : static_cast<unsigned __int128>(total);
  const double value = std::ldexp(static_cast<double>(static_cast<std::uint64_t>(magnitude >> 64)), 64) +
                       static_cast<double>(static_cast<std::uint64_t>(magnitude));
  return std::ldexp(negative ? -value : value, -shift);
}

inline double reproducible_sum(const std::vector<double>& terms, const Communicator& comm) {
  return reproducible_sum(terms, &comm);
}
inline double reproducible_sum_local(const std::vector<double>& terms) { return reproducible_sum(terms, nullptr); }

}  // namespace numfrac
