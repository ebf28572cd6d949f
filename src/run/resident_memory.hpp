// The process's resident memory as the kernel counts it (Linux /proc/self/status), beside the memory report's
// count of the data structures (run_loop.cpp): what a run really holds, libraries, heap slack and set-up's
// peak included (docs/performance.md, Memory).
#pragma once

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

namespace numfrac {

struct ResidentMemory {
  double now = 0.0;   // bytes resident (VmRSS); 0 where the system does not say
  double peak = 0.0;  // bytes, the most resident so far (VmHWM)
};

inline ResidentMemory resident_memory() {
  ResidentMemory m;
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    const bool rss = line.rfind("VmRSS:", 0) == 0, hwm = line.rfind("VmHWM:", 0) == 0;
    if (!rss && !hwm) continue;
    const double bytes = 1024.0 * std::strtod(line.c_str() + 6, nullptr);  // the value is in kB
    (rss ? m.now : m.peak) = bytes;
  }
  return m;
}

// With NUMFRAC_MEMORY_PHASES set, one line on stderr per call: where set-up is and what is resident (for
// finding where the bytes go; the run's results do not depend on it).
inline void report_resident_memory(const char* phase) {
  if (!std::getenv("NUMFRAC_MEMORY_PHASES")) return;
  const ResidentMemory m = resident_memory();
  std::fprintf(stderr, "numfrac: memory at %-22s resident %.1f MiB, peak %.1f MiB\n", phase, m.now / 1048576.0,
               m.peak / 1048576.0);
}

}  // namespace numfrac
