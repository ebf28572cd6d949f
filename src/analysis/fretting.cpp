#include "analysis/fretting.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "io/figure.hpp"
#include "model/errors.hpp"

namespace numfrac {

namespace {

// The rows of a CSV file numfrac wrote (a header, then numbers), as numbers.
std::vector<std::vector<double>> read_rows(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot be read (is this the output directory of a run with [fretting]?)");
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> rows;
  for (int number = 2; std::getline(in, line); ++number) {
    std::vector<double> row;
    std::stringstream cells(line);
    for (std::string cell; std::getline(cells, cell, ',');) {
      std::size_t used = 0;
      double v = 0.0;
      try {
        v = std::stod(cell, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0)
        throw InputError(path + ": line " + std::to_string(number) + ": expected numbers, found '" + cell + "'");
      row.push_back(v);
    }
    rows.push_back(row);
  }
  return rows;
}

}  // namespace

int fretting_command(const std::string& run_dir) {
  const std::string cycles_csv = run_dir + "/fretting.csv";
  const std::vector<std::vector<double>> rows = read_rows(cycles_csv);
  if (rows.empty() || rows.back().size() < 10)
    throw InputError(cycles_csv + ": holds no cycle (the run ended before its first cycle did)");
  // The damage picture where the run recorded a cycle's damage (fretting_damage.csv, older runs have none).
  std::vector<std::string> figures = {"fretting_loops", "fretting_cycles"};
  if (std::ifstream(run_dir + "/fretting_damage.csv")) figures.push_back("fretting_damage");
  for (const std::string& figure : figures) {
    std::string why;
    const std::string png = run_dir + "/" + figure + ".png";
    if (draw_figure(figure, run_dir, png, {}, &why)) {
      std::printf("%s\n", why.c_str());
    } else {
      std::fprintf(stderr, "numfrac fretting: warning: %s not drawn: %s\n", png.c_str(), why.c_str());
    }
  }
  const std::vector<double>& last = rows.back();
  std::printf(
      "fretting: %zu cycles; cycle %.0f: normal load %.6g N, Q* %.6g N, displacement amplitude %.6g m, slip "
      "amplitude %.6g m, dissipated %.6g J, %.0f broken bonds, deepest %.6g m\n",
      rows.size(), last[0], last[2], last[3], last[4], last[5], last[6], last[7], last[9]);
  if (last.size() >= 17)
    std::printf(
        "fretting: cycle %.0f: %.0f cracks, the longest %.6g m at %.3g degrees to the surface (bent by %.3g), %.0f "
        "platelets (%.6g m^3), wear %.6g m^3\n",
        last[0], last[10], last[11], last[12], last[13], last[14], last[15], last[16]);
  return 0;
}

}  // namespace numfrac
