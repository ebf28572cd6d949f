#include "run/run_loop.hpp"

#include <omp.h>
#include <unistd.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>

#include "io/checkpoint_file.hpp"
#include "io/particle_file.hpp"
#include "io/snapshot_writer.hpp"
#include "io/text_output.hpp"
#include "numfrac/version.hpp"
#include "partition/reproducible_sum.hpp"
#include "run/checkpoint.hpp"
#include "run/distributed.hpp"
#include "run/parts/fretting.hpp"
#include "run/resident_memory.hpp"
#include "run/simulation.hpp"
#include "scene/builder.hpp"
#include "scene/raster_geometry.hpp"

namespace numfrac {
namespace {

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) {
  if (!g_stop_signal) g_stop_signal = sig;
}

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Gives the free pages of the heap back to the system. Set-up frees its temporaries (the lattice's pair lists,
// the step bound's Lanczos vectors) in many sizes, and glibc keeps what lies between live blocks resident
// until asked: 37 bytes a particle on the 1e6 bar (docs/performance.md, Memory).
void release_free_heap() {
#ifdef __GLIBC__
  malloc_trim(0);
#endif
}

struct MemoryReport {
  double particle_bytes = 0, bond_bytes = 0, adjacency_bytes = 0, work_bytes = 0, contact_bytes = 0, other_bytes = 0;
  double total() const {
    return particle_bytes + bond_bytes + adjacency_bytes + work_bytes + contact_bytes + other_bytes;
  }
};

template <int D>
MemoryReport memory_of(const Simulation<D>& sim) {
  const double n = static_cast<double>(sim.particles().size());
  const double m = static_cast<double>(sim.bonds().size());
  MemoryReport r;
  r.particle_bytes = n * Particles<D>::bytes_per_particle();
  const Body<D>& body = sim.body();
  r.bond_bytes =
      m * Bonds<D>::bytes_per_bond() + static_cast<double>(body.bonds.frames.size() * sizeof(BondFrame<D>)) +
      static_cast<double>(body.bond_law.size() * sizeof(Beam) + body.bond_section.size() * sizeof(StressSection) +
                          body.bond_strength.size() * sizeof(BondStrength) +
                          body.bonds.strength_factor.size() * sizeof(double) +
                          body.bond_temperature.size() * sizeof(double));
  r.adjacency_bytes = (n + 1) * sizeof(std::size_t) + 2.0 * m * (sizeof(std::int32_t) + sizeof(std::uint8_t));
  // Per bond: its loads and energy (bonding.loads = "stored" only), and its failure measure when fracture is
  // on (kernels/bond_forces.hpp, kernels/bond_stream.hpp).
  const double load_bytes = sim.bond_loads() == BondLoads::stored ? sizeof(BondLoad<D>) + sizeof(double) : 0.0;
  r.work_bytes = m * (load_bytes + (sim.fracture_enabled() ? sizeof(double) : 0)) + sim.bond_pass_buffer_bytes();
  r.contact_bytes = sim.contact_bytes();  // the list as built at set-up (it grows as cracks open)
  // The motion rule per particle (Boundaries), and the table of group sets (the same on every rank).
  r.other_bytes = n * sizeof(std::uint32_t) + static_cast<double>(body.group_sets.bytes());
  return r;
}

// `numfrac check`'s line for the [bed]: its surface (the plane, or the raster bed's file, extent, heights and
// lowering) and its friction law with the coefficient's source (a number, or a [geometry.fields] raster).
std::string bed_description(const Scene& scene) {
  const BedSpec& b = scene.bed;
  std::ostringstream out;
  out << std::setprecision(10) << "bed          ";
  if (const auto* raster = dynamic_cast<const RasterBed*>(b.raster.get())) out << raster->describe();
  else
    out << "plane through (" << b.point[0] << ", " << b.point[1] << ", " << b.point[2] << ") m, normal (" << b.normal[0]
        << ", " << b.normal[1] << ", " << b.normal[2] << ")";
  out << "; friction ";
  auto coefficient = [&](const char* name, double value, const char* unit) {
    out << name << " = ";
    if (b.coefficient_field && scene.shape.columns) {
      const auto& field = scene.shape.columns->fields[*b.coefficient_field];
      out << "field '" << field.first << "' (" << field.second.source << ")";
      if (const auto range = field.second.range()) out << ", " << range->first << " to " << range->second;
    } else {
      out << value;
    }
    out << " " << unit;
  };
  switch (b.law) {
    case BedSpec::Law::coulomb:
      out << "Coulomb, coefficient " << b.coefficient << " (the bed wall's contact friction)";
      break;
    case BedSpec::Law::linear:
      out << "linear, ";
      coefficient("beta", b.beta, "Pa s/m");
      break;
    case BedSpec::Law::weertman:
      out << "Weertman, ";
      coefficient("C", b.weertman_c, "Pa (s/m)^(1/m)");
      out << ", m = " << b.weertman_m << ", velocity floor " << b.velocity_floor << " m/s";
      break;
  }
  return out.str();
}

std::string human_seconds(double s) {
  std::ostringstream o;
  o << std::setprecision(3);
  if (!std::isfinite(s)) return "?";
  if (s < 120) o << s << " s";
  else if (s < 7200) o << s / 60 << " min";
  else o << s / 3600 << " h";
  return o.str();
}

struct StepPlan {
  double dt = 0.0;
  std::int64_t steps = 0;
  std::string dt_origin;
};

template <int D>
StepPlan plan_steps(const Scene& scene, const StepBound& bound, std::optional<std::int64_t> steps_override) {
  StepPlan plan;
  if (scene.time.dt) {
    plan.dt = *scene.time.dt;
    plan.dt_origin = "time.dt";
  } else {
    if (!std::isfinite(bound.lanczos))
      throw InputError(scene.file +
                       ": key 'time.dt': \"auto\" needs a free particle with a bond (or contacts); every "
                       "particle is fixed or unbonded, so give dt in seconds");
    plan.dt = scene.time.safety * bound.lanczos;
    // A step that is zero or subnormal (an absurd density or stiffness) would run without advancing time.
    if (!(plan.dt >= std::numeric_limits<double>::min())) {
      std::ostringstream o;
      o << scene.file << ": key 'time.dt': \"auto\" computes a critical step of " << bound.lanczos
        << " s, which is no usable time step; check the materials' density and young (and the particle sizes)";
      throw InputError(o.str());
    }
    std::ostringstream o;
    o << "auto: " << scene.time.safety << " x critical step";
    plan.dt_origin = o.str();
  }
  if (steps_override) plan.steps = *steps_override;
  else if (scene.time.steps) plan.steps = *scene.time.steps;
  else {
    // Step numbers and times t = step * dt stay exact up to 2^53 steps; more would also overflow the count.
    const double steps = std::ceil(*scene.time.end_time / plan.dt - 1e-9);
    if (!(steps <= 9007199254740992.0)) {
      std::ostringstream o;
      o << scene.file << ": key 'time.end_time': end_time / dt = " << *scene.time.end_time << " s / " << plan.dt
        << " s = " << steps << " steps, more than the 2^53 a run can count; shorten end_time or raise dt";
      throw InputError(o.str());
    }
    plan.steps = static_cast<std::int64_t>(steps);
  }
  plan.steps = std::max<std::int64_t>(plan.steps, 1);
  return plan;
}

JsonObject ledger_json(const EnergyLedger& l, bool melting, bool plasticity = false) {
  JsonObject j;
  j.add("time", l.time)
      .add("kinetic_translation", l.kinetic_translation)
      .add("kinetic_rotation", l.kinetic_rotation)
      .add("elastic", l.elastic)
      .add("damping_dissipated", l.damping_dissipated)
      .add("external_work", l.external_work)
      .add("broken_bonds_energy", l.broken_bonds)
      .add("contact_work", l.contact_work);
  if (melting) j.add("melted_energy", l.melted_energy);
  if (plasticity) j.add("plastic_work", l.plastic_work);
  j.add("initial_total", l.initial_total)
      .add("imbalance", l.imbalance())
      .add("relative_imbalance", l.relative_imbalance());
  // Force fields ([ocean], [bed]): each one's work, a part of external_work.
  for (std::size_t f = 0; f < l.field_work.size() && f < l.field_names.size(); ++f)
    j.add("work_" + l.field_names[f], l.field_work[f]);
  return j;
}

// summary.json's per-body totals of a several-body scene: counts, broken bonds, mass and centre-of-mass
// velocity (from the half-step velocities), summed over ranks reproducibly (the same bits on any ranks).
template <int D>
JsonObject bodies_json(const Simulation<D>& sim, const Communicator& comm) {
  const Body<D>& body = sim.body();
  const Particles<D>& p = body.particles;
  JsonObject out;
  for (const BodyReport& r : body.bodies) {
    const auto first = static_cast<std::int64_t>(r.first_particle);
    const auto end = first + static_cast<std::int64_t>(r.particles);
    auto inside = [&](std::int64_t gid) { return gid >= first && gid < end; };
    std::array<std::vector<double>, D> momentum;
    for (std::size_t a = 0; a < p.n_owned; ++a)
      if (inside(p.global_id[a]))
        for (int c = 0; c < D; ++c) momentum[c].push_back(p.mass[a] * p.velocity[a][c]);
    std::int64_t broken = 0;  // each bond counted by the rank that owns its end i
    for (std::size_t k = 0; k < body.bonds.size(); ++k)
      if (static_cast<std::size_t>(body.bonds.i[k]) < p.n_owned && !body.bonds.alive[k] &&
          inside(body.bonds.gid_i(p, k)))
        ++broken;
    JsonObject velocity;
    static const char* axes[] = {"x", "y", "z"};
    for (int c = 0; c < D; ++c) velocity.add(axes[c], reproducible_sum(momentum[c], comm) / r.mass);
    out.add(r.name, JsonObject{}
                        .add("particles", static_cast<long long>(r.particles))
                        .add("bonds", static_cast<long long>(r.bonds))
                        .add("bonds_broken", static_cast<long long>(comm.sum(static_cast<std::int64_t>(broken))))
                        .add("mass", r.mass)
                        .add("velocity", velocity));
  }
  return out;
}

// This rank's block of a whole snapshot read back from a file (rows and bonds cut as block_snapshot cuts them),
// for writing it again collectively.
SnapshotData snapshot_block(const SnapshotData& whole, const Communicator& comm) {
  if (comm.size() == 1) return whole;
  const auto R = static_cast<std::int64_t>(comm.size()), r = static_cast<std::int64_t>(comm.rank());
  auto block = [&](std::int64_t total) {
    return std::make_pair((total * r + R - 1) / R, (total * (r + 1) + R - 1) / R);
  };
  SnapshotData s;
  s.step = whole.step;
  s.time = whole.time;
  s.dimension = whole.dimension;
  s.omitted = whole.omitted;
  const auto rows = static_cast<std::int64_t>(whole.global_id().size());
  const auto [first, last] = block(rows);
  for (const SnapshotColumn& c : snapshot_columns()) {
    if (!whole.holds(c.name)) continue;
    const std::size_t w = c.values_per_row(whole.dimension);
    std::visit(
        // The bounds copied in: clang 14 (the fuzz preset's) cannot capture structured bindings.
        [&, first = first, last = last](const auto& values) {
          using T = typename std::decay_t<decltype(values)>::value_type;
          std::vector<T>& out = s.column<T>(c.name);
          out.assign(values.begin() + first * static_cast<std::int64_t>(w),
                     values.begin() + last * static_cast<std::int64_t>(w));
        },
        whole.values(c.name));
  }
  const auto bonds = static_cast<std::int64_t>(whole.bonds.size() / 2);
  const auto [bond_first, bond_last] = block(bonds);
  s.bonds.assign(whole.bonds.begin() + 2 * bond_first, whole.bonds.begin() + 2 * bond_last);
  s.row_offset = first;
  s.total_rows = rows;
  s.bond_offset = bond_first;
  s.total_bonds = bonds;
  return s;
}

// A CSV output continued from a checkpoint's step: its rows before that step kept (a crash may have cut the
// last one short), the rest dropped; a new file where there is none.
std::unique_ptr<CsvWriter> continued_csv(const std::string& path, const std::vector<std::string>& columns,
                                         std::optional<std::int64_t> from_step) {
  if (!from_step) return std::make_unique<CsvWriter>(path, columns);
  const std::vector<std::vector<double>> kept = csv_rows_before(path, columns, *from_step);
  const std::string temp = path + ".restart";
  auto writer = std::make_unique<CsvWriter>(temp, columns);
  for (const std::vector<double>& row : kept) writer->row(row);
  // The open file keeps its rows under the new name.
  std::error_code ec;
  std::filesystem::rename(temp, path, ec);
  if (ec) throw std::runtime_error(path + ": cannot replace with " + temp + ": " + ec.message());
  return writer;
}

template <int D>
int run_dimension(const Scene& scene, const RunOptions& options, const Communicator& comm) {
  const bool root = comm.is_root();
  const auto t_start = Clock::now();
  // Installed before set-up, so a signal during the build or the time-step bound still ends in a summary.
  catch_stop_signals();
  // Refused before set-up rather than at the first repartition (Simulation::migrate).
  if (options.repartition_every > 0 && (comm.size() > 1 || options.distributed) && scene.periodic.any())
    throw InputError(
        "--repartition-every: a periodic body keeps the partition it started with (its periodic images do not "
        "migrate)");
  SetupOptions setup_options;
  setup_options.distributed = options.distributed;
  DistributedSetup<D> setup = set_up_simulation<D>(scene, comm, setup_options);
  release_free_heap();
  report_resident_memory("set-up's end");
  Simulation<D>& sim = *setup.sim;
  const double setup_peak_rss_bytes = resident_memory().peak;
  const double setup_build = seconds_since(t_start);
  const StepBound bound = setup.bound;
  StepPlan plan = plan_steps<D>(scene, bound, options.steps);
  sim.set_dt(plan.dt);
  // A restart: the state of the checkpoint's step, and the run it was part of (its planned steps, unless --steps
  // asks for another total).
  std::optional<std::int64_t> restart_step;
  if (!options.restart.empty()) {
    // Each rank reads only its part's rows.
    const CheckpointContents contents = read_checkpoint_for(sim, comm, options.restart);
    const RestoredRun restored = restore_checkpoint(sim, comm, contents, options.restart);
    restart_step = restored.step;
    if (!options.steps) plan.steps = restored.planned_steps;
    if (root)
      std::fprintf(stderr, "numfrac: restarting from %s at step %lld (t = %.6g s)\n", options.restart.c_str(),
                   static_cast<long long>(restored.step), sim.time());
  }
  const std::int64_t checkpoint_every =
      options.checkpoint_every > 0 ? options.checkpoint_every : scene.output.checkpoint_every;
  const double checkpoint_seconds =
      options.checkpoint_seconds > 0.0 ? options.checkpoint_seconds : scene.output.checkpoint_seconds;
  const std::string checkpoint_dir = (std::filesystem::path(options.out_dir) / "checkpoints").string();
  CheckpointRun checkpoint_run{options.scene_text, options.scene_file, options.scene_overrides, plan.steps};
  auto write_checkpoint_now = [&] {
    ScopedPhase timer(sim.timers(), Phase::output);
    const std::string path =
        write_checkpoint(sim, comm, checkpoint_dir, checkpoint_run, static_cast<int>(scene.output.checkpoint_keep));
    if (root && options.progress)
      std::fprintf(stderr, "%snumfrac: step %lld: checkpoint %s\n", isatty(fileno(stderr)) ? "\r" : "",
                   static_cast<long long>(sim.step_index()), path.c_str());
  };
  const std::size_t n_particles = sim.total_particles();
  const std::size_t n_bonds = sim.total_bonds();
  if (root && plan.dt > bound.lanczos)
    std::fprintf(stderr,
                 "numfrac: warning: dt = %.6g s exceeds the computed critical step %.6g s; expect the run "
                 "to be stopped as unstable\n",
                 plan.dt, bound.lanczos);

  const std::string dir = options.out_dir;
  if (root && !restart_step) {
    std::filesystem::create_directories(options.out_dir);
    // A directory never mixes two runs: an earlier run's files (say snapshots, when this run writes none) go.
    for (const char* name :
         {"snapshots.h5", "snapshots.xdmf", "diagnostics.csv", "summary.json", "events.csv", "probes.csv"})
      std::filesystem::remove(std::filesystem::path(dir) / name);
  }
  const std::int64_t snapshot_every =
      scene.output.snapshot_every > 0 ? scene.output.snapshot_every : std::max<std::int64_t>(1, plan.steps / 20);
  const std::int64_t diagnostics_every =
      scene.output.diagnostics_every > 0 ? scene.output.diagnostics_every : std::max<std::int64_t>(1, plan.steps / 200);
  // The stability guard runs every step; the ledger is measured at least every 50 steps for the progress line.
  const std::int64_t measure_every = std::min<std::int64_t>(diagnostics_every, 50);

  // Snapshots: one file, written collectively by every rank (parallel HDF5), each rank a block of rows in
  // global-id order. Rank 0 writes the other files; the other ranks send it their events.
  if (root && restart_step) std::filesystem::create_directories(options.out_dir);
  std::unique_ptr<SnapshotWriter> snapshots;
  // A restart keeps the snapshots of the steps before its own: read from the old file, written again.
  const std::string snapshot_file = (std::filesystem::path(dir) / "snapshots.h5").string();
  const std::string snapshot_before = snapshot_file + ".before-restart";
  std::vector<SnapshotData> kept_snapshots;
  if (scene.output.snapshots && restart_step) {
    if (root && std::filesystem::exists(snapshot_file)) std::filesystem::rename(snapshot_file, snapshot_before);
    comm.barrier();
    // Up to the first snapshot a crash cut short (or a file it left unreadable).
    try {
      if (std::filesystem::exists(snapshot_before)) {
        const std::size_t count = snapshot_count(snapshot_before);
        for (std::size_t k = 0; k < count; ++k) {
          SnapshotData s = read_snapshot(snapshot_before, k);
          if (s.step >= *restart_step) break;
          kept_snapshots.push_back(snapshot_block(s, comm));
        }
      }
    } catch (const std::exception& e) {
      if (root)
        std::fprintf(stderr, "numfrac: warning: %s: %s; the snapshots before it are kept\n", snapshot_before.c_str(),
                     e.what());
    }
  }
  if (scene.output.snapshots)
    snapshots = comm.size() > 1 ? std::make_unique<SnapshotWriter>(dir, comm.fortran_handle())
                                : std::make_unique<SnapshotWriter>(dir);
  if (snapshots && restart_step) {
    for (const SnapshotData& s : kept_snapshots) snapshots->write(s);
    kept_snapshots.clear();
    comm.barrier();
    if (root) std::filesystem::remove(snapshot_before);
  }
  auto write_snapshot = [&] {
    ScopedPhase timer(sim.timers(), Phase::output);
    SnapshotSelection selection = snapshot_selection(scene, sim.particles());
    if (sim.calving().enabled()) {
      std::vector<std::int64_t> labels = sim.calving().labels();
      labels.resize(sim.particles().n_owned, kCalvingGlacier);  // before the first detection: all glacier
      selection.supplied.emplace("calving_label", std::move(labels));
    }
    snapshots->write(block_snapshot(sim, comm, selection));
  };
  std::vector<std::string> columns = {"step",
                                      "time",
                                      "kinetic_translation",
                                      "kinetic_rotation",
                                      "elastic",
                                      "damping_dissipated",
                                      "external_work",
                                      "broken_bonds_energy",
                                      "ledger_imbalance",
                                      "relative_imbalance",
                                      "bonds_broken",
                                      "wall_seconds"};
  for (int p = 0; p < static_cast<int>(Phase::count); ++p)
    columns.push_back(std::string("seconds_") + phase_name(static_cast<Phase>(p)));
  if (sim.contacts_enabled()) {
    for (const char* c : {"contact_work", "contact_elastic", "contacts", "contact_list_builds"}) columns.push_back(c);
    // Per rigid boundary (walls, then indenters): NAME.x .. (m), NAME.vx .. (m/s), NAME.fx .. (N), NAME.mz
    // (2D) or NAME.mx, NAME.my, NAME.mz (N m, about its reference point).
    static const char* axes[] = {"x", "y", "z"};
    for (std::size_t b = 0; b < sim.rigid().size(); ++b) {
      const std::string& name = sim.rigid().name(b);
      for (const char* quantity : {"", "v", "f"})
        for (int c = 0; c < D; ++c) columns.push_back(name + "." + quantity + axes[c]);
      for (int c = D == 2 ? 2 : 0; c < 3; ++c) columns.push_back(name + ".m" + axes[c]);
    }
  }
  // A periodic cell's mean stress (docs/models/periodic.md): xx, yy, (zz,) xy(, xz, yz).
  static const std::vector<std::pair<int, int>> stress_components =
      D == 2 ? std::vector<std::pair<int, int>>{{0, 0}, {1, 1}, {0, 1}}
             : std::vector<std::pair<int, int>>{{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};
  const bool periodic = sim.body().cell.any();
  if (periodic)
    for (const auto& [row, col] : stress_components)
      columns.push_back(std::string("cell_stress_") + "xyz"[row] + "xyz"[col]);
  // Melting (docs/models/melting-freezing.md): the energy melted bonds released (J) and their count.
  if (sim.melting_enabled())
    for (const char* c : {"melted_energy", "bonds_melted"}) columns.push_back(c);
  // Force fields ([ocean], [bed]): each one's work (J), a part of external_work.
  const std::size_t n_fields = sim.external_forces().size();
  for (std::size_t f = 0; f < n_fields; ++f) columns.push_back(std::string("work_") + sim.external_forces().name(f));
  // Plasticity (docs/models/plasticity.md): the energy released by bonds re-formed at yield (J) and their count.
  if (sim.plasticity_enabled())
    for (const char* c : {"plastic_work", "bonds_yielded"}) columns.push_back(c);
  // Freezing at a distance (docs/models/melting-freezing.md): the bonds made at run time so far.
  if (sim.freezing_enabled()) columns.push_back("bonds_frozen");
  std::unique_ptr<CsvWriter> diagnostics;
  if (root) diagnostics = continued_csv(dir + "/diagnostics.csv", columns, restart_step);
  // Probes (src/run/parts/probes.hpp): measured inside the step, written here.
  sim.probes().set_default_every(diagnostics_every);
  sim.probes().set_last_step(plan.steps - 1);  // plan.steps counts from step 0, also on a restart
  std::unique_ptr<CsvWriter> probes;
  if (root && sim.probes().any()) probes = continued_csv(dir + "/probes.csv", sim.probes().columns(), restart_step);
  // Calving ([calving], src/run/parts/calving.hpp): the iceberg catalogue and a row per detection.
  std::unique_ptr<CsvWriter> icebergs, calving_rows, calving_front;
  if (root && !restart_step && sim.calving().enabled())
    for (const char* name : {"icebergs.csv", "calving.csv", "calving_front.csv"})
      std::filesystem::remove(std::filesystem::path(dir) / name);
  if (root && sim.calving().enabled()) {
    icebergs = continued_csv(dir + "/icebergs.csv", Calving<D>::iceberg_columns(), restart_step);
    calving_rows = continued_csv(dir + "/calving.csv", Calving<D>::calving_columns(), restart_step);
    if (sim.calving().writes_front_bins())
      calving_front = continued_csv(dir + "/calving_front.csv", Calving<D>::front_columns(), restart_step);
  }
  // Fretting ([fretting], src/run/parts/fretting.hpp): per cycle and per recorded step of the driven indenter.
  Fretting<D> fretting(scene, sim, plan.steps, plan.dt);
  std::unique_ptr<CsvWriter> fretting_cycles, fretting_loops, fretting_damage;
  if (root && fretting.enabled()) {
    fretting_cycles = continued_csv(dir + "/fretting.csv", Fretting<D>::cycle_columns(), restart_step);
    fretting_loops = continued_csv(dir + "/fretting_loops.csv", Fretting<D>::loop_columns(), restart_step);
    fretting_damage = continued_csv(dir + "/fretting_damage.csv", Fretting<D>::damage_columns(), restart_step);
  }
  const FrettingReductions fretting_ranks{
      [&](double v) { return comm.size() > 1 ? comm.max(v) : v; },
      [&](const std::vector<double>& v) { return comm.size() > 1 ? comm.gather_to_root(v) : v; }};
  std::unique_ptr<CsvWriter> events;
  const bool log_events = sim.fracture_enabled() && scene.fracture.event_log;
  if (root && log_events)
    events = continued_csv(dir + "/events.csv",
                           std::vector<std::string>{"step", "time", "gid_i", "gid_j", "x", "y", "z", "tensile",
                                                    "normal_stress", "shear_stress"},
                           restart_step);

  if (root) {
    std::fprintf(
        stderr,
        "numfrac: %zu particles, %zu bonds (%dD), dt = %.6g s (%s; critical %.6g s), %lld steps to t = %.6g s\n",
        n_particles, n_bonds, D, plan.dt, plan.dt_origin.c_str(), bound.lanczos, static_cast<long long>(plan.steps),
        plan.dt * static_cast<double>(plan.steps));
    std::fprintf(stderr, "numfrac: set-up %.3g s, of which the critical step %.3g s (Lanczos, %d iterations)\n",
                 setup_build, setup.bound_seconds, bound.lanczos_iterations);
    std::fprintf(stderr, "numfrac: output in %s\n", dir.c_str());
    if (sim.domain())
      std::fprintf(stderr,
                   "numfrac: %d ranks x %d threads; METIS cut %lld of %zu bonds (%s graph of %zu vertices, %.3g s)\n",
                   comm.size(), omp_get_max_threads(), static_cast<long long>(setup.partition.edge_cut), n_bonds,
                   setup.partition.coarsened ? "coarsened" : "particle", setup.partition.graph_vertices,
                   setup.partition.seconds);
  }

  const bool tty = isatty(fileno(stderr));
  std::string status = "completed";
  std::string failure;
  const auto t_loop = Clock::now();
  double last_progress = 0.0;
  std::int64_t steps_done = 0;
  auto last_checkpoint = Clock::now();
  Rebalancer<D> rebalancer(scene, sim);  // [parallel]: repartitions when the modelled imbalance pays for it
  rebalancer.set_end_step(plan.steps);
  // The set-up's ghost updates (the step bound's) are not the run's traffic.
  const double update_doubles_at_start = sim.domain() ? sim.domain()->contact_stats.update_doubles : 0.0;
  try {
    for (std::int64_t n = sim.step_index(); n < plan.steps; ++n) {
      // Every rank stops at the same step when any of them got the signal.
      const bool stop =
          comm.size() > 1 ? comm.max(g_stop_signal ? double(g_stop_signal) : 0.0) > 0.0 : g_stop_signal != 0;
      if (stop) {
        if (!g_stop_signal) g_stop_signal = SIGTERM;
        status = "interrupted";
        break;
      }
      if (scene.output.snapshots && n % snapshot_every == 0) write_snapshot();
      if (sim.domain() && options.repartition_every > 0 && n > 0 && n % options.repartition_every == 0) {
        const auto t_repartition = Clock::now();
        const auto [moved, cut] = sim.repartition();
        rebalancer.repartitioned(comm.max(seconds_since(t_repartition)));
        if (root && options.progress)
          std::fprintf(stderr, "%snumfrac: step %lld: repartitioned, %lld particles moved rank, %lld live bonds cut\n",
                       tty ? "\r" : "", static_cast<long long>(n), static_cast<long long>(moved),
                       static_cast<long long>(cut));
      }
      if (rebalancer.check(n, steps_done, seconds_since(t_loop)) && root && options.progress) {
        const auto& c = rebalancer.checks().back();
        std::fprintf(stderr,
                     "%snumfrac: step %lld: modelled imbalance %.3f, rebalanced to %.3f, %lld particles moved rank\n",
                     tty ? "\r" : "", static_cast<long long>(n), c.imbalance, c.imbalance_after,
                     static_cast<long long>(c.moved));
      }
      const bool diagnostics_row = n % diagnostics_every == 0 || n + 1 == plan.steps;
      sim.step(diagnostics_row || n % measure_every == 0);
      ++steps_done;
      if (sim.probes().any())
        for (const std::vector<double>& row : sim.probes().take_rows())
          if (probes) probes->row(row);
      if (sim.calving().enabled()) {
        for (const std::vector<double>& row : sim.calving().take_iceberg_rows())
          if (icebergs) icebergs->row(row);
        for (const std::vector<double>& row : sim.calving().take_calving_rows())
          if (calving_rows) calving_rows->row(row);
        for (const std::vector<double>& row : sim.calving().take_front_rows())
          if (calving_front) calving_front->row(row);
      }
      if (fretting.enabled()) {
        fretting.observe(sim, fretting_ranks);
        for (const std::vector<double>& row : fretting.take_cycle_rows())
          if (fretting_cycles) fretting_cycles->row(row);
        for (const std::vector<double>& row : fretting.take_loop_rows())
          if (fretting_loops) fretting_loops->row(row);
        for (const std::vector<double>& row : fretting.take_damage_rows())
          if (fretting_damage) fretting_damage->row(row);
      }
      if (log_events)
        for (const BreakEvent& e : gather_events(sim.take_events(), comm))
          events->row({double(e.step), e.time, double(e.gid_i), double(e.gid_j), e.position[0], e.position[1],
                       e.position[2], e.tensile ? 1.0 : 0.0, e.normal_stress, e.shear_stress});
      if (diagnostics_row) {
        ScopedPhase timer(sim.timers(), Phase::diagnostics);
        const EnergyLedger& l = sim.ledger();
        std::vector<double> row = {double(l.step),
                                   l.time,
                                   l.kinetic_translation,
                                   l.kinetic_rotation,
                                   l.elastic,
                                   l.damping_dissipated,
                                   l.external_work,
                                   l.broken_bonds,
                                   l.imbalance(),
                                   l.relative_imbalance(),
                                   double(sim.total_bonds() - sim.live_bonds()),
                                   seconds_since(t_loop)};
        for (double s : sim.timers().seconds) row.push_back(s);
        if (sim.contacts_enabled()) {
          for (double v :
               {l.contact_work, l.contact_elastic, double(sim.contacts_touching()), double(sim.contact_list_builds())})
            row.push_back(v);
          const RigidBoundaries<D>& rigid = sim.rigid();
          for (std::size_t b = 0; b < rigid.size(); ++b) {
            for (int c = 0; c < D; ++c) row.push_back(rigid.positions()[b][c]);
            for (int c = 0; c < D; ++c) row.push_back(rigid.velocities()[b][c]);
            for (int c = 0; c < D; ++c) row.push_back(rigid.forces()[b][c]);
            if constexpr (D == 2) row.push_back(rigid.moments()[b]);
            else
              for (int c = 0; c < 3; ++c) row.push_back(rigid.moments()[b][c]);
          }
        }
        if (periodic) {
          const StressTensor<D> stress = sim.cell_stress();
          for (const auto& [r, c] : stress_components) row.push_back(stress[static_cast<std::size_t>(r * D + c)]);
        }
        if (sim.melting_enabled()) {
          row.push_back(l.melted_energy);
          row.push_back(static_cast<double>(sim.bonds_melted()));
        }
        for (std::size_t f = 0; f < n_fields; ++f) row.push_back(f < l.field_work.size() ? l.field_work[f] : 0.0);
        if (sim.plasticity_enabled()) {
          row.push_back(l.plastic_work);
          row.push_back(static_cast<double>(sim.bonds_yielded()));
        }
        if (sim.freezing_enabled()) row.push_back(static_cast<double>(sim.bonds_frozen()));
        if (diagnostics) diagnostics->row(row);
      }
      const double elapsed = seconds_since(t_loop);
      if (root && options.progress &&
          (elapsed - last_progress >= scene.output.progress_seconds || n + 1 == plan.steps)) {
        last_progress = elapsed;
        const double rate = static_cast<double>(steps_done) / std::max(elapsed, 1e-9);
        const EnergyLedger& l = sim.ledger();
        std::fprintf(stderr,
                     "%sstep %lld/%lld (%.0f%%)  t = %.4g s  %.4g steps/s  ETA %s  E_kin %.4g J  E_el %.4g J  "
                     "ledger %.1e%s",
                     tty ? "\r" : "", static_cast<long long>(n + 1), static_cast<long long>(plan.steps),
                     100.0 * double(n + 1) / double(plan.steps), sim.time(), rate,
                     human_seconds(double(plan.steps - n - 1) / rate).c_str(), l.kinetic(), l.elastic,
                     l.relative_imbalance(), tty ? "   " : "\n");
      }
      // Checkpoints after the step's outputs: the rows of step n are in the files, the checkpoint is at n + 1.
      bool checkpoint_due = checkpoint_every > 0 && (n + 1) % checkpoint_every == 0;
      if (checkpoint_seconds > 0.0) {
        // The slowest rank's clock decides, so that every rank agrees.
        const double since = seconds_since(last_checkpoint);
        checkpoint_due = checkpoint_due || (comm.size() > 1 ? comm.max(since) : since) >= checkpoint_seconds;
      }
      if (checkpoint_due) {
        write_checkpoint_now();
        last_checkpoint = Clock::now();
      }
    }
  } catch (const UnstableError& e) {
    status = "unstable";
    failure = e.what();
  }
  if (root && options.progress && tty) std::fprintf(stderr, "\n");
  // Once, at the end, with the largest overlap of the run.
  const std::string contact_warning = sim.contact_warning();
  if (root && !contact_warning.empty()) std::fprintf(stderr, "numfrac: warning: %s\n", contact_warning.c_str());
  const double loop_seconds = seconds_since(t_loop);

  // A run stopped by a signal leaves a checkpoint to continue from.
  if (status == "interrupted") write_checkpoint_now();
  // The final state: after the last completed step (also when interrupted or unstable, for inspection).
  if (scene.output.snapshots) write_snapshot();
  if (snapshots) snapshots->close();
  const std::size_t bonds_broken = sim.total_bonds() - sim.live_bonds();
  const std::int64_t bonds_melted = sim.melting_enabled() ? sim.bonds_melted() : 0;
  const std::int64_t bonds_yielded = sim.plasticity_enabled() ? sim.bonds_yielded() : 0;
  const double calving_seconds = sim.calving().enabled() ? comm.max(sim.calving().seconds()) : 0.0;
  if (root && sim.calving().enabled() && sim.calving().detections() > 0)
    std::fprintf(
        stderr,
        "numfrac: calving: %lld detections, %lld icebergs, %.3g s detecting (%.3g ns per particle per detection)\n",
        static_cast<long long>(sim.calving().detections()), static_cast<long long>(sim.calving().icebergs_reported()),
        calving_seconds, 1e9 * calving_seconds / (double(sim.calving().detections()) * double(n_particles)));
  // Memory and phase times: the largest over the ranks (the slowest rank sets the pace).
  const MemoryReport memory = memory_of(sim);
  const double bytes_per_rank = comm.max(memory.total());
  // What the processes hold beside that count (libraries, heap slack, set-up's peak), summed over the ranks.
  const ResidentMemory resident = resident_memory();
  const double resident_bytes = comm.size() > 1 ? comm.sum(resident.now) : resident.now;
  const double peak_resident_bytes = comm.size() > 1 ? comm.sum(resident.peak) : resident.peak;
  const double counted_bytes = comm.size() > 1 ? comm.sum(memory.total()) : memory.total();
  // Set-up memory per rank: the most particles each rank held while setting up (the whole body where every rank
  // builds it) and its peak resident memory after set-up (summary.json "setup_memory", docs/parallel.md).
  JsonObject setup_memory;
  {
    std::vector<double> held =
        comm.gather_to_root(std::vector<double>{static_cast<double>(setup.setup_particles_held)});
    std::vector<double> peak = comm.gather_to_root(std::vector<double>{setup_peak_rss_bytes});
    setup_memory.add("particles_held_by_rank", held).add("peak_rss_bytes_by_rank", peak);
  }
  // Every rank's phase times and loop time, in rank order, before they are reduced to the slowest rank's: the
  // per-rank breakdown and each phase's imbalance (summary.json "timings_per_rank_seconds", docs/scaling.md).
  std::vector<double> local_times(sim.timers().seconds.begin(), sim.timers().seconds.end());
  local_times.push_back(loop_seconds);
  const std::vector<double> times_by_rank = comm.gather_to_root(local_times);
  JsonObject timings_per_rank;
  if (root) {
    const auto ranks = static_cast<std::size_t>(comm.size()), n_times = local_times.size();
    for (std::size_t p = 0; p < n_times; ++p) {
      std::vector<double> of_phase(ranks);
      for (std::size_t r = 0; r < ranks; ++r) of_phase[r] = times_by_rank[r * n_times + p];
      timings_per_rank.add(p + 1 < n_times ? phase_name(static_cast<Phase>(p)) : "loop", of_phase);
    }
  }
  for (double& t : sim.timers().seconds) t = comm.max(t);
  JsonObject timings;
  for (int p = 0; p < static_cast<int>(Phase::count); ++p)
    timings.add(phase_name(static_cast<Phase>(p)), sim.timers().seconds[p]);
  report_resident_memory("the loop's end");
  timings.add("setup", setup_build).add("setup_step_bound", setup.bound_seconds).add("loop", loop_seconds);
  const double particle_steps = double(n_particles) * double(std::max<std::int64_t>(steps_done, 1));
  JsonObject summary;
  summary.add("numfrac_version", std::string(kVersion))
      .add("scene", scene.file)
      .add("status", status)
      .add("dimension", static_cast<long long>(D))
      .add("particles", static_cast<long long>(n_particles))
      .add("bonds", static_cast<long long>(n_bonds))
      .add("bonds_broken", static_cast<long long>(bonds_broken))
      .add("steps", static_cast<long long>(sim.step_index()))
      .add("dt", plan.dt)
      .add("critical_dt", bound.lanczos)
      .add("simulated_time", sim.time())
      .add("wall_seconds", seconds_since(t_start))
      .add("ns_per_particle_step", 1e9 * loop_seconds / particle_steps)
      .add("ns_per_particle_step_compute", 1e9 *
                                               (sim.timers()[Phase::bonds] + sim.timers()[Phase::contacts] +
                                                sim.timers()[Phase::fracture] + sim.timers()[Phase::integrate]) /
                                               particle_steps)
      .add("bytes_per_particle",
           comm.size() > 1 ? comm.sum(memory.total()) / double(n_particles) : memory.total() / double(n_particles))
      .add("bytes_largest_rank", bytes_per_rank)
      .add("setup_memory", setup_memory)
      .add("threads", static_cast<long long>(omp_get_max_threads()))
      .add("ranks", static_cast<long long>(comm.size()))
      .add("bond_loads", std::string(scene.bonding.loads == BondLoads::streamed ? "streamed" : "stored"))
      .add("energy", ledger_json(sim.ledger(), sim.melting_enabled(), sim.plasticity_enabled()))
      .add("timings_seconds", timings)
      .add("timings_per_rank_seconds", timings_per_rank);
  if (sim.melting_enabled()) summary.add("bonds_melted", static_cast<long long>(bonds_melted));
  if (sim.plasticity_enabled()) summary.add("bonds_yielded", static_cast<long long>(bonds_yielded));
  if (sim.freezing_enabled()) summary.add("bonds_frozen", static_cast<long long>(sim.bonds_frozen()));
  if (sim.calving().enabled())
    summary.add("calving", JsonObject()
                               .add("detections", static_cast<long long>(sim.calving().detections()))
                               .add("icebergs", static_cast<long long>(sim.calving().icebergs_reported()))
                               .add("detection_seconds", calving_seconds));
  if (!sim.body().bodies.empty()) summary.add("bodies", bodies_json(sim, comm));
  if (!failure.empty()) summary.add("failure", failure);
  if (!contact_warning.empty()) summary.add("contact_warning", contact_warning);
  if (const Domain<D>* domain = sim.domain()) {
    // Halo traffic over the run, summed over the ranks (docs/parallel.md, contact ghosts).
    const auto& g = domain->contact_stats;
    JsonObject halo;
    halo.add("contact_ghost_rebuilds", static_cast<long long>(g.rebuilds))
        .add("contact_ghosts_sent", static_cast<long long>(comm.sum(g.sent)))
        .add("contact_ghosts_sent_by_bounding_boxes", static_cast<long long>(comm.sum(g.box_rule_sent)))
        .add("ghost_update_bytes", comm.sum(g.update_doubles - update_doubles_at_start) * double(sizeof(double)));
    summary.add("halo", halo);
  }
  if (rebalancer.active()) {
    // Per check, by step: the modelled imbalance; per repartition, the particles moved (docs/parallel.md).
    JsonObject imbalance, moved, rank_costs, rank_terms;
    for (const auto& c : rebalancer.checks()) {
      imbalance.add(std::to_string(c.step), c.imbalance);
      if (c.repartitioned) moved.add(std::to_string(c.step), static_cast<long long>(c.moved));
      rank_costs.add(std::to_string(c.step), c.rank_costs);
      rank_terms.add(std::to_string(c.step), c.rank_terms);
    }
    JsonObject balance;
    balance.add("checks", static_cast<long long>(rebalancer.checks().size()))
        .add("repartitions", static_cast<long long>(rebalancer.repartitions()))
        .add("repartition_seconds", rebalancer.repartition_seconds_total())
        .add("imbalance_by_step", imbalance)
        .add("moved_by_step", moved)
        .add("cost_by_rank_by_step", rank_costs)
        .add("cost_terms_by_rank_by_step", rank_terms);  // per rank: particles, bond ends, pair ends, ghosts sent
    summary.add("rebalance", balance);
  }
  if (root) write_file_atomically(dir + "/summary.json", summary.str() + "\n");

  if (status == "unstable") {
    if (!root) return 3;
    std::fprintf(stderr, "numfrac: %s\nnumfrac: the state at the failure is the last snapshot in %s\n", failure.c_str(),
                 dir.c_str());
    return 3;
  }
  if (status == "interrupted") {
    const int signal_number = int(g_stop_signal);
    g_stop_signal = 0;  // consumed: a later run in the same process starts afresh
    const int code = signal_number == SIGUSR1 ? kExitRequeue : 128 + signal_number;
    if (!root) return code;
    std::fprintf(stderr,
                 "numfrac: interrupted by signal %d at step %lld; checkpoint, state and summary written to %s "
                 "(continue with numfrac run --restart %s)\n",
                 signal_number, static_cast<long long>(sim.step_index()), dir.c_str(),
                 checkpoint_path(checkpoint_dir, sim.step_index()).c_str());
    return code;
  }
  if (root) {
    std::fprintf(stderr,
                 "numfrac: done: %lld steps in %s (%.3g ns per particle-step on %d threads); ledger closes to %.2e\n",
                 static_cast<long long>(steps_done), human_seconds(loop_seconds).c_str(),
                 1e9 * loop_seconds / particle_steps, omp_get_max_threads(), sim.ledger().relative_imbalance());
    if (resident_bytes > 0.0)
      std::fprintf(stderr,
                   "numfrac: memory: %.0f bytes per particle counted (summary.json bytes_per_particle); resident "
                   "%.0f, at the peak %.0f\n",
                   counted_bytes / double(n_particles), resident_bytes / double(n_particles),
                   peak_resident_bytes / double(n_particles));
    std::printf("Output: %s\n", std::filesystem::absolute(dir).c_str());
    if (snapshots)
      std::printf(
          "  open %s/snapshots.xdmf in ParaView (choose the Xdmf3 reader); diagnostics.csv and summary.json beside "
          "it\n",
          std::filesystem::absolute(dir).c_str());
  }
  return 0;
}

// Packing fraction, coordination and size distributions of a random packing or an imported set.
void report_packing(const Scene& scene, const PackingReport& r, std::ostream& out) {
  const int D = scene.dimension;
  out << "packing      fraction " << r.packing_fraction << " (" << (D == 2 ? "area" : "volume")
      << (r.fraction_estimated_from_all ? ", of the whole set over its bounding box: too few particles for a bulk"
                                        : ", bulk");
  if (r.generated) {
    out << "; jammed tile " << r.periodic_fraction << " with " << r.tile_particles << " particles";
    if (r.tiles > 1) out << ", repeated " << r.tiles << " times";
    out << ", " << r.sweeps << " sweeps, " << human_seconds(r.generation_seconds);
    // The factor that made each periodic edge a whole number of tiles (docs/models/periodic.md).
    if (scene.periodic.any())
      out << "; radii scaled by " << std::setprecision(9) << r.periodic_radius_scale << std::setprecision(6)
          << " to tile the periodic edges";
  }
  out << "); largest overlap " << 100.0 * r.max_overlap << " % of r_i + r_j\n";
  if (r.removed_diluted + r.removed_unconnected > 0)
    out << "             removed " << r.removed_diluted << " particles to dilute, " << r.removed_unconnected
        << " not bonded to the largest cluster\n";
  out << "coordination mean " << r.mean_coordination_interior << " in the bulk (" << r.interior_particles
      << (r.interior_particles == r.particles ? " particles: all of them, too few for a bulk"
                                              : " particles at least 2 largest diameters inside")
      << "), " << r.mean_coordination << " overall; bulk histogram";
  std::size_t total = 0;
  for (std::size_t c : r.coordination_histogram) total += c;
  for (std::size_t z = 0; z < r.coordination_histogram.size(); ++z)
    if (r.coordination_histogram[z] > 0)
      out << " " << z << ":" << std::setprecision(3) << 100.0 * double(r.coordination_histogram[z]) / double(total)
          << "%";
  out << std::setprecision(6) << "\n";
  out << "radii        min " << r.radius_min << ", p10 " << r.radius_percentiles[0] << ", p25 "
      << r.radius_percentiles[1] << ", median " << r.radius_percentiles[2] << ", p75 " << r.radius_percentiles[3]
      << ", p90 " << r.radius_percentiles[4] << ", max " << r.radius_max << ", mean " << r.radius_mean << " m\n";
  out << "calibration  affine: E = E_b x " << r.bond_sum << " (the bonds' (1/V) sum l^2 (A/l) w(k_s/k_n))";
  for (std::size_t m = 0; m < scene.materials.size(); ++m)
    out << "; E_b(" << scene.materials[m].name << ") = " << r.bond_modulus[m] << " Pa";
  if (r.measured) {
    out << "\n             measured on a sample block of " << r.sample_particles << " particles (" << r.sample_probes
        << " static solves, " << r.sample_iterations
        << " CG iterations): with affine bonds E = " << r.sample_young_affine << " Pa, nu = " << r.sample_poisson_affine
        << "; rotational stiffnesses x " << r.rotation_factor << ", all stiffnesses x " << r.stiffness_factor
        << " give E = " << r.sample_young << " Pa, nu = " << r.sample_poisson << "\n";
  } else {
    out << "\n             the built body's affine E = " << r.affine_young
        << " Pa (with its per-particle factors); a relaxed random network is softer (about 0.8 x in 2D, 0.7 x in 3D) "
           "and its nu higher: calibration = \"measured\" corrects both (docs/models/random-packing.md)\n";
  }
}

// check's lines for a several-body scene: one per body.
template <int D>
void report_bodies(const Scene& scene, const Body<D>& body, std::ostream& out) {
  static const char* lattice_names[] = {"triangular", "fcc", "simple_cubic"};
  for (std::size_t b = 0; b < body.bodies.size(); ++b) {
    const BodyReport& r = body.bodies[b];
    const BodySpec& spec = scene.bodies[b];
    out << "body         " << r.name << ": " << r.particles << " particles (global ids " << r.first_particle << " to "
        << r.first_particle + r.particles - 1 << "), " << r.bonds << " bonds, mass " << r.mass << " kg, material";
    for (std::size_t m = 0; m < r.materials.size(); ++m)
      out << (m ? ", " : " ") << scene.materials[static_cast<std::size_t>(r.materials[m])].name;
    if (!spec.packing)
      out << "; " << lattice_names[int(spec.lattice.type)] << " lattice, spacing " << spec.lattice.spacing << " m";
    else if (r.packing && r.packing->generated)
      out << "; random " << (spec.packing->mode == PackingSpec::Mode::dense ? "dense" : "loose")
          << " packing, fraction " << r.packing->packing_fraction << ", mean diameter " << 2.0 * r.packing->radius_mean
          << " m";
    else out << "; particles from " << spec.packing->file;
    if (norm(spec.velocity) > 0.0 || norm(spec.angular_velocity) > 0.0) {
      out << "; initial velocity (" << spec.velocity[0] << ", " << spec.velocity[1];
      if (D == 3) out << ", " << spec.velocity[2];
      out << ") m/s, angular velocity ";
      if (D == 2) out << spec.angular_velocity[2];
      else
        out << "(" << spec.angular_velocity[0] << ", " << spec.angular_velocity[1] << ", " << spec.angular_velocity[2]
            << ")";
      out << " rad/s";
    }
    out << "\n";
  }
}

template <int D>
int check_dimension(const Scene& scene, std::ostream& out) {
  const auto t0 = Clock::now();
  Simulation<D> sim(scene, build_body<D>(scene));
  const double build_seconds = seconds_since(t0);
  const Body<D>& body = sim.body();
  const std::size_t n = sim.particles().n_owned;
  const std::size_t m = sim.bonds().size();
  static const char* lattice_names[] = {"triangular", "fcc", "simple_cubic"};
  out << std::setprecision(6);
  if (!scene.bodies.empty()) {
    out << "scene        " << scene.file << " (" << D << "D, " << scene.bodies.size() << " bodies)\n";
  } else if (scene.packing) {
    const PackingReport& r = *body.packing;
    out << "scene        " << scene.file << " (" << D << "D, "
        << (r.generated
                ? (scene.packing->mode == PackingSpec::Mode::dense ? "random dense packing" : "random loose packing")
                : "particles from " + scene.packing->file)
        << ", mean diameter " << 2.0 * r.radius_mean << " m)\n";
  } else {
    out << "scene        " << scene.file << " (" << D << "D, " << lattice_names[int(scene.lattice.type)]
        << " lattice, spacing " << scene.lattice.spacing << " m)\n";
  }
  out << "particles    " << n << "\n";
  out << "bonds        " << m << " (mean coordination " << (n ? 2.0 * double(m) / double(n) : 0.0) << ")\n";
  if (!scene.bodies.empty()) {
    report_bodies(scene, body, out);
  } else if (scene.packing) {
    report_packing(scene, *body.packing, out);
  } else {
    // The lattice's own packing fraction (discs / spheres of diameter = spacing) and the body's coordination.
    static const double lattice_fraction[] = {M_PI / (2.0 * std::sqrt(3.0)), M_PI / (3.0 * std::sqrt(2.0)), M_PI / 6.0};
    std::vector<std::size_t> degree(n, 0), histogram;
    const std::vector<std::int32_t> ends_j = body.origin_ends_j();
    for (std::size_t k = 0; k < m; ++k) {
      ++degree[body.bonds.i[k]];
      ++degree[ends_j[k]];
    }
    for (std::size_t z : degree) {
      if (histogram.size() <= z) histogram.resize(z + 1, 0);
      ++histogram[z];
    }
    out << "packing      fraction " << lattice_fraction[int(scene.lattice.type)] << " (" << (D == 2 ? "area" : "volume")
        << ", the lattice's); coordination histogram";
    for (std::size_t z = 0; z < histogram.size(); ++z)
      if (histogram[z] > 0)
        out << " " << z << ":" << std::setprecision(3) << 100.0 * double(histogram[z]) / double(n) << "%";
    out << std::setprecision(6) << "; radius " << 0.5 * scene.lattice.spacing << " m (all equal)\n";
  }
  for (std::size_t g = 0; g < scene.groups.size(); ++g) {
    static const char* kinds[] = {"fixed", "prescribed velocity", "applied force", "initial velocity",
                                  "per-component control"};
    out << "group        " << scene.groups[g].name << ": " << body.group_size[g] << " particles, "
        << kinds[int(scene.groups[g].kind)] << "\n";
  }
  for (std::size_t t = 0; t < body.calibration.size(); ++t) {
    const BondCalibration& cal = body.calibration[t];
    // Several bodies: the body whose type this is gives the material and the lattice.
    bool packed = scene.packing.has_value();
    const LatticeSpec* lattice = &scene.lattice;
    for (std::size_t b = 0; b < body.bodies.size(); ++b)
      if (t >= body.bodies[b].first_type && t < body.bodies[b].first_type + body.bodies[b].types) {
        packed = scene.bodies[b].packing.has_value();
        lattice = &scene.bodies[b].lattice;
      }
    const MaterialSpec& mat = scene.materials[lattice->material];
    const Beam& beam = cal.type.beam;
    out << "bond type    " << cal.type.name << ": " << law_name(cal.type.kind)
        << (packed ? ", mean k_n = " : ", k_n = ") << beam.k_n << " N/m";
    if (cal.type.kind == BondLawKind::lennard_jones) {
      out << ", epsilon = " << cal.type.lj.epsilon << " J";
    } else {
      out << ", k_bend = " << beam.k_bend << " N m/rad";
      if (beam.k_bend_cross != 0.0) out << ", k_bend_cross = " << beam.k_bend_cross << " N m/rad";
      if (D == 3) out << ", k_twist = " << beam.k_twist << " N m/rad";
    }
    out << " (k_s/k_n = " << cal.alpha << ")\n";
    if (packed) continue;
    if (cal.beam_young > 0.0) {
      out << "             beam: E_b = " << cal.beam_young << " Pa, section size " << cal.section_size;
      if (cal.phi > 0.0) out << ", Phi = " << cal.phi;
      out << "\n";
    }
    out << "             lattice formula gives back E = " << cal.predicted_young
        << " Pa, nu = " << cal.predicted_poisson;
    if (std::fabs(cal.predicted_poisson - mat.poisson) > 1e-6 && lattice->type != LatticeType::simple_cubic)
      out << "  (differs from the material's nu: the section or the law fixes it)";
    out << "\n";
  }
  const MemoryReport mem = memory_of(sim);
  out << "memory       " << mem.total() / 1048576.0 << " MiB = " << mem.total() / double(n)
      << " bytes/particle: particles " << mem.particle_bytes / double(n) << ", bonds " << mem.bond_bytes / double(n)
      << ", adjacency " << mem.adjacency_bytes / double(n) << ", bond results " << mem.work_bytes / double(n)
      << ", contacts " << mem.contact_bytes / double(n) << ", other " << mem.other_bytes / double(n) << "\n";
  if (sim.contacts_enabled() && mem.contact_bytes == 0.0) {
    // The contact list is built at the first step: its per-particle part (positions at the build, CSR
    // offset, a mark per bond; the gathered force and torque once a pair or a rigid surface can touch) is known
    // now, its pairs are not. Per pair: ends, bond, springs, touching, global ids, two CSR entries, result
    // (kernels/contacts.hpp).
    const double per_particle = sizeof(Vec<D>) + sizeof(std::size_t) + double(sim.bonds().size()) / double(n);
    const std::size_t gather = sizeof(Vec<D>) + sizeof(AngularVector<D>);
    const std::size_t per_pair = 2 * sizeof(std::uint32_t) + sizeof(std::int64_t) + sizeof(ContactState<D>) + 1 +
                                 2 * sizeof(std::int64_t) + 2 * (sizeof(std::uint32_t) + 1) + sizeof(ContactResult<D>);
    out << "             contacts: the list is built at the first step, then " << per_particle
        << " bytes/particle plus " << per_pair << " bytes per pair that can touch (unbonded or bond broken), and "
        << gather << " bytes/particle for the contact loads once any pair is listed or a wall or indenter is on\n";
  }
  // The bound takes the longest on a large scene (two Lanczos runs of up to 61 bond passes each): what is
  // known already is on the screen while it runs.
  out.flush();
  const auto t_bound = Clock::now();
  const StepBound bound = sim.step_bound(true);
  const double bound_seconds = seconds_since(t_bound);
  const StepPlan plan = plan_steps<D>(scene, bound, std::nullopt);
  if (sim.contacts_enabled()) {
    const ContactLaw& law = sim.contact_law();
    out << "contacts     " << (law.model == ContactModel::linear ? "linear, k = " : "hertz, E* = ") << law.stiffness
        << (law.model == ContactModel::linear ? " N/m" : " Pa") << ", damping ratio " << law.damping_ratio
        << " (restitution " << scene.contacts.restitution << "), friction " << law.friction << ", k_t/k_n "
        << law.tangential_ratio << ", rolling friction " << law.rolling_friction << ", skin "
        << scene.contacts.skin * body.length_scale << " m; bound " << bound.contact << " s\n";
    for (const WallSpec& w : scene.walls)
      if (scene.bed.enabled && w.name == "bed")
        out << bed_description(scene) << "\n";  // the [bed] table's wall: what the bed is
      else
        out << "wall         " << w.name << ": through (" << w.point[0] << ", " << w.point[1]
            << (D == 3 ? ", " + std::to_string(w.point[2]) : std::string()) << ") m, normal (" << w.normal[0] << ", "
            << w.normal[1] << (D == 3 ? ", " + std::to_string(w.normal[2]) : std::string()) << "), friction "
            << w.friction << "\n";
    for (const IndenterSpec& in : scene.indenters) {
      out << "indenter     " << in.name << ": "
          << (in.shape == IndenterSpec::Shape::cylinder ? "cylinder"
              : D == 2                                  ? "disc"
                                                        : "sphere")
          << " of radius " << in.radius << " m at (";
      for (int c = 0; c < D; ++c) out << (c ? ", " : "") << in.center[c];
      out << ") m, friction " << in.friction;
      if (in.mass) out << ", mass " << *in.mass << " kg";
      out << "\n";
    }
  }
  out << "critical dt  " << bound.lanczos << " s (all modes; Lanczos, " << bound.lanczos_iterations << " iterations"
      << (sim.contacts_enabled() ? ", and the contact bound" : "") << "); " << bound.lanczos_translation
      << " s with rotations held\n";
  out << "safe bound   " << bound.gershgorin << " s (Gershgorin: translations " << bound.gershgorin_translation
      << " s, rotations " << bound.gershgorin_rotation << " s)\n";
  out << "dt           " << plan.dt << " s (" << plan.dt_origin << ") = " << plan.dt / bound.lanczos
      << " of the critical step\n";
  out << "steps        " << plan.steps << " to t = " << plan.dt * double(plan.steps) << " s\n";
  sim.set_dt(plan.dt);
  const int probe = 5;
  const auto t1 = Clock::now();
  for (int k = 0; k < probe; ++k) sim.step(k == probe - 1);
  const double per_step = seconds_since(t1) / probe;
  out << "cost         " << per_step * 1e3 << " ms/step measured over " << probe << " steps on "
      << omp_get_max_threads() << " threads (" << 1e9 * per_step / double(n) << " ns per particle-step); run estimate "
      << human_seconds(per_step * double(plan.steps)) << " plus set-up ("
      << human_seconds(build_seconds + bound_seconds) << ", of which the critical step " << human_seconds(bound_seconds)
      << ")\n";
  return 0;
}

}  // namespace

void catch_stop_signals() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGUSR1}) sigaction(sig, &action, nullptr);
}

int run_scene(const Scene& scene, const RunOptions& options, const Communicator& comm) {
  return scene.dimension == 2 ? run_dimension<2>(scene, options, comm) : run_dimension<3>(scene, options, comm);
}

namespace {

template <int D>
int export_dimension(const Scene& scene, const std::string& path, std::ostream& out) {
  const auto t0 = Clock::now();
  const Body<D> body = build_body<D>(scene);
  ParticleSet set;
  set.dimension = D;
  std::vector<std::string> names;
  std::vector<int> scene_materials =
      scene.packing ? scene.packing->materials : std::vector<int>{scene.lattice.material};
  for (int m : scene_materials) names.push_back(scene.materials[m].name);
  const Particles<D>& p = body.particles;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    Vec3 x{};
    for (int k = 0; k < D; ++k) x[k] = p.position[a][k];
    set.position.push_back(x);
    set.radius.push_back(p.radius[a]);
    const auto found = std::find(scene_materials.begin(), scene_materials.end(), p.material[a]);
    set.material.push_back(static_cast<std::uint16_t>(found - scene_materials.begin()));
  }
  const std::vector<std::int32_t> ends_j = body.origin_ends_j();
  for (std::size_t k = 0; k < body.bonds.size(); ++k) set.bonds.push_back({body.bonds.i[k], ends_j[k]});
  // The initial motion an imported file gave the body (before its groups), written where there is any.
  bool moving = false, spinning = false;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    moving = moving || norm(p.velocity[a]) > 0.0;
    spinning = spinning || detail::ang_norm2(p.angular_velocity[a]) > 0.0;
  }
  for (std::size_t a = 0; moving && a < p.n_owned; ++a) {
    Vec3 v{};
    for (int k = 0; k < D; ++k) v[k] = p.velocity[a][k];
    set.velocity.push_back(v);
  }
  for (std::size_t a = 0; spinning && a < p.n_owned; ++a) {
    Vec3 w{};
    if constexpr (D == 2) w[2] = p.angular_velocity[a];
    else w = p.angular_velocity[a];
    set.angular_velocity.push_back(w);
  }
  for (const std::string& file : write_particle_file(path, set, names)) out << "wrote        " << file << "\n";
  out << "particles    " << set.size() << ", bonds " << set.bonds.size() << " (built in "
      << human_seconds(seconds_since(t0)) << "); read it back with [packing] file = \""
      << std::filesystem::path(path).filename().string() << "\"\n";
  return 0;
}

}  // namespace

namespace {

template <int D>
int partition_dimension(const Scene& scene, int ranks, std::size_t coarsen_above, std::ostream& out,
                        const Communicator* comm = nullptr) {
  const auto t0 = Clock::now();
  const Body<D> body = build_body<D>(scene);
  const double build_seconds = seconds_since(t0);
  const Particles<D>& p = body.particles;
  const std::size_t n = p.n_owned;
  std::vector<Vec3> positions(n);
  double max_radius = 0.0;
  for (std::size_t a = 0; a < n; ++a) {
    for (int c = 0; c < D; ++c) positions[a][c] = p.position[a][c];
    max_radius = std::max(max_radius, p.radius[a]);
  }
  PartitionOptions options;
  options.parts = ranks;
  options.coarsen_above = coarsen_above;
  PartitionResult part;
  std::int64_t occupied = 0;
  LatticeCensus census;
  std::vector<std::int64_t> built(static_cast<std::size_t>(ranks), 0);  // particles each rank builds at set-up
  const std::vector<std::int32_t> ends_j = body.origin_ends_j();
  if (!scene.packing && scene.bodies.empty() && !scene.periodic.any() && ranks > 1) {
    // What a run does with a lattice: cut the grid cells of a site census (docs/parallel.md).
    const auto t_cut = Clock::now();
    census = lattice_census(scene, census_cell_side(scene, ranks));
    for (const std::int64_t c : census.count) occupied += c > 0;
    if (occupied >= 16 * ranks) {
      const std::vector<int> cell_part = partition_cells(census.count, census.dims, ranks);
      // A rank builds its cells and every cell next to one of them: each cell is built by the parts around it.
      const auto& dims = census.dims;
      std::vector<int> around;
      for (std::int64_t z = 0; z < dims[2]; ++z)
        for (std::int64_t y = 0; y < dims[1]; ++y)
          for (std::int64_t x = 0; x < dims[0]; ++x) {
            const auto c = static_cast<std::size_t>((z * dims[1] + y) * dims[0] + x);
            if (census.count[c] == 0) continue;
            around.clear();
            for (std::int64_t dz = -1; dz <= 1; ++dz)
              for (std::int64_t dy = -1; dy <= 1; ++dy)
                for (std::int64_t dx = -1; dx <= 1; ++dx) {
                  const std::int64_t X = x + dx, Y = y + dy, Z = z + dz;
                  if (X < 0 || Y < 0 || Z < 0 || X >= dims[0] || Y >= dims[1] || Z >= dims[2]) continue;
                  const int q = cell_part[static_cast<std::size_t>((Z * dims[1] + Y) * dims[0] + X)];
                  if (q >= 0) around.push_back(q);
                }
            std::sort(around.begin(), around.end());
            around.erase(std::unique(around.begin(), around.end()), around.end());
            for (const int q : around) built[static_cast<std::size_t>(q)] += census.count[c];
          }
      part.owner.resize(n);
      for (std::size_t a = 0; a < n; ++a)
        part.owner[a] = cell_part[static_cast<std::size_t>(census.cell_of(positions[a]))];
      for (std::size_t k = 0; k < body.bonds.size(); ++k)
        part.edge_cut +=
            part.owner[static_cast<std::size_t>(body.bonds.i[k])] != part.owner[static_cast<std::size_t>(ends_j[k])];
      part.coarsened = true;
      part.graph_vertices = static_cast<std::size_t>(occupied);
      part.seconds = seconds_since(t_cut);
    }
  }
  if (part.owner.empty()) part = partition_bond_graph(positions, body.bonds.i, ends_j, options);
  const double reach = scene.contacts.enabled ? 2.0 * max_radius + scene.contacts.skin * body.length_scale : 0.0;
  const PartStatistics s =
      partition_statistics(positions, D, body.bonds.i, ends_j, part.owner, ranks, reach, Domain<D>::kStateValues);
  auto stats = [](const std::vector<std::size_t>& v) {
    std::vector<std::size_t> sorted(v);
    std::sort(sorted.begin(), sorted.end());
    double mean = 0.0;
    for (std::size_t x : v) mean += double(x);
    mean /= double(std::max<std::size_t>(v.size(), 1));
    std::ostringstream o;
    o << "min " << sorted.front() << ", median " << sorted[sorted.size() / 2] << ", mean " << std::setprecision(4)
      << mean << ", max " << sorted.back();
    return std::make_pair(o.str(), mean);
  };
  out << "scene        " << scene.file << " (" << D << "D): " << n << " particles, " << body.bonds.size()
      << " bonds (built in " << human_seconds(build_seconds) << ")\n";
  out << "partition    METIS k-way into " << ranks << " parts of the "
      << (occupied > 0 && part.coarsened
              ? "lattice's grid cells (site census, cells of " + std::to_string(census.cell_side) + " m)"
          : part.coarsened ? std::string("coarsened (grid-cell) bond graph")
                           : std::string("particle bond graph"))
      << ", " << part.graph_vertices << " vertices, in " << human_seconds(part.seconds) << " (census included)\n";
  out << "edge cut     " << part.edge_cut << " bonds (" << std::setprecision(4)
      << 100.0 * double(part.edge_cut) / double(std::max<std::size_t>(body.bonds.size(), 1))
      << " % of all): each is evaluated on both of its ranks\n";
  const auto [owned_text, owned_mean] = stats(s.owned);
  const std::size_t owned_max = *std::max_element(s.owned.begin(), s.owned.end());
  out << "particles    per rank " << owned_text << "; imbalance max/mean " << std::setprecision(4)
      << double(owned_max) / owned_mean << "\n";
  out << "bonds        per rank " << stats(s.bonds).first
      << " (of which both ends owned: " << stats(s.interior_bonds).first << ")\n";
  out << "bond ghosts  per rank " << stats(s.bond_ghosts).first << "\n";
  if (reach > 0.0)
    out << "contact gh.  per rank " << stats(s.contact_ghosts).first << " (cells within " << reach
        << " m of owned particles)\n";
  out << "neighbours   per rank " << stats(s.neighbours).first << "\n";
  const auto [halo_text, halo_mean] = stats(s.halo_bytes);
  double halo_total = 0.0;
  for (std::size_t b : s.halo_bytes) halo_total += double(b);
  out << "halo         bytes received per rank per step " << halo_text << "; all ranks " << halo_total
      << " bytes/step (" << Domain<D>::kStateValues << " doubles per ghost)\n";
  // Set-up memory (docs/parallel.md): lattices build only a rank's cells and the layer around them;
  // packings build the whole body on every rank.
  const double per_particle =
      Particles<D>::bytes_per_particle() + (double(body.bonds.size()) * Bonds<D>::bytes_per_bond() +
                                            double(body.bonds.frames.size() * sizeof(BondFrame<D>))) /
                                               double(std::max<std::size_t>(n, 1));
  if (occupied > 0 && part.coarsened)
    out << "memory       set-up per rank: the census, " << double(census.count.size()) * 8.0 / 1048576.0
        << " MiB, and its cells with the layer around them, at most " << *std::max_element(built.begin(), built.end())
        << " particles = " << double(*std::max_element(built.begin(), built.end())) * per_particle / 1048576.0
        << " MiB\n";
  else out << "memory       set-up: the whole body on every rank, " << double(n) * per_particle / 1048576.0 << " MiB\n";
  if (ranks <= 16) {
    out << "rank  particles  bonds  interior  bond_ghosts  contact_ghosts  neighbours  halo_bytes\n";
    for (int r = 0; r < ranks; ++r) {
      const auto q = static_cast<std::size_t>(r);
      out << std::setw(4) << r << std::setw(11) << s.owned[q] << std::setw(7) << s.bonds[q] << std::setw(10)
          << s.interior_bonds[q] << std::setw(13) << s.bond_ghosts[q] << std::setw(16) << s.contact_ghosts[q]
          << std::setw(12) << s.neighbours[q] << std::setw(12) << s.halo_bytes[q] << "\n";
    }
  }
  if (comm && comm->size() == 1 && ranks > 1) {
    // The repartitioner from this cut (docs/parallel.md, "Repartitioning"): the particle graph, every vertex
    // weighted by the cost model at the start (1 + cost_bond x bonds + cost_ghost x the parts it is a bond
    // ghost on; no contact pairs yet), repartitioned by Zoltan for `ranks` parts.
    LocalGraph graph;
    graph.dimension = D;
    graph.parts = ranks;
    graph.part = part.owner;
    std::vector<std::vector<std::int64_t>> partners(n);
    for (std::size_t k = 0; k < body.bonds.size(); ++k) {
      const auto i = static_cast<std::size_t>(body.bonds.i[k]), j = static_cast<std::size_t>(ends_j[k]);
      if (i == j) continue;
      partners[i].push_back(static_cast<std::int64_t>(j));
      partners[j].push_back(static_cast<std::int64_t>(i));
    }
    graph.edge_offset.assign(1, 0);
    for (std::size_t a = 0; a < n; ++a) {
      graph.gid.push_back(static_cast<std::int64_t>(a));
      for (int c = 0; c < 3; ++c) graph.xyz.push_back(positions[a][static_cast<std::size_t>(c)]);
      std::vector<int> ghost_on;
      for (const std::int64_t b : partners[a]) {
        graph.edge_gid.push_back(b);
        graph.edge_rank.push_back(0);
        if (part.owner[static_cast<std::size_t>(b)] != part.owner[a])
          ghost_on.push_back(part.owner[static_cast<std::size_t>(b)]);
      }
      std::sort(ghost_on.begin(), ghost_on.end());
      ghost_on.erase(std::unique(ghost_on.begin(), ghost_on.end()), ghost_on.end());
      graph.weight.push_back(static_cast<float>(1.0 + scene.parallel.cost_bond * double(partners[a].size()) +
                                                scene.parallel.cost_ghost * double(ghost_on.size())));
      graph.edge_offset.push_back(graph.edge_gid.size());
    }
    partners.clear();
    // The scene's repartitioner ([parallel] repartitioner; --set parallel.repartitioner=graph compares).
    for (const RepartitionMethod method : {scene.parallel.repartitioner == "graph"    ? RepartitionMethod::graph
                                           : scene.parallel.repartitioner == "scotch" ? RepartitionMethod::scotch
                                                                                      : RepartitionMethod::rcb}) {
      RepartitionOptions options;
      options.method = method;
      options.migration_multiplier = static_cast<double>(scene.parallel.balance_every);
      const RepartitionOutcome r = repartition_graph(graph, *comm, options);
      out << (method == RepartitionMethod::graph    ? "repart graph  Zoltan graph (PHG, REPARTITION)"
              : method == RepartitionMethod::scotch ? "repart scotch PT-Scotch (dgraphPart, relabelled)"
                                                    : "repart rcb    Zoltan RCB")
          << " from this cut: cut " << r.cut << " bonds (" << std::setprecision(4)
          << 100.0 * double(r.cut) / double(std::max<std::size_t>(body.bonds.size(), 1)) << " %), modelled imbalance "
          << r.imbalance_before << " -> " << r.imbalance_after << ", moved " << r.moved << " particles ("
          << 100.0 * double(r.moved) / double(std::max<std::size_t>(n, 1)) << " %), in " << human_seconds(r.seconds)
          << "\n";
    }
  }
  return 0;
}

}  // namespace

int partition_scene(const Scene& scene, int ranks, std::size_t coarsen_above, std::ostream& out) {
  if (ranks < 1) throw InputError("command line: --ranks must be at least 1");
  return scene.dimension == 2 ? partition_dimension<2>(scene, ranks, coarsen_above, out)
                              : partition_dimension<3>(scene, ranks, coarsen_above, out);
}

int export_packing(const Scene& scene, const std::string& path, std::ostream& out) {
  return scene.dimension == 2 ? export_dimension<2>(scene, path, out) : export_dimension<3>(scene, path, out);
}

int partition_scene(const Scene& scene, int ranks, std::size_t coarsen_above, std::ostream& out,
                    const Communicator& comm) {
  if (ranks < 1) throw InputError("command line: --ranks must be at least 1");
  return scene.dimension == 2 ? partition_dimension<2>(scene, ranks, coarsen_above, out, &comm)
                              : partition_dimension<3>(scene, ranks, coarsen_above, out, &comm);
}

int check_scene(const Scene& scene, std::ostream& out) {
  return scene.dimension == 2 ? check_dimension<2>(scene, out) : check_dimension<3>(scene, out);
}

}  // namespace numfrac
