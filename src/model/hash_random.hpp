// Counter-based pseudo-random numbers (splitmix64): the value depends only on the counter, never on a stream
// state, so results are the same for any thread or rank count.
#pragma once

#include <cstdint>

namespace numfrac {

inline std::uint64_t splitmix64(std::uint64_t k) {
  std::uint64_t z = k * 0x9e3779b97f4a7c15ULL + 0x632be59bd9b4e019ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Uniform in [-1, 1).
inline double hashed_uniform(std::uint64_t k) { return static_cast<double>(splitmix64(k) >> 11) * 0x1.0p-52 - 1.0; }

}  // namespace numfrac
