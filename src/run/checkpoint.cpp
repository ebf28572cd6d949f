#include "run/checkpoint.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <stdexcept>
#include <tuple>
#include <unordered_map>
#include <utility>

#include "model/errors.hpp"
#include "numfrac/version.hpp"
#include "partition/migration.hpp"

namespace numfrac {

namespace {

template <int D>
using ParticleFields = typename Particles<D>::List;

// The "particles" table's row layout: the checkpointed fields, then the extras.
template <int D>
std::string particle_layout(bool strength_factor, std::size_t contact_values, std::size_t calving_values = 0) {
  std::string text;
  ParticleFields<D>::for_each([&](const auto& field) {
    if (FieldList<Particles<D>>::selected(field.use, kFieldCheckpointed))
      text += (text.empty() ? "" : ",") + std::string(field.name) + ":" + std::to_string(field.slots);
  });
  if (strength_factor) text += ",particle_strength_factor:1";
  text += ",rigid_contact_springs:" + std::to_string(contact_values);
  if (calving_values > 0) text += ",calving_label:" + std::to_string(calving_values);
  return text;
}

double word_of(std::int64_t value) {
  double w = 0.0;
  pack_value(value, &w);
  return w;
}
std::int64_t int_of(double word) {
  std::int64_t value = 0;
  unpack_value(value, &word);
  return value;
}

// Rows [first, last) of `total`, this rank's block (global index g belongs to rank floor(g R / total)).
struct Block {
  std::int64_t first = 0, last = 0;
};
Block block_of_rank(std::int64_t total, int rank, int ranks) {
  const auto r = static_cast<std::int64_t>(rank), R = static_cast<std::int64_t>(ranks);
  return {(total * r + R - 1) / R, (total * (r + 1) + R - 1) / R};
}

// Rows keyed by a global index, each on its rank, into the table of this rank's block: every row sent as
// [index, values...] to the rank whose block holds it, sorted there.
CheckpointTable gather_block(const std::string& name, const std::string& layout, std::size_t width, std::int64_t total,
                             const std::vector<std::vector<double>>& keyed, const Communicator& comm) {
  const auto R = static_cast<std::int64_t>(comm.size());
  std::vector<std::vector<double>> in;
  if (comm.size() > 1) {
    std::vector<std::vector<double>> out(static_cast<std::size_t>(R));
    for (const std::vector<double>& row : keyed) {
      const std::int64_t g = int_of(row[0]);
      auto& to = out[static_cast<std::size_t>(g * R / std::max<std::int64_t>(total, 1))];
      to.insert(to.end(), row.begin(), row.end());
    }
    in = comm.all_to_all(out);
  } else {
    in.emplace_back();
    for (const std::vector<double>& row : keyed) in[0].insert(in[0].end(), row.begin(), row.end());
  }
  std::vector<const double*> rows;
  for (const std::vector<double>& from : in)
    for (std::size_t q = 0; q + width + 1 <= from.size(); q += width + 1) rows.push_back(&from[q]);
  std::sort(rows.begin(), rows.end(), [](const double* x, const double* y) { return int_of(x[0]) < int_of(y[0]); });
  const Block block = block_of_rank(total, comm.rank(), comm.size());
  if (static_cast<std::int64_t>(rows.size()) != block.last - block.first)
    throw std::logic_error("checkpoint: table " + name + " misses rows of its block");
  CheckpointTable t;
  t.name = name;
  t.layout = layout;
  t.width = width;
  t.total_rows = total;
  t.row_offset = block.first;
  t.values.reserve(rows.size() * width);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    if (int_of(rows[r][0]) != block.first + static_cast<std::int64_t>(r))
      throw std::logic_error("checkpoint: table " + name + " has a gap in its global indices");
    t.values.insert(t.values.end(), rows[r] + 1, rows[r] + 1 + width);
  }
  return t;
}

// A table every rank knows whole, written by rank 0 (single row tables) or one row per rank.
CheckpointTable rank_row_table(const std::string& name, const std::string& layout, const std::vector<double>& row,
                               const Communicator& comm, bool one_row_per_rank) {
  CheckpointTable t;
  t.name = name;
  t.layout = layout;
  t.width = row.size();
  if (one_row_per_rank) {
    t.total_rows = comm.size();
    t.row_offset = comm.rank();
    t.values = row;
  } else {
    t.total_rows = 1;
    t.row_offset = 0;
    if (comm.is_root()) t.values = row;
  }
  return t;
}

[[noreturn]] void unfit(const std::string& file, const std::string& what) {
  throw InputError(file + ": the checkpoint does not fit this scene's body: " + what);
}

const CheckpointTable& table_of(const CheckpointContents& c, const std::string& name, const std::string& file) {
  const CheckpointTable* t = c.table(name);
  if (!t) throw InputError(file + ": not a usable numfrac checkpoint: table " + name + " is missing");
  return *t;
}

}  // namespace

std::string scene_identity_hash(const std::string& text, const std::string& overrides) {
  return text_hash(text + '\0' + overrides);
}

struct CheckpointAccess {
  // The parts' state that is the same on every rank (collective: the contacts' largest overlap).
  template <int D>
  static std::vector<double> shared_state(Simulation<D>& sim) {
    PartStateOut out;
    sim.boundaries_.save_state(out);
    sim.rigid_.save_state(out);
    sim.contacts_.save_state(out, sim.halo_);
    sim.ledger_.save_state(out, sim.external_forces_.size());
    out.put(sim.largest_overlap_warned_);
    sim.calving_.save_state(out);  // nothing without [calving]
    return out.values;
  }
  template <int D>
  static void restore_shared_state(Simulation<D>& sim, PartStateIn& in) {
    sim.boundaries_.restore_state(in);
    sim.rigid_.restore_state(in);
    sim.contacts_.restore_state(in);
    sim.ledger_.restore_state(in, sim.external_forces_.size());
    in.get(sim.largest_overlap_warned_);
    sim.calving_.restore_state(in);
  }
  // Per rank: the ledger book's 6 sums, the broken energy, the cell work (2), melting's 2 sums, each force
  // field's work sums (2 per field), and plasticity's 2 sums.
  template <int D>
  static std::size_t rank_values(const Simulation<D>& sim) {
    return 13 + 2 * sim.external_forces_.size();
  }
  template <int D>
  static std::vector<double> rank_state(const Simulation<D>& sim) {
    PartStateOut out;
    sim.ledger_book_.save_state(out);
    out.put(sim.fracture_.broken_energy());
    out.put(sim.cell_work_sum_);
    out.put(sim.cell_work_start_);
    // Melting's running sums: the count as a double (exact below 2^53) so rows add across rank counts.
    out.put(sim.melting_.melted_energy());
    out.put(static_cast<double>(sim.melting_.melts()));
    sim.external_forces_.save_state(out);
    // Plasticity's running sums, the count as a double as melting's.
    out.put(sim.plasticity_.plastic_work());
    out.put(static_cast<double>(sim.plasticity_.yields()));
    return out.values;
  }
  template <int D>
  static void restore_rank_state(Simulation<D>& sim, const double* row, const std::string& file) {
    PartStateIn in{row, row + rank_values(sim)};
    // The counts travel as doubles: one that is no count (negative, fractional, beyond 2^53, not finite) is a
    // damaged or forged file, refused before it is converted.
    auto count = [&](double value, const char* what) {
      if (!(value >= 0.0 && value <= 9007199254740992.0 && value == std::floor(value)))
        unfit(file, std::string("its per-rank ") + what + " count is " + std::to_string(value) + ", not a count");
      return static_cast<std::int64_t>(value);
    };
    sim.ledger_book_.restore_state(in);
    double broken = 0.0;
    in.get(broken);
    sim.fracture_.set_broken_energy(broken);
    in.get(sim.cell_work_sum_);
    in.get(sim.cell_work_start_);
    double melted_energy = 0.0, melts = 0.0;
    in.get(melted_energy);
    in.get(melts);
    sim.melting_.set_totals(melted_energy, count(melts, "melt"));
    sim.external_forces_.restore_state(in);
    double plastic_work = 0.0, yields = 0.0;
    in.get(plastic_work);
    in.get(yields);
    sim.plasticity_.set_totals(plastic_work, count(yields, "yield"));
  }

  template <int D>
  static std::string write(Simulation<D>& sim, const Communicator& comm, const std::string& directory,
                           const CheckpointRun& run, int keep) {
    Particles<D>& p = sim.body_.particles;
    // The bonds broken after the last step are booked now, with the ghosts' fresh velocities: what the next
    // step does first, in the same order, so the bits are the same.
    if (sim.halo_.update_pending()) sim.halo_.finish_update(p);
    sim.fracture_.book_pending_breaks(sim.body_, sim.dt_);
    if (sim.melting_.enabled()) sim.melting_.book_pending_melts(sim.body_, sim.dt_);
    if (sim.plasticity_.enabled()) sim.plasticity_.book_pending(sim.body_, sim.dt_);

    CheckpointContents c;
    c.strings = {{"numfrac_version", std::string(kVersion)},
                 {"scene_text", run.scene_text},
                 {"scene_file", run.scene_file},
                 {"scene_overrides", run.scene_overrides},
                 {"scene_hash", scene_identity_hash(run.scene_text, run.scene_overrides)},
                 {"contact_warning", sim.contact_warning_}};
    const std::int64_t N = static_cast<std::int64_t>(sim.total_particles());
    const std::int64_t M = static_cast<std::int64_t>(sim.total_bonds());

    // Particles by global id.
    const bool strength_factor = comm.max(sim.body_.particle_strength_factor.empty() ? 0.0 : 1.0) > 0.0;
    const std::size_t contact_values = sim.contacts_.travelling_values();
    const std::vector<double> contact_extras = sim.contacts_.pack_travelling(p);
    const std::size_t field_slots = ParticleFields<D>::record_slots(kFieldCheckpointed);
    const std::size_t calving_values = sim.calving_.travelling_values();
    const std::size_t width = field_slots + (strength_factor ? 1 : 0) + contact_values + calving_values;
    std::vector<std::vector<double>> keyed(p.n_owned);
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      std::vector<double>& row = keyed[a];
      row.resize(1 + width);
      row[0] = word_of(p.global_id[a]);
      ParticleFields<D>::pack(p, a, kFieldCheckpointed, row.data() + 1);
      std::size_t at = 1 + field_slots;
      if (strength_factor) row[at++] = sim.body_.particle_strength_factor[a];
      std::copy(contact_extras.begin() + static_cast<std::ptrdiff_t>(a * contact_values),
                contact_extras.begin() + static_cast<std::ptrdiff_t>((a + 1) * contact_values), row.begin() + at);
      if (calving_values > 0) sim.calving_.pack_travelling(a, row.data() + at + contact_values);
    }
    c.tables.push_back(gather_block("particles", particle_layout<D>(strength_factor, contact_values, calving_values),
                                    width, N, keyed, comm));

    // Bonds by their index in the whole body, each from the rank that owns its end i.
    const BondRecord<D> record(sim.body_, comm);
    const Bonds<D>& b = sim.body_.bonds;
    keyed.clear();
    for (std::size_t k = 0; k < b.size(); ++k) {
      if (static_cast<std::size_t>(b.i[k]) >= p.n_owned) continue;
      std::vector<double> row(1 + record.slots());
      row[0] = word_of(sim.halo_.global_bond(k));
      record.pack(sim.body_, k, row.data() + 1);
      keyed.push_back(std::move(row));
    }
    c.tables.push_back(gather_block("bonds", record.layout(), record.slots(), M, keyed, comm));

    // Contact springs: each rank its own, in a block of its own.
    {
      constexpr std::size_t history = sizeof(ContactState<D>) / sizeof(double);
      CheckpointTable t;
      t.name = "springs";
      t.layout = "gid_i:1,gid_j:1,history:" + std::to_string(history) + ",touching:1";
      t.width = 3 + history;
      for (const ContactSpring<D>& s : sim.contacts_.touching_springs(p)) {
        PartStateOut out;
        out.put(s.gid_i);
        out.put(s.gid_j);
        out.put(s.history);
        out.put(s.touching);
        t.values.insert(t.values.end(), out.values.begin(), out.values.end());
      }
      const auto rows = static_cast<std::int64_t>(t.rows());
      t.row_offset = comm.size() > 1 ? comm.exclusive_prefix_sum(rows) : 0;
      t.total_rows = comm.size() > 1 ? comm.sum(rows) : rows;
      c.tables.push_back(std::move(t));
    }

    const std::vector<double> shared = shared_state(sim);
    c.tables.push_back(rank_row_table("parts", "boundaries,rigid,contacts,ledger,overlap_warned", shared, comm, false));
    c.tables.push_back(rank_row_table("ranks",
                                      "ledger_book:6,broken_energy:1,cell_work:2,melted_energy:1,melts:1,field_work:" +
                                          std::to_string(2 * sim.external_forces_.size()) + ",plastic_work:1,yields:1",
                                      rank_state(sim), comm, true));
    PartStateOut head;
    head.put(sim.step_);
    head.put(sim.dt_);
    head.put(run.planned_steps);
    head.put(N);
    head.put(M);
    head.put(static_cast<std::int64_t>(D));
    c.tables.push_back(
        rank_row_table("run", "step,dt,planned_steps,particles,bonds,dimension", head.values, comm, false));

    const std::string path = checkpoint_path(directory, sim.step_);
    write_checkpoint_file(path, c, comm.fortran_handle());
    if (comm.is_root()) prune_checkpoints(directory, keep);
    return path;
  }

  // The rows this rank's part needs: its particles' (owned, ghosts, images), the bonds between two of them,
  // the springs touching one.
  template <int D>
  static CheckpointContents read_for(const Simulation<D>& sim, const Communicator& comm, const std::string& file) {
    const Particles<D>& p = sim.body_.particles;
    const std::size_t N = sim.total_particles();
    auto local = std::make_shared<std::vector<bool>>(N, false);
    for (std::size_t a = 0; a < p.size(); ++a)
      if (p.global_id[a] >= 0 && static_cast<std::size_t>(p.global_id[a]) < N)
        (*local)[static_cast<std::size_t>(p.global_id[a])] = true;
    auto here = [local](std::int64_t gid) {
      return gid >= 0 && static_cast<std::size_t>(gid) < local->size() && (*local)[static_cast<std::size_t>(gid)];
    };
    auto record = std::make_shared<BondRecord<D>>(sim.body_, comm);
    // A bond made at run time (freezing at a distance) is read by the owner of its end i, which sends it on.
    auto owned = std::make_shared<std::vector<bool>>(N, false);
    for (std::size_t a = 0; a < p.n_owned; ++a)
      if (p.global_id[a] >= 0 && static_cast<std::size_t>(p.global_id[a]) < N)
        (*owned)[static_cast<std::size_t>(p.global_id[a])] = true;
    const auto created_from = sim.freezing_.enabled() ? static_cast<std::int64_t>(sim.freezing_.set_up_bonds())
                                                      : std::numeric_limits<std::int64_t>::max();
    std::vector<CheckpointRowFilter> filters;
    filters.push_back({"particles", [here](std::int64_t index, const double*, std::size_t) { return here(index); }});
    // A row of another width is kept by none: restore refuses the table by its width.
    filters.push_back(
        {"bonds", [here, record, owned, created_from](std::int64_t index, const double* row, std::size_t width) {
           if (width != record->slots()) return false;
           if (index >= created_from) {
             const std::int64_t gid = record->gid_i(row);
             return gid >= 0 && static_cast<std::size_t>(gid) < owned->size() &&
                    (*owned)[static_cast<std::size_t>(gid)];
           }
           return here(record->gid_i(row)) && here(record->gid_j(row));
         }});
    filters.push_back({"springs", [here](std::int64_t, const double* row, std::size_t width) {
                         return width >= 2 && (here(int_of(row[0])) || here(int_of(row[1])));
                       }});
    return read_checkpoint_file(file, filters);
  }

  // Several ranks: the bonds made at run time whose end i this rank owns, sent to both ends' owners (each end j's
  // owner found by asking every rank) by a migration in place, which also makes each end j a bond ghost.
  template <int D>
  static void restore_created_bonds(Simulation<D>& sim, const Communicator& comm, const CheckpointTable& bonds,
                                    const BondRecord<D>& record, std::int64_t set_up_bonds, std::int64_t M,
                                    const std::string& file) {
    const Particles<D>& p = sim.body_.particles;
    std::vector<std::int64_t> owned(p.global_id.begin(), p.global_id.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
    std::sort(owned.begin(), owned.end());
    auto owns = [&](std::int64_t gid) { return std::binary_search(owned.begin(), owned.end(), gid); };
    std::vector<AddedBond> added;
    std::vector<double> partners;
    for (std::size_t r = 0; r < bonds.rows(); ++r) {
      const std::int64_t index = bonds.filtered ? bonds.row_index[r] : bonds.row_offset + static_cast<std::int64_t>(r);
      if (index < set_up_bonds || !owns(record.gid_i(bonds.row(r)))) continue;
      AddedBond bond;
      bond.global = index;
      bond.owner_i = comm.rank();
      bond.record.assign(bonds.row(r), bonds.row(r) + bonds.width);
      added.push_back(std::move(bond));
      partners.push_back(static_cast<double>(record.gid_j(bonds.row(r))));
    }
    const auto P = static_cast<std::size_t>(comm.size());
    const std::vector<std::vector<double>> asked = comm.all_to_all(std::vector<std::vector<double>>(P, partners));
    std::vector<std::vector<double>> answer(P);
    for (std::size_t r = 0; r < P; ++r)
      for (const double gid : asked[r]) answer[r].push_back(owns(static_cast<std::int64_t>(gid)) ? 1.0 : 0.0);
    const std::vector<std::vector<double>> answered = comm.all_to_all(answer);
    for (std::size_t q = 0; q < added.size(); ++q) {
      added[q].owner_j = -1;
      for (std::size_t r = 0; r < P; ++r)
        if (answered[r][q] != 0.0) added[q].owner_j = static_cast<int>(r);
      if (added[q].owner_j < 0)
        unfit(file, "its bond " + std::to_string(added[q].global) + " joins particle " +
                        std::to_string(static_cast<std::int64_t>(partners[q])) + ", which no rank holds");
    }
    if (comm.sum(static_cast<std::int64_t>(added.size())) != M - set_up_bonds)
      unfit(file, "its bonds made at run time are not " + std::to_string(M - set_up_bonds) + " whole rows");
    sim.halo_.domain()->global_bonds = M;
    sim.migrate_in_place(added);
  }

  template <int D>
  static RestoredRun restore(Simulation<D>& sim, const Communicator& comm, const CheckpointContents& c,
                             const std::string& file) {
    Particles<D>& p = sim.body_.particles;
    if (sim.step_ != 0) throw std::logic_error("restore_checkpoint after the first step");
    const CheckpointTable& run = table_of(c, "run", file);
    if (run.rows() != 1 || run.width != 6) unfit(file, "its run table has the wrong shape");
    RestoredRun restored;
    PartStateIn head{run.row(0), run.row(0) + run.width};
    std::int64_t N = 0, M = 0, dimension = 0;
    head.get(restored.step);
    head.get(restored.dt);
    head.get(restored.planned_steps);
    head.get(N);
    head.get(M);
    head.get(dimension);
    if (dimension != D) unfit(file, "it is of a " + std::to_string(dimension) + "D run");
    // With freezing at a distance the checkpoint also holds the bonds made at run time, after the set-up ones.
    const auto set_up_bonds = static_cast<std::int64_t>(sim.total_bonds());
    const bool created_bonds = sim.freezing_.enabled() && M > set_up_bonds;
    if (N != static_cast<std::int64_t>(sim.total_particles()) || (M != set_up_bonds && !created_bonds))
      unfit(file, "it holds " + std::to_string(N) + " particles and " + std::to_string(M) + " bonds, the scene makes " +
                      std::to_string(sim.total_particles()) + " and " + std::to_string(sim.total_bonds()));

    // Particles: every local one but the periodic images (placed from their origins by the ghost update).
    const CheckpointTable& particles = table_of(c, "particles", file);
    const bool strength_factor = comm.max(sim.body_.particle_strength_factor.empty() ? 0.0 : 1.0) > 0.0;
    const std::size_t contact_values = sim.contacts_.travelling_values();
    const std::size_t field_slots = ParticleFields<D>::record_slots(kFieldCheckpointed);
    const std::size_t calving_values = sim.calving_.travelling_values();
    if (particles.layout != particle_layout<D>(strength_factor, contact_values, calving_values) ||
        particles.total_rows != N ||
        particles.width != field_slots + (strength_factor ? 1 : 0) + contact_values + calving_values)
      unfit(file, "its particle rows hold '" + particles.layout + "', this build and scene need '" +
                      particle_layout<D>(strength_factor, contact_values, calving_values) + "'");
    std::vector<double> calving_labels(calving_values > 0 ? p.n_owned : 0);
    std::vector<std::uint8_t> image(p.size(), 0);
    for (const PeriodicImage& im : sim.body_.images) image[static_cast<std::size_t>(im.slot)] = 1;
    std::vector<double> contact_extras(p.n_owned * contact_values);
    for (std::size_t a = 0; a < p.size(); ++a) {
      if (image[a]) continue;
      const std::int64_t gid = p.global_id[a];
      if (gid < 0 || gid >= N) unfit(file, "particle global id " + std::to_string(gid) + " is out of its range");
      const double* row = particles.find_row(gid);
      if (!row) unfit(file, "it has no row for particle " + std::to_string(gid));
      ParticleFields<D>::unpack(p, a, kFieldCheckpointed, row);
      if (p.global_id[a] != gid) unfit(file, "its particle rows are not in global-id order");
      std::size_t at = field_slots;
      if (strength_factor && a < sim.body_.particle_strength_factor.size())
        sim.body_.particle_strength_factor[a] = row[at];
      at += strength_factor ? 1 : 0;
      if (a < p.n_owned)
        std::copy(row + at, row + at + contact_values,
                  contact_extras.begin() + static_cast<std::ptrdiff_t>(a * contact_values));
      if (calving_values > 0 && a < p.n_owned) calving_labels[a] = row[at + contact_values];
    }
    if (calving_values > 0) sim.calving_.unpack_travelling(p.n_owned, calving_labels);

    // Bonds, matched by their ends' global ids.
    const CheckpointTable& bonds = table_of(c, "bonds", file);
    const BondRecord<D> record(sim.body_, comm);
    if (bonds.layout != record.layout() || bonds.total_rows != M || bonds.width != record.slots())
      unfit(file, "its bond rows hold '" + bonds.layout + "', this scene's bonds need '" + record.layout() + "'");
    // The rows by their ends (a sorted array: a third of a map's memory); of rows with the same ends, the last.
    struct Ends {
      std::int64_t gid_i, gid_j;
      std::size_t row;
    };
    auto index_of_row = [&](std::size_t r) {
      return bonds.filtered ? bonds.row_index[r] : bonds.row_offset + static_cast<std::int64_t>(r);
    };
    std::vector<Ends> row_of;
    row_of.reserve(bonds.rows());
    for (std::size_t r = 0; r < bonds.rows(); ++r)
      if (index_of_row(r) < set_up_bonds) row_of.push_back({record.gid_i(bonds.row(r)), record.gid_j(bonds.row(r)), r});
    auto before = [](const Ends& x, const Ends& y) {
      return std::tie(x.gid_i, x.gid_j, x.row) < std::tie(y.gid_i, y.gid_j, y.row);
    };
    std::sort(row_of.begin(), row_of.end(), before);
    Bonds<D>& b = sim.body_.bonds;
    for (std::size_t k = 0; k < b.size(); ++k) {
      const Ends key{b.gid_i(p, k), b.gid_j(p, k), std::numeric_limits<std::size_t>::max()};
      const auto it = std::upper_bound(row_of.begin(), row_of.end(), key, before);
      const bool found = it != row_of.begin() && std::prev(it)->gid_i == key.gid_i && std::prev(it)->gid_j == key.gid_j;
      if (!found || !record.restore(sim.body_, k, bonds.row(std::prev(it)->row)))
        unfit(file, "it has no bond between particles " + std::to_string(b.gid_i(p, k)) + " and " +
                        std::to_string(b.gid_j(p, k)));
    }
    if (created_bonds && sim.halo_.distributed())
      restore_created_bonds(sim, comm, bonds, record, set_up_bonds, M, file);
    if (created_bonds && !sim.halo_.distributed()) {
      // The bonds made at run time, appended in their index order (the table's), as the run made them.
      std::unordered_map<std::int64_t, std::size_t> local;
      for (std::size_t a = 0; a < p.size(); ++a) local.emplace(p.global_id[a], a);
      for (std::size_t r = 0; r < bonds.rows(); ++r) {
        if (index_of_row(r) < set_up_bonds) continue;
        const double* row = bonds.row(r);
        if (!local.count(record.gid_i(row)) || !local.count(record.gid_j(row)))
          unfit(file, "its bond " + std::to_string(index_of_row(r)) + " joins a particle this run does not hold");
        if (index_of_row(r) != static_cast<std::int64_t>(b.size()))
          unfit(file, "its bonds made at run time are not in index order");
        record.unpack(sim.body_, row, [&](std::int64_t gid) { return static_cast<std::int32_t>(local.at(gid)); });
      }
      sim.bond_pass_.rebuild(sim.body_, sim.halo_.distributed());
    }

    // The parts' shared state, then the springs (which rebuild the contact list at the next step).
    const CheckpointTable& parts = table_of(c, "parts", file);
    const std::vector<double> expected = shared_state(sim);
    if (parts.rows() != 1 || parts.width != expected.size())
      unfit(file, "its parts' state has " + std::to_string(parts.width) + " values, this scene's parts " +
                      std::to_string(expected.size()));
    PartStateIn in{parts.row(0), parts.row(0) + parts.width};
    restore_shared_state(sim, in);
    if (const std::string* warning = c.string("contact_warning")) sim.contact_warning_ = *warning;
    std::vector<ContactSpring<D>> springs;
    {
      const CheckpointTable& table = table_of(c, "springs", file);
      constexpr std::size_t history = sizeof(ContactState<D>) / sizeof(double);
      if (table.width != 3 + history) unfit(file, "its contact springs have the wrong width");
      std::vector<std::int64_t> owned(p.global_id.begin(),
                                      p.global_id.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
      std::sort(owned.begin(), owned.end());
      auto here = [&](std::int64_t gid) { return std::binary_search(owned.begin(), owned.end(), gid); };
      for (std::size_t r = 0; r < table.rows(); ++r) {
        PartStateIn s{table.row(r), table.row(r) + table.width};
        ContactSpring<D> spring;
        s.get(spring.gid_i);
        s.get(spring.gid_j);
        s.get(spring.history);
        s.get(spring.touching);
        if (here(spring.gid_i) || here(spring.gid_j)) springs.push_back(spring);
      }
    }
    if (sim.contacts_.enabled()) sim.contacts_.unpack_travelling(p, contact_extras, springs);

    // Each rank's sums: row by row on the same rank count, else all of them on rank 0 (the totals are the same
    // to round-off; docs/checkpoint-restart.md).
    const CheckpointTable& ranks = table_of(c, "ranks", file);
    const std::size_t kRankValues = rank_values(sim);
    if (ranks.width != kRankValues || ranks.rows() < 1) unfit(file, "its per-rank sums have the wrong shape");
    if (static_cast<int>(ranks.rows()) == comm.size()) {
      restore_rank_state(sim, ranks.row(static_cast<std::size_t>(comm.rank())), file);
    } else {
      std::vector<double> total(kRankValues, 0.0);
      if (comm.is_root())
        for (std::size_t r = 0; r < ranks.rows(); ++r)
          for (std::size_t v = 0; v < kRankValues; ++v) total[v] += ranks.row(r)[v];
      restore_rank_state(sim, total.data(), file);
    }

    if (restored.dt != sim.dt_) unfit(file, "its dt differs from the scene's");
    sim.step_ = restored.step;
    sim.bond_pass_.forget_results();
    // Ghosts and images from the restored owners, as after a step.
    sim.body_.cell.time = sim.time();
    sim.halo_.start_update(p);
    return restored;
  }
};

template <int D>
std::string write_checkpoint(Simulation<D>& sim, const Communicator& comm, const std::string& directory,
                             const CheckpointRun& run, int keep) {
  return CheckpointAccess::write(sim, comm, directory, run, keep);
}

template <int D>
RestoredRun restore_checkpoint(Simulation<D>& sim, const Communicator& comm, const CheckpointContents& contents,
                               const std::string& file) {
  return CheckpointAccess::restore(sim, comm, contents, file);
}

template <int D>
CheckpointContents read_checkpoint_for(const Simulation<D>& sim, const Communicator& comm, const std::string& file) {
  return CheckpointAccess::read_for(sim, comm, file);
}

template std::string write_checkpoint<2>(Simulation<2>&, const Communicator&, const std::string&, const CheckpointRun&,
                                         int);
template std::string write_checkpoint<3>(Simulation<3>&, const Communicator&, const std::string&, const CheckpointRun&,
                                         int);
template RestoredRun restore_checkpoint<2>(Simulation<2>&, const Communicator&, const CheckpointContents&,
                                           const std::string&);
template RestoredRun restore_checkpoint<3>(Simulation<3>&, const Communicator&, const CheckpointContents&,
                                           const std::string&);
template CheckpointContents read_checkpoint_for<2>(const Simulation<2>&, const Communicator&, const std::string&);
template CheckpointContents read_checkpoint_for<3>(const Simulation<3>&, const Communicator&, const std::string&);

}  // namespace numfrac
