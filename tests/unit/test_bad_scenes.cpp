// Bad scenes: every one must fail with an InputError (never another exception) whose message tells the
// user where (file, line, dotted key) and what was expected. Table-driven: one row per bad scene.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>  // getpid: a temporary file name no other test run uses

#include "io/scene_reader.hpp"
#include "support/scene_text.hpp"

namespace numfrac {
namespace {

using testing::auto_steps;
using testing::box_geometry;
using testing::fixed_group;
using testing::ice;
using testing::lattice_table;
using testing::rock;

// A valid 2D scene; the rows below break it one edit at a time. Its line 5 is "young = 1.0e9".
const std::string plate = "dimension = 2\ngravity = [0.0, -9.81]\n" + ice() + lattice_table("triangular", "0.1") +
                          box_geometry("0.0, 0.0", "1.0, 0.5") + fixed_group("clamp", "-1.0, -1.0", "0.01, 1.0") +
                          auto_steps(100) + "[output]\nsnapshot_every = 10\n";

// The sphere cut out of `block`.
const std::string hole = "{ type = \"sphere\", center = [0.05, 0.025, 0.025], radius = 0.01 }";

// A valid 3D scene with the optional tables present (bonding, subtract, end_time).
const std::string block = "dimension = 3\ngravity = [0.0, 0.0, -9.81]\n" + rock() + lattice_table("fcc", "0.01") +
                          box_geometry("0.0, 0.0, 0.0", "0.1, 0.05, 0.05", "subtract = [ " + hole + " ]\n") +
                          "[bonding]\ncutoff = 1.1\nlaw = \"shear_beam\"\n[time]\ndt = \"auto\"\nend_time = 0.01\n";

// Replaces the first occurrence of `from` (which must be there: otherwise the scene stays valid and the
// row fails with "did not throw", so a mistyped row cannot pass).
std::string with(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}
std::string without(const std::string& text, const std::string& line) { return with(text, line + "\n", ""); }

struct BadScene {
  std::string name;                    // test name
  std::string toml;                    // scene text, read as "bad.toml"
  std::vector<std::string> overrides;  // --set assignments
  std::vector<std::string> expected;   // substrings the message must contain
  std::string line_of;                 // if set: the message gives the line of the first line containing this
  std::string source = "bad.toml";     // where the error is: the file, or the --set for command-line mistakes
};

// "bad.toml:N:" for the first line of `text` that contains `fragment` (0 if none, which fails the row).
std::string location_of(const std::string& text, const std::string& fragment) {
  const auto at = text.find(fragment);
  const long line = at == std::string::npos ? 0 : 1 + std::count(text.begin(), text.begin() + at, '\n');
  return "bad.toml:" + std::to_string(line) + ":";
}

// Whether the message has "bad.toml:" followed by a line number.
bool gives_a_line(const std::string& message) {
  for (auto at = message.find("bad.toml:"); at != std::string::npos; at = message.find("bad.toml:", at + 1))
    if (at + 9 < message.size() && std::isdigit(static_cast<unsigned char>(message[at + 9]))) return true;
  return false;
}

std::vector<BadScene> bad_scenes() {
  const std::string two_materials =
      with(plate, "[lattice]", "[materials.snow]\ndensity = 300.0\nyoung = 1.0e7\npoisson = 0.1\n[lattice]");
  const std::string shaker = with(plate, "fixed = true", "velocity_amplitude = [0.0, 0.01]");
  return {
      // Invalid TOML: line and column of the offending character.
      {"SyntaxMissingValue", with(plate, "young = 1.0e9", "young ="), {}, {"bad.toml:5:8: not valid TOML"}, ""},
      {"SyntaxUnterminatedString", with(plate, "\"triangular\"", "\"triangular"), {}, {"not valid TOML"}, "type ="},
      {"SyntaxDuplicateKey",
       with(plate, "young = 1.0e9", "young = 1.0e9\nyoung = 2.0e9"),
       {},
       {"not valid TOML"},
       "young = 2.0e9"},
      {"SyntaxDuplicateTable", plate + "[ time ]\nsafety = 0.3\n", {}, {"not valid TOML"}, "[ time ]"},

      // Missing required keys. A missing key has no line of its own; a missing key inside a table gives
      // the table's line.
      {"MissingDimension", without(plate, "dimension = 2"), {}, {"'dimension'", "missing", "2 or 3"}, ""},
      {"MissingMaterials",
       without(without(without(without(plate, "[materials.ice]"), "density = 910.0"), "young = 1.0e9"),
               "poisson = 0.3"),
       {},
       {"'materials'", "missing", "a table"},
       ""},
      {"MissingLattice",
       without(without(without(plate, "[lattice]"), "type = \"triangular\""), "spacing = 0.1"),
       {},
       {"'lattice'", "missing", "[lattice] table", "[packing] table"},
       ""},
      {"MissingGeometry",
       without(without(plate, "[geometry]"), "shape = { type = \"box\", min = [0.0, 0.0], max = [1.0, 0.5] }"),
       {},
       {"'geometry'", "missing", "a table"},
       ""},
      {"MissingTime",
       without(without(without(plate, "[time]"), "dt = \"auto\""), "steps = 100"),
       {},
       {"'time'", "missing", "a table"},
       ""},
      {"MissingDt",
       without(plate, "dt = \"auto\""),
       {},
       {"'time.dt'", "missing", "\"auto\" or a positive number (s)"},
       "[time]"},
      {"MissingDensity",
       without(plate, "density = 910.0"),
       {},
       {"'materials.ice.density'", "missing", "positive number (kg/m^3)"},
       "[materials.ice]"},
      {"MissingShape",
       without(plate, "shape = { type = \"box\", min = [0.0, 0.0], max = [1.0, 0.5] }"),
       {},
       {"'geometry.shape'", "missing", "a shape table"},
       "[geometry]"},
      {"MissingBoxMax",
       with(plate, ", max = [1.0, 0.5] }", " }"),
       {},
       {"'geometry.shape.max'", "missing", "an array of 2 numbers (m)"},
       "shape ="},
      {"MissingGroupRegion",
       without(plate, "region = { type = \"box\", min = [-1.0, -1.0], max = [0.01, 1.0] }"),
       {},
       {"'groups.clamp.region'", "missing", "a shape table"},
       "[groups.clamp]"},
      {"NeitherEndTimeNorSteps",
       without(plate, "steps = 100"),
       {},
       {"'time.", "exactly one of end_time (s) and steps"},
       "[time]"},
      {"BothEndTimeAndSteps",
       with(plate, "steps = 100", "steps = 100\nend_time = 1.0"),
       {},
       {"'time.", "exactly one of end_time (s) and steps"},
       "[time]"},
      {"OutputNotATable",
       with(without(plate, "[output]\nsnapshot_every = 10"), "dimension = 2", "dimension = 2\noutput = \"none\""),
       {},
       {"'output'", "expected a table", "the string \"none\""},
       "output ="},
      {"EmptyMaterials",
       with(block, "[materials.rock]\ndensity = 2500.0\nyoung = 3.0e9\npoisson = 0.2", "[materials]"),
       {},
       {"'materials'", "at least one [materials.NAME] table"},
       "[materials]"},

      // Wrong types.
      {"StringForNumber",
       with(plate, "young = 1.0e9", "young = \"stiff\""),
       {},
       {"'materials.ice.young'", "positive number (Pa)", "the string \"stiff\""},
       "young ="},
      {"NumberForString",
       with(plate, "type = \"triangular\"", "type = 3"),
       {},
       {"'lattice.type'", "\"triangular\"", "the integer 3"},
       "type = 3"},
      {"StringForDimension",
       with(plate, "dimension = 2", "dimension = \"2\""),
       {},
       {"'dimension'", "2 or 3"},
       "dimension ="},
      {"FloatForInteger",
       with(plate, "steps = 100", "steps = 100.5"),
       {},
       {"'time.steps'", "a positive integer", "100.5"},
       "steps ="},
      {"StringForBoolean",
       with(plate, "fixed = true", "fixed = \"yes\""),
       {},
       {"'groups.clamp.fixed'", "true or false", "the string \"yes\""},
       "fixed ="},
      {"Vector3In2D",
       with(plate, "gravity = [0.0, -9.81]", "gravity = [0.0, 0.0, -9.81]"),
       {},
       {"'gravity'", "an array of 2 numbers (m/s^2)", "3 elements"},
       "gravity ="},
      {"Vector2In3D",
       with(block, "min = [0.0, 0.0, 0.0]", "min = [0.0, 0.0]"),
       {},
       {"'geometry.shape.min'", "an array of 3 numbers (m)", "2 elements"},
       "shape ="},
      {"NumberForVector",
       with(plate, "gravity = [0.0, -9.81]", "gravity = -9.81"),
       {},
       {"'gravity'", "an array of 2 numbers (m/s^2)", "-9.81"},
       "gravity ="},
      {"NonNumberVectorElement",
       with(plate, "max = [1.0, 0.5]", "max = [1.0, \"wide\"]"),
       {},
       {"'geometry.shape.max'", "an array of 2 numbers (m)", "element 1", "the string \"wide\""},
       "shape ="},
      {"MaterialNotATable",
       with(plate, "[lattice]", "[materials]\nsnow = 1\n[lattice]"),
       {},
       {"'materials.snow'", "expected a table", "the integer 1"},
       "snow ="},
      {"SubtractNotAnArray",
       with(block, "[ " + hole + " ]", hole),
       {},
       {"'geometry.subtract'", "an array of shape tables"},
       "subtract ="},
      // The key of a bad array element is its full path, as in "geometry.subtract.0.radius".
      {"SubtractElementNotATable",
       with(block, "subtract = [ {", "subtract = [ 5, {"),
       {},
       {"'geometry.subtract.0'", "a shape table"},
       "subtract ="},

      // Out-of-range values.
      {"NegativeDensity",
       with(plate, "density = 910.0", "density = -910.0"),
       {},
       {"'materials.ice.density'", "positive number (kg/m^3)", "-910"},
       "density ="},
      {"NegativeYoung",
       with(plate, "young = 1.0e9", "young = -1.0e9"),
       {},
       {"bad.toml:5:", "'materials.ice.young'", "positive number (Pa)"},
       "young ="},
      {"ZeroYoung",
       with(plate, "young = 1.0e9", "young = 0"),
       {},
       {"'materials.ice.young'", "positive number (Pa)"},
       "young ="},
      {"InfiniteYoung",
       with(plate, "young = 1.0e9", "young = inf"),
       {},
       {"'materials.ice.young'", "positive number (Pa)", "inf"},
       "young ="},
      {"NanYoung",
       with(plate, "young = 1.0e9", "young = nan"),
       {},
       {"'materials.ice.young'", "positive number (Pa)", "nan"},
       "young ="},
      {"PoissonHalf",
       with(plate, "poisson = 0.3", "poisson = 0.5"),
       {},
       {"'materials.ice.poisson'", "a number in (-1, 0.5)"},
       "poisson ="},
      {"PoissonMinusOne",
       with(plate, "poisson = 0.3", "poisson = -1"),
       {},
       {"'materials.ice.poisson'", "a number in (-1, 0.5)"},
       "poisson ="},
      {"NegativeDamping",
       with(plate, "poisson = 0.3", "poisson = 0.3\ndamping = -1.0"),
       {},
       {"'materials.ice.damping'", "non-negative number (1/s)"},
       "damping ="},
      {"DimensionFour",
       with(plate, "dimension = 2", "dimension = 4"),
       {},
       {"'dimension'", "2 or 3", "4"},
       "dimension ="},
      {"DimensionOne", with(plate, "dimension = 2", "dimension = 1"), {}, {"'dimension'", "2 or 3"}, "dimension ="},
      // 2^32 + 2 must not wrap around to 2 when narrowed to int.
      {"DimensionHuge",
       with(plate, "dimension = 2", "dimension = 4294967298"),
       {},
       {"'dimension'", "2 or 3"},
       "dimension ="},
      {"ZeroSpacing",
       with(plate, "spacing = 0.1", "spacing = 0"),
       {},
       {"'lattice.spacing'", "positive number (m)"},
       "spacing ="},
      {"ZeroThickness",
       with(plate, "spacing = 0.1", "spacing = 0.1\nthickness = 0.0"),
       {},
       {"'lattice.thickness'", "positive number (m)"},
       "thickness ="},
      {"CutoffOne",
       with(block, "cutoff = 1.1", "cutoff = 1.0"),
       {},
       {"'bonding.cutoff'", "a number in (1, 1.4)"},
       "cutoff ="},
      {"CutoffTooLong",
       with(block, "cutoff = 1.1", "cutoff = 1.4"),
       {},
       {"'bonding.cutoff'", "a number in (1, 1.4)"},
       "cutoff ="},
      {"SafetyZero",
       with(plate, "dt = \"auto\"", "dt = \"auto\"\nsafety = 0.0"),
       {},
       {"'time.safety'", "a number in (0, 1]"},
       "safety ="},
      {"SafetyAboveOne",
       with(plate, "dt = \"auto\"", "dt = \"auto\"\nsafety = 1.5"),
       {},
       {"'time.safety'", "a number in (0, 1]"},
       "safety ="},
      {"NegativeDt",
       with(plate, "dt = \"auto\"", "dt = -1e-6"),
       {},
       {"'time.dt'", "\"auto\" or a positive number (s)"},
       "dt ="},
      {"ZeroDt",
       with(plate, "dt = \"auto\"", "dt = 0.0"),
       {},
       {"'time.dt'", "\"auto\" or a positive number (s)"},
       "dt ="},
      {"FastDt",
       with(plate, "dt = \"auto\"", "dt = \"fast\""),
       {},
       {"'time.dt'", "\"auto\" or a positive number (s)", "the string \"fast\""},
       "dt ="},
      {"ZeroSteps",
       with(plate, "steps = 100", "steps = 0"),
       {},
       {"'time.steps'", "a positive integer", "the integer 0"},
       "steps ="},
      {"NegativeEndTime",
       with(block, "end_time = 0.01", "end_time = -0.01"),
       {},
       {"'time.end_time'", "a positive number (s)"},
       "end_time ="},
      {"ZeroSnapshotEvery",
       with(plate, "snapshot_every = 10", "snapshot_every = 0"),
       {},
       {"'output.snapshot_every'", "a positive integer (steps)"},
       "snapshot_every ="},
      {"NegativeDiagnosticsEvery",
       with(plate, "snapshot_every = 10", "diagnostics_every = -5"),
       {},
       {"'output.diagnostics_every'", "a positive integer (steps)"},
       "diagnostics_every ="},
      {"ZeroProgressSeconds",
       with(plate, "snapshot_every = 10", "progress_seconds = 0"),
       {},
       {"'output.progress_seconds'", "a positive number (s)"},
       "progress_seconds ="},
      {"ZeroRadius",
       with(block, "radius = 0.01", "radius = 0.0"),
       {},
       {"'geometry.subtract.0.radius'", "a positive number (m)"},
       "subtract ="},

      // Unknown keys, at every level, with the keys that level knows.
      {"UnknownTopKey",
       with(plate, "gravity =", "gravty ="),
       {},
       {"'gravty'", "unknown key", "gravity", "dimension", "materials", "lattice", "geometry", "bonding", "groups",
        "time", "output"},
       "gravty ="},
      {"UnknownMaterialKey",
       with(plate, "poisson = 0.3", "poisson = 0.3\ncolour = \"white\""),
       {},
       {"'materials.ice.colour'", "unknown key", "density", "young", "poisson", "damping"},
       "colour ="},
      {"UnknownLatticeKey",
       with(plate, "spacing = 0.1", "spacing = 0.1\norientation = 0.0"),
       {},
       {"'lattice.orientation'", "unknown key", "type", "spacing", "material", "thickness"},
       "orientation ="},
      // thickness belongs to 2D plates only.
      {"ThicknessIn3D",
       with(block, "spacing = 0.01", "spacing = 0.01\nthickness = 0.01"),
       {},
       {"'lattice.thickness'", "unknown key"},
       "thickness ="},
      {"UnknownGeometryKey",
       with(plate, "[groups.clamp]", "holes = []\n[groups.clamp]"),
       {},
       {"'geometry.holes'", "unknown key", "shape", "subtract"},
       "holes ="},
      {"UnknownShapeKey",
       with(plate, "max = [1.0, 0.5] }", "max = [1.0, 0.5], radius = 1.0 }"),
       {},
       {"'geometry.shape.radius'", "unknown key", "type", "min", "max"},
       "shape ="},
      {"UnknownBondingKey",
       with(block, "law = \"shear_beam\"", "law = \"shear_beam\"\nstrength = 1.0"),
       {},
       {"'bonding.strength'", "unknown key", "cutoff", "law"},
       "strength ="},
      // A fixed group must still list the other kinds' keys: a misspelt "velocity" must be findable.
      {"UnknownGroupKey",
       with(plate, "fixed = true", "fixed = true\nveloctiy = [1.0, 0.0]"),
       {},
       {"'groups.clamp.veloctiy'", "unknown key", "region", "fixed", "velocity", "force"},
       "veloctiy ="},
      {"UnknownTimeKey",
       with(plate, "steps = 100", "steps = 100\nstop = 3"),
       {},
       {"'time.stop'", "unknown key", "dt", "safety", "steps", "end_time"},
       "stop ="},
      {"UnknownOutputKey",
       with(plate, "snapshot_every = 10", "snapshot_evry = 10"),
       {},
       {"'output.snapshot_evry'", "unknown key", "snapshot_every", "diagnostics_every", "snapshots",
        "progress_seconds"},
       "snapshot_evry ="},

      // Lattice and shapes that do not fit the dimension or do not make sense.
      {"FccIn2D",
       with(plate, "\"triangular\"", "\"fcc\""),
       {},
       {"'lattice.type'", "\"triangular\"", "in 2D", "\"fcc\""},
       "type = \"fcc\""},
      {"TriangularIn3D",
       with(block, "\"fcc\"", "\"triangular\""),
       {},
       {"'lattice.type'", "\"fcc\" or \"simple_cubic\"", "\"triangular\""},
       "type = \"triangular\""},
      {"CylinderIn2D",
       with(plate, "shape = { type = \"box\", min = [0.0, 0.0], max = [1.0, 0.5] }",
            "shape = { type = \"cylinder\", from = [0.0, 0.0], to = [1.0, 0.0], radius = 0.1 }"),
       {},
       {"'geometry.shape.type'", "in 2D", "\"cylinder\""},
       "shape ="},
      {"UnknownShapeType",
       with(block, "type = \"sphere\"", "type = \"ball\""),
       {},
       {"'geometry.subtract.0.type'", "\"box\", \"sphere\" or \"cylinder\"", "\"ball\""},
       "subtract ="},
      {"BoxMaxBelowMin",
       with(plate, "max = [1.0, 0.5]", "max = [1.0, -0.5]"),
       {},
       {"'geometry.shape.max'", "exceed min"},
       "shape ="},
      {"BoxFlat",
       with(block, "max = [0.1, 0.05, 0.05]", "max = [0.1, 0.05, 0.0]"),
       {},
       {"'geometry.shape.max'", "exceed min"},
       "shape ="},
      {"CylinderWithoutLength",
       with(block, hole, "{ type = \"cylinder\", from = [0.0, 0.0, 0.0], to = [0.0, 0.0, 0.0], radius = 0.01 }"),
       {},
       {"'geometry.subtract.0.to'", "differ from 'from'"},
       "subtract ="},
      // The message must name the materials there are.
      {"LatticeMaterialMissing",
       with(plate, "spacing = 0.1", "spacing = 0.1\nmaterial = \"snow\""),
       {},
       {"'lattice.material'", "\"snow\"", "\"ice\""},
       "material ="},
      {"TwoMaterialsWithoutLatticeMaterial",
       two_materials,
       {},
       {"'lattice.material'", "missing", "the name of a [materials.NAME] table"},
       "[lattice]"},
      {"UnknownBondLaw",
       with(block, "\"shear_beam\"", "\"linear_spring\""),
       {},
       {"'bonding.law'", "\"shear_beam\"", "linear_spring"},
       "law ="},

      // Groups: exactly one kind, and sinusoidal velocities need a frequency.
      {"GroupWithoutKind", without(plate, "fixed = true"), {}, {"'groups.clamp", "exactly one of"}, "[groups.clamp]"},
      {"GroupNotFixed",
       with(plate, "fixed = true", "fixed = false"),
       {},
       {"'groups.clamp", "exactly one of"},
       "[groups.clamp]"},
      {"GroupFixedAndForce",
       with(plate, "fixed = true", "fixed = true\nforce = [1.0, 0.0]"),
       {},
       {"'groups.clamp", "exactly one of"},
       "[groups.clamp]"},
      {"GroupVelocityAndForce",
       with(plate, "fixed = true", "velocity = [1.0, 0.0]\nforce = [1.0, 0.0]"),
       {},
       {"'groups.clamp", "exactly one of"},
       "[groups.clamp]"},
      // A displacement table whose times do not increase (docs/scene-file.md, Time functions).
      {"TableTimesNotIncreasing",
       with(plate, "fixed = true",
            "x = { displacement = { type = \"table\", points = [[0.0, 0.0], [2.0e-3, 1.0e-5], [1.0e-3, 2.0e-5]] } }"),
       {},
       {"'groups.clamp.x", "the times must increase strictly; element 2 has t = 0.001"},
       ""},
      {"AmplitudeWithoutFrequency",
       shaker,
       {},
       {"'groups.clamp.frequency'", "missing", "a positive number (Hz)"},
       "[groups.clamp]"},
      {"NegativeFrequency",
       with(shaker, "velocity_amplitude = [0.0, 0.01]", "velocity_amplitude = [0.0, 0.01]\nfrequency = -5.0"),
       {},
       {"'groups.clamp.frequency'", "a positive number (Hz)"},
       "frequency ="},
      {"StringPhase",
       with(shaker, "velocity_amplitude = [0.0, 0.01]",
            "velocity_amplitude = [0.0, 0.01]\nfrequency = 5.0\nphase = \"zero\""),
       {},
       {"'groups.clamp.phase'", "a number (rad)"},
       "phase ="},
      {"GroupForceWrongLength",
       with(plate, "fixed = true", "force = [1.0, 0.0, 0.0]"),
       {},
       {"'groups.clamp.force'", "an array of 2 numbers (N, total on the group)"},
       "force ="},

      // --set mistakes in the assignment itself are the command line's, not the file's.
      {"SetWithoutEquals", plate, {"lattice.spacing"}, {"key.path=value"}, "", "--set 'lattice.spacing'"},
      {"SetWithoutKey", plate, {"=0.2"}, {"key.path=value"}, "", "--set '=0.2'"},
      {"SetEmptyComponent", plate, {"lattice..spacing=0.2"}, {"empty component"}, "", "--set 'lattice..spacing=0.2'"},
      {"SetLeadingDot", plate, {".dimension=3"}, {"empty component"}, "", "--set '.dimension=3'"},
      // "lattice.spacing." must not silently set lattice.spacing.
      {"SetTrailingDot", plate, {"lattice.spacing.=0.02"}, {"empty component"}, "", "--set 'lattice.spacing.=0.02'"},
      {"SetIndexPastArray",
       block,
       {"geometry.subtract.1.radius=0.02"},
       {"index 1 out of range"},
       "",
       "--set 'geometry.subtract.1.radius=0.02'"},
      {"SetLastIndexPastArray",
       block,
       {"geometry.shape.min.3=0.0"},
       {"index 3 out of range"},
       "",
       "--set 'geometry.shape.min.3=0.0'"},
      // A component that is not a number must not be read as index 0.
      {"SetNonNumericIndex",
       block,
       {"geometry.subtract.first.radius=0.02"},
       {"index"},
       "",
       "--set 'geometry.subtract.first.radius=0.02'"},
      {"SetChildOfNumber", plate, {"lattice.spacing.x=1"}, {"not a table"}, "", "--set 'lattice.spacing.x=1'"},
      // The component that is not a table is "spacing", not the "a" below it.
      {"SetGrandchildOfNumber",
       plate,
       {"lattice.spacing.a.b=1"},
       {"spacing' is not a table"},
       "",
       "--set 'lattice.spacing.a.b=1'"},

      // Bad values given with --set: reported against the key, flagged as from --set, with no line of the file.
      {"SetBadNumber",
       plate,
       {"materials.ice.young=-5"},
       {"'materials.ice.young'", "positive number (Pa)", "from --set"},
       ""},
      {"SetBadQuotedString",
       plate,
       {"materials.ice.young=\"stiff\""},
       {"'materials.ice.young'", "positive number (Pa)", "from --set"},
       ""},
      {"SetBadBareWord", plate, {"lattice.type=cubic"}, {"'lattice.type'", "\"cubic\"", "from --set"}, ""},
      {"SetBadArray", plate, {"gravity=[0, 0, -1]"}, {"'gravity'", "an array of 2 numbers", "from --set"}, ""},
      {"SetBadNewTable", plate, {"bonding.cutoff=2"}, {"'bonding.cutoff'", "a number in (1, 1.4)", "from --set"}, ""},
      {"SetUnknownKey", plate, {"time.stop=3"}, {"'time.stop'", "unknown key", "from --set"}, ""},
      // Fracture: both strengths or neither; disorder in [0, 1) and only with strengths.
      {"OnlyTensileStrength",
       with(plate, "poisson = 0.3", "poisson = 0.3\ntensile_strength = 1.0e6"),
       {},
       {"'materials.ice.tensile_strength'", "give both tensile_strength and shear_strength"},
       "tensile_strength"},
      {"NegativeShearStrength",
       with(plate, "poisson = 0.3", "poisson = 0.3\ntensile_strength = 1.0e6\nshear_strength = -1.0"),
       {},
       {"'materials.ice.shear_strength'", "a positive number (Pa)"},
       "shear_strength"},
      {"DisorderOne",
       with(plate, "poisson = 0.3",
            "poisson = 0.3\ntensile_strength = 1.0e6\nshear_strength = 1.0e6\nstrength_disorder = 1.0"),
       {},
       {"'materials.ice.strength_disorder'", "[0, 1)"},
       "strength_disorder"},
      {"DisorderWithoutStrength",
       with(plate, "poisson = 0.3", "poisson = 0.3\nstrength_disorder = 0.2"),
       {},
       {"'materials.ice.strength_disorder'", "needs tensile_strength"},
       "strength_disorder"},
      {"FractureUnknownCriterion",
       plate + "[fracture]\ncriterion = \"average\"\n",
       {},
       {"'fracture.criterion'", "\"bond\" or \"particle\""},
       "criterion ="},
      // Contacts and walls.
      {"ContactUnknownModel",
       plate + "[contacts]\nmodel = \"hooke\"\n",
       {},
       {"'contacts.model'", "\"linear\" or \"hertz\""},
       "model ="},
      {"ContactHertzIn2D",
       plate + "[contacts]\nmodel = \"hertz\"\n",
       {},
       {"'contacts.model'", "3D contact law"},
       "model ="},
      {"ContactNegativeRollingFriction",
       plate + "[contacts]\nrolling_friction = -0.1\n",
       {},
       {"'contacts.rolling_friction'", "a non-negative number"},
       "rolling_friction"},
      {"ContactRestitutionZero",
       plate + "[contacts]\nrestitution = 0.0\n",
       {},
       {"'contacts.restitution'", "(0, 1]"},
       "restitution"},
      {"ContactHertzWithStiffness",
       with(block, "[time]", "[contacts]\nmodel = \"hertz\"\nstiffness = 1.0e5\n[time]"),
       {},
       {"'contacts.stiffness'", "young and poisson"},
       "stiffness"},
      {"BondPrecisionUnknown",
       with(block, "law = \"shear_beam\"", "law = \"shear_beam\"\nprecision = \"float16\""),
       {},
       {"'bonding.precision'", "expected \"float64\"", "float16"},
       "precision ="},
      {"BondPrecisionFloat32Removed",
       with(block, "law = \"shear_beam\"", "law = \"shear_beam\"\nprecision = \"float32\""),
       {},
       {"'bonding.precision'", "\"float32\" was removed", "gained energy", "use \"float64\""},
       "precision ="},
      {"BondPrecisionFloat32RemovedIn2D",
       plate + "[bonding]\nprecision = \"float32\"\n",
       {},
       {"'bonding.precision'", "\"float32\" was removed"},
       "precision ="},
      {"BondPrecisionInABondType",
       with(block, "law = \"shear_beam\"",
            "law = \"shear_beam\"\n[bonding.types.soft]\nregion = { type = \"sphere\", center = [0.0, 0.0, 0.0], "
            "radius = 0.02 }\nprecision = \"float64\""),
       {},
       {"'bonding.types.soft.precision'", "unknown key"},
       "precision ="},
      {"BondLoadsUnknown",
       with(block, "law = \"shear_beam\"", "law = \"shear_beam\"\nloads = \"cached\""),
       {},
       {"'bonding.loads'", "\"stored\" or \"streamed\"", "cached"},
       "loads ="},
      {"BondLoadsRecomputedRemoved",
       with(block, "law = \"shear_beam\"", "law = \"shear_beam\"\nloads = \"recomputed\""),
       {},
       {"'bonding.loads'", "\"recomputed\" was removed", "\"streamed\" keeps the same data", "same bits at lower cost"},
       "loads ="},
      {"BondLoadsRecomputedRemovedFromTheCommandLine",
       block,
       {"bonding.loads=\"recomputed\""},
       {"'bonding.loads'", "\"recomputed\" was removed", "from --set"},
       ""},
      {"BondLoadsStreamedWithParticleCriterion",
       plate + "[bonding]\nloads = \"streamed\"\n[fracture]\ncriterion = \"particle\"\n",
       {},
       {"'fracture.criterion'", "bonding.loads = \"streamed\" does not keep"},
       "criterion ="},
      {"WallWithoutContacts",
       plate + "[walls.floor]\npoint = [0.0, 0.0]\nnormal = [0.0, 1.0]\n",
       {},
       {"'walls.floor", "need a [contacts] table"},
       ""},
      {"WallZeroNormal",
       plate + "[contacts]\n[walls.floor]\npoint = [0.0, 0.0]\nnormal = [0.0, 0.0]\n",
       {},
       {"'walls.floor.normal'", "non-zero vector"},
       "normal ="},
      {"IntegerBeyondExactDoubles",
       with(plate, "gravity = [0.0, -9.81]", "gravity = [0.0, -9007199254740993]"),
       {},
       {"'gravity'", "-9007199254740993", "beyond +-2^53", "write it as a float"},
       "gravity ="},
      {"IntegerBeyondExactDoublesInANumberKey",
       with(plate, "young = 1.0e9", "young = 20000000000000000"),
       {},
       {"'materials.ice.young'", "20000000000000000", "beyond +-2^53"},
       "young ="},
      {"PoissonBeyondExactDoubles",
       with(plate, "poisson = 0.3", "poisson = 9007199254740993"),
       {},
       {"'materials.ice.poisson'", "9007199254740993", "beyond +-2^53", "write it as a float"},
       "poisson ="},
      {"PoissonNotANumber",
       with(plate, "poisson = 0.3", "poisson = nan"),
       {},
       {"'materials.ice.poisson'", "expected a number in (-1, 0.5)", "got the number nan"},
       "poisson ="},
      {"PoissonInfinite",
       with(plate, "poisson = 0.3", "poisson = -inf"),
       {},
       {"'materials.ice.poisson'", "expected a number in (-1, 0.5)", "got the number -inf"},
       "poisson ="},
      {"LongStringIsCutInTheMessage",
       with(plate, "type = \"triangular\"", "type = \"" + std::string(100000, 'x') + "\""),
       {},
       {"'lattice.type'", "(100000 characters)"},
       ""},
      {"WeibullModulusBelowOne",
       with(plate, "young = 1.0e9",
            "young = 1.0e9\ntensile_strength = 1.0e6\nshear_strength = 1.0e6\n"
            "strength_factor = { distribution = \"weibull\", modulus = 1e-6 }"),
       {},
       {"'materials.ice.strength_factor.modulus'", "at least 1"},
       "modulus ="},
      // Absurd material values and sizes (the critical step would underflow to 0 or overflow).
      {"DensitySubnormal",
       with(plate, "density = 910.0", "density = 5e-324"),
       {},
       {"'materials.ice.density'", "from 1e-6 to 1e8"},
       "density ="},
      {"DensityAstronomical",
       with(plate, "density = 910.0", "density = 1e300"),
       {},
       {"'materials.ice.density'", "from 1e-6 to 1e8"},
       "density ="},
      {"YoungFarBelowAnyMaterial",
       with(plate, "young = 1.0e9", "young = 1e-300"),
       {},
       {"'materials.ice.young'", "from 1e-6 to 1e15"},
       "young ="},
      {"SpacingBelowANanometre",
       with(plate, "spacing = 0.1", "spacing = 1e-12"),
       {},
       {"'lattice.spacing'", "from 1e-9 to 1e6"},
       "spacing ="},
      {"SnapshotFieldUnknown",
       plate + "snapshot_fields = [\"position\", \"speed\"]\n",
       {},
       {"'output.snapshot_fields'", "unknown field \"speed\"", "\"velocity\"", "\"displacement\"", "\"bonds\""},
       "snapshot_fields ="},
      {"SnapshotFieldsNotStrings",
       plate + "snapshot_fields = [1]\n",
       {},
       {"'output.snapshot_fields'", "expected a string", "the valid names are"},
       "snapshot_fields ="},
      {"SnapshotRegionBadShape",
       plate + "snapshot_region = { type = \"cube\" }\n",
       {},
       {"'output.snapshot_region.type'", "\"box\""},
       "snapshot_region ="},
      {"ProbeWithoutRegion",
       plate + "[probes.mid]\nevery = 10\n",
       {},
       {"'probes.mid.region'", "missing; expected a shape table"},
       ""},
      {"ProbeEveryZero",
       plate + "[probes.mid]\nregion = { type = \"box\", min = [0.0, 0.0], max = [1.0, 0.5] }\nevery = 0\n",
       {},
       {"'probes.mid.every'", "a positive integer"},
       "every = 0"},
      {"ProbePlaneWithoutNormal",
       plate + "[probes.mid]\nregion = { type = \"box\", min = [0.0, 0.0], max = [1.0, 0.5] }\n"
               "plane_point = [0.5, 0.0]\n",
       {},
       {"'probes.mid.plane_normal'", "both plane_point (m) and plane_normal"},
       ""},
      {"ProbeZeroNormal",
       plate + "[probes.mid]\nregion = { type = \"box\", min = [0.0, 0.0], max = [1.0, 0.5] }\n"
               "plane_point = [0.5, 0.0]\nplane_normal = [0.0, 0.0]\n",
       {},
       {"'probes.mid.plane_normal'", "non-zero vector"},
       "plane_normal ="},
      {"ProbeUnknownKey",
       plate + "[probes.mid]\nregion = { type = \"box\", min = [0.0, 0.0], max = [1.0, 0.5] }\nquantity = \"x\"\n",
       {},
       {"'probes.mid.quantity'", "unknown key"},
       "quantity ="},
      {"ProbeNameWithComma",
       plate + "[probes.\"a,b\"]\nregion = { type = \"box\", min = [0.0, 0.0], max = [1.0, 0.5] }\n",
       {},
       {"'probes.a,b'", "no commas"},
       ""},
      // Periodic boundaries (docs/models/periodic.md): each periodic edge a whole number of lattice cells, and
      // the message says which lengths would fit (triangular 0.1: sqrt(3) x 0.1 m along y).
      {"PeriodicAxisNotWholeCells",
       with(plate, "[groups.clamp]", "periodic = [\"x\", \"y\"]\n[groups.clamp]"),
       {},
       {"'geometry.shape'", "periodic axis y", "not a whole number of lattice cells",
        "0.3464101615 m (2 cells) or 0.5196152423 m (3 cells) would fit"},
       "shape ="},
      {"PeriodicFccAxisNotWholeCells",
       with(block, "subtract = [", "periodic = [\"x\"]\nsubtract = ["),
       {},
       {"'geometry.shape'", "periodic axis x", "0.09899494937 m (7 cells) or 0.113137085 m (8 cells) would fit"},
       "shape ="},
      {"PeriodicUnknownAxis",
       with(plate, "[groups.clamp]", "periodic = [\"w\"]\n[groups.clamp]"),
       {},
       {"'geometry.periodic'", "axis names from \"x\", \"y\"", "element 0 is \"w\""},
       "periodic ="},
      {"PeriodicZIn2D",
       with(plate, "[groups.clamp]", "periodic = [\"z\"]\n[groups.clamp]"),
       {},
       {"'geometry.periodic'", "element 0 is \"z\""},
       "periodic ="},
      {"PeriodicAxisTwice",
       with(plate, "[groups.clamp]", "periodic = [\"x\", \"x\"]\n[groups.clamp]"),
       {},
       {"'geometry.periodic'", "listed twice"},
       "periodic ="},
      {"PeriodicEdgeShorterThanTwoReaches",
       with(with(plate, "max = [1.0, 0.5]", "max = [0.2, 0.5]"), "[groups.clamp]",
            "periodic = [\"x\"]\n[groups.clamp]"),
       {},
       {"'geometry.shape'", "periodic axis x", "longer than twice the bonds' reach"},
       ""},
      {"ShearRateWithoutPeriodicXY",
       with(plate, "[groups.clamp]", "shear_rate = 1.0\n[groups.clamp]"),
       {},
       {"'geometry.shear_rate'", "needs periodic"},
       "shear_rate ="},
      {"PeriodicWithStreamedLoads",
       with(plate, "[groups.clamp]", "periodic = [\"x\"]\n[bonding]\nloads = \"streamed\"\n[groups.clamp]"),
       {},
       {"'bonding.loads'", "periodic boundaries need loads = \"stored\""},
       ""},
      {"PeriodicEdgeShorterThanTwoContactReaches",
       with(plate, "[groups.clamp]", "periodic = [\"x\"]\n[contacts]\nskin = 5.0\n[groups.clamp]"),
       {},
       {"'geometry.shape'", "periodic axis x", "longer than twice the contact reach", "0.6 m"},
       ""},
      // The ocean and the bed (docs/models/water-pressure.md, drag.md, basal-friction.md).
      {"OceanNegativeDensity",
       plate + "[ocean]\nsea_level = 0.2\ndensity = -1027.0\n",
       {},
       {"'ocean.density'", "a positive number (kg/m^3)"},
       "density = -1027.0"},
      {"OceanMissingSeaLevel", plate + "[ocean]\ndensity = 1027.0\n", {}, {"'ocean.sea_level'", "missing"}, ""},
      {"OceanNegativeDragCoefficient",
       plate + "[ocean]\nsea_level = 0.2\ndrag = { coefficient = -0.5 }\n",
       {},
       {"'ocean.drag.coefficient'", "a non-negative number"},
       "drag ="},
      {"OceanNegativeLinearDrag",
       plate + "[ocean]\nsea_level = 0.2\ndrag = { linear = -3.0 }\n",
       {},
       {"'ocean.drag.linear'", "a non-negative number"},
       "drag ="},
      {"OceanNegativeAirDensity",
       plate + "[ocean]\nsea_level = 0.2\ndrag = { air_coefficient = 1.0, air_density = -1.2 }\n",
       {},
       {"'ocean.drag.air_density'", "a positive number"},
       "drag ="},
      {"OceanTideZeroPeriod",
       plate + "[ocean]\nsea_level = 0.2\ntide = { amplitude = 1.0, period = 0.0 }\n",
       {},
       {"'ocean.tide.period'", "a positive number (s)"},
       "tide ="},
      {"OceanTideUnknownKey",
       plate + "[ocean]\nsea_level = 0.2\ntide = { amplitude = 1.0, period = 10.0, frequency = 1.0 }\n",
       {},
       {"'ocean.tide.frequency'", "unknown key"},
       "tide ="},
      {"OceanPressureWithoutGravity",
       with(plate, "gravity = [0.0, -9.81]", "gravity = [1.0, 0.0]") + "[ocean]\nsea_level = 0.2\n",
       {},
       {"'ocean.sea_level'", "gravity pointing down", "ocean.pressure = false"},
       "sea_level ="},
      {"OceanPressureOnALatticeAndAPackingSharingAMaterial",
       "dimension = 2\ngravity = [0.0, -9.81]\n" + ice() +
           "[bodies.block]\nlattice = { type = \"triangular\", spacing = 0.05, thickness = 0.1 }\nshape = { type = "
           "\"box\", min = "
           "[0.0, 0.0], max = [1.0, 0.5] }\n[bodies.heap]\npacking = { radius = 0.05, thickness = 0.1 }\nshape = { "
           "type = \"box\", "
           "min = [2.0, 0.0], max = [3.0, 0.5] }\n" +
           auto_steps(10) + "[ocean]\nsea_level = 0.2\n",
       {},
       {"'ocean.sea_level'", "bodies 'block' and 'heap' share a material, one a lattice and one a packing"},
       "sea_level ="},
      {"OceanPressureOnBodiesSharingAMaterial",
       "dimension = 2\ngravity = [0.0, -9.81]\n" + ice() +
           "[bodies.coarse]\nlattice = { type = \"triangular\", spacing = 0.1, thickness = 0.1 }\nshape = { type = "
           "\"box\", min = "
           "[0.0, 0.0], max = [1.0, 0.5] }\n[bodies.fine]\nlattice = { type = \"triangular\", spacing = 0.05, "
           "thickness = 0.1 }\n"
           "shape = { type = \"box\", min = [2.0, 0.0], max = [3.0, 0.5] }\n" +
           auto_steps(10) + "[ocean]\nsea_level = 0.2\n",
       {},
       {"'ocean.sea_level'", "bodies 'coarse' and 'fine' share a material on different lattices"},
       "sea_level ="},
      {"BedWithoutContacts",
       plate +
           "[bed]\nplane = { point = [0.0, 0.0], normal = [0.0, 1.0] }\nfriction = { law = \"linear\", beta = 1e6 }\n",
       {},
       {"'bed.plane'", "[contacts]"},
       ""},
      {"BedNegativeBeta",
       plate + "[contacts]\n[bed]\nplane = { point = [0.0, 0.0], normal = [0.0, 1.0] }\n"
               "friction = { law = \"linear\", beta = -1e6 }\n",
       {},
       {"'bed.friction.beta'", "a positive number (Pa s/m)"},
       "friction ="},
      {"BedUnknownLaw",
       plate +
           "[contacts]\n[bed]\nplane = { point = [0.0, 0.0], normal = [0.0, 1.0] }\nfriction = { law = \"budd\" }\n",
       {},
       {"'bed.friction.law'", "\"coulomb\", \"linear\" or \"weertman\"", "\"budd\""},
       "friction ="},
      {"BedNegativeFrictionCoefficient",
       plate + "[contacts]\n[bed]\nplane = { point = [0.0, 0.0], normal = [0.0, 1.0] }\n"
               "friction = { law = \"coulomb\", coefficient = -0.3 }\n",
       {},
       {"'bed.friction.coefficient'", "a non-negative number"},
       "friction ="},
      {"BedNormalPointingDown",
       plate + "[contacts]\n[bed]\nplane = { point = [0.0, 0.0], normal = [0.0, -1.0] }\n"
               "friction = { law = \"linear\", beta = 1e6 }\n",
       {},
       {"'bed.plane.normal'", "pointing up"},
       "plane ="},
      {"BedWeertmanZeroExponent",
       plate + "[contacts]\n[bed]\nplane = { point = [0.0, 0.0], normal = [0.0, 1.0] }\n"
               "friction = { law = \"weertman\", c = 1e5, m = 0.0 }\n",
       {},
       {"'bed.friction.m'", "a positive number"},
       "friction ="},
      {"BedRasterSurfaceWithoutARaster",
       plate + "[contacts]\n[bed]\nsurface = \"raster\"\nfriction = { law = \"coulomb\", coefficient = 0.3 }\n",
       {},
       {"'bed.surface'", "a [geometry] raster with a bed raster, or a profile with a bed column"},
       "surface ="},
      {"BedUnknownSurface",
       plate + "[contacts]\n[bed]\nsurface = \"mesh\"\nfriction = { law = \"coulomb\", coefficient = 0.3 }\n",
       {},
       {"'bed.surface'", "\"raster\"", "\"mesh\""},
       "surface ="},
      {"BedPlaneAndRasterSurface",
       plate + "[contacts]\n[bed]\nsurface = \"raster\"\nplane = { point = [0.0, 0.0], normal = [0.0, 1.0] }\n"
               "friction = { law = \"coulomb\", coefficient = 0.3 }\n",
       {},
       {"'bed.plane'", "not both"},
       "plane ="},
      {"WallUnknownKey",
       plate + "[contacts]\n[walls.floor]\npoint = [0.0, 0.0]\nnormal = [0.0, 1.0]\nspeed = 1.0\n",
       {},
       {"'walls.floor.speed'", "unknown key"},
       "speed ="},
  };
}

// Test names instead of a byte dump in gtest's output.
void PrintTo(const BadScene& bad, std::ostream* out) { *out << bad.name; }

class BadSceneTest : public ::testing::TestWithParam<BadScene> {};

TEST_P(BadSceneTest, FailsWithAnInputErrorThatSaysWhereAndWhat) {
  const BadScene& bad = GetParam();
  std::string message;
  try {
    read_scene_text(bad.toml, "bad.toml", bad.overrides);
    FAIL() << "did not throw; scene:\n" << bad.toml;
  } catch (const InputError& e) {
    message = e.what();
  } catch (const std::exception& e) {
    FAIL() << "threw a non-InputError: " << e.what();
  } catch (...) {
    FAIL() << "threw something that is not a std::exception";
  }
  std::vector<std::string> expected = bad.expected;
  expected.push_back(bad.source);
  if (!bad.line_of.empty()) expected.push_back(location_of(bad.toml, bad.line_of));
  for (const std::string& fragment : expected)
    EXPECT_NE(message.find(fragment), std::string::npos) << "missing \"" << fragment << "\" in: " << message;
  // A value from --set has no line in the file: a line number there would point at an unrelated line.
  if (!bad.overrides.empty()) {
    EXPECT_FALSE(gives_a_line(message)) << "line number for a --set value in: " << message;
  }
}

INSTANTIATE_TEST_SUITE_P(Table, BadSceneTest, ::testing::ValuesIn(bad_scenes()),
                         [](const ::testing::TestParamInfo<BadScene>& info) { return info.param.name; });

// The read_scene_file path: errors name the path the user gave.
TEST(BadSceneFile, MissingFileNamesThePath) {
  const std::string path = "/nonexistent/numfrac/scene.toml";
  try {
    read_scene_file(path);
    FAIL() << "did not throw";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos) << e.what();
  }
}

// A directory opens on Linux but cannot be read: that must not be reported as an empty scene.
TEST(BadSceneFile, DirectoryIsNotAScene) {
  const std::string path = ::testing::TempDir();
  try {
    read_scene_file(path);
    FAIL() << "did not throw";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("cannot"), std::string::npos) << e.what();
  }
}

// An endless file is refused after a bounded read, not read until the memory is full.
TEST(BadSceneFile, EndlessFileIsRefusedAtOnce) {
  try {
    read_scene_file("/dev/zero");
    FAIL() << "did not throw";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/zero: not a scene file: longer than 16 MiB"), std::string::npos)
        << e.what();
  }
}

TEST(BadSceneFile, ErrorInAFileNamesItsPathAndLine) {
  const std::filesystem::path path =
      std::filesystem::path(::testing::TempDir()) / ("numfrac_bad_scene_" + std::to_string(::getpid()) + ".toml");
  {
    std::ofstream out(path);
    out << with(plate, "young = 1.0e9", "young = -1.0e9");
  }
  try {
    read_scene_file(path.string());
    ADD_FAILURE() << "did not throw";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string() + ":5: key 'materials.ice.young'"), std::string::npos)
        << e.what();
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace numfrac
