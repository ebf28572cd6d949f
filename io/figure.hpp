// Figures drawn by the plotting module python/numfrac_plot (matplotlib), run as a child process.
#pragma once

#include <string>
#include <vector>

namespace numfrac {

// Draws a figure with the plotting module: `PYTHON -m numfrac_plot FIGURE --out=PNG OPTIONS... -- DIRECTORY`, with
// the module's folder on PYTHONPATH. The module: $NUMFRAC_PLOT (a folder holding numfrac_plot/), else the
// installed copy (share/numfrac/python beside the executable's bin/), else the source tree's python/. The
// interpreter: $NUMFRAC_PYTHON, else the one CMake found with matplotlib, else python3 on PATH. Returns true when
// PNG was written, with the module's summary line in *message; otherwise PNG is absent (a partial or stale one
// removed) and *message is one line saying why: what is missing, or the module's last line of output.
bool draw_figure(const std::string& figure, const std::string& directory, const std::string& png,
                 const std::vector<std::string>& options, std::string* message);

}  // namespace numfrac
