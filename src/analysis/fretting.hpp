// `numfrac fretting RUN_DIR`: the figures of a fretting run ([fretting], docs/fretting.md) from the CSV files it
// wrote, drawn by python/numfrac_plot: RUN_DIR/fretting_loops.png (the recorded cycles' loops overlaid) and
// RUN_DIR/fretting_cycles.png (the per-cycle figures against cycle number) and, where the run recorded damage
// (fretting_damage.csv), RUN_DIR/fretting_damage.png (broken bonds and platelets under the pad in cross-section).
#pragma once

#include <string>

namespace numfrac {

// Returns the exit status: 2 (one message) when RUN_DIR/fretting.csv is missing or holds no cycle; a figure that
// cannot be drawn (no python3 or matplotlib) is a warning, as for `numfrac fragments`.
int fretting_command(const std::string& run_dir);

}  // namespace numfrac
