#include "analysis/fragments.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <numeric>

#include "io/text_output.hpp"
#include "model/errors.hpp"

namespace numfrac {
namespace {

struct UnionFind {
  std::vector<std::int64_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::int64_t find(std::int64_t a) {
    while (parent[static_cast<std::size_t>(a)] != a) {
      parent[static_cast<std::size_t>(a)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(a)])];
      a = parent[static_cast<std::size_t>(a)];
    }
    return a;
  }
  void unite(std::int64_t a, std::int64_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  }
};

}  // namespace

std::vector<Fragment> find_fragments(const SnapshotData& s) {
  const std::size_t n = s.global_id.size();
  UnionFind sets(n);
  for (std::size_t k = 0; k + 1 < s.bonds.size(); k += 2) sets.unite(s.bonds[k], s.bonds[k + 1]);
  std::map<std::int64_t, Fragment> by_root;
  for (std::size_t a = 0; a < n; ++a) {
    Fragment& f = by_root[sets.find(static_cast<std::int64_t>(a))];
    const double m = s.mass.empty() ? 1.0 : s.mass[a];
    if (f.particles == 0 || s.global_id[a] < f.smallest_global_id) f.smallest_global_id = s.global_id[a];
    ++f.particles;
    f.mass += m;
    for (int c = 0; c < 3; ++c) f.centre[c] += m * s.position[3 * a + c];
  }
  std::vector<Fragment> out;
  out.reserve(by_root.size());
  for (auto& [root, f] : by_root) {
    for (double& c : f.centre) c /= f.mass;
    out.push_back(f);
  }
  std::sort(out.begin(), out.end(), [](const Fragment& a, const Fragment& b) {
    return a.mass != b.mass ? a.mass > b.mass : a.smallest_global_id < b.smallest_global_id;
  });
  return out;
}

PowerLawFit fit_size_distribution(const std::vector<Fragment>& fragments, double m0, int bins_per_decade,
                                  double min_particles, int min_count) {
  PowerLawFit fit;
  if (fragments.empty() || !(m0 > 0.0)) return fit;
  const double largest = fragments.front().mass;
  const double ratio = std::pow(10.0, 1.0 / bins_per_decade);
  // Edges at m0 10^(k/b - 1/(2b)): bin k is centred (in log) on m0 10^(k/b), so the first holds single particles.
  std::vector<double> sum_log;
  for (double low = m0 / std::sqrt(ratio); low <= largest * 1.000001; low *= ratio) {
    SizeBin bin;
    bin.low = low;
    bin.high = low * ratio;
    fit.bins.push_back(bin);
    sum_log.push_back(0.0);
  }
  for (const Fragment& f : fragments) {
    const auto k = static_cast<std::size_t>(std::floor(std::log(f.mass / fit.bins[0].low) / std::log(ratio)));
    const std::size_t at = std::min(k, fit.bins.size() - 1);
    ++fit.bins[at].count;
    sum_log[at] += std::log10(f.mass);
  }
  // Width: the number of whole-particle sizes s m0 in the bin (fragments of a lattice come in those), in kg.
  std::vector<double> centre(fit.bins.size(), 0.0);
  for (std::size_t k = 0; k < fit.bins.size(); ++k) {
    SizeBin& b = fit.bins[k];
    const double sizes = std::ceil(b.high / m0 - 1e-9) - std::ceil(b.low / m0 - 1e-9);
    const double width = sizes >= 1.0 ? sizes * m0 : b.high - b.low;
    b.density = double(b.count) / width;
    centre[k] = b.count ? sum_log[k] / double(b.count) : 0.0;
  }
  std::size_t first = 0;
  while (first < fit.bins.size() && fit.bins[first].high <= min_particles * m0 * 1.000001) ++first;
  std::size_t last = first;
  while (last < fit.bins.size() && fit.bins[last].count >= min_count) ++last;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int used = 0;
  for (std::size_t k = first; k < last; ++k) {
    const double x = centre[k], y = std::log10(fit.bins[k].density);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    ++used;
    fit.bins[k].in_fit = true;
  }
  fit.fitted_bins = used;
  if (used >= 3) {
    const double slope = (used * sxy - sx * sy) / (used * sxx - sx * sx);
    fit.exponent = -slope;
    fit.prefactor = std::pow(10.0, (sy - slope * sx) / used);
    fit.fit_low = fit.bins[first].low;
    fit.fit_high = fit.bins[last - 1].high;
    fit.decades = std::log10(fit.fit_high / fit.fit_low);
  } else {
    for (SizeBin& b : fit.bins) b.in_fit = false;
    fit.fitted_bins = 0;
  }
  return fit;
}

void write_fragment_csvs(const std::string& directory, const std::vector<Fragment>& fragments, const PowerLawFit& fit) {
  auto csv_row = [](std::string& out, const std::vector<double>& values) {
    char b[32];
    for (std::size_t k = 0; k < values.size(); ++k) {
      std::snprintf(b, sizeof b, "%.17g", values[k]);
      if (k) out += ',';
      out += b;
    }
    out += "\n";
  };
  std::string list = "rank,particles,mass,x,y,z,smallest_global_id\n";
  for (std::size_t k = 0; k < fragments.size(); ++k) {
    const Fragment& f = fragments[k];
    csv_row(list, {double(k), double(f.particles), f.mass, f.centre[0], f.centre[1], f.centre[2],
                   double(f.smallest_global_id)});
  }
  write_file_atomically(directory + "/fragments.csv", list);
  std::string sizes = "mass_low,mass_high,count,density,in_fit\n";
  for (const SizeBin& b : fit.bins) csv_row(sizes, {b.low, b.high, double(b.count), b.density, b.in_fit ? 1.0 : 0.0});
  write_file_atomically(directory + "/fragment_sizes.csv", sizes);
}

// ---------------------------------------------------------------------------------------------------------
// Figures: python/numfrac_plot (matplotlib) in a child process.
namespace {

bool is_file(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec);
}

// The folder that holds numfrac_plot/, or "" with *why saying where it was looked for.
std::string plot_module_folder(std::string* why) {
  namespace fs = std::filesystem;
  const auto holds_module = [](const fs::path& folder) { return is_file(folder / "numfrac_plot" / "__main__.py"); };
  if (const char* env = std::getenv("NUMFRAC_PLOT"); env && *env) {
    if (holds_module(env)) return env;
    *why = std::string("NUMFRAC_PLOT=") + env + " holds no numfrac_plot/__main__.py";
    return "";
  }
  std::vector<fs::path> folders;
  std::error_code ec;
  const fs::path executable = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) folders.push_back((executable.parent_path() / NUMFRAC_PLOT_INSTALLED_RELATIVE).lexically_normal());
  folders.emplace_back(NUMFRAC_PLOT_SOURCE_DIR);
  for (const fs::path& folder : folders)
    if (holds_module(folder)) return folder.string();
  *why = "the numfrac_plot module is in none of";
  for (const fs::path& folder : folders) *why += ' ' + folder.string();
  *why += " (set NUMFRAC_PLOT to the folder that holds numfrac_plot/)";
  return "";
}

// The child's environment: ours, with the module's folder first on PYTHONPATH, the file-only backend, and no
// bytecode written next to the module (an installed copy may be read-only).
std::vector<std::string> child_environment(const std::string& module_folder) {
  std::vector<std::string> env;
  std::string python_path = "PYTHONPATH=" + module_folder;
  for (char** e = environ; *e; ++e) {
    const std::string entry = *e;
    if (entry.rfind("PYTHONPATH=", 0) == 0) {
      if (entry.size() > 11) python_path += ':' + entry.substr(11);
    } else if (entry.rfind("MPLBACKEND=", 0) != 0 && entry.rfind("PYTHONDONTWRITEBYTECODE=", 0) != 0) {
      env.push_back(entry);
    }
  }
  env.push_back(python_path);
  env.push_back("MPLBACKEND=Agg");
  env.push_back("PYTHONDONTWRITEBYTECODE=1");
  return env;
}

std::string last_line(const std::string& text) {
  const std::size_t end = text.find_last_not_of(" \t\r\n");
  if (end == std::string::npos) return "";
  const std::size_t newline = text.find_last_of('\n', end);
  const std::size_t begin = newline == std::string::npos ? 0 : newline + 1;
  return text.substr(begin, end + 1 - begin);
}

}  // namespace

bool draw_figure(const std::string& figure, const std::string& directory, const std::string& png,
                 const std::vector<std::string>& options, std::string* message) {
  // A figure that was not drawn is absent: neither a partial one nor one left from an earlier call.
  const auto fail = [&](const std::string& reason) {
    std::error_code ec;
    std::filesystem::remove(png + ".tmp", ec);
    std::filesystem::remove(png, ec);
    *message = reason;
    return false;
  };
  std::string reason;
  const std::string module_folder = plot_module_folder(&reason);
  if (module_folder.empty()) return fail(reason);

  const char* python_env = std::getenv("NUMFRAC_PYTHON");
  const bool from_env = python_env && *python_env;
  const std::string configured = NUMFRAC_PYTHON_CONFIGURED;
  const std::string python = from_env                                                       ? python_env
                             : !configured.empty() && access(configured.c_str(), X_OK) == 0 ? configured
                                                                                            : "python3";
  // "--out=" and "--" keep a path that starts with '-' from reading as an option.
  std::vector<std::string> args = {python, "-m", "numfrac_plot", figure, "--out=" + png};
  args.insert(args.end(), options.begin(), options.end());
  args.insert(args.end(), {"--", directory});
  const std::vector<std::string> env = child_environment(module_folder);
  std::vector<char*> argv, envp;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  for (const std::string& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  argv.push_back(nullptr);
  envp.push_back(nullptr);

  // stdin from /dev/null; stdout and stderr into one pipe, kept for the reason of a failure.
  int out[2];
  if (pipe2(out, O_CLOEXEC) != 0) return fail(std::string("cannot make a pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, out[1], 1);
  posix_spawn_file_actions_adddup2(&actions, out[1], 2);
  pid_t child = 0;
  const int spawned = posix_spawnp(&child, python.c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  close(out[1]);
  if (spawned != 0) {
    close(out[0]);
    if (from_env) return fail("cannot run NUMFRAC_PYTHON=" + python + ": " + std::strerror(spawned));
    if (spawned == ENOENT)
      return fail(python + " is not installed (not found" + (python == "python3" ? " on PATH)" : ")"));
    return fail("cannot run " + python + ": " + std::strerror(spawned));
  }
  std::string output;
  char buffer[4096];
  for (;;) {
    const ssize_t got = read(out[0], buffer, sizeof buffer);
    if (got > 0) {
      output.append(buffer, static_cast<std::size_t>(got));
      if (output.size() > 65536) output.erase(0, output.size() - 16384);  // only the tail says why
    } else if (got == 0 || errno != EINTR) {
      break;
    }
  }
  close(out[0]);
  int status = 0;
  while (waitpid(child, &status, 0) < 0 && errno == EINTR) {
  }
  const std::string said = last_line(output);
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0 && is_file(png)) {
    *message = said;
    return true;
  }
  if (!said.empty()) return fail(said);
  if (WIFSIGNALED(status))
    return fail(python + " -m numfrac_plot was killed by signal " + std::to_string(WTERMSIG(status)));
  return fail(python + " -m numfrac_plot exited with status " + std::to_string(WEXITSTATUS(status)) + " and no PNG");
}

bool draw_fragment_sizes(const std::string& directory, double time, std::int64_t step, int dimension) {
  char time_text[32];
  std::snprintf(time_text, sizeof time_text, "%.17g", time);
  std::string why;
  if (draw_figure("fragments", directory, directory + "/fragment_sizes.png",
                  {"--time", time_text, "--step", std::to_string(step), "--dimension", std::to_string(dimension)},
                  &why))
    return true;
  std::fprintf(stderr,
               "numfrac fragments: warning: %s/fragment_sizes.png not drawn: %s; "
               "fragments.csv and fragment_sizes.csv are written\n",
               directory.c_str(), why.c_str());
  return false;
}

int fragments_command(const std::string& run_dir, long long snapshot, int bins_per_decade) {
  const std::string h5 = run_dir + "/snapshots.h5";
  if (!std::filesystem::exists(h5))
    throw InputError(h5 + ": no such file (give the output directory of a run that wrote snapshots)");
  const std::size_t count = snapshot_count(h5);
  if (count == 0) throw InputError(h5 + ": holds no complete snapshot");
  const long long index = snapshot < 0 ? static_cast<long long>(count) + snapshot : snapshot;
  if (index < 0 || index >= static_cast<long long>(count))
    throw InputError("--snapshot " + std::to_string(snapshot) + ": " + h5 + " holds snapshots 0.." +
                     std::to_string(count - 1) + " (negative counts from the end)");
  const SnapshotData s = read_snapshot(h5, static_cast<std::size_t>(index));
  const std::vector<Fragment> fragments = find_fragments(s);
  const double m0 = s.mass.empty() ? 1.0 : *std::min_element(s.mass.begin(), s.mass.end());
  const PowerLawFit fit = fit_size_distribution(fragments, m0, bins_per_decade);

  write_fragment_csvs(run_dir, fragments, fit);
  const bool drawn = draw_fragment_sizes(run_dir, s.time, s.step, s.dimension);

  std::printf("snapshot %lld of %zu: step %lld, t = %.6g s, %zu particles, %zu live bonds\n", index, count,
              static_cast<long long>(s.step), s.time, s.global_id.size(), s.bonds.size() / 2);
  std::printf("fragments: %zu; largest %lld particles (%.4g kg, %.1f%% of the mass); single particles %lld\n",
              fragments.size(), static_cast<long long>(fragments.front().particles), fragments.front().mass,
              100.0 * fragments.front().mass /
                  std::accumulate(fragments.begin(), fragments.end(), 0.0,
                                  [](double a, const Fragment& f) { return a + f.mass; }),
              static_cast<long long>(std::count_if(fragments.begin(), fragments.end(),
                                                   [](const Fragment& f) { return f.particles == 1; })));
  if (fit.fitted_bins > 0)
    std::printf(
        "power law n(m) ~ m^-tau: tau = %.3f over %.2f decades (%.4g to %.4g kg, %d bins); "
        "brittle fragmentation predicts (2D-1)/D = %.3f\n",
        fit.exponent, fit.decades, fit.fit_low, fit.fit_high, fit.fitted_bins, s.dimension == 2 ? 1.5 : 5.0 / 3.0);
  else std::printf("power law: too few fragment sizes to fit (need 3 bins of >= 3 fragments from 2 particles up)\n");
  std::printf("wrote %s/fragments.csv, fragment_sizes.csv%s\n", run_dir.c_str(), drawn ? ", fragment_sizes.png" : "");
  return 0;
}

}  // namespace numfrac
