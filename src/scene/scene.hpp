// Scene: the typed, validated description of a run (read from TOML by io/scene_reader). SI units.
// Vectors are stored with three components; in 2D the third is zero.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <memory>

#include "model/errors.hpp"
#include "model/lattice.hpp"
#include "model/vec.hpp"
#include "physics/bond_type.hpp"
#include "physics/contact.hpp"
#include "physics/control.hpp"
#include "scene/distribution.hpp"
#include "scene/packing.hpp"

namespace numfrac {

// [materials.NAME.rheology]: melting and freezing of bonds (docs/models/melting-freezing.md). Each live bond
// melts in a step with probability 1 - exp(-lambda dt), lambda = c A E (2 E U / V)^((n-1)/2), and freezes at
// once, stress-free at its geometry of that step.
struct RheologySpec {
  std::optional<double> rate_factor;     // A, Pa^-n s^-1; absent: A(T) by the Arrhenius law of ice (temperature)
  double exponent = 3.0;                 // n, Glen's exponent
  double rate_scale = 1.0;               // A_scale: A is multiplied by it (time acceleration)
  std::optional<double> lattice_factor;  // c; absent: the measured factor of the body's lattice
  std::uint64_t seed = 1;                // of the melting draws (Philox keyed by seed, the ends' ids, the step)
  // Temperature (deg C) at a particle's initial position: temperature + temperature_gradient (height -
  // temperature_height), the height being y in 2D and z in 3D (m, K/m).
  std::optional<double> temperature;
  double temperature_gradient = 0.0;
  double temperature_height = 0.0;
  // temperature = "particles": each particle's temperature from the [packing] file's temperature column (deg C);
  // a bond takes the mean of its ends'.
  bool temperature_from_particles = false;
  // refreeze_rate (lambda_f, 1/s): a melted bond stays broken and refreezes, stress-free at the geometry of its
  // step, with probability 1 - exp(-lambda_f dt) per step; absent: it freezes at once, in the step it melted.
  std::optional<double> refreeze_rate;
};

// [materials.NAME.plasticity]: bonds that yield (docs/models/plasticity.md). A bond whose stresses reach the
// yield ellipse (the fracture criterion with these strengths; the compressive fibre against yield_compressive)
// re-forms stress-free at its geometry of that step instead of breaking. Absent strengths never yield.
struct PlasticitySpec {
  double yield_tensile = std::numeric_limits<double>::infinity();      // sigma_y, Pa
  double yield_shear = std::numeric_limits<double>::infinity();        // tau_y, Pa
  double yield_compressive = std::numeric_limits<double>::infinity();  // sigma_yc, Pa (default: yield_tensile)
};

// [materials.NAME.freezing]: freezing at a distance (docs/models/melting-freezing.md). Each pair of particles
// without a live bond, closer than distance (r_i + r_j), gains a new bond in a step with probability
// 1 - exp(-rate dt), stress-free at its geometry of that step.
struct FreezingSpec {
  double rate = 0.0;       // lambda_f, 1/s
  double distance = 1.0;   // the freezing distance over r_i + r_j, in (0, 1]
  std::uint64_t seed = 1;  // of the freezing draws (Philox keyed by seed, the pair's ids, the step)
};

struct MaterialSpec {
  std::string name;
  double density = 0.0;  // kg/m^3
  double young = 0.0;    // Pa
  double poisson = 0.0;  // 1
  double damping = 0.0;  // 1/s, mass-proportional viscous damping rate (C = damping * M)
  // Elliptical fracture criterion sigma^2/sigma0^2 + tau^2/tau0^2 >= 1 per bond; both absent = unbreakable.
  std::optional<double> tensile_strength;  // sigma0, Pa
  std::optional<double> shear_strength;    // tau0, Pa
  double strength_disorder = 0.0;          // per-bond strength factor uniform in [1 - w, 1 + w], w < 1
  // Per-particle factors (random packings and lattices): a particle's Young's modulus and strengths are the
  // material's times a draw from these (constant 1 = none). A bond takes the series (harmonic) mean of its
  // ends' stiffness factors and the smaller of their strength factors.
  DistributionSpec young_factor;
  DistributionSpec strength_factor;
  std::optional<RheologySpec> rheology;      // absent: bonds never melt
  std::optional<PlasticitySpec> plasticity;  // absent: bonds never yield
  std::optional<FreezingSpec> freezing;      // absent: no bond is made at run time
  bool has_particle_factors() const { return !young_factor.is_constant() || !strength_factor.is_constant(); }
};

struct RasterColumns;  // scene/raster_geometry.hpp
class BedSurface;      // physics/basal_friction.hpp

// A solid region: box, sphere (3D) / disc (2D), cylinder (3D, finite, between two axis points), or the ice
// columns of rasters or a flow-line profile (raster_geometry.hpp).
struct ShapeSpec {
  enum class Kind { box, sphere, cylinder, raster };
  Kind kind = Kind::box;
  Vec3 min{}, max{};            // box corners, m
  Vec3 center{};                // sphere/disc centre, m
  double radius = 0.0;          // sphere/disc/cylinder radius, m
  Vec3 axis_from{}, axis_to{};  // cylinder axis end points, m
  // raster: the columns; a region may keep only the layer of `layer_depth` (m) above their base or below
  // their top.
  std::shared_ptr<const RasterColumns> columns;
  enum class Layer { whole, base, top };
  Layer layer = Layer::whole;
  double layer_depth = 0.0;

  // tolerance: the shape is grown by this much (m), so lattice sites on its surface count as inside.
  bool contains(const Vec3& x, double tolerance = 0.0) const;
  void bounding_box(Vec3& lo, Vec3& hi) const;
};

struct LatticeSpec {
  LatticeType type = LatticeType::fcc;
  double spacing = 0.0;    // nearest-neighbour distance = particle diameter, m
  int material = 0;        // index into Scene::materials
  double thickness = 0.0;  // 2D only: out-of-plane thickness of the plate, m (default: spacing)
  // A raster geometry's lattice with its layers shifted vertically to follow the base (follows_base = true):
  // the lowest layer's centres on the bed, so that a body resting on the raster bed sits on it from the start.
  bool follows_base = false;
};

// A random packing of discs/spheres instead of a lattice ([packing]; docs/models/random-packing.md), or a
// particle set read from a file. When a scene has one, LatticeSpec keeps the parts that still apply:
// spacing = the mean particle diameter (the length scale of skins and tolerances), material = the first of
// `materials`, thickness = the 2D thickness.
struct PackingSpec {
  enum class Mode { dense, loose };
  Mode mode = Mode::dense;
  std::optional<double> packing_fraction;  // loose: the target (area fraction in 2D)
  DistributionSpec radius;                 // m
  std::vector<int> materials;              // indices into Scene::materials
  std::vector<double> material_fractions;  // number fractions, sum 1
  std::uint64_t seed = 1;
  double overlap_tolerance = 0.005;    // largest overlap / (r_i + r_j) a generated packing keeps
  std::size_t tile_particles = 20000;  // larger bodies repeat a periodic tile of about this many particles
  bool keep_largest_cluster = true;    // drop particles not bonded to the largest cluster (rattlers, islands);
                                       // the reader's default is false for imported sets
  // jammed: jam_periodic on one tile, repeated above tile_particles (the default; its bits are the scenes').
  // grown: grow_periodic over the whole body, untiled, O(N) (docs/models/random-packing.md).
  enum class Generator { jammed, grown };
  Generator generator = Generator::jammed;
  // affine: bond moduli from the affine estimate (fast; the relaxed network is softer, docs/models/random-packing.md).
  // measured: then corrected by a static test of a sample block of the same packing, so that its E and nu
  // are the material's.
  enum class Calibration { affine, measured };
  Calibration calibration = Calibration::affine;
  // Import: particles (and optionally bonds) from a CSV or HDF5 file, read with the scene.
  std::string file;
  std::string bonds_file;
  std::shared_ptr<const ParticleSet> imported;
  // Set instead of `imported` when the scene was read for a distributed run (read_scene_file's
  // defer_particle_files): the file was checked row by row and summarised, and each rank reads only its block
  // of rows at set-up (docs/parallel.md).
  struct DeferredFile {
    std::string path;   // resolved against the scene's folder
    std::string where;  // the scene file and key, for messages
    std::vector<std::string> material_names;
    Vec3 offset{};  // m, added to every position
    std::int64_t rows = 0;
    bool temperature = false;   // has a temperature column or dataset
    Vec3 box_min{}, box_max{};  // m: the positions' bounding box grown by the largest radius
  };
  std::shared_ptr<const DeferredFile> deferred;
};

// A bond law and, for beams, its cross-section. Without section_size the section is sized so that the
// lattice reproduces the material's Poisson ratio; with it, the section is given and nu follows from it.
struct BondLawSpec {
  BondLawKind law = BondLawKind::shear_beam;
  SectionShape section = SectionShape::circular;
  std::optional<double> section_size;  // circular: radius / particle radius; square: width / spacing
  double beam_poisson = 0.3;           // Poisson ratio of the beam material (shear and torsion moduli)
};

// Bonds whose midpoint lies in `region` get this law instead of the default (first matching type in
// alphabetical order of names).
struct BondTypeSpec {
  std::string name;
  ShapeSpec region;
  BondLawSpec law;
};

struct BondingSpec {
  // Bond every pair closer than cutoff * spacing (lattice) or cutoff * (r_i + r_j) (packing).
  double cutoff = 1.1;
  BondLawSpec law;  // the default type
  std::vector<BondTypeSpec> types;
  BondLoads loads = BondLoads::stored;  // memory against bond-pass time (bond_type.hpp)
};

struct GroupSpec {
  // controlled: per-component control (keys x, y, z, rx, ry, rz, symmetry; docs/models/controls.md).
  enum class Kind { fixed, velocity, force, initial_velocity, controlled };
  std::string name;
  ShapeSpec region;
  Kind kind = Kind::fixed;
  Vec3 velocity{};            // m/s, constant part of a prescribed velocity
  Vec3 velocity_amplitude{};  // m/s, sinusoidal part: amplitude * sin(2 pi f t + phase)
  double frequency = 0.0;     // Hz
  double phase = 0.0;         // rad
  Vec3 force{};               // N, total force on the group, shared equally by its particles
  Vec3 initial_velocity{};    // m/s: free particles that start with this velocity
  // Initial-velocity groups: plus a ramp, v_c += initial_strain_rate_c (x_c - strain_rate_origin_c) (1/s, m).
  Vec3 initial_strain_rate{};
  Vec3 strain_rate_origin{};
  // Initial-velocity groups: plus a rigid rotation, v += omega x (x - rotation_center), spin = omega (rad/s; 2D:
  // z only). Without rotation_center, the group's mass centroid.
  Vec3 initial_angular_velocity{};
  std::optional<Vec3> rotation_center;  // m
  // Controlled groups: translation[c] for x, y, z; rotation[c] for rx, ry, rz (2D: rz only, rotation[2]).
  std::array<ComponentControl, 3> translation{};
  std::array<ComponentControl, 3> rotation{};
  // Rotations about the group's centroid (the group moves as one rigid body) or each particle's own.
  bool rotation_about_centroid = true;
  // Rigid: rotations about the centroid with at least one rotation key; every component then moves the group
  // as one body (a free component by the group's equation of motion).
  bool rigid = false;
  bool moment_in_body_frame = false;  // 3D rigid groups: the applied moment turns with the group
  // Velocity and initial-velocity groups (velocity_fields / initial_velocity_fields): per component, the
  // [geometry.fields] map field (an index into shape.columns->fields) whose value at each particle's initial
  // map point is added to that component's velocity (m/s); none: the constant alone.
  std::array<std::optional<std::size_t>, 3> velocity_field{};
};

struct TimeSpec {
  std::optional<double> dt;        // s; empty = "auto"
  double safety = 0.5;             // auto: dt = safety * critical step
  std::optional<double> end_time;  // s
  std::optional<std::int64_t> steps;
};

struct OutputSpec {
  // Steps between snapshots / diagnostics rows; 0 (key absent) = max(1, steps/20) / max(1, steps/200).
  // The final state is always written as one more snapshot, and the last step as one more row.
  std::int64_t snapshot_every = 0;
  std::int64_t diagnostics_every = 0;
  bool snapshots = true;
  double progress_seconds = 2.0;  // wall-clock seconds between progress lines
  // Checkpoints (docs/checkpoint-restart.md): steps between them (0: none), wall-clock seconds between them (0:
  // none), how many to keep. The command line's --checkpoint-every / --checkpoint-seconds win.
  std::int64_t checkpoint_every = 0;
  double checkpoint_seconds = 0.0;
  std::int64_t checkpoint_keep = 2;
  // Snapshots limited to some columns (io/snapshot_writer.hpp, snapshot_field_names; empty: all) and to the
  // particles whose initial position is in a region (absent: all).
  std::vector<std::string> snapshot_fields;
  std::optional<ShapeSpec> snapshot_region;
};

// [parallel] (docs/parallel.md, "Rebalancing"): on several ranks, every balance_every steps the modelled
// imbalance (max/mean over ranks of the summed particle costs) is measured, and the body is repartitioned when
// it exceeds imbalance_threshold and the predicted saving over the next interval exceeds the repartition's
// measured cost. The costs are per owned particle, in units of one particle's integration.
struct ParallelSpec {
  bool rebalance = true;
  std::int64_t balance_every = 100;  // steps
  double imbalance_threshold = 1.1;  // max/mean modelled cost
  // RCB cuts the bar as well as the graph method at a fraction of its time (docs/parallel.md).
  std::string repartitioner = "rcb";  // "rcb" (Zoltan RCB) or "graph" (Zoltan PHG, REPARTITION)
  // In particle integrations; 0.5 is the fitted cost of a bond end, and contacts and ghosts take it too.
  double cost_bond = 0.5;     // per live bond end
  double cost_contact = 0.5;  // per contact-list pair end
  double cost_ghost = 0.5;    // per ghost copy sent each step
};

// [probes.NAME]: means over the particles of a region (by initial position), and the force carried by the
// region's bonds across a plane, written to probes.csv (src/run/parts/probes.hpp).
struct ProbeSpec {
  std::string name;
  ShapeSpec region;
  std::int64_t every = 0;  // steps between rows; 0 (key absent) = output.diagnostics_every
  bool has_plane = false;
  Vec3 plane_point{};   // m
  Vec3 plane_normal{};  // unit
};

struct FractureSpec {
  enum class Criterion { bond, particle };
  // bond: the ellipse on each bond's own stresses; particle: on the invariants of the particle-averaged
  // stress tensor, and a failing particle loses its most loaded bond.
  Criterion criterion = Criterion::bond;
  std::uint64_t seed = 1;  // of the per-bond strength disorder (counter-based: same for any ranks/threads)
  bool event_log = true;   // events.csv: one row per broken bond
};

// Contacts between unbonded particles (and with walls); absent table = off.
struct ContactSpec {
  bool enabled = false;
  ContactModel model = ContactModel::linear;
  std::optional<double> stiffness;  // linear: N/m (default: the bonds' k_n); hertz: unused (E* from the material)
  double restitution = 0.5;         // 1
  double friction = 0.5;            // 1
  std::optional<double> tangential_ratio;  // k_t / k_n; default 2 (1 - nu) / (2 - nu) (Mindlin)
  double skin = 0.1;                       // x lattice.spacing
  double rolling_friction = 0.0;           // mu_r, 1 (0: off)
  // A broken bond's pair touches at min(rest length, r_i + r_j).
  bool broken_bonds_touch_at_rest_length = false;
};

struct WallSpec {
  std::string name;
  Vec3 point{};           // m
  Vec3 normal{};          // unit, into the domain
  Vec3 velocity{};        // m/s (the key `velocity`: every component velocity-controlled at this constant)
  double friction = 0.0;  // default: contacts.friction
  // Rigid-boundary control (docs/models/rigid-boundaries.md): per translation component; fixed unless given.
  std::array<ComponentControl, 3> translation{
      {{ControlMode::fixed, {}}, {ControlMode::fixed, {}}, {ControlMode::fixed, {}}}};
  std::optional<double> mass;  // kg; required when a component is free or force-controlled
  Vec3 initial_velocity{};     // m/s, of the free and force-controlled components
  // Not a plane but a fixed height field (the bed of [bed] surface = "raster"); point and normal unused.
  std::shared_ptr<const BedSurface> height_field;
};

// A rigid indenter ([indenters.NAME]): a sphere (2D: a disc) or, in 3D, a cylinder of infinite length.
struct IndenterSpec {
  enum class Shape { sphere, cylinder };
  std::string name;
  Shape shape = Shape::sphere;
  Vec3 center{};          // m: the centre (a point of the cylinder's axis)
  Vec3 axis{};            // unit, 3D cylinders
  double radius = 0.0;    // m
  double friction = 0.0;  // default: contacts.friction
  std::array<ComponentControl, 3> translation{
      {{ControlMode::fixed, {}}, {ControlMode::fixed, {}}, {ControlMode::fixed, {}}}};
  // About x, y, z (2D: z only); held unless given (3D cylinders: always held).
  std::array<ComponentControl, 3> rotation{
      {{ControlMode::fixed, {}}, {ControlMode::fixed, {}}, {ControlMode::fixed, {}}}};
  std::optional<double> mass;  // kg
  Vec3 initial_velocity{};     // m/s
};

// [fretting] (docs/fretting.md): an indenter pressed on the body and slid back and forth along x by a
// displacement x = amplitude sin(2 pi frequency (t - start)) from t = start on; per cycle, the loop's figures
// into fretting.csv, and each recorded cycle's steps into fretting_loops.csv (src/run/parts/fretting.hpp).
struct FrettingSpec {
  std::string indenter;                     // the indenter's name; its x component is driven
  double amplitude = 0.0;                   // m, > 0
  double frequency = 0.0;                   // Hz, > 0
  double start = 0.0;                       // s, >= 0: when the cycling starts (the press before it)
  std::int64_t cycles = 0;                  // cycles in fretting.csv; start + cycles / frequency <= the run's end
  std::vector<std::int64_t> record_cycles;  // 1-based cycles whose steps go to fretting_loops.csv
  std::int64_t loop_every = 1;              // steps between the loop file's rows
  std::int64_t platelet_bonds = 3;          // a near-surface piece held by fewer live bonds is a platelet
  std::optional<ShapeSpec> damage_region;   // where cracks, platelets and wear are measured (none: the body)
};

// One of several named bodies ([bodies.NAME]): its own lattice or packing, material and shape, bonded only
// within itself; bodies touch each other through contacts only. Shapes, subtracted shapes and imported
// positions are stored already translated by `offset`. Initial motion: v = velocity + omega x (x - center).
struct BodySpec {
  std::string name;
  LatticeSpec lattice;                 // as Scene::lattice (for a packing: its mean diameter and first material)
  std::optional<PackingSpec> packing;  // set: a random packing or an imported set, not the lattice
  ShapeSpec shape;
  std::vector<ShapeSpec> subtract;
  double cutoff = 1.1;         // bonding.cutoff, or this body's default (1.1 lattice, 1.02 packing)
  Vec3 offset{};               // m, already applied to shape, subtract and imported positions
  Vec3 velocity{};             // m/s, v0
  Vec3 angular_velocity{};     // rad/s (2D: component z only), each particle's own too
  std::optional<Vec3> center;  // m, x0 of the rigid motion; empty = the body's centre of mass
};

// Periodic boundaries ([geometry] periodic, shear_rate, shear_until; docs/models/periodic.md): the box shape's
// faces normal to these axes are joined, and a shearing cell moves the images across y along x.
struct PeriodicSpec {
  std::array<bool, 3> axes{};         // x, y, z
  double shear_rate = 0.0;            // 1/s
  std::optional<double> shear_until;  // s: the shear strain holds from then on (absent: it grows for ever)
  bool any() const { return axes[0] || axes[1] || axes[2]; }
};

// The ocean and the bed (docs/models/water-pressure.md, drag.md, basal-friction.md): absent tables = off.
// The vertical axis is the last one (y in 2D, z in 3D).
struct OceanSpec {
  bool enabled = false;
  double sea_level = 0.0;  // m, the mean z_w
  // Tide: z_w(t) = sea_level + amplitude sin(2 pi t / period + phase); amplitude 0 = none.
  double tide_amplitude = 0.0;      // m
  double tide_period = 0.0;         // s
  double tide_phase = 0.0;          // rad
  double density = 1027.0;          // kg/m^3, rho_w
  bool pressure = true;             // hydrostatic pressure (and so buoyancy) on the exposed surface
  std::optional<ShapeSpec> region;  // where there is water (absent: everywhere below z_w)
  // Drag F = -A (1/2 rho C_d |v| + linear) v on the submerged share; air drag with air_* above z_w.
  double drag_coefficient = 0.0;      // C_d, 1 (0: no quadratic water drag)
  double drag_linear = 0.0;           // kg/(m^2 s)
  double air_density = 1.225;         // kg/m^3
  double air_drag_coefficient = 0.0;  // 1 (0: no air drag)
  bool drag() const { return drag_coefficient > 0.0 || drag_linear > 0.0 || air_drag_coefficient > 0.0; }
};

struct BedSpec {
  enum class Law { coulomb, linear, weertman };
  bool enabled = false;
  Vec3 point{};   // m, a point of the plane bed
  Vec3 normal{};  // unit, upward (into the ice)
  // surface = "raster": the bed of the [geometry] raster or profile, lowered by a particle radius (RasterBed);
  // null: the plane above.
  std::shared_ptr<const BedSurface> raster;
  Law law = Law::coulomb;
  double coefficient = 0.0;      // Coulomb: mu, 1 (applied by the bed's wall contact)
  double beta = 0.0;             // linear: Pa s/m
  double weertman_c = 0.0;       // Weertman: C, Pa (s/m)^(1/m)
  double weertman_m = 3.0;       // Weertman: m, 1
  double velocity_floor = 1e-6;  // Weertman: m/s, regularises |u|^(1/m - 1) at rest
  // beta or c = "NAME": the coefficient from the [geometry.fields] map field of that name (an index into
  // shape.columns->fields), sampled under each particle's current position; none: the constant above.
  std::optional<std::size_t> coefficient_field;
};

// [calving]: online iceberg detection (src/run/parts/calving.hpp, docs/calving.md). Absent: off.
struct CalvingSpec {
  bool enabled = false;
  std::int64_t every = 100;         // steps between detections
  std::int64_t min_particles = 10;  // particles an iceberg holds at least; smaller clusters are debris
  std::string glacier_group;        // the scene group whose clusters are the glacier (e.g. the held bed layer)
  Vec3 seaward{1.0, 0.0, 0.0};      // unit, horizontal: the front position is the largest x . seaward
  double floating_fraction = 0.8;   // 1: an iceberg floats when its submerged volume share reaches this
  double front_bin_width = 0.0;     // m, 3D: the front per across-flow bin of this width (calving_front.csv); 0: none
  bool front_excludes_glacier_group = false;  // the front over the glacier's particles outside glacier_group
};

// [gravity_ramp]: gravity, and the sea's pressure with it, rise from zero to full over `time` (s) as
// (1 - cos(pi t / time)) / 2, so that a body starts unstressed and settles under a load that grows smoothly
// (src/run/parts/gravity_ramp.hpp).
struct GravityRampSpec {
  bool enabled = false;
  double time = 0.0;  // s
};

struct Scene {
  std::string file;  // where it was read from (for messages)
  int dimension = 3;
  std::vector<MaterialSpec> materials;
  LatticeSpec lattice;
  std::optional<PackingSpec> packing;  // set: particles from a random packing or a file, not the lattice
  ShapeSpec shape;
  std::vector<ShapeSpec> subtract;  // notches and holes: removed from shape
  PeriodicSpec periodic;
  BondingSpec bonding;
  FractureSpec fracture;
  ContactSpec contacts;
  std::vector<WallSpec> walls;
  std::vector<IndenterSpec> indenters;
  std::vector<GroupSpec> groups;
  // Several bodies (empty: the single body of lattice / packing, shape and subtract). With bodies, lattice is
  // the first body's (length scale of skins, contact material) and packing is empty.
  std::vector<BodySpec> bodies;
  // Per group (indexed like groups, or empty): the index of the body a group is restricted to, -1 = any.
  std::vector<int> group_body;
  Vec3 gravity{};  // m/s^2
  TimeSpec time;
  OutputSpec output;
  ParallelSpec parallel;
  std::vector<ProbeSpec> probes;
  OceanSpec ocean;
  BedSpec bed;
  CalvingSpec calving;
  std::optional<FrettingSpec> fretting;
  GravityRampSpec gravity_ramp;
};

}  // namespace numfrac
