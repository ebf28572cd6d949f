// The step's phases and their wall-clock timers (diagnostics.csv, summary.json).
#pragma once

#include <array>
#include <chrono>

namespace numfrac {

// halo: waiting for ghost messages that the interior bonds did not hide; reduce: the collective sums of the
// ledger and the stability guard; migrate: repartitions (all three zero on one rank).
enum class Phase : int { bonds, contacts, fracture, integrate, halo, reduce, migrate, diagnostics, output, count };
inline const char* phase_name(Phase p) {
  static const char* names[] = {"bonds",  "contacts", "fracture",    "integrate", "halo",
                                "reduce", "migrate",  "diagnostics", "output"};
  return names[static_cast<int>(p)];
}

struct PhaseTimers {
  std::array<double, static_cast<int>(Phase::count)> seconds{};
  double& operator[](Phase p) { return seconds[static_cast<int>(p)]; }
  double operator[](Phase p) const { return seconds[static_cast<int>(p)]; }
};

// Adds the wall time of its scope to one phase.
class ScopedPhase {
 public:
  ScopedPhase(PhaseTimers& t, Phase p) : timers_(t), phase_(p), start_(std::chrono::steady_clock::now()) {}
  ~ScopedPhase() {
    timers_[phase_] += std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  ScopedPhase(const ScopedPhase&) = delete;
  ScopedPhase& operator=(const ScopedPhase&) = delete;

 private:
  PhaseTimers& timers_;
  Phase phase_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace numfrac
