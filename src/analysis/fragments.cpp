#include "analysis/fragments.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>
#include <stdexcept>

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

// ---------------------------------------------------------------------------------------------------------
// PNG: 8-bit RGB, zlib "stored" (uncompressed) blocks, so no library is needed.
namespace {

std::uint32_t crc32(const unsigned char* data, std::size_t n, std::uint32_t crc = 0xffffffffu) {
  static std::uint32_t table[256];
  static bool ready = false;
  if (!ready) {
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = c & 1 ? 0xedb88320u ^ (c >> 1) : c >> 1;
      table[i] = c;
    }
    ready = true;
  }
  for (std::size_t i = 0; i < n; ++i) crc = table[(crc ^ data[i]) & 0xff] ^ (crc >> 8);
  return crc;
}

void put32(std::string& s, std::uint32_t v) {
  for (int k = 3; k >= 0; --k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
}

void chunk(std::string& png, const char* type, const std::string& data) {
  put32(png, static_cast<std::uint32_t>(data.size()));
  std::string body = std::string(type, 4) + data;
  png += body;
  put32(png, crc32(reinterpret_cast<const unsigned char*>(body.data()), body.size()) ^ 0xffffffffu);
}

struct Image {
  int width, height;
  std::vector<unsigned char> rgb;
  Image(int w, int h) : width(w), height(h), rgb(static_cast<std::size_t>(3 * w * h), 255) {}
  void set(int x, int y, std::array<unsigned char, 3> c) {
    if (x < 0 || y < 0 || x >= width || y >= height) return;
    for (int k = 0; k < 3; ++k) rgb[static_cast<std::size_t>(3 * (y * width + x) + k)] = c[k];
  }
  void line(double x0, double y0, double x1, double y1, std::array<unsigned char, 3> c, int thick = 1) {
    const int steps = static_cast<int>(std::max(std::fabs(x1 - x0), std::fabs(y1 - y0))) + 1;
    for (int s = 0; s <= steps; ++s) {
      const double t = double(s) / steps;
      for (int dx = 0; dx < thick; ++dx)
        for (int dy = 0; dy < thick; ++dy)
          set(static_cast<int>(x0 + t * (x1 - x0)) + dx, static_cast<int>(y0 + t * (y1 - y0)) + dy, c);
    }
  }
  // 3x5 glyphs, scaled.
  void text(int x, int y, const std::string& s, int scale = 2) {
    static const std::map<char, std::array<int, 5>> font = {
        {'0', {7, 5, 5, 5, 7}}, {'1', {2, 6, 2, 2, 7}}, {'2', {7, 1, 7, 4, 7}}, {'3', {7, 1, 7, 1, 7}},
        {'4', {5, 5, 7, 1, 1}}, {'5', {7, 4, 7, 1, 7}}, {'6', {7, 4, 7, 5, 7}}, {'7', {7, 1, 1, 1, 1}},
        {'8', {7, 5, 7, 5, 7}}, {'9', {7, 5, 7, 1, 7}}, {'-', {0, 0, 7, 0, 0}}, {'.', {0, 0, 0, 0, 2}},
        {'e', {0, 7, 7, 4, 7}}, {'=', {0, 7, 0, 7, 0}}, {'t', {2, 7, 2, 2, 3}}, {'a', {0, 3, 5, 5, 3}},
        {'u', {0, 5, 5, 5, 7}}, {'m', {0, 7, 7, 5, 5}}, {'n', {0, 6, 5, 5, 5}}, {'k', {4, 5, 6, 5, 5}},
        {'g', {3, 5, 3, 1, 6}}, {'(', {1, 2, 2, 2, 1}}, {')', {4, 2, 2, 2, 4}}, {'/', {1, 1, 2, 4, 4}},
        {'s', {0, 3, 6, 3, 6}}, {'o', {0, 7, 5, 5, 7}}, {'v', {0, 5, 5, 5, 2}}, {'r', {0, 7, 4, 4, 4}},
        {'c', {0, 7, 4, 4, 7}}, {'d', {1, 1, 7, 5, 7}}, {'l', {2, 2, 2, 2, 2}}, {'f', {3, 2, 7, 2, 2}},
        {'i', {2, 0, 2, 2, 2}}, {'x', {0, 5, 2, 5, 0}}, {'p', {0, 7, 5, 7, 4}}, {'b', {4, 4, 7, 5, 7}},
        {'h', {4, 4, 7, 5, 5}}, {',', {0, 0, 0, 2, 4}}, {'D', {6, 5, 5, 5, 6}}, {':', {0, 2, 0, 2, 0}}};
    for (std::size_t i = 0; i < s.size(); ++i) {
      const auto it = font.find(s[i]);
      if (it == font.end()) continue;
      for (int row = 0; row < 5; ++row)
        for (int col = 0; col < 3; ++col)
          if (it->second[static_cast<std::size_t>(row)] >> (2 - col) & 1)
            for (int a = 0; a < scale; ++a)
              for (int b = 0; b < scale; ++b)
                set(x + static_cast<int>(i) * 4 * scale + col * scale + a, y + row * scale + b, {0, 0, 0});
    }
  }
  std::string png() const {
    std::string raw;
    for (int y = 0; y < height; ++y) {
      raw.push_back(0);  // filter: none
      raw.append(reinterpret_cast<const char*>(&rgb[static_cast<std::size_t>(3 * y * width)]), static_cast<std::size_t>(3 * width));
    }
    std::string z = {0x78, 0x01};
    std::uint32_t a = 1, b = 0;
    for (unsigned char c : raw) {
      a = (a + c) % 65521;
      b = (b + a) % 65521;
    }
    for (std::size_t at = 0; at < raw.size();) {
      const std::size_t len = std::min<std::size_t>(65535, raw.size() - at);
      z.push_back(at + len == raw.size() ? 1 : 0);
      z.push_back(static_cast<char>(len & 0xff));
      z.push_back(static_cast<char>(len >> 8));
      z.push_back(static_cast<char>(~len & 0xff));
      z.push_back(static_cast<char>((~len >> 8) & 0xff));
      z.append(raw, at, len);
      at += len;
    }
    put32(z, (b << 16) | a);
    std::string out = "\x89PNG\r\n\x1a\n";
    std::string header;
    put32(header, static_cast<std::uint32_t>(width));
    put32(header, static_cast<std::uint32_t>(height));
    header += std::string("\x08\x02\x00\x00\x00", 5);
    chunk(out, "IHDR", header);
    chunk(out, "IDAT", z);
    chunk(out, "IEND", "");
    return out;
  }
};

std::string fixed(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

}  // namespace

void write_distribution_png(const std::string& path, const PowerLawFit& fit, const std::string& title) {
  Image img(640, 480);
  const int left = 90, right = 610, top = 50, bottom = 420;
  std::vector<std::pair<double, double>> points;
  for (const SizeBin& b : fit.bins)
    if (b.count > 0) points.emplace_back(std::log10(std::sqrt(b.low * b.high)), std::log10(b.density));
  if (points.empty()) points.emplace_back(0.0, 0.0);
  double x_lo = 1e300, x_hi = -1e300, y_lo = 1e300, y_hi = -1e300;
  for (auto [x, y] : points) {
    x_lo = std::min(x_lo, x);
    x_hi = std::max(x_hi, x);
    y_lo = std::min(y_lo, y);
    y_hi = std::max(y_hi, y);
  }
  x_lo = std::floor(x_lo - 0.1);
  x_hi = std::ceil(x_hi + 0.1);
  y_lo = std::floor(y_lo - 0.1);
  y_hi = std::ceil(y_hi + 0.1);
  auto px = [&](double x) { return left + (x - x_lo) / (x_hi - x_lo) * (right - left); };
  auto py = [&](double y) { return bottom - (y - y_lo) / (y_hi - y_lo) * (bottom - top); };
  const std::array<unsigned char, 3> grey{215, 215, 215}, black{0, 0, 0}, blue{30, 80, 200}, red{210, 40, 30};
  for (double d = x_lo; d <= x_hi + 1e-9; d += 1.0) {
    img.line(px(d), top, px(d), bottom, grey);
    img.text(static_cast<int>(px(d)) - 12, bottom + 8, "1e" + std::to_string(static_cast<int>(d)));
  }
  for (double d = y_lo; d <= y_hi + 1e-9; d += 1.0) {
    img.line(left, py(d), right, py(d), grey);
    img.text(left - 50, static_cast<int>(py(d)) - 5, "1e" + std::to_string(static_cast<int>(d)));
  }
  img.line(left, top, left, bottom, black);
  img.line(left, bottom, right, bottom, black);
  img.line(right, top, right, bottom, black);
  img.line(left, top, right, top, black);
  for (std::size_t k = 0, i = 0; k < fit.bins.size(); ++k) {
    if (fit.bins[k].count == 0) continue;
    const auto [x, y] = points[i++];
    const std::array<unsigned char, 3> c = fit.bins[k].in_fit ? blue : std::array<unsigned char, 3>{120, 120, 120};
    for (int a = -3; a <= 3; ++a) img.line(px(x) - 3, py(y) + a, px(x) + 3, py(y) + a, c);
  }
  if (fit.fitted_bins > 0) {
    const double a = std::log10(fit.fit_low), b = std::log10(fit.fit_high), c = std::log10(fit.prefactor);
    img.line(px(a), py(c - fit.exponent * a), px(b), py(c - fit.exponent * b), red, 2);
  }
  img.text(left, 15, title);
  img.text(left, 30,
           fit.fitted_bins > 0 ? "tau = " + fixed(fit.exponent, 3) + " over " + fixed(fit.decades, 2) + " decades"
                               : std::string("no fit: too few bins"));
  img.text(right - 150, bottom + 30, "mass (kg)");
  img.text(5, top - 20, "n (1/kg)");
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    const std::string bytes = img.png();
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw std::runtime_error(path + ": cannot write");
  }
  std::filesystem::rename(tmp, path);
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

  // Whole files through a temporary name and a rename: complete or absent.
  auto csv_row = [](std::string& out, const std::vector<double>& values) {
    char b[32];
    for (std::size_t k = 0; k < values.size(); ++k) {
      std::snprintf(b, sizeof b, "%.17g", values[k]);
      out += (k ? "," : "") + std::string(b);
    }
    out += "\n";
  };
  std::string list = "rank,particles,mass,x,y,z,smallest_global_id\n";
  for (std::size_t k = 0; k < fragments.size(); ++k) {
    const Fragment& f = fragments[k];
    csv_row(list, {double(k), double(f.particles), f.mass, f.centre[0], f.centre[1], f.centre[2], double(f.smallest_global_id)});
  }
  write_file_atomically(run_dir + "/fragments.csv", list);
  std::string sizes = "mass_low,mass_high,count,density,in_fit\n";
  for (const SizeBin& b : fit.bins) csv_row(sizes, {b.low, b.high, double(b.count), b.density, b.in_fit ? 1.0 : 0.0});
  write_file_atomically(run_dir + "/fragment_sizes.csv", sizes);
  std::ostringstream title;
  title << "fragments at t = " << s.time << " s, step " << s.step << ": " << fragments.size();
  write_distribution_png(run_dir + "/fragment_sizes.png", fit, title.str());

  std::printf("snapshot %lld of %zu: step %lld, t = %.6g s, %zu particles, %zu live bonds\n", index, count,
              static_cast<long long>(s.step), s.time, s.global_id.size(), s.bonds.size() / 2);
  std::printf("fragments: %zu; largest %lld particles (%.4g kg, %.1f%% of the mass); single particles %lld\n",
              fragments.size(), static_cast<long long>(fragments.front().particles), fragments.front().mass,
              100.0 * fragments.front().mass /
                  std::accumulate(fragments.begin(), fragments.end(), 0.0, [](double a, const Fragment& f) { return a + f.mass; }),
              static_cast<long long>(std::count_if(fragments.begin(), fragments.end(), [](const Fragment& f) { return f.particles == 1; })));
  if (fit.fitted_bins > 0)
    std::printf("power law n(m) ~ m^-tau: tau = %.3f over %.2f decades (%.4g to %.4g kg, %d bins); "
                "brittle fragmentation predicts (2D-1)/D = %.3f\n",
                fit.exponent, fit.decades, fit.fit_low, fit.fit_high, fit.fitted_bins,
                s.dimension == 2 ? 1.5 : 5.0 / 3.0);
  else
    std::printf("power law: too few fragment sizes to fit (need 3 bins of >= 3 fragments from 2 particles up)\n");
  std::printf("wrote %s/fragments.csv, fragment_sizes.csv, fragment_sizes.png\n", run_dir.c_str());
  return 0;
}

}  // namespace numfrac
