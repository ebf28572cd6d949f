#include "io/scene_reader.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <toml++/toml.h>

#include "io/particle_file.hpp"
#include "io/raster_reader.hpp"
#include "io/snapshot_writer.hpp"
#include "physics/control.hpp"
#include "scene/periodic.hpp"
#include "scene/raster_geometry.hpp"

namespace numfrac {
namespace {

// read_scene_*'s SceneReadOptions::defer_particle_files, for the [packing] reader (set for one read).
thread_local bool g_defer_particle_files = false;

// Integers beyond 2^53 have no exact double: read as a number they would be rounded (toml++ refuses them).
constexpr std::int64_t kLargestExactInteger = std::int64_t(1) << 53;

// The value of a number node as a double: a float, or an integer of at most 2^53 in magnitude; else none.
std::optional<double> real_of(const toml::node& n) {
  if (n.is_floating_point()) return *n.value<double>();
  if (n.is_integer()) {
    const std::int64_t i = *n.value<std::int64_t>();
    if (i >= -kLargestExactInteger && i <= kLargestExactInteger) return static_cast<double>(i);
  }
  return std::nullopt;
}

// Text from the scene quoted in a message, cut to a readable length.
std::string quote_cut(std::string_view text) {
  constexpr std::size_t kShown = 60;
  if (text.size() <= kShown) return "\"" + std::string(text) + "\"";
  return "\"" + std::string(text.substr(0, kShown)) + "...\" (" + std::to_string(text.size()) + " characters)";
}

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "the string " + quote_cut(*n.value<std::string_view>());
    case toml::node_type::integer: {
      const std::int64_t i = *n.value<std::int64_t>();
      if (real_of(n)) return "the integer " + std::to_string(i);
      return "the integer " + std::to_string(i) + ", beyond +-2^53 (not exact as a number: write it as a float)";
    }
    case toml::node_type::floating_point: {
      std::ostringstream s;
      s << "the number " << *n.value<double>();
      return s.str();
    }
    case toml::node_type::boolean: return *n.value<bool>() ? "true" : "false";
    default: return "a date/time";
  }
}

// A table being read: knows its dotted path, which keys were used, and how to word an error.
class Reader {
 public:
  Reader(const toml::table& table, std::string path, const std::string& file)
      : table_(table), path_(std::move(path)), file_(file) {}

  std::string key_path(std::string_view key) const {
    return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  }

  [[noreturn]] void fail_at(const toml::node* node, std::string_view key, const std::string& what) const {
    std::ostringstream msg;
    msg << file_;
    if (node && node->source().begin.line > 0) msg << ":" << node->source().begin.line;
    else if (!node && table_.source().begin.line > 0) msg << ":" << table_.source().begin.line;
    const std::string shown_key = key_path(key);
    msg << ": key '" << (shown_key.size() <= 200 ? shown_key : shown_key.substr(0, 200) + "...") << "': " << what;
    if (node && node->source().begin.line == 0) msg << " (the value came from --set)";
    throw InputError(msg.str());
  }

  const toml::node* find(std::string_view key) {
    used_.insert(std::string(key));
    return table_.get(key);
  }
  bool has(std::string_view key) {
    used_.insert(std::string(key));
    return table_.contains(key);
  }

  const toml::node& require(std::string_view key, const std::string& expected) {
    const toml::node* n = find(key);
    if (!n) fail_at(nullptr, key, "missing; expected " + expected);
    return *n;
  }

  double number(std::string_view key, const std::string& expected, std::optional<double> fallback,
                bool (*valid)(double)) {
    const toml::node* n = fallback ? find(key) : &require(key, expected);
    if (!n) return *fallback;
    const std::optional<double> v = real_of(*n);
    if (!v || !std::isfinite(*v) || (valid && !valid(*v)))
      fail_at(n, key, "expected " + expected + ", got " + type_name(*n));
    return *v;
  }

  std::int64_t integer(std::string_view key, const std::string& expected, std::optional<std::int64_t> fallback,
                       std::int64_t min_value) {
    const toml::node* n = fallback ? find(key) : &require(key, expected);
    if (!n) return *fallback;
    if (!n->is_integer() || *n->value<std::int64_t>() < min_value)
      fail_at(n, key, "expected " + expected + ", got " + type_name(*n));
    return *n->value<std::int64_t>();
  }

  bool boolean(std::string_view key, bool fallback) {
    const toml::node* n = find(key);
    if (!n) return fallback;
    if (!n->is_boolean()) fail_at(n, key, "expected true or false, got " + type_name(*n));
    return *n->value<bool>();
  }

  std::string string(std::string_view key, const std::string& expected, std::optional<std::string> fallback) {
    const toml::node* n = fallback ? find(key) : &require(key, expected);
    if (!n) return *fallback;
    if (!n->is_string()) fail_at(n, key, "expected " + expected + ", got " + type_name(*n));
    return std::string(*n->value<std::string_view>());
  }

  // An array of `dim` numbers; z = 0 in 2D.
  Vec3 vector(std::string_view key, int dim, const std::string& unit, std::optional<Vec3> fallback) {
    const std::string expected = "an array of " + std::to_string(dim) + " numbers (" + unit + ")";
    const toml::node* n = fallback ? find(key) : &require(key, expected);
    if (!n) return *fallback;
    const toml::array* a = n->as_array();
    if (!a || a->size() != static_cast<std::size_t>(dim))
      fail_at(n, key,
              "expected " + expected + ", got " + type_name(*n) +
                  (a ? " of " + std::to_string(a->size()) + " elements" : ""));
    Vec3 v{};
    for (int k = 0; k < dim; ++k) {
      const toml::node& e = *a->get(k);
      const std::optional<double> x = real_of(e);
      if (!x || !std::isfinite(*x))
        fail_at(&e, key, "expected " + expected + "; element " + std::to_string(k) + " is " + type_name(e));
      v[k] = *x;
    }
    return v;
  }

  const toml::table& table(std::string_view key, bool required) {
    const toml::node* n = required ? &require(key, "a table") : find(key);
    static const toml::table empty;
    if (!n) return empty;
    if (!n->is_table()) fail_at(n, key, "expected a table, got " + type_name(*n));
    return *n->as_table();
  }

  // Unknown keys are errors: a misspelt key must never be silently ignored.
  void finish() const {
    for (auto&& [k, v] : table_) {
      if (used_.count(std::string(k.str()))) continue;
      std::string known;
      for (const auto& u : used_) known += (known.empty() ? "" : ", ") + u;
      fail_at(&v, k.str(), "unknown key" + (known.empty() ? std::string() : " (known here: " + known + ")"));
    }
  }

  const std::string& path() const { return path_; }
  const std::string& file() const { return file_; }

 private:
  const toml::table& table_;
  std::string path_;
  const std::string& file_;
  std::set<std::string> used_;
};

bool positive(double v) { return v > 0.0; }
bool non_negative(double v) { return v >= 0.0; }

// Ranges outside which a density, a modulus or a particle size is a typo, not a material: inside them the
// masses, stiffnesses and the critical step stay far from overflow and underflow (docs/reliability.md).
constexpr double kDensityMin = 1e-6, kDensityMax = 1e8;  // kg/m^3
constexpr double kYoungMin = 1e-6, kYoungMax = 1e15;     // Pa
constexpr double kSizeMin = 1e-9, kSizeMax = 1e6;        // m, particle radii and lattice spacings
bool density_in_range(double v) { return v >= kDensityMin && v <= kDensityMax; }
bool young_in_range(double v) { return v >= kYoungMin && v <= kYoungMax; }
bool size_in_range(double v) { return v >= kSizeMin && v <= kSizeMax; }

// geometry: the scene's shape, for the regions that follow it (a raster geometry's base and surface layers).
ShapeSpec read_shape(Reader& parent, std::string_view key, const toml::node& node, int dim, const std::string& path,
                     const ShapeSpec* geometry = nullptr) {
  if (!node.is_table())
    parent.fail_at(
        &node, key,
        "expected a shape table such as { type = \"box\", min = [...], max = [...] }, got " + type_name(node));
  Reader r(*node.as_table(), path, parent.file());
  ShapeSpec s;
  const std::string type = r.string("type", "\"box\", \"sphere\" (\"disc\" in 2D) or \"cylinder\" (3D)", {});
  if (type == "box" || type == "rectangle") {
    s.kind = ShapeSpec::Kind::box;
    s.min = r.vector("min", dim, "m", {});
    s.max = r.vector("max", dim, "m", {});
    for (int k = 0; k < dim; ++k)
      if (!(s.max[k] > s.min[k])) r.fail_at(r.find("max"), "max", "every component must exceed min's");
  } else if (type == "sphere" || type == "disc" || type == "circle") {
    s.kind = ShapeSpec::Kind::sphere;
    s.center = r.vector("center", dim, "m", {});
    s.radius = r.number("radius", "a positive number (m)", {}, positive);
  } else if (type == "cylinder" && dim == 3) {
    s.kind = ShapeSpec::Kind::cylinder;
    s.axis_from = r.vector("from", dim, "m", {});
    s.axis_to = r.vector("to", dim, "m", {});
    s.radius = r.number("radius", "a positive number (m)", {}, positive);
    if (norm(s.axis_to - s.axis_from) <= 0.0) r.fail_at(r.find("to"), "to", "must differ from 'from'");
  } else if (geometry && (type == "base_layer" || type == "surface_layer")) {
    // The ice within `depth` of the raster geometry's base or surface (docs/models/raster-geometry.md).
    if (geometry->kind != ShapeSpec::Kind::raster)
      r.fail_at(r.find("type"), "type",
                quote_cut(type) +
                    " follows a raster geometry ([geometry] raster or profile); this scene's shape is "
                    "not one");
    s = *geometry;
    s.layer = type == "base_layer" ? ShapeSpec::Layer::base : ShapeSpec::Layer::top;
    s.layer_depth = r.number("depth", "a positive number (m)", {}, positive);
  } else {
    r.fail_at(r.find("type"), "type",
              dim == 2 ? "expected \"box\" (or \"rectangle\") or \"disc\" in 2D, got " + quote_cut(type)
                       : "expected \"box\", \"sphere\" or \"cylinder\", got " + quote_cut(type));
  }
  r.finish();
  return s;
}

// A number (a constant) or a table { distribution = "uniform" | "lognormal" | "table" | "weibull", ... }.
// `factor`: a dimensionless per-particle factor (weibull allowed, scaled to mean 1); else a length (m).
DistributionSpec read_distribution(Reader& parent, std::string_view key, const toml::node& node, bool factor) {
  const std::string unit = factor ? "1" : "m";
  DistributionSpec d;
  if (node.is_number()) {
    d.value = parent.number(key, "a positive number (" + unit + ")", {}, positive);
    return d;
  }
  const std::string kinds =
      factor ? "\"uniform\", \"lognormal\", \"table\" or \"weibull\"" : "\"uniform\", \"lognormal\" or \"table\"";
  if (!node.is_table())
    parent.fail_at(&node, key,
                   "expected a positive number (" + unit + ") or a table { distribution = " + kinds + ", ... }, got " +
                       type_name(node));
  Reader r(*node.as_table(), parent.key_path(key), parent.file());
  const std::string kind = r.string("distribution", kinds, {});
  if (kind == "uniform") {
    d.kind = DistributionSpec::Kind::uniform;
    d.min = r.number("min", "a positive number (" + unit + ")", {}, positive);
    d.max = r.number("max", "a positive number (" + unit + ")", {}, positive);
    if (!(d.max >= d.min)) r.fail_at(r.find("max"), "max", "must be at least min");
  } else if (kind == "lognormal") {
    d.kind = DistributionSpec::Kind::lognormal;
    d.median = r.number("median", "a positive number (" + unit + ")", {}, positive);
    d.sigma = r.number("sigma", "a positive number (the standard deviation of ln)", {}, positive);
    d.min = r.number("min", "a positive number (" + unit + ")", 0.0, non_negative);
    d.max = r.number("max", "a positive number (" + unit + ")", std::numeric_limits<double>::infinity(), positive);
    if (!(d.max > d.min)) r.fail_at(r.find("max"), "max", "must exceed min");
    if (!(d.median > d.min && d.median < d.max)) r.fail_at(r.find("median"), "median", "must lie between min and max");
  } else if (kind == "table") {
    d.kind = DistributionSpec::Kind::table;
    const std::string values_key = factor ? "values" : "radii";
    for (const std::string& k : {values_key, std::string("fractions")}) {
      const toml::node* n = r.find(k);
      if (!n) r.fail_at(nullptr, k, "missing; expected an array of positive numbers");
      const toml::array* a = n->as_array();
      if (!a || a->empty()) r.fail_at(n, k, "expected a non-empty array of positive numbers, got " + type_name(*n));
      std::vector<double>& out = k == "fractions" ? d.fractions : d.values;
      for (std::size_t i = 0; i < a->size(); ++i) {
        const toml::node& e = *a->get(i);
        const std::optional<double> x = real_of(e);
        if (!x || !(*x > 0.0) || !std::isfinite(*x))
          r.fail_at(&e, k, "element " + std::to_string(i) + " is " + type_name(e) + "; expected a positive number");
        out.push_back(*x);
      }
    }
    if (d.values.size() != d.fractions.size())
      r.fail_at(r.find("fractions"), "fractions",
                "needs one fraction per entry of " + values_key + " (" + std::to_string(d.values.size()) + "), got " +
                    std::to_string(d.fractions.size()));
    double total = 0.0;
    for (double f : d.fractions) total += f;
    if (std::fabs(total - 1.0) > 1e-6)
      r.fail_at(r.find("fractions"), "fractions",
                "the number fractions must sum to 1, they sum to " + std::to_string(total));
  } else if (kind == "weibull" && factor) {
    d.kind = DistributionSpec::Kind::weibull;
    // Below m = 1 the scatter exceeds the mean (a coefficient of variation above 1) and, as m falls further, the
    // factors of almost every particle collapse to zero: a material without strength, not a disorder.
    d.modulus = r.number("modulus", "a number of at least 1 (the Weibull modulus m; brittle solids: 2 to 20)", {},
                         [](double m) { return m >= 1.0; });
    d.value = 1.0;
  } else {
    r.fail_at(r.find("distribution"), "distribution", "expected " + kinds + ", got " + quote_cut(kind));
  }
  r.finish();
  return d;
}

// A path in the scene relative to the scene file's folder (absolute paths as given).
std::string resolve_scene_path(const std::string& scene_file, const std::string& f) {
  namespace fs = std::filesystem;
  const fs::path scene_dir = fs::path(scene_file).parent_path();
  const fs::path path(f);
  return path.is_absolute() || scene_dir.empty() ? path.string() : (scene_dir / path).string();
}

// The knots of a time table from a CSV file: two numbers per line (t in s, the value), separated by a comma;
// '#' starts a comment; a first line that is not two numbers is a header. Times strictly increasing.
void read_time_table_csv(const std::string& path, const std::string& where, TimeFunction& f) {
  std::ifstream in(path);
  if (!in) throw InputError(where + ": cannot open the table file '" + path + "'");
  std::string line;
  int line_number = 0;
  bool first = true;
  while (std::getline(in, line)) {
    ++line_number;
    const std::string text = line.substr(0, line.find('#'));
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::size_t comma = text.find(',');
    double t = 0.0, v = 0.0;
    bool ok = comma != std::string::npos;
    if (ok) {
      auto parse = [](std::string field, double& out) {
        const std::size_t b = field.find_first_not_of(" \t\r"), e = field.find_last_not_of(" \t\r");
        if (b == std::string::npos) return false;
        field = field.substr(b, e - b + 1);
        const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), out);
        return ec == std::errc() && ptr == field.data() + field.size() && std::isfinite(out);
      };
      ok = parse(text.substr(0, comma), t) && parse(text.substr(comma + 1), v);
    }
    if (!ok) {
      if (first) {
        first = false;
        continue;  // a header
      }
      throw InputError(path + ":" + std::to_string(line_number) + ": expected two numbers 't, value' (" + where +
                       "), got '" + text + "'");
    }
    first = false;
    if (!f.times.empty() && !(t > f.times.back()))
      throw InputError(path + ":" + std::to_string(line_number) + ": the times must increase strictly (" + where +
                       "); " + std::to_string(t) + " follows " + std::to_string(f.times.back()));
    f.times.push_back(t);
    f.values.push_back(v);
  }
  if (f.times.empty()) throw InputError(path + ": no 't, value' line in the table file (" + where + ")");
}

// A function of time (docs/models/controls.md): a number (constant) or a table
//   { type = "constant", value = c }
//   { type = "ramp", from = a, to = b, start = t0, end = t1 }
//   { type = "sine", amplitude = A, frequency = f, phase = p, offset = c, start = t0 }
//   { type = "table", file = "u.csv" } or { type = "table", points = [[t0, v0], [t1, v1], ...] }
// `unit`: the unit of the value, for messages.
TimeFunction read_time_function(Reader& parent, std::string_view key, const toml::node& node, const std::string& unit,
                                const std::string& scene_file) {
  const std::string expected =
      "a number (" + unit + ") or a time function { type = \"constant\" | \"ramp\" | \"sine\" | \"table\", ... }";
  if (node.is_number()) {
    const std::optional<double> v = real_of(node);
    if (!v || !std::isfinite(*v)) parent.fail_at(&node, key, "expected " + expected + ", got " + type_name(node));
    return TimeFunction::constant_value(*v);
  }
  if (!node.is_table()) parent.fail_at(&node, key, "expected " + expected + ", got " + type_name(node));
  Reader r(*node.as_table(), parent.key_path(key), parent.file());
  TimeFunction f;
  const std::string type = r.string("type", "\"constant\", \"ramp\", \"sine\" or \"table\"", {});
  const std::string value_unit = "a number (" + unit + ")";
  if (type == "constant") {
    f.kind = TimeFunction::Kind::constant;
    f.value = r.number("value", value_unit, {}, nullptr);
  } else if (type == "ramp") {
    f.kind = TimeFunction::Kind::ramp;
    f.from = r.number("from", value_unit, 0.0, nullptr);
    f.to = r.number("to", value_unit, {}, nullptr);
    f.start = r.number("start", "a non-negative number (s)", 0.0, non_negative);
    f.end = r.number("end", "a number (s) after start", {}, nullptr);
    if (!(f.end > f.start))
      r.fail_at(r.find("end"), "end", "expected a time after start (" + std::to_string(f.start) + " s)");
  } else if (type == "sine") {
    f.kind = TimeFunction::Kind::sine;
    f.amplitude = r.number("amplitude", value_unit, {}, nullptr);
    f.frequency = r.number("frequency", "a positive number (Hz)", {}, positive);
    f.phase = r.number("phase", "a number (rad)", 0.0, nullptr);
    f.offset = r.number("offset", value_unit, 0.0, nullptr);
    f.start = r.number("start", "a non-negative number (s)", 0.0, non_negative);
  } else if (type == "table") {
    f.kind = TimeFunction::Kind::table;
    if (r.has("file") == r.has("points"))
      r.fail_at(nullptr, "file", "a table takes exactly one of file = \"t_value.csv\" and points = [[t, value], ...]");
    if (r.has("file")) {
      const std::string file = r.string("file", "a path to a CSV file of 't, value' lines", {});
      read_time_table_csv(resolve_scene_path(scene_file, file), scene_file + ": key '" + r.key_path("file") + "'", f);
    } else {
      const toml::node* points = r.find("points");
      const toml::array* a = points->as_array();
      const std::string shape = "an array of [t, value] pairs (s, " + unit + ") with t strictly increasing";
      if (!a || a->empty()) r.fail_at(points, "points", "expected " + shape + ", got " + type_name(*points));
      for (std::size_t k = 0; k < a->size(); ++k) {
        const toml::array* pair = a->get(k)->as_array();
        const bool numbers = pair && pair->size() == 2 && real_of(*pair->get(0)) && real_of(*pair->get(1));
        const double t = numbers ? *real_of(*pair->get(0)) : 0.0;
        const double v = numbers ? *real_of(*pair->get(1)) : 0.0;
        if (!numbers || !std::isfinite(t) || !std::isfinite(v))
          r.fail_at(a->get(k), "points", "expected " + shape + "; element " + std::to_string(k) + " is not [t, value]");
        if (!f.times.empty() && !(t > f.times.back()))
          r.fail_at(a->get(k), "points",
                    "the times must increase strictly; element " + std::to_string(k) + " has t = " + std::to_string(t) +
                        " after " + std::to_string(f.times.back()));
        f.times.push_back(t);
        f.values.push_back(v);
      }
    }
  } else {
    r.fail_at(r.find("type"), "type", "expected \"constant\", \"ramp\", \"sine\" or \"table\", got " + quote_cut(type));
  }
  r.finish();
  return f;
}

// The control of one degree of freedom (physics/control.hpp): "free", "fixed", or a one-key table naming the
// controlled quantity with a time function, e.g. { force = -1e3 } or { displacement = { type = "table", ... } }.
// Translations take velocity (m/s), displacement (m), force (N); rotations angular_velocity (rad/s),
// rotation (rad), moment (N m).
ComponentControl read_component_control(Reader& parent, std::string_view key, const toml::node& node, bool rotation,
                                        const std::string& scene_file) {
  struct Choice {
    const char* name;
    ControlMode mode;
    const char* unit;
  };
  static const Choice translation_choices[] = {{"velocity", ControlMode::velocity, "m/s"},
                                               {"displacement", ControlMode::displacement, "m"},
                                               {"force", ControlMode::force, "N"}};
  static const Choice rotation_choices[] = {{"angular_velocity", ControlMode::velocity, "rad/s"},
                                            {"rotation", ControlMode::displacement, "rad"},
                                            {"moment", ControlMode::force, "N m"}};
  const Choice* choices = rotation ? rotation_choices : translation_choices;
  const std::string expected = std::string("\"free\", \"fixed\" or a table with one of ") + choices[0].name + ", " +
                               choices[1].name + ", " + choices[2].name;
  ComponentControl c;
  if (node.is_string()) {
    const std::string_view s = *node.value<std::string_view>();
    if (s == "free") c.mode = ControlMode::free;
    else if (s == "fixed") c.mode = ControlMode::fixed;
    else parent.fail_at(&node, key, "expected " + expected + ", got " + quote_cut(std::string(s)));
    return c;
  }
  if (!node.is_table() || node.as_table()->size() != 1)
    parent.fail_at(
        &node, key,
        "expected " + expected + ", got " +
            (node.is_table() ? "a table of " + std::to_string(node.as_table()->size()) + " keys" : type_name(node)));
  Reader r(*node.as_table(), parent.key_path(key), parent.file());
  for (int k = 0; k < 3; ++k) {
    if (!r.has(choices[k].name)) continue;
    c.mode = choices[k].mode;
    c.value = read_time_function(r, choices[k].name, *r.find(choices[k].name), choices[k].unit, scene_file);
  }
  r.finish();  // the one key was none of the choices: an unknown-key message that lists them
  return c;
}

// ---- [materials.NAME.rheology]: melting and freezing of bonds (docs/models/melting-freezing.md) ----
RheologySpec read_rheology(Reader& material) {
  const toml::table& t = material.table("rheology", false);
  Reader r(t, material.key_path("rheology"), material.file());
  RheologySpec h;
  if (r.has("A") && r.has("temperature"))
    r.fail_at(r.find("temperature"), "temperature",
              "give A (Pa^-n s^-1, a constant rate factor) or temperature (deg C: A(T) by the Arrhenius law of "
              "ice), not both");
  if (!r.has("A") && !r.has("temperature"))
    r.fail_at(nullptr, "A",
              "missing; expected A (a positive number, Pa^-n s^-1) or temperature (deg C, for A(T) by the Arrhenius "
              "law of ice)");
  if (r.has("A")) h.rate_factor = r.number("A", "a positive number (Pa^-n s^-1)", {}, positive);
  h.exponent = r.number("n", "a positive number (Glen's exponent)", 3.0, positive);
  h.rate_scale = r.number("A_scale", "a positive number (a factor on A)", 1.0, positive);
  if (r.has("lattice_factor"))
    h.lattice_factor = r.number("lattice_factor", "a positive number (the rate's lattice factor c)", {}, positive);
  h.seed = static_cast<std::uint64_t>(r.integer("seed", "a non-negative integer", 1, 0));
  if (r.has("refreeze_rate"))
    h.refreeze_rate =
        r.number("refreeze_rate", "a positive number (1/s, the rate at which a melted bond refreezes)", {}, positive);
  if (r.has("temperature") && r.find("temperature")->is_string()) {
    if (r.string("temperature", "a number (deg C) or \"particles\"", {}) != "particles")
      r.fail_at(r.find("temperature"), "temperature",
                "expected a number (deg C) or \"particles\" (the [packing] file's temperature column)");
    h.temperature_from_particles = true;
    for (const char* key : {"temperature_gradient", "temperature_height"})
      if (r.has(key))
        r.fail_at(r.find(key), key, "not with temperature = \"particles\" (the file gives each particle's)");
    if (h.exponent != 3.0)
      r.fail_at(r.find("n"), "n",
                "temperature gives ice's A(T) in Pa^-3 s^-1, which is for n = 3; give A (Pa^-n s^-1) for another n");
  } else if (r.has("temperature")) {
    h.temperature = r.number("temperature", "a number of degrees Celsius at or below 0 (ice)", {},
                             [](double v) { return v <= 0.0 && v > -273.15; });
    h.temperature_gradient = r.number("temperature_gradient", "a number (K/m)", 0.0, nullptr);
    h.temperature_height = r.number("temperature_height", "a number (m)", 0.0, nullptr);
    if (h.exponent != 3.0)
      r.fail_at(r.find("n"), "n",
                "temperature gives ice's A(T) in Pa^-3 s^-1, which is for n = 3; give A (Pa^-n s^-1) for another n");
  } else {
    for (const char* key : {"temperature_gradient", "temperature_height"})
      if (r.has(key)) r.fail_at(r.find(key), key, "needs temperature (deg C at temperature_height)");
  }
  r.finish();
  return h;
}

// Melting needs each bond's elastic energy U from a beam law, kept per bond by the stored pass.
void check_rheology(Reader& top, const Scene& scene) {
  for (const MaterialSpec& m : scene.materials) {
    if (!m.rheology) continue;
    const std::string key = "materials." + m.name + ".rheology";
    bool lennard_jones = scene.bonding.law.law == BondLawKind::lennard_jones;
    for (const BondTypeSpec& t : scene.bonding.types) lennard_jones |= t.law.law == BondLawKind::lennard_jones;
    if (lennard_jones)
      top.fail_at(nullptr, key,
                  "melting needs the bonds' elastic energy U from a beam law (shear_beam, euler_bernoulli or "
                  "timoshenko); a lennard_jones bond has no stress-free rest state to measure U from");
    if (scene.bonding.loads != BondLoads::stored)
      top.fail_at(nullptr, key,
                  "melting reads each bond's elastic energy U from the bond pass, which bonding.loads = \"streamed\" "
                  "does not keep; use bonding.loads = \"stored\"");
    if (m.rheology->temperature_from_particles) {
      if (!scene.bodies.empty() || !scene.packing || !scene.packing->imported)
        top.fail_at(nullptr, key + ".temperature",
                    "\"particles\" reads the temperature column of the particle file of [packing] file = \"...\"; "
                    "this scene has none (" +
                        std::string(scene.bodies.empty() ? "no imported [packing]" : "[bodies] are not supported") +
                        ")");
      if (scene.packing->imported ? scene.packing->imported->temperature.empty()
                                  : !scene.packing->deferred->temperature)
        top.fail_at(nullptr, key + ".temperature",
                    "\"particles\" needs a temperature column (CSV) or dataset (HDF5) in " + scene.packing->file +
                        " (deg C, -273.15 < T <= 0); it has none");
    }
  }
}
// ---- end of rheology ----

// ---- [materials.NAME.plasticity]: bonds that yield and re-form (docs/models/plasticity.md) ----
PlasticitySpec read_plasticity(Reader& material) {
  const toml::table& t = material.table("plasticity", false);
  Reader r(t, material.key_path("plasticity"), material.file());
  PlasticitySpec y;
  if (!r.has("yield_tensile") && !r.has("yield_shear"))
    r.fail_at(nullptr, "yield_tensile",
              "missing; expected yield_tensile and/or yield_shear (positive numbers, Pa: the bond yield strengths)");
  const double infinite = std::numeric_limits<double>::infinity();
  y.yield_tensile =
      r.number("yield_tensile", "a positive number (Pa, the bond tensile yield strength)", infinite, positive);
  y.yield_shear = r.number("yield_shear", "a positive number (Pa, the bond shear yield strength)", infinite, positive);
  y.yield_compressive = r.number("yield_compressive", "a positive number (Pa, the bond compressive yield strength)",
                                 y.yield_tensile, positive);
  r.finish();
  return y;
}

// A re-formed bond needs a beam law's stress-free rest state and the bond loads every step.
void check_plasticity(Reader& top, const Scene& scene) {
  for (const MaterialSpec& m : scene.materials) {
    if (!m.plasticity) continue;
    const std::string key = "materials." + m.name + ".plasticity";
    bool lennard_jones = scene.bonding.law.law == BondLawKind::lennard_jones;
    for (const BondTypeSpec& t : scene.bonding.types) lennard_jones |= t.law.law == BondLawKind::lennard_jones;
    if (lennard_jones)
      top.fail_at(nullptr, key,
                  "plasticity re-forms bonds at a new rest state of a beam law (shear_beam, euler_bernoulli or "
                  "timoshenko); a lennard_jones bond has none");
    if (scene.bonding.loads != BondLoads::stored)
      top.fail_at(nullptr, key,
                  "plasticity reads each bond's loads and energy from the bond pass, which bonding.loads = "
                  "\"streamed\" does not keep; use bonding.loads = \"stored\"");
  }
}
// ---- end of plasticity ----

// ---- [materials.NAME.freezing]: new bonds between near particles (docs/models/melting-freezing.md) ----
FreezingSpec read_freezing(Reader& material) {
  const toml::table& t = material.table("freezing", false);
  Reader r(t, material.key_path("freezing"), material.file());
  FreezingSpec f;
  f.rate = r.number("rate", "a positive number (1/s, the freezing rate of a pair within the freezing distance)", {},
                    positive);
  f.distance = r.number("distance", "a number in (0, 1] (the freezing distance over r_i + r_j)", 1.0,
                        [](double v) { return v > 0.0 && v <= 1.0; });
  f.seed = static_cast<std::uint64_t>(r.integer("seed", "a non-negative integer", 1, 0));
  r.finish();
  return f;
}

// New bonds come from the contact list's pairs, need a beam law's stress-free rest state, and join one body.
void check_freezing(Reader& top, const Scene& scene) {
  for (const MaterialSpec& m : scene.materials) {
    if (!m.freezing) continue;
    const std::string key = "materials." + m.name + ".freezing";
    bool lennard_jones = scene.bonding.law.law == BondLawKind::lennard_jones;
    for (const BondTypeSpec& t : scene.bonding.types) lennard_jones |= t.law.law == BondLawKind::lennard_jones;
    if (lennard_jones)
      top.fail_at(nullptr, key,
                  "a new bond is made stress-free at its geometry by a beam law (shear_beam, euler_bernoulli or "
                  "timoshenko); a lennard_jones bond has no rest state to set");
    if (!scene.contacts.enabled)
      top.fail_at(nullptr, key,
                  "freezing finds its pairs in the contact list; enable [contacts] (the pairs within the freezing "
                  "distance are the contacts within distance x (r_i + r_j))");
    if (scene.bonding.loads != BondLoads::stored)
      top.fail_at(nullptr, key, "freezing needs bonding.loads = \"stored\" (the streamed pass's window is fixed)");
    if (!scene.bodies.empty())
      top.fail_at(nullptr, key, "freezing is for a single body ([bodies] keep their bond ranges fixed)");
    if (scene.periodic.any())
      top.fail_at(nullptr, key, "freezing does not run on a periodic body (its bonds to images are fixed at set-up)");
  }
}
// ---- end of freezing ----

// A melted bond that waits to refreeze (rheology.refreeze_rate) is broken meanwhile: its ends must not meet as a
// contact pair while the bond may come back, and freezing at a distance would give the pair a second bond.
void check_refreezing(Reader& top, const Scene& scene) {
  for (const MaterialSpec& m : scene.materials) {
    if (!m.rheology || !m.rheology->refreeze_rate) continue;
    const std::string key = "materials." + m.name + ".rheology.refreeze_rate";
    // The melted bonds wait or freeze at once for the whole body, not per material.
    for (const MaterialSpec& other : scene.materials)
      if (other.rheology && !other.rheology->refreeze_rate)
        top.fail_at(nullptr, "materials." + other.name + ".rheology.refreeze_rate",
                    "missing; when one material's melted bonds refreeze at a rate (" + key +
                        "), every material with a rheology gives refreeze_rate");
    for (const MaterialSpec& other : scene.materials)
      if (other.freezing)
        top.fail_at(nullptr, key,
                    "not with [materials." + other.name +
                        ".freezing]: a melted bond refreezes itself, and freezing at a distance would give its pair "
                        "a second bond");
    if (scene.contacts.enabled)
      top.fail_at(nullptr, key,
                  "a melted bond that waits to refreeze is not a contact pair; refreeze_rate does not run with "
                  "[contacts] (leave refreeze_rate out: melted bonds then freeze at once)");
  }
}

void read_materials(Reader& top, Scene& scene) {
  const toml::table& mats = top.table("materials", true);
  if (mats.empty()) top.fail_at(top.find("materials"), "materials", "expected at least one [materials.NAME] table");
  Reader list(mats, "materials", scene.file);
  for (auto&& [name, node] : mats) {
    const toml::table& t = list.table(name.str(), true);
    Reader r(t, "materials." + std::string(name.str()), scene.file);
    MaterialSpec m;
    m.name = std::string(name.str());
    m.density = r.number("density", "a positive number (kg/m^3) from 1e-6 to 1e8", {}, density_in_range);
    m.young = r.number("young", "a positive number (Pa) from 1e-6 to 1e15", {}, young_in_range);
    m.poisson = r.number("poisson", "a number in (-1, 0.5)", {}, [](double v) { return v > -1.0 && v < 0.5; });
    m.damping = r.number("damping", "a non-negative number (1/s)", 0.0, non_negative);
    if (r.has("tensile_strength") != r.has("shear_strength"))
      r.fail_at(r.find(r.has("tensile_strength") ? "tensile_strength" : "shear_strength"),
                r.has("tensile_strength") ? "tensile_strength" : "shear_strength",
                "give both tensile_strength and shear_strength (Pa) for breakable bonds, or neither");
    if (r.has("tensile_strength")) {
      m.tensile_strength = r.number("tensile_strength", "a positive number (Pa)", {}, positive);
      m.shear_strength = r.number("shear_strength", "a positive number (Pa)", {}, positive);
    }
    m.strength_disorder = r.number("strength_disorder", "a number in [0, 1) (relative half-width)", 0.0,
                                   [](double v) { return v >= 0.0 && v < 1.0; });
    if (m.strength_disorder > 0.0 && !m.tensile_strength)
      r.fail_at(r.find("strength_disorder"), "strength_disorder", "needs tensile_strength and shear_strength");
    if (const toml::node* n = r.find("young_factor")) m.young_factor = read_distribution(r, "young_factor", *n, true);
    if (const toml::node* n = r.find("strength_factor")) {
      if (!m.tensile_strength) r.fail_at(n, "strength_factor", "needs tensile_strength and shear_strength");
      m.strength_factor = read_distribution(r, "strength_factor", *n, true);
    }
    if (r.has("rheology")) m.rheology = read_rheology(r);
    if (r.has("plasticity")) m.plasticity = read_plasticity(r);
    if (r.has("freezing")) m.freezing = read_freezing(r);
    r.finish();
    scene.materials.push_back(m);
  }
  list.finish();
}

int material_index(Reader& r, std::string_view key, const toml::node* node, const std::string& name,
                   const Scene& scene) {
  for (std::size_t m = 0; m < scene.materials.size(); ++m)
    if (scene.materials[m].name == name) return static_cast<int>(m);
  std::string names;
  for (const auto& m : scene.materials) names += (names.empty() ? "\"" : ", \"") + m.name + "\"";
  r.fail_at(node, key, "no material named " + quote_cut(name) + " (there are: " + names + ")");
}

// Mean of a distribution by the midpoint rule on its inverse CDF (for the length scale; exact for tables).
double distribution_mean(const DistributionSpec& d) {
  const int n = 4096;
  double sum = 0.0;
  for (int k = 0; k < n; ++k) sum += d.sample((k + 0.5) / n);
  return sum / n;
}

// A [packing] table (or a body's), read into `lattice` (its length scale, first material, thickness) and
// `packing`; imported positions are translated by `offset`.
void read_packing_table(Reader& r, const Scene& scene, LatticeSpec& lattice, std::optional<PackingSpec>& packing,
                        const Vec3& offset) {
  const int dim = scene.dimension;
  PackingSpec p;
  // Materials: one name, or a list with number fractions.
  if (r.has("material") && r.has("materials"))
    r.fail_at(r.find("materials"), "materials",
              "give material = \"NAME\" or materials = [...] with fractions, not both");
  if (const toml::node* list = r.find("materials")) {
    const toml::array* a = list->as_array();
    if (!a || a->empty())
      r.fail_at(list, "materials", "expected a non-empty array of material names, got " + type_name(*list));
    for (std::size_t k = 0; k < a->size(); ++k) {
      const toml::node& e = *a->get(k);
      if (!e.is_string())
        r.fail_at(&e, "materials",
                  "element " + std::to_string(k) + " is " + type_name(e) + "; expected a material name");
      p.materials.push_back(material_index(r, "materials", &e, std::string(*e.value<std::string_view>()), scene));
    }
    if (const toml::node* f = r.find("fractions")) {
      const toml::array* fa = f->as_array();
      if (!fa || fa->size() != a->size())
        r.fail_at(f, "fractions",
                  "expected an array of " + std::to_string(a->size()) + " number fractions (one per material)");
      double total = 0.0;
      for (std::size_t k = 0; k < fa->size(); ++k) {
        const toml::node& e = *fa->get(k);
        const std::optional<double> x = real_of(e);
        if (!x || !(*x >= 0.0) || !std::isfinite(*x))
          r.fail_at(&e, "fractions",
                    "element " + std::to_string(k) + " is " + type_name(e) + "; expected a non-negative number");
        p.material_fractions.push_back(*x);
        total += p.material_fractions.back();
      }
      if (std::fabs(total - 1.0) > 1e-6)
        r.fail_at(f, "fractions", "the fractions must sum to 1, they sum to " + std::to_string(total));
    } else if (a->size() == 1) {
      p.material_fractions = {1.0};
    } else {
      r.fail_at(nullptr, "fractions",
                "missing; expected the number fraction of each of the " + std::to_string(a->size()) + " materials");
    }
  } else {
    const std::optional<std::string> only =
        scene.materials.size() == 1 ? std::optional<std::string>(scene.materials[0].name) : std::nullopt;
    const std::string name = r.string("material", "the name of a [materials.NAME] table", only);
    p.materials = {material_index(r, "material", r.find("material"), name, scene)};
    p.material_fractions = {1.0};
  }
  p.file = r.string("file", "a path to a .csv or .h5 particle file", std::string());
  double mean_radius = 0.0;
  namespace fs = std::filesystem;
  const fs::path scene_dir = fs::path(scene.file).parent_path();
  auto resolve = [&](const std::string& f) {
    const fs::path path(f);
    return path.is_absolute() || scene_dir.empty() ? path.string() : (scene_dir / path).string();
  };
  std::vector<std::string> names;
  for (int m : p.materials) names.push_back(scene.materials[m].name);
  const std::string where = scene.file + ": key '" + r.key_path("file") + "'";
  if (!p.file.empty()) {
    for (const char* key :
         {"mode", "packing_fraction", "radius", "seed", "overlap_tolerance", "tile_particles", "generator"})
      if (r.has(key)) r.fail_at(r.find(key), key, "applies to generated packings, not to one read from 'file'");
    p.bonds_file = r.string("bonds", "a path to a .csv file of bonds (columns i,j)", std::string());
    // A distributed run's particle file: checked and summarised here, each rank reads its block at set-up. Bonds
    // from a file, or the largest cluster (which needs the whole bond graph), keep the whole read.
    if (g_defer_particle_files && &packing == &scene.packing && p.bonds_file.empty() &&
        !r.has("keep_largest_cluster")) {
      const ParticleFileScan scan = scan_particle_file(resolve(p.file), dim, names, where, offset);
      if (!scan.bonds) {
        auto file = std::make_shared<PackingSpec::DeferredFile>();
        file->path = resolve(p.file);
        file->where = where;
        file->material_names = names;
        file->offset = offset;
        file->rows = scan.rows;
        file->temperature = scan.temperature;
        // The shape an imported set gets without [geometry] (bounding_box_of), from the scan.
        file->box_min = scan.lo;
        file->box_max = scan.hi;
        for (int k = 0; k < dim; ++k) {
          file->box_min[k] = scan.lo[k] - scan.radius_max;
          file->box_max[k] = scan.hi[k] + scan.radius_max;
        }
        p.deferred = file;
        mean_radius = scan.radius_sum / static_cast<double>(scan.rows);
      }
    }
  }
  if (!p.file.empty() && !p.deferred) {
    auto set = std::make_shared<ParticleSet>(read_particle_file(resolve(p.file), dim, names, where));
    if (!p.bonds_file.empty()) {
      if (!set->bonds.empty())
        r.fail_at(r.find("bonds"), "bonds", "the particle file already holds bonds; give them in one place");
      set->bonds =
          read_bond_file(resolve(p.bonds_file), set->size(), scene.file + ": key '" + r.key_path("bonds") + "'");
    }
    for (Vec3& x : set->position) x = x + offset;
    double sum = 0.0;
    for (double x : set->radius) sum += x;
    mean_radius = sum / static_cast<double>(set->size());
    p.imported = set;
  }
  if (p.file.empty()) {
    if (r.has("bonds")) r.fail_at(r.find("bonds"), "bonds", "applies to packings read from 'file'");
    const std::string mode = r.string("mode", "\"dense\" or \"loose\"", std::string("dense"));
    if (mode == "loose") p.mode = PackingSpec::Mode::loose;
    else if (mode != "dense")
      r.fail_at(r.find("mode"), "mode", "expected \"dense\" or \"loose\", got " + quote_cut(mode));
    if (p.mode == PackingSpec::Mode::loose)
      p.packing_fraction = r.number("packing_fraction",
                                    std::string("a number in (0.2, 0.8) for a loose packing (the ") +
                                        (dim == 2 ? "area" : "volume") + " fraction of the solid)",
                                    {}, [](double v) { return v > 0.2 && v < 0.8; });
    else if (r.has("packing_fraction"))
      r.fail_at(r.find("packing_fraction"), "packing_fraction",
                "applies to mode = \"loose\"; a dense packing jams at its own fraction");
    p.radius =
        read_distribution(r, "radius", r.require("radius", "a positive number (m) or a distribution table"), false);
    const double smallest = p.radius.sample(0.0), largest = p.radius.sample(1.0 - 1e-12);
    if (largest > 20.0 * smallest)
      r.fail_at(r.find("radius"), "radius",
                "the radii span a ratio of " + std::to_string(largest / smallest) +
                    "; at most 20 is supported (give min and max to truncate the distribution)");
    if (!size_in_range(smallest) || !size_in_range(largest)) {
      std::ostringstream o;
      o << "the radii span " << smallest << " to " << largest << " m; expected radii from 1e-9 to 1e6 m";
      r.fail_at(r.find("radius"), "radius", o.str());
    }
    p.seed = static_cast<std::uint64_t>(r.integer("seed", "a non-negative integer", 1, 0));
    p.overlap_tolerance = r.number("overlap_tolerance", "a number in (0, 0.05] (largest overlap / (r_i + r_j))", 0.005,
                                   [](double v) { return v > 0.0 && v <= 0.05; });
    p.tile_particles = static_cast<std::size_t>(r.integer("tile_particles", "an integer >= 500", 20000, 500));
    const std::string generator = r.string("generator", "\"jammed\" or \"grown\"", std::string("jammed"));
    if (generator == "grown") {
      p.generator = PackingSpec::Generator::grown;
      if (r.has("tile_particles"))
        r.fail_at(r.find("tile_particles"), "tile_particles",
                  "applies to generator = \"jammed\"; \"grown\" never tiles");
    } else if (generator != "jammed") {
      r.fail_at(r.find("generator"), "generator", "expected \"jammed\" or \"grown\", got " + quote_cut(generator));
    }
    mean_radius = distribution_mean(p.radius);
  }
  // Imported sets are kept as they are (their rows are the user's numbering) unless asked.
  p.keep_largest_cluster = r.boolean("keep_largest_cluster", p.file.empty());
  const std::string calibration = r.string("calibration", "\"affine\" or \"measured\"", std::string("affine"));
  if (calibration == "measured") {
    if (!p.file.empty())
      r.fail_at(r.find("calibration"), "calibration",
                "\"measured\" tests a generated sample of the packing; a set read from 'file' uses \"affine\"");
    p.calibration = PackingSpec::Calibration::measured;
  } else if (calibration != "affine") {
    r.fail_at(r.find("calibration"), "calibration",
              "expected \"affine\" or \"measured\", got " + quote_cut(calibration));
  }
  lattice.spacing = 2.0 * mean_radius;
  lattice.material = p.materials[0];
  if (dim == 2) lattice.thickness = r.number("thickness", "a positive number (m)", lattice.spacing, positive);
  lattice.follows_base = r.boolean("follows_base", false);
  if (lattice.follows_base && &lattice != &scene.lattice)
    r.fail_at(r.find("follows_base"), "follows_base", "is for the scene's [lattice] over a raster geometry");
  r.finish();
  packing = std::move(p);
}

void read_packing(Reader& top, Scene& scene) {
  Reader r(top.table("packing", true), "packing", scene.file);
  read_packing_table(r, scene, scene.lattice, scene.packing, Vec3{});
}

// A [lattice] table (or a body's) into `lattice`.
void read_lattice_table(Reader& r, const Scene& scene, LatticeSpec& lattice) {
  const int dim = scene.dimension;
  const std::string type =
      r.string("type", dim == 2 ? "\"triangular\" (or \"hexagonal\")" : "\"fcc\" or \"simple_cubic\"", {});
  if (dim == 2 && (type == "triangular" || type == "hexagonal")) lattice.type = LatticeType::triangular;
  else if (dim == 3 && type == "fcc") lattice.type = LatticeType::fcc;
  else if (dim == 3 && (type == "simple_cubic" || type == "sc")) lattice.type = LatticeType::simple_cubic;
  else
    r.fail_at(r.find("type"), "type",
              std::string("expected ") +
                  (dim == 2 ? "\"triangular\" or \"hexagonal\" in 2D" : "\"fcc\" or \"simple_cubic\" in 3D") +
                  ", got " + quote_cut(type));
  lattice.spacing = r.number("spacing", "a positive number (m) from 1e-9 to 1e6", {}, size_in_range);
  const std::optional<std::string> only =
      scene.materials.size() == 1 ? std::optional<std::string>(scene.materials[0].name) : std::nullopt;
  const std::string mat = r.string("material", "the name of a [materials.NAME] table", only);
  lattice.material = -1;
  for (std::size_t m = 0; m < scene.materials.size(); ++m)
    if (scene.materials[m].name == mat) lattice.material = static_cast<int>(m);
  if (lattice.material < 0)
    r.fail_at(r.find("material"), "material", [&] {
      std::string names;
      for (const auto& m : scene.materials) names += (names.empty() ? "\"" : ", \"") + m.name + "\"";
      return "no material named \"" + mat + "\" (there are: " + names + ")";
    }());
  if (dim == 2) lattice.thickness = r.number("thickness", "a positive number (m)", lattice.spacing, positive);
  lattice.follows_base = r.boolean("follows_base", false);
  if (lattice.follows_base && &lattice != &scene.lattice)
    r.fail_at(r.find("follows_base"), "follows_base", "is for the scene's [lattice] over a raster geometry");
  r.finish();
}

void read_lattice(Reader& top, Scene& scene) {
  Reader r(top.table("lattice", true), "lattice", scene.file);
  read_lattice_table(r, scene, scene.lattice);
}

// An imported particle set needs no shape: its bounding box, grown by the largest radius.
ShapeSpec bounding_box_of(const ParticleSet& set, int dim) {
  ShapeSpec box;
  box.kind = ShapeSpec::Kind::box;
  double r_max = 0.0;
  for (double r : set.radius) r_max = std::max(r_max, r);
  box.min = box.max = set.position[0];
  for (const Vec3& x : set.position)
    for (int k = 0; k < dim; ++k) {
      box.min[k] = std::min(box.min[k], x[k] - r_max);
      box.max[k] = std::max(box.max[k], x[k] + r_max);
    }
  return box;
}

// The keys `shape` (required) and `subtract` of a [geometry] table or a body's table.
void read_shape_keys(Reader& r, int dim, ShapeSpec& shape, std::vector<ShapeSpec>& subtract, bool with_shape = true) {
  if (with_shape) shape = read_shape(r, "shape", r.require("shape", "a shape table"), dim, r.key_path("shape"));
  if (const toml::node* sub = r.find("subtract")) {
    const toml::array* a = sub->as_array();
    if (!a) r.fail_at(sub, "subtract", "expected an array of shape tables, got " + type_name(*sub));
    for (std::size_t k = 0; k < a->size(); ++k)
      subtract.push_back(
          read_shape(r, "subtract." + std::to_string(k), *a->get(k), dim, r.key_path("subtract." + std::to_string(k))));
  }
}

// ---- Raster geometry: [geometry] raster = { ... } (2D and 3D) or profile = "file.csv" (2D) ----------------------
// docs/models/raster-geometry.md.

// "file:line: key 'path.key'" for messages raised outside a Reader (the raster reader's).
std::string key_location(const Reader& r, const toml::node* node, std::string_view key) {
  std::string where = r.file();
  if (node && node->source().begin.line > 0) where += ":" + std::to_string(node->source().begin.line);
  return where + ": key '" + r.key_path(key) + "'";
}

// An array of `count` numbers, or of pairs of numbers (count = 0: any number of pairs, at least two).
std::vector<double> read_numbers(Reader& r, std::string_view key, std::size_t count, const std::string& expected) {
  const toml::node* n = r.find(key);
  const toml::array* a = n ? n->as_array() : nullptr;
  if (!a || (count > 0 && a->size() != count) || (count == 0 && a->size() < 2))
    r.fail_at(n, key, n ? "expected " + expected + ", got " + type_name(*n) : "missing; expected " + expected);
  std::vector<double> v;
  for (std::size_t k = 0; k < a->size(); ++k) {
    const toml::node& e = *a->get(k);
    if (count == 0) {
      const toml::array* pair = e.as_array();
      if (!pair || pair->size() != 2 || !real_of(*pair->get(0)) || !real_of(*pair->get(1)))
        r.fail_at(&e, key, "expected " + expected + "; element " + std::to_string(k) + " is " + type_name(e));
      v.push_back(*real_of(*pair->get(0)));
      v.push_back(*real_of(*pair->get(1)));
    } else {
      if (!real_of(e))
        r.fail_at(&e, key, "expected " + expected + "; element " + std::to_string(k) + " is " + type_name(e));
      v.push_back(*real_of(e));
    }
  }
  for (double x : v)
    if (!std::isfinite(x)) r.fail_at(n, key, "expected " + expected + "; an element is not finite");
  return v;
}

// A flow-line profile: CSV with a header naming x, surface and bed and/or thickness (m); '#' starts a comment.
void read_profile_csv(const std::string& path, const std::string& where, RasterColumns& c) {
  std::ifstream in(path);
  if (!in || std::filesystem::is_directory(path))
    throw InputError(where + ": cannot open the profile file '" + path + "'");
  std::string line;
  int line_number = 0;
  std::vector<std::string> names;
  int col_x = -1, col_s = -1, col_b = -1, col_h = -1;
  auto fail = [&](const std::string& what) {
    throw InputError(where + ": " + path + ":" + std::to_string(line_number) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++line_number;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) {
      const auto b = cell.find_first_not_of(" \t\r"), e = cell.find_last_not_of(" \t\r");
      cells.push_back(b == std::string::npos ? std::string() : cell.substr(b, e - b + 1));
    }
    if (names.empty()) {
      names = cells;
      for (std::size_t k = 0; k < names.size(); ++k) {
        int* col = names[k] == "x"           ? &col_x
                   : names[k] == "surface"   ? &col_s
                   : names[k] == "bed"       ? &col_b
                   : names[k] == "thickness" ? &col_h
                                             : nullptr;
        if (!col)
          fail("unknown column " + quote_cut(names[k]) +
               "; expected a header naming the columns x, surface, and bed and/or thickness (m), e.g. x,surface,bed");
        if (*col >= 0) fail("column " + quote_cut(names[k]) + " is named twice");
        *col = static_cast<int>(k);
      }
      if (col_x < 0 || col_s < 0 || (col_b < 0 && col_h < 0))
        fail("expected a header naming the columns x, surface, and bed and/or thickness (m), e.g. x,surface,bed");
      continue;
    }
    if (cells.size() != names.size())
      fail(std::to_string(cells.size()) + " values; the header names " + std::to_string(names.size()) + " columns");
    std::vector<double> v(cells.size());
    for (std::size_t k = 0; k < cells.size(); ++k) {
      const char* end = cells[k].data() + cells[k].size();
      const auto [ptr, err] = std::from_chars(cells[k].data(), end, v[k]);
      if (err != std::errc() || ptr != end || !std::isfinite(v[k]))
        fail("column " + names[k] + ": expected a number (m), got " + quote_cut(cells[k]));
    }
    if (!c.profile_x.empty() && !(v[col_x] > c.profile_x.back())) fail("x must increase from row to row");
    double base = col_h >= 0 ? v[col_s] - v[col_h] : v[col_b];
    if (col_h >= 0 && col_b >= 0) base = std::max(base, v[col_b]);
    c.profile_x.push_back(v[col_x]);
    c.profile_top.push_back(v[col_s]);
    c.profile_base.push_back(base);
    if (col_b >= 0) c.profile_bed.push_back(v[col_b]);
  }
  if (c.profile_x.size() < 2) fail("expected a header and at least two rows");
  bool any_ice = false;
  for (std::size_t k = 0; k < c.profile_x.size(); ++k) any_ice = any_ice || c.profile_top[k] > c.profile_base[k];
  if (!any_ice) throw InputError(where + ": " + path + ": the base is at or above the surface in every row: no ice");
}

// [geometry.fields]: NAME = "file" or NAME = { file = "...", band = N }: map fields sampled per particle
// (docs/models/raster-geometry.md), on the surface's grid unless resampling is allowed.
void read_map_fields(Reader& g, const Scene& scene, const RasterRequest& geometry_request, bool same_grid,
                     RasterColumns& c) {
  const toml::table& table = g.table("fields", false);
  Reader list(table, g.key_path("fields"), scene.file);
  for (auto&& [name, node] : table) {
    const std::string key(name.str());
    RasterRequest request = geometry_request;
    std::string file;
    const toml::node* at = list.find(key);
    if (node.is_string()) {
      file = list.string(key, "a raster file name or { file = \"...\", band = N }", {});
    } else if (node.is_table()) {
      Reader r(*node.as_table(), list.key_path(key), scene.file);
      file = r.string("file", "a raster file name (GeoTIFF, NetCDF, ...)", {});
      request.band = static_cast<int>(r.integer("band", "a band number >= 1", geometry_request.band, 1));
      r.finish();
    } else {
      list.fail_at(at, key, "expected a raster file name or { file = \"...\", band = N }, got " + type_name(node));
    }
    RasterField field = read_raster(resolve_scene_path(scene.file, file), request, key_location(list, at, key));
    if (same_grid && !field.grid.same_nodes(c.surface.grid))
      list.fail_at(at, key,
                   "'" + field.source + "' and the surface '" + c.surface.source +
                       "' lie on different grids; regrid them alike (gdalwarp) or give geometry.raster.resample = "
                       "\"bilinear\"");
    c.fields.emplace_back(key, std::move(field));
  }
  list.finish();
}

ShapeSpec read_raster_geometry(Reader& g, const Scene& scene) {
  const int dim = scene.dimension;
  if (g.has("shape"))
    g.fail_at(g.find("shape"), "shape", "give either a shape or a raster geometry (raster / profile), not both");
  auto c = std::make_shared<RasterColumns>();
  c->dimension = dim;
  ShapeSpec shape;
  shape.kind = ShapeSpec::Kind::raster;
  if (g.has("profile")) {
    if (g.has("raster")) g.fail_at(g.find("raster"), "raster", "give either raster or profile, not both");
    if (dim == 3)
      g.fail_at(g.find("profile"), "profile", "a profile is a 2D flow-line section; in 3D give raster = { ... }");
    const std::string file = g.string("profile", "a CSV file with columns x, surface, bed (m)", {});
    read_profile_csv(resolve_scene_path(scene.file, file), key_location(g, g.find("profile"), "profile"), *c);
    if (g.has("fields"))
      g.fail_at(g.find("fields"), "fields",
                "map fields need a map: a raster geometry (3D, or a 2D line), not a profile");
    c->finish();
    shape.columns = c;
    return shape;
  }
  const toml::node& node = g.require("raster", "a table { surface = \"...\", bed = \"...\", ... }");
  if (!node.is_table())
    g.fail_at(&node, "raster", "expected a table { surface = \"...\", bed = \"...\", ... }, got " + type_name(node));
  Reader r(*node.as_table(), "geometry.raster", scene.file);
  RasterRequest request;
  request.band = static_cast<int>(r.integer("band", "a band number >= 1", 1, 1));
  if (request.band > 1'000'000)
    r.fail_at(r.find("band"), "band", "expected a band number, got " + std::to_string(request.band));
  const std::string resample = r.string("resample", "\"none\" or \"bilinear\"", std::string("none"));
  if (resample != "none" && resample != "bilinear")
    r.fail_at(r.find("resample"), "resample", "expected \"none\" or \"bilinear\", got " + quote_cut(resample));
  std::array<double, 4> window{};
  if (dim == 3) {
    if (r.has("line")) r.fail_at(r.find("line"), "line", "a 2D flow line; a 3D geometry takes a window");
    if (r.has("window")) {
      const std::vector<double> w = read_numbers(r, "window", 4, "[x_min, y_min, x_max, y_max] (m)");
      if (!(w[2] > w[0] && w[3] > w[1]))
        r.fail_at(r.find("window"), "window", "expected x_max > x_min and y_max > y_min");
      std::copy(w.begin(), w.end(), window.begin());
      request.window = window;
    }
  } else {
    if (r.has("window"))
      r.fail_at(r.find("window"), "window", "a 3D window; a 2D section follows line = [[x, y], ...]");
    const std::vector<double> v =
        read_numbers(r, "line", 0, "an array of at least two [x, y] map points (m): the flow line");
    double along = 0.0;
    window = {v[0], v[1], v[0], v[1]};
    for (std::size_t k = 0; k < v.size(); k += 2) {
      if (k > 0) {
        const double step = std::hypot(v[k] - v[k - 2], v[k + 1] - v[k - 1]);
        if (!(step > 0.0))
          r.fail_at(r.find("line"), "line",
                    "points " + std::to_string(k / 2 - 1) + " and " + std::to_string(k / 2) + " coincide");
        along += step;
      }
      c->line.push_back({v[k], v[k + 1]});
      c->line_distance.push_back(along);
      window = {std::min(window[0], v[k]), std::min(window[1], v[k + 1]), std::max(window[2], v[k]),
                std::max(window[3], v[k + 1])};
    }
  }
  if (dim == 2) {
    request.window = window;
    request.window_name = "the line's bounding box";
  }
  auto read = [&](std::string_view key) -> std::optional<RasterField> {
    if (!r.has(key)) return std::nullopt;
    const std::string file = r.string(key, "a raster file name (GeoTIFF, NetCDF, ...)", {});
    return read_raster(resolve_scene_path(scene.file, file), request, key_location(r, r.find(key), key));
  };
  if (!r.has("surface")) r.fail_at(nullptr, "surface", "missing; expected a raster file of the surface elevation (m)");
  if (!r.has("bed") && !r.has("thickness"))
    r.fail_at(nullptr, "bed", "missing; expected a raster of the bed elevation (m) or a thickness raster (m)");
  c->surface = *read("surface");
  if (!request.window) {
    // No window: the surface raster's nodes; the other rasters must cover them.
    const RasterGrid& s = c->surface.grid;
    window = {s.x_min(), s.y_min(), s.x_max(), s.y_max()};
    request.window = window;
    request.window_name = "the surface raster's extent (no window given)";
  }
  c->window = window;
  c->bed = read("bed");
  c->thickness = read("thickness");
  r.finish();
  for (const char* key : {"bed", "thickness"}) {
    const std::optional<RasterField>& f = std::string_view(key) == "bed" ? c->bed : c->thickness;
    if (f && resample == "none" && !f->grid.same_nodes(c->surface.grid))
      r.fail_at(r.find(key), key,
                "'" + f->source + "' and the surface '" + c->surface.source +
                    "' lie on different grids (origin, pixel size or size differ); numfrac does not resample "
                    "unless told: regrid them alike (gdalwarp) or give resample = \"bilinear\" (each raster "
                    "interpolated on its own grid)");
  }
  read_map_fields(g, scene, request, resample == "none", *c);
  c->finish();
  // Somewhere there must be ice, and the fields must cover it: probe the surface's nodes and cell centres (2D:
  // points along the line, a quarter pixel apart).
  bool data = false, ice = false;
  std::vector<std::optional<Vec3>> field_gap(c->fields.size());
  auto probe = [&](const Vec3& model) {
    const std::array<double, 2> m = *c->map_point(model);
    const bool has = c->surface.at(m[0], m[1]) && (!c->bed || c->bed->at(m[0], m[1])) &&
                     (!c->thickness || c->thickness->at(m[0], m[1]));
    data = data || has;
    if (!(has && c->column(model[0], model[1]))) return;
    ice = true;
    for (std::size_t f = 0; f < c->fields.size(); ++f)
      if (!field_gap[f] && !c->field_at(f, model)) field_gap[f] = Vec3{{m[0], m[1], 0.0}};
  };
  const RasterGrid& grid = c->surface.grid;
  if (dim == 3) {
    for (std::int64_t j = 0; j + 1 < 2 * grid.ny; ++j)
      for (std::int64_t i = 0; i + 1 < 2 * grid.nx; ++i) {
        const double x = grid.x0 + 0.5 * static_cast<double>(i) * grid.dx,
                     y = grid.y0 + 0.5 * static_cast<double>(j) * grid.dy;
        if (x >= window[0] && x <= window[2] && y >= window[1] && y <= window[3]) probe(Vec3{{x, y, 0.0}});
      }
  } else {
    const double step = 0.25 * std::min(std::abs(grid.dx), std::abs(grid.dy));
    const double length = c->line_distance.back();
    const auto n = static_cast<std::int64_t>(std::ceil(length / step));
    for (std::int64_t k = 0; k <= n; ++k) probe(Vec3{{std::min(length, static_cast<double>(k) * step), 0.0, 0.0}});
  }
  const std::string where = dim == 3 ? "window" : "line";
  if (!data)
    r.fail_at(r.find(where), where,
              "no point of the " + where + " has data in every raster (surface '" + c->surface.source +
                  "'): every node there is no-data");
  if (!ice)
    r.fail_at(r.find(where), where,
              std::string("the ") + (c->thickness ? "base (surface - thickness, or the bed)" : "bed") +
                  " is at or above the surface everywhere in the " + where + ": no ice (surface '" + c->surface.source +
                  "')");
  for (std::size_t f = 0; f < c->fields.size(); ++f)
    if (field_gap[f]) {
      std::ostringstream msg;
      msg.precision(10);
      msg << key_location(g, nullptr, "fields." + c->fields[f].first) << ": raster '" << c->fields[f].second.source
          << "' has no data at the map point (" << (*field_gap[f])[0] << ", " << (*field_gap[f])[1]
          << ") m, which holds ice: a field must cover all the ice";
      throw InputError(msg.str());
    }
  shape.columns = c;
  return shape;
}

// [geometry] periodic, shear_rate, shear_until (docs/models/periodic.md).
void read_periodic(Reader& r, Scene& scene) {
  const int dim = scene.dimension;
  const toml::node* list = r.find("periodic");
  if (list) {
    const std::string expected =
        dim == 2 ? "an array of axis names from \"x\", \"y\"" : "an array of axis names from \"x\", \"y\", \"z\"";
    const toml::array* a = list->as_array();
    if (!a) r.fail_at(list, "periodic", "expected " + expected + ", got " + type_name(*list));
    for (std::size_t k = 0; k < a->size(); ++k) {
      const toml::node& e = *a->get(k);
      const std::string name = e.is_string() ? std::string(*e.value<std::string_view>()) : std::string();
      const int axis = name == "x" ? 0 : name == "y" ? 1 : name == "z" ? 2 : -1;
      if (axis < 0 || axis >= dim)
        r.fail_at(&e, "periodic",
                  "expected " + expected + "; element " + std::to_string(k) + " is " +
                      (e.is_string() ? "\"" + name + "\"" : type_name(e)));
      if (scene.periodic.axes[axis]) r.fail_at(&e, "periodic", "axis \"" + name + "\" is listed twice");
      scene.periodic.axes[axis] = true;
    }
    if (scene.periodic.any() && scene.shape.kind != ShapeSpec::Kind::box)
      r.fail_at(r.find("shape"), "shape", "periodic boundaries need a box shape (its faces are the cell's)");
    for (int k = 0; k < dim; ++k) {
      if (!scene.periodic.axes[k]) continue;
      const std::string problem = periodic_length_problem(scene, k);
      if (!problem.empty()) r.fail_at(r.find("shape"), "shape", problem);
    }
  }
  if (r.has("shear_rate")) {
    scene.periodic.shear_rate = r.number("shear_rate", "a number (1/s)", 0.0, nullptr);
    if (!scene.periodic.axes[0] || !scene.periodic.axes[1])
      r.fail_at(r.find("shear_rate"), "shear_rate",
                "a shearing cell needs periodic = [\"x\", \"y\", ...] (x along the flow, y across it)");
  }
  if (r.has("shear_until")) {
    if (!r.has("shear_rate")) r.fail_at(r.find("shear_until"), "shear_until", "given without shear_rate");
    scene.periodic.shear_until = r.number("shear_until", "a number >= 0 (s)", 0.0, non_negative);
  }
}

void read_geometry(Reader& top, Scene& scene) {
  const int dim = scene.dimension;
  if (!top.has("geometry") && scene.packing && scene.packing->imported) {
    scene.shape = bounding_box_of(*scene.packing->imported, dim);
    return;
  }
  if (!top.has("geometry") && scene.packing && scene.packing->deferred) {
    scene.shape = ShapeSpec{};
    scene.shape.kind = ShapeSpec::Kind::box;
    scene.shape.min = scene.packing->deferred->box_min;
    scene.shape.max = scene.packing->deferred->box_max;
    return;
  }
  Reader r(top.table("geometry", true), "geometry", scene.file);
  if (r.has("raster") || r.has("profile")) scene.shape = read_raster_geometry(r, scene);
  read_shape_keys(r, dim, scene.shape, scene.subtract, scene.shape.kind != ShapeSpec::Kind::raster);
  read_periodic(r, scene);
  r.finish();
}

ShapeSpec translated(ShapeSpec s, const Vec3& offset) {
  s.min = s.min + offset;
  s.max = s.max + offset;
  s.center = s.center + offset;
  s.axis_from = s.axis_from + offset;
  s.axis_to = s.axis_to + offset;
  return s;
}

// [bodies.NAME]: several bodies, each with its own lattice or packing, shape, offset and initial motion.
void read_bodies(Reader& top, Scene& scene) {
  const int dim = scene.dimension;
  const toml::table& bodies = top.table("bodies", true);
  if (bodies.empty()) top.fail_at(top.find("bodies"), "bodies", "expected at least one [bodies.NAME] table");
  Reader list(bodies, "bodies", scene.file);
  for (auto&& [name, node] : bodies) {
    const std::string path = "bodies." + std::string(name.str());
    Reader r(list.table(name.str(), true), path, scene.file);
    BodySpec b;
    b.name = std::string(name.str());
    b.offset = r.vector("offset", dim, "m", Vec3{});
    if (r.has("packing") == r.has("lattice"))
      r.fail_at(nullptr, r.has("packing") ? "packing" : "lattice",
                r.has("packing") ? "give lattice or packing, not both"
                                 : "missing; expected a lattice table (a regular lattice) or a packing table (a "
                                   "random packing or a particle file)");
    if (r.has("packing")) {
      Reader t(r.table("packing", true), path + ".packing", scene.file);
      read_packing_table(t, scene, b.lattice, b.packing, b.offset);
    } else {
      Reader t(r.table("lattice", true), path + ".lattice", scene.file);
      read_lattice_table(t, scene, b.lattice);
    }
    if (!r.has("shape") && b.packing && b.packing->imported) {
      if (r.has("subtract")) r.fail_at(r.find("subtract"), "subtract", "needs a shape to subtract from");
      b.shape = bounding_box_of(*b.packing->imported, dim);  // the positions are translated already
    } else {
      read_shape_keys(r, dim, b.shape, b.subtract);
      b.shape = translated(b.shape, b.offset);
      for (ShapeSpec& s : b.subtract) s = translated(s, b.offset);
    }
    b.velocity = r.vector("velocity", dim, "m/s", Vec3{});
    if (dim == 2) b.angular_velocity[2] = r.number("angular_velocity", "a number (rad/s, about z)", 0.0, nullptr);
    else b.angular_velocity = r.vector("angular_velocity", dim, "rad/s", Vec3{});
    if (r.has("rotation_center")) b.center = r.vector("rotation_center", dim, "m", {});
    if (dim == 2 && !scene.bodies.empty() && b.lattice.thickness != scene.bodies[0].lattice.thickness)
      r.fail_at(r.find(b.packing ? "packing" : "lattice"), b.packing ? "packing.thickness" : "lattice.thickness",
                "every 2D body must have the same thickness (the energies are those of one plate); body '" +
                    scene.bodies[0].name + "' has " + std::to_string(scene.bodies[0].lattice.thickness) + " m");
    r.finish();
    scene.bodies.push_back(std::move(b));
  }
  list.finish();
  scene.lattice = scene.bodies[0].lattice;
  scene.shape = scene.bodies[0].shape;
}

// The bodies' bond cutoff: bonding.cutoff when given, else each body's default (lattice 1.1, packing 1.02).
void settle_body_cutoffs(const toml::table& root, Scene& scene) {
  const toml::table* bonding = root.get_as<toml::table>("bonding");
  const bool given = bonding && bonding->contains("cutoff");
  for (BodySpec& b : scene.bodies) b.cutoff = given ? scene.bonding.cutoff : (b.packing ? 1.02 : 1.1);
}

// groups.NAME.body (several-body scenes): read and removed before read_groups sees the group, so that the
// group's own reader stays as it is. Returns the body index per group name.
std::map<std::string, int> take_group_bodies(toml::table& root, const Scene& scene) {
  std::map<std::string, int> body_of;
  toml::table* groups = root.get_as<toml::table>("groups");
  if (!groups) return body_of;
  for (auto&& [name, node] : *groups) {
    toml::table* t = node.as_table();
    if (!t || !t->contains("body")) continue;
    Reader r(*t, "groups." + std::string(name.str()), scene.file);
    if (scene.bodies.empty())
      r.fail_at(r.find("body"), "body", "applies to scenes with [bodies.NAME] tables; this scene has one body");
    const std::string body = r.string("body", "the name of a [bodies.NAME] table", {});
    int index = -1;
    std::string names;
    for (std::size_t k = 0; k < scene.bodies.size(); ++k) {
      if (scene.bodies[k].name == body) index = static_cast<int>(k);
      names += (names.empty() ? "\"" : ", \"") + scene.bodies[k].name + "\"";
    }
    if (index < 0) r.fail_at(r.find("body"), "body", "no body named \"" + body + "\" (there are: " + names + ")");
    body_of[std::string(name.str())] = index;
    t->erase("body");
  }
  return body_of;
}

// law, section, section_size, beam_poisson; `base` supplies the defaults.
BondLawSpec read_bond_law(Reader& r, const BondLawSpec& base) {
  BondLawSpec spec = base;
  const std::string law = r.string("law", "\"shear_beam\", \"euler_bernoulli\", \"timoshenko\" or \"lennard_jones\"",
                                   std::string(law_name(base.law)));
  if (law == "shear_beam") spec.law = BondLawKind::shear_beam;
  else if (law == "euler_bernoulli") spec.law = BondLawKind::euler_bernoulli;
  else if (law == "timoshenko") spec.law = BondLawKind::timoshenko;
  else if (law == "lennard_jones") spec.law = BondLawKind::lennard_jones;
  else
    r.fail_at(
        r.find("law"), "law",
        "expected \"shear_beam\", \"euler_bernoulli\", \"timoshenko\" or \"lennard_jones\", got " + quote_cut(law));
  const std::string section = r.string("section", "\"circular\" or \"square\"",
                                       std::string(base.section == SectionShape::circular ? "circular" : "square"));
  if (section == "circular") spec.section = SectionShape::circular;
  else if (section == "square") spec.section = SectionShape::square;
  else r.fail_at(r.find("section"), "section", "expected \"circular\" or \"square\", got " + quote_cut(section));
  if (r.has("section_size"))
    spec.section_size =
        r.number("section_size", "a positive number (circular: radius / particle radius; square: width / spacing)", {},
                 positive);
  spec.beam_poisson = r.number("beam_poisson", "a number in (-1, 0.5)", base.beam_poisson,
                               [](double v) { return v > -1.0 && v < 0.5; });
  const bool beam = spec.law == BondLawKind::euler_bernoulli || spec.law == BondLawKind::timoshenko;
  for (const char* key : {"section", "section_size"})
    if (!beam && r.has(key))
      r.fail_at(
          r.find(key), key,
          std::string("applies to euler_bernoulli and timoshenko beams only; law is \"") + law_name(spec.law) + "\"");
  return spec;
}

void read_bonding(Reader& top, Scene& scene) {
  Reader r(top.table("bonding", false), "bonding", scene.file);
  scene.bonding.cutoff = scene.packing ? r.number("cutoff", "a number in (1, 1.4) (times r_i + r_j)", 1.02,
                                                  [](double v) { return v > 1.0 && v < 1.4; })
                                       : r.number("cutoff", "a number in (1, 1.4) (times lattice.spacing)", 1.1,
                                                  [](double v) { return v > 1.0 && v < 1.4; });
  scene.bonding.law = read_bond_law(r, BondLawSpec{});
  // One value left: the bond pass runs in float64 (docs/scene-file.md).
  const std::string precision = r.string("precision", "\"float64\"", std::string("float64"));
  if (precision == "float32")
    r.fail_at(r.find("precision"), "precision",
              "\"float32\" was removed: it gained energy steadily (its energy ledger drifted to 1e-4 .. 0.5 of the "
              "energy at small strains, where float64 closes to 1e-6 or better) for about 4 % less time per step; "
              "use \"float64\" or leave the key out");
  else if (precision != "float64")
    r.fail_at(r.find("precision"), "precision", "expected \"float64\", got " + quote_cut(precision));
  const std::string loads = r.string("loads", "\"stored\" or \"streamed\"", std::string("stored"));
  if (loads == "streamed") scene.bonding.loads = BondLoads::streamed;
  else if (loads == "recomputed")
    r.fail_at(r.find("loads"), "loads",
              "\"recomputed\" was removed: \"streamed\" keeps the same data (no per-bond loads or energies) and "
              "gives the same bits at lower cost (each bond evaluated once instead of at both ends); use loads = "
              "\"streamed\"");
  else if (loads != "stored")
    r.fail_at(r.find("loads"), "loads", "expected \"stored\" or \"streamed\", got " + quote_cut(loads));
  const toml::table& types = r.table("types", false);
  Reader list(types, "bonding.types", scene.file);
  for (auto&& [name, node] : types) {
    const std::string path = "bonding.types." + std::string(name.str());
    Reader t(list.table(name.str(), true), path, scene.file);
    BondTypeSpec spec;
    spec.name = std::string(name.str());
    spec.region = read_shape(t, "region", t.require("region", "a shape table"), scene.dimension, path + ".region");
    spec.law = read_bond_law(t, scene.bonding.law);
    t.finish();
    scene.bonding.types.push_back(spec);
  }
  if (scene.bonding.types.size() > 1000)
    list.fail_at(nullptr, scene.bonding.types[1000].name, "at most 1000 bond types");
  list.finish();
  r.finish();
}

void read_fracture(Reader& top, Scene& scene) {
  Reader r(top.table("fracture", false), "fracture", scene.file);
  const std::string criterion = r.string("criterion", "\"bond\" or \"particle\"", std::string("bond"));
  if (criterion == "particle") {
    scene.fracture.criterion = FractureSpec::Criterion::particle;
    if (scene.bonding.loads != BondLoads::stored)
      r.fail_at(r.find("criterion"), "criterion",
                "\"particle\" averages the bonds' stored loads, which bonding.loads = \"streamed\" does not keep; "
                "use criterion = \"bond\" or bonding.loads = \"stored\"");
  } else if (criterion != "bond") {
    r.fail_at(r.find("criterion"), "criterion", "expected \"bond\" or \"particle\", got " + quote_cut(criterion));
  }
  scene.fracture.seed = static_cast<std::uint64_t>(r.integer("seed", "a non-negative integer", 1, 0));
  scene.fracture.event_log = r.boolean("event_log", true);
  r.finish();
}

void read_contacts(Reader& top, Scene& scene) {
  if (!top.has("contacts")) return;
  Reader r(top.table("contacts", true), "contacts", scene.file);
  ContactSpec& c = scene.contacts;
  c.enabled = true;
  const std::string model = r.string("model", "\"linear\" or \"hertz\"", std::string("linear"));
  if (model == "hertz") {
    if (scene.dimension == 2)
      r.fail_at(r.find("model"), "model", "\"hertz\" is a 3D contact law (spheres); use \"linear\" in 2D");
    c.model = ContactModel::hertz;
  } else if (model != "linear") {
    r.fail_at(r.find("model"), "model", "expected \"linear\" or \"hertz\", got " + quote_cut(model));
  }
  if (r.has("stiffness")) {
    if (c.model == ContactModel::hertz)
      r.fail_at(r.find("stiffness"), "stiffness",
                "the hertz law takes its stiffness from the material's young and poisson");
    c.stiffness = r.number("stiffness", "a positive number (N/m)", {}, positive);
  }
  c.restitution = r.number("restitution", "a number in (0, 1]", 0.5, [](double v) { return v > 0.0 && v <= 1.0; });
  c.friction = r.number("friction", "a non-negative number", 0.5, non_negative);
  if (r.has("tangential_ratio"))
    c.tangential_ratio = r.number("tangential_ratio", "a non-negative number", {}, non_negative);
  c.skin = r.number("skin", "a positive number (x lattice.spacing)", 0.1, positive);
  c.rolling_friction = r.number("rolling_friction", "a non-negative number", 0.0, non_negative);
  c.broken_bonds_touch_at_rest_length = r.boolean("broken_bonds_touch_at_rest_length", false);
  r.finish();
}

// The per-component control of a rigid boundary (docs/models/rigid-boundaries.md): translation keys x, y, z
// and, where `rotations` names them, rotation keys (rz in 2D; rx, ry, rz in 3D); the mass that free and
// force-controlled components need, and their initial velocity. velocity_key: the key (walls' `velocity`) that
// sets every translation component to a constant velocity, or null.
void read_rigid_controls(Reader& r, const Scene& scene, bool rotations, const char* velocity_key,
                         std::array<ComponentControl, 3>& translation, std::array<ComponentControl, 3>* rotation,
                         std::optional<double>& mass, Vec3& initial_velocity) {
  const int dim = scene.dimension;
  static const char* axes[] = {"x", "y", "z"};
  static const char* turns[] = {"rx", "ry", "rz"};
  bool any_component = false;
  for (int c = 0; c < dim; ++c) {
    if (const toml::node* n = r.find(axes[c])) {
      translation[c] = read_component_control(r, axes[c], *n, false, scene.file);
      any_component = true;
    }
  }
  if (velocity_key && r.has(velocity_key)) {
    if (any_component)
      r.fail_at(r.find(velocity_key), velocity_key,
                "a component is controlled twice: velocity = [...] sets every component's velocity; give it or the "
                "per-component keys x, y" +
                    std::string(dim == 3 ? ", z" : "") + ", not both");
    const Vec3 v = r.vector(velocity_key, dim, "m/s", Vec3{});
    for (int c = 0; c < dim; ++c) {
      translation[c].mode = ControlMode::velocity;
      translation[c].value = TimeFunction::constant_value(v[c]);
    }
  }
  bool dynamic = false;
  for (int c = 0; c < dim; ++c)
    dynamic = dynamic || translation[c].mode == ControlMode::free || translation[c].mode == ControlMode::force;
  if (rotation) {
    for (int c = dim == 2 ? 2 : 0; c < 3; ++c) {
      if (const toml::node* n = r.find(turns[c])) {
        if (!rotations)
          r.fail_at(n, turns[c], "a cylinder's rotation is held (only a sphere or a 2D disc takes rotation keys)");
        (*rotation)[c] = read_component_control(r, turns[c], *n, true, scene.file);
        dynamic = dynamic || (*rotation)[c].mode == ControlMode::free || (*rotation)[c].mode == ControlMode::force;
      }
    }
  }
  if (dynamic) {
    mass = r.number("mass", "a positive number (kg): a free or force-controlled component moves with it", {}, positive);
    initial_velocity = r.vector("initial_velocity", dim, "m/s", Vec3{});
  } else {
    for (const char* key : {"mass", "initial_velocity"})
      if (r.has(key))
        r.fail_at(r.find(key), key,
                  "only used when a component is free or force-controlled (e.g. y = \"free\" or y = { force = -1e3 })");
  }
}

void read_walls(Reader& top, Scene& scene) {
  if (!top.has("walls")) return;
  const toml::table& walls = top.table("walls", true);
  Reader list(walls, "walls", scene.file);
  const int dim = scene.dimension;
  for (auto&& [name, node] : walls) {
    const std::string path = "walls." + std::string(name.str());
    Reader r(list.table(name.str(), true), path, scene.file);
    if (!scene.contacts.enabled)
      r.fail_at(nullptr, "point", "walls need a [contacts] table (the contact law they push with)");
    WallSpec w;
    w.name = std::string(name.str());
    w.point = r.vector("point", dim, "m", {});
    w.normal = r.vector("normal", dim, "1, pointing into the domain", {});
    const double length = norm(w.normal);
    if (!(length > 0.0)) r.fail_at(r.find("normal"), "normal", "a non-zero vector (pointing into the domain)");
    w.normal = (1.0 / length) * w.normal;
    read_rigid_controls(r, scene, false, "velocity", w.translation, nullptr, w.mass, w.initial_velocity);
    for (int c = 0; c < dim; ++c)
      if (w.translation[c].mode == ControlMode::velocity && w.translation[c].value.kind == TimeFunction::Kind::constant)
        w.velocity[c] = w.translation[c].value.value;
    w.friction = r.number("friction", "a non-negative number", scene.contacts.friction, non_negative);
    r.finish();
    scene.walls.push_back(w);
  }
  list.finish();
}

// The per-component keys of a controlled group (docs/models/controls.md): x, y(, z), rz (2D) or rx, ry, rz (3D),
// symmetry, rotation_about, moment_frame. Returns whether the group has any of them.
bool read_component_controls(Reader& r, GroupSpec& g, int dim, const std::string& scene_file) {
  static const char* translation_keys[] = {"x", "y", "z"};
  static const char* rotation_keys[] = {"rx", "ry", "rz"};
  bool any = false, any_rotation = false;
  std::array<bool, 3> t_given{}, r_given{};
  for (int c = 0; c < dim; ++c)
    if (const toml::node* n = r.find(translation_keys[c])) {
      g.translation[c] = read_component_control(r, translation_keys[c], *n, false, scene_file);
      t_given[c] = any = true;
    }
  for (int c = dim == 2 ? 2 : 0; c < 3; ++c)
    if (const toml::node* n = r.find(rotation_keys[c])) {
      g.rotation[c] = read_component_control(r, rotation_keys[c], *n, true, scene_file);
      r_given[c] = any = any_rotation = true;
    }
  const toml::node* about = r.find("rotation_about");
  const toml::node* symmetry = r.find("symmetry");
  if (symmetry) {
    const std::string axis = r.string("symmetry", "\"x\", \"y\"" + std::string(dim == 3 ? " or \"z\"" : " "), {});
    const int normal = axis == "x" ? 0 : axis == "y" ? 1 : axis == "z" && dim == 3 ? 2 : -1;
    if (normal < 0)
      r.fail_at(symmetry, "symmetry",
                "expected the normal axis of the symmetry plane, \"x\", \"y\"" +
                    std::string(dim == 3 ? " or \"z\"" : "") + ", got " + quote_cut(axis));
    // Normal displacement held, and the rotations that would turn the plane's particles out of it: 2D rz; 3D
    // the two about the in-plane axes.
    auto hold = [&](ComponentControl& c, bool& given, const char* key) {
      if (given)
        r.fail_at(r.find(key), key,
                  "component controlled twice: symmetry = \"" + axis + "\" already holds " + std::string(key));
      c.mode = ControlMode::fixed;
      given = true;
    };
    hold(g.translation[normal], t_given[normal], translation_keys[normal]);
    for (int c = dim == 2 ? 2 : 0; c < 3; ++c)
      if (c != normal) hold(g.rotation[c], r_given[c], rotation_keys[c]);
    if (about && r.string("rotation_about", "", {}) == "centroid")
      r.fail_at(about, "rotation_about", "a symmetry plane holds each particle's own rotations: expected \"particle\"");
    g.rotation_about_centroid = false;
    any = true;
  }
  if (about) {
    const std::string s = r.string("rotation_about", "\"centroid\" or \"particle\"", {});
    if (s != "centroid" && s != "particle")
      r.fail_at(about, "rotation_about", "expected \"centroid\" or \"particle\", got " + quote_cut(s));
    g.rotation_about_centroid = s == "centroid";
  }
  g.rigid = g.rotation_about_centroid && any_rotation && !symmetry;
  if (const toml::node* frame = r.find("moment_frame")) {
    const std::string s = r.string("moment_frame", "\"space\" or \"body\"", {});
    if (s != "space" && s != "body")
      r.fail_at(frame, "moment_frame", "expected \"space\" or \"body\", got " + quote_cut(s));
    g.moment_in_body_frame = s == "body";
    if (g.moment_in_body_frame) {
      if (!g.rigid)
        r.fail_at(frame, "moment_frame",
                  "a body-fixed moment needs a rigid group: rotation_about = \"centroid\" and a rotation key");
      for (int c = 0; c < 3; ++c)
        if (g.rotation[c].controls_motion())
          r.fail_at(frame, "moment_frame",
                    std::string("a body-fixed moment needs every rotation free or moment-controlled; ") +
                        rotation_keys[c] + " prescribes the motion");
    }
  }
  return any;
}

void read_indenters(Reader& top, Scene& scene) {
  if (!top.has("indenters")) return;
  const toml::table& indenters = top.table("indenters", true);
  Reader list(indenters, "indenters", scene.file);
  const int dim = scene.dimension;
  for (auto&& [name, node] : indenters) {
    const std::string path = "indenters." + std::string(name.str());
    Reader r(list.table(name.str(), true), path, scene.file);
    if (!scene.contacts.enabled)
      r.fail_at(nullptr, "shape", "indenters need a [contacts] table (the contact law they push with)");
    IndenterSpec s;
    s.name = std::string(name.str());
    for (const WallSpec& w : scene.walls)
      if (w.name == s.name)
        list.fail_at(&node, s.name, "a wall has this name already: rigid boundaries need distinct names");
    const std::string shapes = dim == 2 ? "\"disc\" (or \"cylinder\")" : "\"sphere\" or \"cylinder\"";
    const std::string shape = r.string("shape", shapes, {});
    if ((dim == 2 && (shape == "disc" || shape == "cylinder")) || (dim == 3 && shape == "sphere")) {
      s.shape = IndenterSpec::Shape::sphere;
    } else if (dim == 3 && shape == "cylinder") {
      s.shape = IndenterSpec::Shape::cylinder;
      s.axis = r.vector("axis", dim, "1, the cylinder's direction", {});
      const double length = norm(s.axis);
      if (!(length > 0.0)) r.fail_at(r.find("axis"), "axis", "a non-zero vector (the cylinder's direction)");
      s.axis = (1.0 / length) * s.axis;
    } else {
      r.fail_at(r.find("shape"), "shape", "expected " + shapes + ", got " + quote_cut(shape));
    }
    s.center = r.vector("center", dim, "m", {});
    s.radius = r.number("radius", "a positive number (m)", {}, positive);
    read_rigid_controls(r, scene, s.shape == IndenterSpec::Shape::sphere, nullptr, s.translation, &s.rotation, s.mass,
                        s.initial_velocity);
    s.friction = r.number("friction", "a non-negative number", scene.contacts.friction, non_negative);
    r.finish();
    scene.indenters.push_back(s);
  }
  list.finish();
}

// A group's velocity_fields / initial_velocity_fields = { x = "NAME", ... }: per component, a [geometry.fields]
// map field (m/s) added to the group's constant velocity, sampled at each particle's initial map point.
void read_velocity_fields(Reader& r, const char* key, const Scene& scene, GroupSpec& g) {
  const toml::node* node = r.find(key);
  if (!node) return;
  const std::string path = r.key_path(key);
  if (!node->is_table())
    r.fail_at(node, key, "expected a table { x = \"NAME\", ... } of [geometry.fields] names, got " + type_name(*node));
  Reader fields(*node->as_table(), path, scene.file);
  const std::shared_ptr<const RasterColumns>& columns = scene.shape.columns;
  bool any = false;
  for (int c = 0; c < scene.dimension; ++c) {
    const char* component = c == 0 ? "x" : c == 1 ? "y" : "z";
    if (!fields.has(component)) continue;
    const std::string name = fields.string(component, "the name of a [geometry.fields] map field (m/s)", {});
    const std::optional<std::size_t> index = columns ? columns->field_index(name) : std::nullopt;
    if (!index)
      fields.fail_at(fields.find(component), component,
                     "expected the name of a [geometry.fields] map field, got " + quote_cut(name) +
                         (columns && !columns->fields.empty() ? "" : " (the scene has no map fields)"));
    g.velocity_field[static_cast<std::size_t>(c)] = *index;
    any = true;
  }
  if (!any)
    r.fail_at(node, key,
              "expected at least one component (x, y" + std::string(scene.dimension == 3 ? ", z" : "") + ")");
  fields.finish();
}

void read_groups(Reader& top, Scene& scene) {
  const toml::table& groups = top.table("groups", false);
  Reader list(groups, "groups", scene.file);
  const int dim = scene.dimension;
  for (auto&& [name, node] : groups) {
    const std::string path = "groups." + std::string(name.str());
    Reader r(list.table(name.str(), true), path, scene.file);
    GroupSpec g;
    g.name = std::string(name.str());
    g.region = read_shape(r, "region", r.require("region", "a shape table"), dim, path + ".region", &scene.shape);
    const bool fixed = r.boolean("fixed", false);
    const bool has_velocity = r.has("velocity") || r.has("velocity_amplitude") || r.has("velocity_fields");
    const bool has_force = r.has("force");
    const bool has_initial = r.has("initial_velocity") || r.has("initial_velocity_fields");
    const bool has_components = read_component_controls(r, g, dim, scene.file);
    if (has_components && (fixed || has_velocity || has_force))
      r.fail_at(nullptr,
                fixed          ? "fixed"
                : has_velocity ? "velocity"
                               : "force",
                std::string("component controlled twice: ") +
                    (fixed          ? "fixed = true"
                     : has_velocity ? "velocity"
                                    : "force") +
                    " controls every component, and the group also has per-component keys (x, y, z, rx, ry, rz, "
                    "symmetry); use the component keys alone, e.g. x = \"fixed\"");
    if (has_components && has_initial)
      r.fail_at(r.find("initial_velocity"), "initial_velocity",
                "an initial-velocity group takes no per-component control (x, y, z, rx, ry, rz, symmetry): use a "
                "second group over the same region");
    if (int(fixed) + int(has_velocity) + int(has_force) + int(has_initial) + int(has_components) != 1)
      r.fail_at(nullptr, "fixed",
                "a group takes exactly one of: fixed = true, velocity = [...] (with optional velocity_amplitude, "
                "frequency, phase), force = [...], initial_velocity = [...], per-component keys (x, y, z, rx, ry, "
                "rz, symmetry)");
    if (has_components) {
      g.kind = GroupSpec::Kind::controlled;
    } else if (fixed) {
      g.kind = GroupSpec::Kind::fixed;
    } else if (has_velocity) {
      g.kind = GroupSpec::Kind::velocity;
      g.velocity = r.vector("velocity", dim, "m/s", Vec3{});
      g.velocity_amplitude = r.vector("velocity_amplitude", dim, "m/s", Vec3{});
      const bool sinusoidal = norm(g.velocity_amplitude) > 0.0;
      g.frequency = r.number("frequency", "a positive number (Hz)",
                             sinusoidal ? std::nullopt : std::optional<double>(0.0), positive);
      g.phase = r.number("phase", "a number (rad)", 0.0, nullptr);
      read_velocity_fields(r, "velocity_fields", scene, g);
    } else if (has_initial) {
      g.kind = GroupSpec::Kind::initial_velocity;
      read_velocity_fields(r, "initial_velocity_fields", scene, g);
      g.initial_velocity = r.vector("initial_velocity", dim, "m/s",
                                    r.has("initial_velocity_fields") ? std::optional<Vec3>(Vec3{}) : std::nullopt);
      g.initial_strain_rate = r.vector("initial_strain_rate", dim, "1/s", Vec3{});
      g.strain_rate_origin = r.vector("strain_rate_origin", dim, "m", Vec3{});
      if (dim == 2)
        g.initial_angular_velocity[2] = r.number("initial_angular_velocity", "a number (rad/s)", 0.0, nullptr);
      else g.initial_angular_velocity = r.vector("initial_angular_velocity", 3, "rad/s", Vec3{});
      if (r.has("rotation_center")) g.rotation_center = r.vector("rotation_center", dim, "m", {});
    } else {
      g.kind = GroupSpec::Kind::force;
      g.force = r.vector("force", dim, "N, total on the group", {});
    }
    r.finish();
    scene.groups.push_back(g);
  }
  list.finish();
}

void read_time(Reader& top, Scene& scene) {
  Reader r(top.table("time", true), "time", scene.file);
  const toml::node& dt = r.require("dt", "\"auto\" or a positive number (s)");
  if (dt.is_string() && *dt.value<std::string_view>() == "auto") {
    scene.time.dt.reset();
  } else if (const std::optional<double> v = real_of(dt); v && *v > 0.0 && std::isfinite(*v)) {
    scene.time.dt = *v;
  } else {
    r.fail_at(&dt, "dt", "expected \"auto\" or a positive number (s), got " + type_name(dt));
  }
  scene.time.safety = r.number("safety", "a number in (0, 1] (fraction of the critical step)", 0.5,
                               [](double v) { return v > 0.0 && v <= 1.0; });
  if (r.has("end_time") == r.has("steps")) r.fail_at(nullptr, "end_time", "give exactly one of end_time (s) and steps");
  if (r.has("end_time")) scene.time.end_time = r.number("end_time", "a positive number (s)", {}, positive);
  if (r.has("steps")) scene.time.steps = r.integer("steps", "a positive integer", {}, 1);
  r.finish();
}

void read_output(Reader& top, Scene& scene) {
  Reader r(top.table("output", false), "output", scene.file);
  scene.output.snapshot_every = r.integer("snapshot_every", "a positive integer (steps)", 0, 1);
  scene.output.diagnostics_every = r.integer("diagnostics_every", "a positive integer (steps)", 0, 1);
  scene.output.snapshots = r.boolean("snapshots", true);
  scene.output.progress_seconds = r.number("progress_seconds", "a positive number (s)", 2.0, positive);
  scene.output.checkpoint_every = r.integer("checkpoint_every", "a positive integer (steps)", 0, 1);
  scene.output.checkpoint_seconds = r.number("checkpoint_seconds", "a positive number (s)", 0.0, positive);
  scene.output.checkpoint_keep = r.integer("checkpoint_keep", "a positive integer (checkpoints)", 2, 1);
  // Snapshots limited to some fields (by name) and to a region.
  const std::vector<std::string> valid = snapshot_field_names();
  std::string listed;
  for (const std::string& v : valid) listed += (listed.empty() ? "\"" : ", \"") + v + "\"";
  const std::string expected = "an array of field names (" + listed + ")";
  if (const toml::node* n = r.find("snapshot_fields")) {
    const toml::array* a = n->as_array();
    if (!a || a->empty()) r.fail_at(n, "snapshot_fields", "expected " + expected + ", got " + type_name(*n));
    for (const toml::node& e : *a) {
      const std::string name = e.is_string() ? std::string(*e.value<std::string_view>()) : std::string();
      if (!e.is_string() || std::find(valid.begin(), valid.end(), name) == valid.end())
        r.fail_at(&e, "snapshot_fields",
                  (e.is_string() ? "unknown field \"" + name + "\"" : "expected a string, got " + type_name(e)) +
                      "; the valid names are " + listed);
      if (name == "calving_label" && !top.has("calving"))
        r.fail_at(&e, "snapshot_fields", "\"calving_label\" is written only by a scene with [calving]");
      scene.output.snapshot_fields.push_back(name);
    }
  }
  if (const toml::node* n = r.find("snapshot_region"))
    scene.output.snapshot_region = read_shape(r, "snapshot_region", *n, scene.dimension, "output.snapshot_region");
  r.finish();
}

// [parallel]: the rebalancing rule and the cost model (docs/parallel.md, "Rebalancing").
void read_parallel(Reader& top, Scene& scene) {
  Reader r(top.table("parallel", false), "parallel", scene.file);
  ParallelSpec& p = scene.parallel;
  auto non_negative = [](double x) { return x >= 0.0; };
  auto at_least_one = [](double x) { return x >= 1.0; };
  p.rebalance = r.boolean("rebalance", p.rebalance);
  p.balance_every = r.integer("balance_every", "a positive integer (steps)", p.balance_every, 1);
  p.imbalance_threshold =
      r.number("imbalance_threshold", "a number >= 1 (max/mean modelled cost)", p.imbalance_threshold, at_least_one);
  p.repartitioner = r.string("repartitioner", "\"graph\", \"rcb\" or \"scotch\"", p.repartitioner);
  if (p.repartitioner != "graph" && p.repartitioner != "rcb" && p.repartitioner != "scotch")
    r.fail_at(r.find("repartitioner"), "repartitioner",
              "expected \"graph\", \"rcb\" or \"scotch\", got \"" + p.repartitioner + "\"");
  p.cost_bond = r.number("cost_bond", "a number >= 0 (particle integrations)", p.cost_bond, non_negative);
  p.cost_contact = r.number("cost_contact", "a number >= 0 (particle integrations)", p.cost_contact, non_negative);
  p.cost_ghost = r.number("cost_ghost", "a number >= 0 (particle integrations)", p.cost_ghost, non_negative);
  r.finish();
}

// [probes.NAME]: a region (a shape table, as groups take), optional every (steps) and a plane (point, normal).
// ---- The ocean and the bed ([ocean], [ocean.drag], [bed]; docs/models/water-pressure.md, drag.md,
// basal-friction.md) ----

// The surface patches that water pressure and basal friction act on come from a lattice's missing neighbours
// (a lattice bonds nearest neighbours only: bonding.cutoff is below the second shell), or for a random packing
// from its bonds' sums; each particle's kind is its material's.
void require_lattice_surface(Reader& r, const toml::node* at, std::string_view key, const Scene& scene,
                             const std::string& what) {
  // Several bodies: each particle's lattice (or packing) known from its material.
  auto materials_of = [](const BodySpec& body) {
    std::vector<int> out{body.lattice.material};
    if (body.packing) out.insert(out.end(), body.packing->materials.begin(), body.packing->materials.end());
    return out;
  };
  for (std::size_t b = 0; b < scene.bodies.size(); ++b) {
    const BodySpec& body = scene.bodies[b];
    for (std::size_t e = 0; e < b; ++e) {
      const BodySpec& other_body = scene.bodies[e];
      const LatticeSpec& other = other_body.lattice;
      bool shared = false;
      for (const int m : materials_of(body))
        for (const int o : materials_of(other_body)) shared = shared || m == o;
      if (!shared) continue;
      if (body.packing && other_body.packing) continue;
      if (body.packing || other_body.packing)
        r.fail_at(at, key,
                  what + " finds a particle's surface by its material: bodies '" + other_body.name + "' and '" +
                      body.name + "' share a material, one a lattice and one a packing; give each its own material");
      if (other.type != body.lattice.type || other.spacing != body.lattice.spacing)
        r.fail_at(at, key,
                  what + " finds a particle's lattice by its material: bodies '" + scene.bodies[e].name + "' and '" +
                      body.name + "' share a material on different lattices; give each its own material");
    }
  }
}

void read_gravity_ramp(Reader& top, Scene& scene) {
  if (!top.has("gravity_ramp")) return;
  Reader r(top.table("gravity_ramp", true), "gravity_ramp", scene.file);
  scene.gravity_ramp.enabled = true;
  scene.gravity_ramp.time =
      r.number("time", "a positive number (s, the time over which gravity rises to full)", {}, positive);
  r.finish();
}

void read_ocean(Reader& top, Scene& scene) {
  if (!top.has("ocean")) return;
  Reader r(top.table("ocean", true), "ocean", scene.file);
  OceanSpec& o = scene.ocean;
  o.enabled = true;
  o.sea_level = r.number("sea_level", "a number (m, the height z_w of the sea surface)", {}, nullptr);
  o.density = r.number("density", "a positive number (kg/m^3)", 1027.0, positive);
  if (const toml::node* n = r.find("tide")) {
    if (!n->is_table())
      r.fail_at(n, "tide", "expected a table { amplitude = m, period = s, phase = rad }, got " + type_name(*n));
    Reader t(*n->as_table(), "ocean.tide", scene.file);
    o.tide_amplitude = t.number("amplitude", "a number (m)", {}, nullptr);
    o.tide_period = t.number("period", "a positive number (s)", {}, positive);
    o.tide_phase = t.number("phase", "a number (rad)", 0.0, nullptr);
    t.finish();
  }
  o.pressure = r.boolean("pressure", true);
  if (const toml::node* n = r.find("region")) o.region = read_shape(r, "region", *n, scene.dimension, "ocean.region");
  if (const toml::node* n = r.find("drag")) {
    if (!n->is_table())
      r.fail_at(n, "drag", "expected a table { coefficient = C_d, linear = kg/(m^2 s), ... }, got " + type_name(*n));
    Reader d(*n->as_table(), "ocean.drag", scene.file);
    o.drag_coefficient = d.number("coefficient", "a non-negative number (C_d)", 0.0, non_negative);
    o.drag_linear = d.number("linear", "a non-negative number (kg/(m^2 s))", 0.0, non_negative);
    o.air_drag_coefficient = d.number("air_coefficient", "a non-negative number (C_d of air)", 0.0, non_negative);
    o.air_density = d.number("air_density", "a positive number (kg/m^3)", 1.225, positive);
    d.finish();
  }
  if (o.pressure) {
    const Vec3& g = scene.gravity;
    bool down = g[scene.dimension - 1] < 0.0;
    for (int k = 0; k < scene.dimension - 1; ++k) down = down && g[k] == 0.0;
    if (!down)
      r.fail_at(r.find("sea_level"), "sea_level",
                std::string("the hydrostatic pressure needs gravity pointing down the vertical axis (gravity = ") +
                    (scene.dimension == 2 ? "[0.0, -9.81]" : "[0.0, 0.0, -9.81]") +
                    "); without it, set ocean.pressure = false");
    require_lattice_surface(r, r.find("sea_level"), "sea_level", scene, "water pressure");
  }
  r.finish();
}

// [calving]: online iceberg detection (docs/calving.md). The glacier group must be a scene group.
void read_calving(Reader& top, Scene& scene) {
  if (!top.has("calving")) return;
  if (scene.periodic.any())
    top.fail_at(top.find("calving"), "calving", "iceberg detection does not run on a periodic body (its images)");
  Reader r(top.table("calving", true), "calving", scene.file);
  CalvingSpec& c = scene.calving;
  c.enabled = true;
  c.every = r.integer("every", "a positive integer (steps between detections)", 100, 1);
  c.min_particles = r.integer("min_particles", "a positive integer (particles an iceberg holds at least)", 10, 1);
  c.glacier_group = r.string("glacier_group", "the name of a scene group (its clusters are the glacier)", {});
  bool known = false;
  for (const GroupSpec& g : scene.groups) known = known || g.name == c.glacier_group;
  if (!known) r.fail_at(r.find("glacier_group"), "glacier_group", "no scene group is named '" + c.glacier_group + "'");
  const int dim = scene.dimension;
  const Vec3 seaward = r.vector("seaward", dim, "1, a horizontal direction", Vec3{1.0, 0.0, 0.0});
  const double length = norm(seaward);
  if (!(length > 0.0) || seaward[dim - 1] != 0.0)
    r.fail_at(r.find("seaward"), "seaward",
              "expected a non-zero horizontal direction (its vertical component, the last, 0)");
  c.seaward = (1.0 / length) * seaward;
  c.floating_fraction = r.number("floating_fraction", "a number in (0, 1] (submerged volume share)", 0.8,
                                 [](double v) { return v > 0.0 && v <= 1.0; });
  if (r.has("front_bin_width") && dim != 3)
    r.fail_at(r.find("front_bin_width"), "front_bin_width",
              "the front per across-flow bin is for 3D scenes (a 2D section has one front)");
  c.front_bin_width =
      r.number("front_bin_width", "a positive number (m, the across-flow width of a front bin)", 0.0, positive);
  c.front_excludes_glacier_group = r.boolean("front_excludes_glacier_group", false);
  r.finish();
}

// A sliding law's coefficient given as the name of a map field ([bed] friction.beta or .c = "NAME"): sets
// scene.bed.coefficient_field and returns true; false when the key is not a string (a number follows). The field
// must exist and hold no negative value (zero, e.g. under floating ice, is no friction).
bool read_bed_coefficient_field(Reader& f, const char* key, Scene& scene) {
  const toml::node* node = f.find(key);
  if (!node || !node->is_string()) return false;
  const std::string name = f.string(key, "a positive number or the name of a [geometry.fields] map field", {});
  const std::shared_ptr<const RasterColumns>& columns = scene.shape.columns;
  const std::optional<std::size_t> index = columns ? columns->field_index(name) : std::nullopt;
  if (!index) {
    std::string known;
    if (columns)
      for (const auto& field : columns->fields) known += (known.empty() ? "" : ", ") + field.first;
    f.fail_at(node, key,
              "expected the name of a [geometry.fields] map field, got " + quote_cut(name) +
                  (known.empty() ? " (the scene has no map fields)" : " (the fields: " + known + ")"));
  }
  const RasterField& field = columns->fields[*index].second;
  for (std::size_t k = 0; k < field.value.size(); ++k)
    if (field.valid[k] && field.value[k] < 0.0)
      f.fail_at(node, key,
                "the map field '" + name + "' (raster '" + field.source + "') holds a negative value, " +
                    std::to_string(field.value[k]) + "; expected values >= 0");
  scene.bed.coefficient_field = *index;
  return true;
}

void read_bed(Reader& top, Scene& scene) {
  if (!top.has("bed")) return;
  Reader r(top.table("bed", true), "bed", scene.file);
  BedSpec& b = scene.bed;
  b.enabled = true;
  const int dim = scene.dimension;
  if (!scene.contacts.enabled)
    r.fail_at(nullptr, "plane", "the bed needs a [contacts] table (its normal reaction is a wall contact)");
  if (r.has("surface")) {
    // The bed of the raster geometry (or a profile's bed column) as the contact surface.
    const std::string surface = r.string("surface", "\"raster\" (the [geometry] raster's bed)", {});
    if (surface != "raster")
      r.fail_at(r.find("surface"), "surface",
                "expected \"raster\" (or give plane = { point, normal }), got " + quote_cut(surface));
    if (r.has("plane")) r.fail_at(r.find("plane"), "plane", "give either plane or surface = \"raster\", not both");
    const std::shared_ptr<const RasterColumns>& columns = scene.shape.columns;
    if (scene.shape.kind != ShapeSpec::Kind::raster || !columns || (!columns->bed && columns->profile_bed.empty()))
      r.fail_at(r.find("surface"), "surface",
                "\"raster\" needs a [geometry] raster with a bed raster, or a profile with a bed column");
    std::optional<double> radius;
    if (!scene.packing && scene.bodies.empty()) radius = 0.5 * scene.lattice.spacing;
    const double lowered =
        r.number("lowered", "a non-negative number (m; default: half the lattice spacing)", radius, non_negative);
    b.raster = std::make_shared<RasterBed>(columns, lowered);
    b.normal = Vec3{};
    b.normal[dim - 1] = 1.0;
  } else {
    const toml::node& plane_node =
        r.require("plane", "a table { point = [...], normal = [...] } (or surface = \"raster\")");
    if (!plane_node.is_table())
      r.fail_at(&plane_node, "plane",
                "expected a table { point = [...], normal = [...] }, got " + type_name(plane_node));
    Reader plane(*plane_node.as_table(), "bed.plane", scene.file);
    b.point = plane.vector("point", dim, "m", {});
    b.normal = plane.vector("normal", dim, "1, pointing up into the ice", {});
    const double length = norm(b.normal);
    if (!(length > 0.0) || !(b.normal[dim - 1] > 0.0))
      plane.fail_at(plane.find("normal"), "normal", "a vector pointing up (a positive vertical component)");
    b.normal = (1.0 / length) * b.normal;
    plane.finish();
  }
  const toml::node& law_node = r.require("friction", "a table { law = \"coulomb\" | \"linear\" | \"weertman\", ... }");
  if (!law_node.is_table())
    r.fail_at(&law_node, "friction",
              "expected a table { law = \"coulomb\" | \"linear\" | \"weertman\", ... }, got " + type_name(law_node));
  Reader f(*law_node.as_table(), "bed.friction", scene.file);
  const std::string law = f.string("law", "\"coulomb\", \"linear\" or \"weertman\"", {});
  if (law == "coulomb") {
    b.law = BedSpec::Law::coulomb;
    b.coefficient = f.number("coefficient", "a non-negative number (mu)", {}, non_negative);
  } else if (law == "linear") {
    b.law = BedSpec::Law::linear;
    if (!read_bed_coefficient_field(f, "beta", scene))
      b.beta = f.number("beta", "a positive number (Pa s/m) or a [geometry.fields] name", {}, positive);
  } else if (law == "weertman") {
    b.law = BedSpec::Law::weertman;
    if (!read_bed_coefficient_field(f, "c", scene))
      b.weertman_c = f.number("c", "a positive number (Pa (s/m)^(1/m)) or a [geometry.fields] name", {}, positive);
    b.weertman_m = f.number("m", "a positive number (the exponent m)", 3.0, positive);
    b.velocity_floor = f.number("velocity_floor", "a positive number (m/s)", 1e-6, positive);
  } else {
    f.fail_at(f.find("law"), "law", "expected \"coulomb\", \"linear\" or \"weertman\", got " + quote_cut(law));
  }
  f.finish();
  if (b.law != BedSpec::Law::coulomb)
    require_lattice_surface(r, r.find("friction"), "friction", scene, "basal friction");
  for (const WallSpec& w : scene.walls)
    if (w.name == "bed") r.fail_at(nullptr, "plane", "the bed makes a wall named 'bed'; rename [walls.bed]");
  // The bed's normal reaction (and Coulomb friction) is a fixed wall of the contact law.
  WallSpec wall;
  wall.name = "bed";
  wall.point = b.point;
  wall.normal = b.normal;
  wall.friction = b.law == BedSpec::Law::coulomb ? b.coefficient : 0.0;
  wall.height_field = b.raster;
  scene.walls.push_back(wall);
  r.finish();
}
// ---- end of the ocean and the bed ----

void read_probes(Reader& top, Scene& scene) {
  const toml::table& probes = top.table("probes", false);
  Reader list(probes, "probes", scene.file);
  const int dim = scene.dimension;
  for (auto&& [name, node] : probes) {
    const std::string path = "probes." + std::string(name.str());
    Reader r(list.table(name.str(), true), path, scene.file);
    ProbeSpec probe;
    probe.name = std::string(name.str());
    if (probe.name.find_first_of(",\"\n") != std::string::npos)
      list.fail_at(&node, name.str(), "a probe name is a CSV column prefix: no commas, quotes or line breaks");
    probe.region = read_shape(r, "region", r.require("region", "a shape table"), dim, path + ".region", &scene.shape);
    probe.every = r.integer("every", "a positive integer (steps)", 0, 1);
    if (r.has("plane_point") != r.has("plane_normal"))
      r.fail_at(nullptr, r.has("plane_point") ? "plane_normal" : "plane_point",
                "a plane needs both plane_point (m) and plane_normal");
    if (r.has("plane_point")) {
      probe.has_plane = true;
      probe.plane_point = r.vector("plane_point", dim, "m", {});
      const Vec3 normal = r.vector("plane_normal", dim, "1", {});
      const double length = norm(normal);
      if (!(length > 0.0)) r.fail_at(r.find("plane_normal"), "plane_normal", "expected a non-zero vector");
      probe.plane_normal = (1.0 / length) * normal;
    }
    r.finish();
    scene.probes.push_back(probe);
  }
  list.finish();
}

// A number as %.6g (the messages' times and frequencies).
std::string shortest(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", v);
  return text;
}

// [fretting] (docs/fretting.md): the indenter it drives along x, the slip amplitude (m) and frequency (Hz), the
// start of the cycling (s), the cycles that must fit the run, the cycles whose steps are recorded.
void read_fretting(Reader& top, Scene& scene) {
  if (!top.has("fretting")) return;
  Reader r(top.table("fretting", true), "fretting", scene.file);
  FrettingSpec f;
  f.indenter = r.string("indenter", "the name of an [indenters.NAME] table", {});
  IndenterSpec* pad = nullptr;
  for (IndenterSpec& in : scene.indenters)
    if (in.name == f.indenter) pad = &in;
  if (!pad)
    r.fail_at(r.find("indenter"), "indenter",
              "expected the name of an [indenters.NAME] table, got " + quote_cut(f.indenter));
  if (pad->translation[0].mode != ControlMode::fixed)
    r.fail_at(r.find("indenter"), "indenter",
              "[fretting] drives the x component of indenters." + f.indenter + "; leave its x out (or \"fixed\")");
  f.amplitude = r.number("amplitude", "a positive number (m): the slip amplitude", {}, positive);
  f.frequency = r.number("frequency", "a positive number (Hz)", {}, positive);
  f.start = r.number("start", "a non-negative number (s): when the cycling starts", 0.0, non_negative);
  f.cycles = r.integer("cycles", "a positive integer", {}, 1);
  if (scene.time.end_time) {
    const double end = f.start + static_cast<double>(f.cycles) / f.frequency;
    if (end > *scene.time.end_time * (1.0 + 1e-12))
      r.fail_at(r.find("cycles"), "cycles",
                std::to_string(f.cycles) + " cycles at " + shortest(f.frequency) +
                    " Hz from start = " + shortest(f.start) + " s end at t = " + shortest(end) +
                    " s, after the run's time.end_time = " + shortest(*scene.time.end_time) +
                    " s; give fewer cycles or a later end_time");
  }
  if (const toml::node* n = r.find("record_cycles")) {
    const toml::array* a = n->as_array();
    const std::string expected = "an array of cycle numbers from 1 to cycles (" + std::to_string(f.cycles) + ")";
    if (!a) r.fail_at(n, "record_cycles", "expected " + expected + ", got " + type_name(*n));
    for (std::size_t k = 0; k < a->size(); ++k) {
      const toml::node* e = a->get(k);
      if (!e->is_integer() || *e->value<std::int64_t>() < 1 || *e->value<std::int64_t>() > f.cycles)
        r.fail_at(e, "record_cycles", "expected " + expected + "; element " + std::to_string(k) + " is not one");
      f.record_cycles.push_back(*e->value<std::int64_t>());
    }
  }
  f.loop_every = r.integer("loop_every", "a positive integer (steps)", 1, 1);
  f.platelet_bonds = r.integer("platelet_bonds", "a positive integer (bonds)", 3, 1);
  if (const toml::node* n = r.find("damage_region")) {
    f.damage_region = read_shape(r, "damage_region", *n, scene.dimension, "fretting.damage_region", &scene.shape);
    Vec3 lo{}, hi{}, body_lo{}, body_hi{};
    f.damage_region->bounding_box(lo, hi);
    scene.shape.bounding_box(body_lo, body_hi);
    bool overlaps = true;
    for (int d = 0; d < scene.dimension; ++d) overlaps = overlaps && lo[d] <= body_hi[d] && hi[d] >= body_lo[d];
    if (!overlaps)
      r.fail_at(n, "damage_region",
                "expected a region that overlaps the body (geometry.shape); this one lies outside it");
  }
  r.finish();
  TimeFunction slide;
  slide.kind = TimeFunction::Kind::sine;
  slide.amplitude = f.amplitude;
  slide.frequency = f.frequency;
  slide.start = f.start;
  pad->translation[0] = ComponentControl{ControlMode::displacement, slide};
  scene.fretting = f;
}

// A key-path component that indexes an array: all digits, or an error.
std::size_t array_index(const std::string& part, const std::string& assignment) {
  std::size_t index = 0;
  const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), index);
  if (ec != std::errc() || end != part.data() + part.size())
    throw InputError("command line: --set '" + assignment + "': '" + part + "' is not an array index");
  return index;
}

// --set key.path=value: replaces (or adds) one value in the parsed tree. The value is copied, so it carries no
// source position: errors about it then say it came from --set instead of quoting a line of the file.
void apply_override(toml::table& root, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError("command line: --set '" + assignment + "': expected key.path=value");
  const std::string path = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  toml::table parsed;
  try {
    parsed = toml::parse("value = " + text);
  } catch (const toml::parse_error&) {
    parsed = toml::table{};
    parsed.insert("value", text);
  }
  if (path.back() == '.') throw InputError("command line: --set '" + assignment + "': empty component in key path");
  std::vector<std::string> parts;
  std::stringstream ss(path);
  for (std::string part; std::getline(ss, part, '.');) {
    if (part.empty()) throw InputError("command line: --set '" + assignment + "': empty component in key path");
    parts.push_back(part);
  }
  toml::node* here = &root;
  for (std::size_t k = 0; k + 1 < parts.size(); ++k) {
    if (toml::table* t = here->as_table()) {
      if (!t->contains(parts[k])) t->insert(parts[k], toml::table{});
      here = t->get(parts[k]);
    } else if (toml::array* a = here->as_array()) {
      const std::size_t index = array_index(parts[k], assignment);
      if (index >= a->size())
        throw InputError("command line: --set '" + assignment + "': index " + parts[k] + " out of range");
      here = a->get(index);
    } else {
      throw InputError("command line: --set '" + assignment + "': '" + parts[k - 1] + "' is not a table");
    }
  }
  toml::node* value = parsed.get("value");
  if (toml::table* t = here->as_table()) {
    t->insert_or_assign(parts.back(), *value);
  } else if (toml::array* a = here->as_array()) {
    const std::size_t index = array_index(parts.back(), assignment);
    if (index >= a->size())
      throw InputError("command line: --set '" + assignment + "': index " + parts.back() + " out of range");
    a->replace(a->begin() + static_cast<std::ptrdiff_t>(index), *value);
  } else {
    throw InputError("command line: --set '" + assignment + "': the parent of '" + parts.back() + "' is not a table");
  }
}

Scene read_scene(toml::table& root, const std::string& name, const std::vector<std::string>& overrides) {
  for (const auto& o : overrides) apply_override(root, o);
  Scene scene;
  scene.file = name;
  Reader top(root, "", scene.file);
  const std::int64_t dimension = top.integer("dimension", "2 or 3", {}, 2);
  if (dimension != 2 && dimension != 3)
    top.fail_at(top.find("dimension"), "dimension", "expected 2 or 3, got " + std::to_string(dimension));
  scene.dimension = static_cast<int>(dimension);
  read_materials(top, scene);
  if (root.contains("bodies")) {
    const toml::table* geometry = root["geometry"].as_table();
    if (geometry != nullptr && geometry->contains("raster"))
      top.fail_at(top.find("geometry"), "geometry.raster",
                  "a raster geometry builds the scene's one body; [bodies.NAME] take box, sphere or cylinder shapes "
                  "only: remove [bodies] or the raster");
    for (const char* key : {"lattice", "packing", "geometry"})
      if (root.contains(key))
        top.fail_at(top.find(key), key,
                    "a scene with [bodies.NAME] tables gives each body its own lattice or packing and shape; move [" +
                        std::string(key) + "] into the bodies");
    read_bodies(top, scene);
  } else {
    if (top.has("packing") == top.has("lattice"))
      top.fail_at(nullptr, top.has("packing") ? "packing" : "lattice",
                  top.has("packing")
                      ? "give [lattice] or [packing], not both"
                      : "missing; expected a [lattice] table (a regular lattice) or a [packing] table (a "
                        "random packing or a particle file)");
    if (top.has("packing")) read_packing(top, scene);
    else read_lattice(top, scene);
    read_geometry(top, scene);
    if (scene.lattice.follows_base && scene.shape.kind != ShapeSpec::Kind::raster)
      top.fail_at(top.find("lattice"), "lattice.follows_base",
                  "follows a raster geometry's base; give [geometry] raster or profile");
  }
  read_bonding(top, scene);
  check_rheology(top, scene);
  check_plasticity(top, scene);
  if (!scene.bodies.empty()) settle_body_cutoffs(root, scene);
  read_fracture(top, scene);
  read_contacts(top, scene);
  check_freezing(top, scene);
  check_refreezing(top, scene);
  read_walls(top, scene);
  read_indenters(top, scene);
  const std::map<std::string, int> group_bodies = take_group_bodies(root, scene);
  read_groups(top, scene);
  if (!group_bodies.empty()) {
    scene.group_body.assign(scene.groups.size(), -1);
    for (std::size_t g = 0; g < scene.groups.size(); ++g)
      if (const auto it = group_bodies.find(scene.groups[g].name); it != group_bodies.end())
        scene.group_body[g] = it->second;
  }
  scene.gravity = top.vector("gravity", scene.dimension, "m/s^2", Vec3{});
  read_time(top, scene);
  read_output(top, scene);
  read_parallel(top, scene);
  read_probes(top, scene);
  read_ocean(top, scene);
  read_bed(top, scene);
  read_calving(top, scene);
  read_fretting(top, scene);
  read_gravity_ramp(top, scene);
  top.finish();
  check_periodic_scene(scene);
  return scene;
}

}  // namespace

Scene read_scene_text(const std::string& text, const std::string& name, const std::vector<std::string>& overrides) {
  toml::table root;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    std::ostringstream msg;
    msg << name << ":" << e.source().begin.line << ":" << e.source().begin.column
        << ": not valid TOML: " << e.description();
    throw InputError(msg.str());
  }
  return read_scene(root, name, overrides);
}

Scene read_scene_file(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path, std::ios::binary);
  if (!in || std::filesystem::is_directory(path))
    throw InputError(path + ": cannot open the scene file (does it exist and is it readable?)");
  // A scene is a few kilobytes; reading stops past a limit, so that a wrong path (/dev/zero, a data file) is
  // refused at once instead of filling the memory.
  constexpr std::size_t kLargestScene = 16u << 20;
  std::string text(kLargestScene + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > kLargestScene)
    throw InputError(path + ": not a scene file: longer than " + std::to_string(kLargestScene >> 20) +
                     " MiB (a scene is a TOML text of a few kilobytes)");
  return read_scene_text(text, path, overrides);
}

namespace {
// Sets the reader's deferral for one read.
struct DeferParticleFiles {
  explicit DeferParticleFiles(bool on) { g_defer_particle_files = on; }
  ~DeferParticleFiles() { g_defer_particle_files = false; }
};
}  // namespace

Scene read_scene_file(const std::string& path, const std::vector<std::string>& overrides,
                      const SceneReadOptions& options) {
  const DeferParticleFiles defer(options.defer_particle_files);
  return read_scene_file(path, overrides);
}

Scene read_scene_text(const std::string& text, const std::string& name, const std::vector<std::string>& overrides,
                      const SceneReadOptions& options) {
  const DeferParticleFiles defer(options.defer_particle_files);
  return read_scene_text(text, name, overrides);
}

}  // namespace numfrac
