#include "run/distributed.hpp"

#include "io/particle_file.hpp"
#include "model/errors.hpp"
#include "partition/reproducible_sum.hpp"
#include "run/resident_memory.hpp"
#include "scene/builder.hpp"
#include "scene/sizing.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <optional>
#include <string>
#include <variant>

namespace numfrac {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<double> bound_values(const StepBound& b) {
  return {b.gershgorin, b.gershgorin_translation, b.gershgorin_rotation,
          b.lanczos,    b.lanczos_translation,    double(b.lanczos_iterations),
          b.contact};
}
StepBound bound_from(const std::vector<double>& v) {
  StepBound b;
  b.gershgorin = v[0];
  b.gershgorin_translation = v[1];
  b.gershgorin_rotation = v[2];
  b.lanczos = v[3];
  b.lanczos_translation = v[4];
  b.lanczos_iterations = static_cast<int>(v[5]);
  b.contact = v[6];
  return b;
}

// Rows of `values` (width per particle) gathered to rank 0 and put in global-id order.
std::vector<double> gather_rows(const std::vector<std::int64_t>& gids, const std::vector<double>& values,
                                std::size_t width, const Communicator& comm,
                                std::vector<std::int64_t>* sorted_gids = nullptr) {
  const std::vector<std::int64_t> all_gids = comm.gather_to_root(gids);
  const std::vector<double> all_values = comm.gather_to_root(values);
  if (!comm.is_root()) return {};
  std::vector<std::size_t> order(all_gids.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return all_gids[x] < all_gids[y]; });
  std::vector<double> rows(all_values.size());
  for (std::size_t q = 0; q < order.size(); ++q)
    std::copy_n(all_values.begin() + static_cast<std::ptrdiff_t>(order[q] * width), width,
                rows.begin() + static_cast<std::ptrdiff_t>(q * width));
  if (sorted_gids) {
    sorted_gids->resize(order.size());
    for (std::size_t q = 0; q < order.size(); ++q) (*sorted_gids)[q] = all_gids[order[q]];
  }
  return rows;
}

// The mean k_n of bonds spread over ranks (`bonds` here, `total` over all): a reproducible sum, so the mean
// is the same bits on any rank count.
double mean_bond_stiffness(const std::vector<Beam>& bonds, const Communicator& comm, std::size_t total) {
  std::vector<double> k_n;
  for (const Beam& b : bonds) k_n.push_back(b.k_n);
  return reproducible_sum(k_n, comm) / static_cast<double>(total);
}

// The index each bond has in the whole body's storage order (by type, then by the global ids of its ends),
// for the bonds whose end i this rank owns, without any rank holding all bonds: per type, a bond's index is
// the bonds of lower types, plus those of its type whose end i has a lower global id (a prefix sum over
// global ids, done in blocks of ids as block_snapshot cuts rows), plus those of its own end i with a lower
// partner id.
template <int D>
void assign_global_bond_indices(const Body<D>& part, Domain<D>& domain, std::int64_t total_particles) {
  const Communicator& comm = domain.comm();
  const Bonds<D>& b = part.bonds;
  const Particles<D>& particles = part.particles;
  const std::size_t n_owned = part.particles.n_owned;
  const std::size_t types = part.bond_types.size();
  const auto R = static_cast<std::int64_t>(comm.size());
  const std::int64_t N = std::max<std::int64_t>(total_particles, 1);
  auto block_of = [&](std::int64_t gid) { return static_cast<std::size_t>(gid * R / N); };
  // Per (type, gid_i): this rank's bonds, in (gid_j) order.
  std::vector<std::size_t> mine;
  for (std::size_t k = 0; k < b.size(); ++k)
    if (static_cast<std::size_t>(b.i[k]) < n_owned) mine.push_back(k);
  std::sort(mine.begin(), mine.end(), [&](std::size_t x, std::size_t y) {
    if (b.type[x] != b.type[y]) return b.type[x] < b.type[y];
    if (b.gid_i(particles, x) != b.gid_i(particles, y)) return b.gid_i(particles, x) < b.gid_i(particles, y);
    return b.gid_j(particles, x) < b.gid_j(particles, y);
  });
  std::vector<std::int64_t> per_type(types, 0);
  std::vector<std::vector<double>> out(static_cast<std::size_t>(R));
  for (std::size_t q = 0; q < mine.size();) {
    std::size_t e = q;
    while (e < mine.size() && b.type[mine[e]] == b.type[mine[q]] &&
           b.gid_i(particles, mine[e]) == b.gid_i(particles, mine[q]))
      ++e;
    out[block_of(b.gid_i(particles, mine[q]))].insert(
        out[block_of(b.gid_i(particles, mine[q]))].end(),
        {double(b.type[mine[q]]), double(b.gid_i(particles, mine[q])), double(e - q)});
    per_type[b.type[mine[q]]] += static_cast<std::int64_t>(e - q);
    q = e;
  }
  std::vector<std::int64_t> type_total = per_type;
  comm.sum(type_total);
  std::vector<std::int64_t> type_start(types, 0);
  for (std::size_t t = 1; t < types; ++t) type_start[t] = type_start[t - 1] + type_total[t - 1];
  // Blocks: prefix sums over (type, gid) within the block, then over the blocks below.
  const std::vector<std::vector<double>> in = comm.all_to_all(out);
  struct Entry {
    std::int64_t type, gid, count;
    std::size_t from, slot;
  };
  std::vector<Entry> entries;
  for (std::size_t r = 0; r < in.size(); ++r)
    for (std::size_t q = 0; q + 3 <= in[r].size(); q += 3)
      entries.push_back({static_cast<std::int64_t>(in[r][q]), static_cast<std::int64_t>(in[r][q + 1]),
                         static_cast<std::int64_t>(in[r][q + 2]), r, q / 3});
  std::sort(entries.begin(), entries.end(),
            [](const Entry& x, const Entry& y) { return x.type != y.type ? x.type < y.type : x.gid < y.gid; });
  std::vector<std::int64_t> block_total(types, 0);
  for (const Entry& e : entries) block_total[static_cast<std::size_t>(e.type)] += e.count;
  const std::vector<std::int64_t> below = comm.exclusive_prefix_sum(block_total);
  std::vector<std::vector<double>> reply(static_cast<std::size_t>(R));
  for (std::size_t r = 0; r < in.size(); ++r) reply[r].assign(in[r].size() / 3, 0.0);
  std::vector<std::int64_t> running(types, 0);
  for (const Entry& e : entries) {
    const auto t = static_cast<std::size_t>(e.type);
    reply[e.from][e.slot] = static_cast<double>(type_start[t] + below[t] + running[t]);
    running[t] += e.count;
  }
  const std::vector<std::vector<double>> first = comm.all_to_all(reply);
  // Answers come back in the order this rank asked.
  std::vector<std::size_t> asked(static_cast<std::size_t>(R), 0);
  domain.global_bond.assign(b.size(), -1);
  for (std::size_t q = 0; q < mine.size();) {
    std::size_t e = q;
    while (e < mine.size() && b.type[mine[e]] == b.type[mine[q]] &&
           b.gid_i(particles, mine[e]) == b.gid_i(particles, mine[q]))
      ++e;
    const std::size_t r = block_of(b.gid_i(particles, mine[q]));
    const auto start = static_cast<std::int64_t>(first[r][asked[r]++]);
    for (std::size_t f = q; f < e; ++f) domain.global_bond[mine[f]] = start + static_cast<std::int64_t>(f - q);
    q = e;
  }
}

}  // namespace

double census_cell_side(const Scene& scene, int ranks) {
  const int D = scene.dimension;
  const double spacing = scene.lattice.spacing;
  const double reach = scene.bonding.cutoff * spacing * (1.0 + 1e-6);
  Vec3 lo, hi;
  scene.shape.bounding_box(lo, hi);
  double volume = 1.0;
  for (int k = 0; k < D; ++k) volume *= std::max(hi[k] - lo[k], spacing);
  static const double site_volume_factor[] = {std::sqrt(3.0) / 2.0, 1.0 / std::sqrt(2.0), 1.0};
  const double site_volume = site_volume_factor[static_cast<int>(scene.lattice.type)] * std::pow(spacing, D);
  const double sites_estimate = std::max(1.0, volume / site_volume);
  // Cells of about 64 sites, at least 32 per rank, never thinner than the bonds' reach (so that one layer of
  // cells around a rank's own holds every partner of its particles).
  const double side_64 = std::pow(volume * 64.0 / sites_estimate, 1.0 / D);
  const double side_ranks = std::pow(volume / (32.0 * ranks), 1.0 / D);
  return std::max(reach, std::min(side_64, side_ranks));
}

namespace {

// Each group's whole-body size, summed over the ranks' owned particles, into part.group_size; checked against
// the scene's expectations.
template <int D>
void count_group_sizes(const Scene& scene, Body<D>& part, const Communicator& comm) {
  const Particles<D>& p = part.particles;
  std::vector<std::int64_t> groups(scene.groups.size(), 0);
  for (std::size_t a = 0; a < p.n_owned; ++a)
    for (const std::uint32_t g : part.group_sets.groups(p.group_set[a])) ++groups[g];
  comm.sum(groups);
  part.group_size.assign(groups.begin(), groups.end());
  check_group_sizes(scene, part.group_size);
}

// The sets of groups the ranks' particles are in: their union, sorted, becomes every rank's table, so that a
// group-set index means the same on every rank and travels as it is.
template <int D>
void merge_group_sets(Body<D>& body, const Communicator& comm) {
  const std::vector<std::int64_t> found = comm.gather_to_root(body.group_sets.flatten());
  std::vector<int> table;
  if (comm.is_root()) {
    GroupSets merged;
    merged.add_flattened(found);
    merged.sort();
    for (const std::int64_t v : merged.flatten()) table.push_back(static_cast<int>(v));
  }
  comm.broadcast(table);
  GroupSets merged;
  merged.add_flattened(table);
  renumber_into(body.group_sets, std::move(merged), body.particles.group_set);
}

// Lattice scenes on several ranks: no rank builds the whole body. Every rank counts the lattice sites per
// cell of a grid (a census: O(N) time, O(cells) memory); rank 0 cuts the cell graph with METIS; every rank
// then builds the particles of its cells and of the cells around them (the bonds' reach), and keeps its part.
template <int D>
bool set_up_lattice_part(const Scene& scene, const Communicator& comm, DistributedSetup<D>& setup) {
  check_scene_size(scene, comm.size());  // before the census, which visits every site
  const double side = census_cell_side(scene, comm.size());
  const LatticeCensus census = lattice_census(scene, side);
  std::int64_t occupied = 0;
  for (const std::int64_t c : census.count) occupied += c > 0;
  if (occupied < 16 * comm.size()) return false;  // too few cells per rank to cut well: the whole-body path
  auto t0 = std::chrono::steady_clock::now();
  std::vector<int> cell_part;
  if (comm.is_root()) cell_part = partition_cells(census.count, census.dims, comm.size());
  comm.broadcast(cell_part);
  setup.partition.coarsened = true;
  setup.partition.graph_vertices = static_cast<std::size_t>(occupied);
  setup.partition.seconds = seconds_since(t0);
  const int me = comm.rank();
  std::vector<std::uint8_t> keep(cell_part.size(), 0);
  const auto& dims = census.dims;
  for (std::int64_t z = 0; z < dims[2]; ++z)
    for (std::int64_t y = 0; y < dims[1]; ++y)
      for (std::int64_t x = 0; x < dims[0]; ++x) {
        if (cell_part[static_cast<std::size_t>((z * dims[1] + y) * dims[0] + x)] != me) continue;
        for (std::int64_t dz = -1; dz <= 1; ++dz)
          for (std::int64_t dy = -1; dy <= 1; ++dy)
            for (std::int64_t dx = -1; dx <= 1; ++dx) {
              const std::int64_t X = x + dx, Y = y + dy, Z = z + dz;
              if (X < 0 || Y < 0 || Z < 0 || X >= dims[0] || Y >= dims[1] || Z >= dims[2]) continue;
              keep[static_cast<std::size_t>((Z * dims[1] + Y) * dims[0] + X)] = 1;
            }
      }
  t0 = std::chrono::steady_clock::now();
  Body<D> superset =
      build_lattice_part<D>(scene, census, [&](std::int64_t c) { return keep[static_cast<std::size_t>(c)] != 0; });
  setup.setup_particles_held = static_cast<std::int64_t>(superset.particles.size());
  merge_group_sets(superset, comm);
  std::vector<int> owner(superset.particles.n_owned);
  for (std::size_t a = 0; a < owner.size(); ++a) {
    Vec3 x{};
    for (int k = 0; k < D; ++k) x[k] = superset.particles.position[a][k];
    owner[a] = cell_part[static_cast<std::size_t>(census.cell_of(x))];
  }
  auto domain = std::make_unique<Domain<D>>(comm);
  Body<D> part = distribute_body(superset, owner, *domain);
  superset = Body<D>{};
  // Whole-body counts, summed over the ranks' owned particles and bonds.
  const Particles<D>& p = part.particles;
  count_group_sizes(scene, part, comm);
  std::int64_t bonds_here = 0;
  for (std::size_t k = 0; k < part.bonds.size(); ++k)
    bonds_here += static_cast<std::size_t>(part.bonds.i[k]) < p.n_owned;
  domain->global_particles = census.sites;
  domain->global_bonds = comm.sum(bonds_here);
  assign_global_bond_indices(part, *domain, census.sites);
  std::int64_t cut = 0;
  for (std::size_t k = 0; k < part.bonds.size(); ++k)
    cut +=
        static_cast<std::size_t>(part.bonds.i[k]) < p.n_owned && static_cast<std::size_t>(part.bonds.j[k]) >= p.n_owned;
  setup.partition.edge_cut = comm.sum(cut);
  setup.build_seconds = seconds_since(t0);
  Scene local_scene = scene;
  if (scene.contacts.enabled && !scene.contacts.stiffness && comm.max(part.bond_law.empty() ? 0.0 : 1.0) > 0.0) {
    std::vector<Beam> mine;
    for (std::size_t k = 0; k < part.bonds.size(); ++k)
      if (static_cast<std::size_t>(part.bonds.i[k]) < p.n_owned) mine.push_back(part.bond_law[k]);
    local_scene.contacts.stiffness = mean_bond_stiffness(mine, comm, static_cast<std::size_t>(domain->global_bonds));
  }
  setup.sim = std::make_unique<Simulation<D>>(local_scene, std::move(part), std::move(domain));
  return true;
}

// Throws the same InputError on every rank when any rank has one: the lowest key's (lowest rank on a tie).
void agree_on_error(const Communicator& comm, const std::string* error, double key) {
  constexpr double none = -std::numeric_limits<double>::infinity();
  const auto [best, root] = comm.max_and_rank(error ? -key : none);
  if (best == none) return;
  std::string message = error ? *error : std::string();
  comm.broadcast(message, root);
  throw InputError(message);
}

// Imported particle sets on several ranks (PackingSpec::deferred): no rank reads or builds the whole set.
// 1. Each rank reads a contiguous block of the file's rows (CSV: a byte range cut at line starts; HDF5: a
//    hyperslab of rows); an error in any block ends every rank with the first block's message.
// 2. The whole set's figures (bounding box, volumes, interior count, radius percentiles) from the blocks, by
//    reductions and folds in row order (imported_set_figures: the bits of one loop over every row).
// 3. A census of the rows per cell of a grid (cells of about 64 particles, at least 32 per rank, never thinner
//    than the bonds' reach), summed over the ranks; rank 0 cuts the occupied cells with METIS.
// 4. Every row goes to the owners of its cell and of the cells around it: each rank then holds its cells'
//    particles and one layer of cells around them, which holds every bond partner of its own particles.
// 5. Each rank builds that subset (build_imported_part: bonds by proximity, laws from the whole set's
//    calibration, summed over the ranks in bond order) and keeps its part (distribute_body).
// Returns false (nothing built) when the set has too few cells per rank to cut, as lattices do.
template <int D>
bool set_up_imported_part(const Scene& scene, const Communicator& comm, DistributedSetup<D>& setup) {
  const PackingSpec::DeferredFile& file = *scene.packing->deferred;
  const int me = comm.rank();
  const auto ranks = static_cast<std::size_t>(comm.size());
  auto t0 = std::chrono::steady_clock::now();
  ParticleBlock block;
  {
    std::optional<std::string> error;
    try {
      block = read_particle_block(file.path, D, file.material_names, file.where, file.offset, me, comm.size(),
                                  [&](std::int64_t lines, std::int64_t rows) {
                                    return std::pair<std::int64_t, std::int64_t>{comm.exclusive_prefix_sum(lines),
                                                                                 comm.exclusive_prefix_sum(rows)};
                                  });
    } catch (const InputError& e) {
      error = e.what();
    }
    agree_on_error(comm, error ? &*error : nullptr, static_cast<double>(me));
  }
  const ParticleSet& rows = block.set;
  std::int64_t held = static_cast<std::int64_t>(rows.size());
  // Every rank's first row: a row's block is the last rank whose first row is at or below it.
  const std::vector<double> firsts = comm.allgather(std::vector<double>{static_cast<double>(block.first_row)});
  auto block_of = [&](std::int64_t gid) {
    return static_cast<std::size_t>(std::upper_bound(firsts.begin(), firsts.end(), static_cast<double>(gid)) -
                                    firsts.begin() - 1);
  };
  PackingCollectives all;
  all.max = [&](double x) { return comm.max(x); };
  all.sum = [&](std::vector<std::int64_t>& v) { comm.sum(v); };
  all.chain = [&](std::vector<double> carried, const std::function<void(std::vector<double>&)>& step) {
    return comm.chain(std::move(carried), step);
  };
  all.agree = [&](const std::string* error, double key) { agree_on_error(comm, error, key); };
  all.bond_sums = [&](const std::vector<std::array<std::int64_t, 3>>& key, const std::vector<double>& values,
                      std::size_t width, std::size_t types, bool across_types) {
    // Each bond's terms to the rank whose row block holds its end i: the ranks then hold the bonds in the
    // whole body's bond order, type by type, block after block.
    std::vector<std::vector<double>> out(ranks);
    for (std::size_t b = 0; b < key.size(); ++b) {
      std::vector<double>& to = out[block_of(key[b][1])];
      to.insert(to.end(), {double(key[b][0]), double(key[b][1]), double(key[b][2])});
      to.insert(to.end(), values.begin() + static_cast<std::ptrdiff_t>(b * width),
                values.begin() + static_cast<std::ptrdiff_t>((b + 1) * width));
    }
    const std::vector<std::vector<double>> in = comm.all_to_all(out);
    std::vector<const double*> records;
    for (const auto& from : in)
      for (std::size_t q = 0; q + 3 + width <= from.size(); q += 3 + width) records.push_back(&from[q]);
    std::sort(records.begin(), records.end(),
              [](const double* x, const double* y) { return std::lexicographical_compare(x, x + 3, y, y + 3); });
    if (!across_types)
      return comm.chain(std::vector<double>(types * width, 0.0), [&](std::vector<double>& acc) {
        for (const double* r : records)
          for (std::size_t c = 0; c < width; ++c) acc[static_cast<std::size_t>(r[0]) * width + c] += r[3 + c];
      });
    std::vector<double> acc(width, 0.0);
    for (std::size_t t = 0; t < types; ++t)
      acc = comm.chain(std::move(acc), [&](std::vector<double>& running) {
        for (const double* r : records)
          if (static_cast<std::size_t>(r[0]) == t)
            for (std::size_t c = 0; c < width; ++c) running[c] += r[3 + c];
      });
    return acc;
  };
  const ImportedSetFigures whole = imported_set_figures<D>(scene, rows, all);
  check_scene_size(scene, comm.size());
  // The census: cells of about 64 rows, at least 32 per rank, never thinner than the bonds' reach.
  const double reach = scene.bonding.cutoff * 2.0 * whole.radius_max * (1.0 + 1e-6);
  double volume = 1.0;
  for (int k = 0; k < D; ++k) volume *= std::max(whole.hi[k] - whole.lo[k], reach);
  const double side_64 = std::pow(volume * 64.0 / static_cast<double>(whole.rows), 1.0 / D);
  const double side_ranks = std::pow(volume / (32.0 * static_cast<double>(ranks)), 1.0 / D);
  const double side = std::max(reach, std::min(side_64, side_ranks));
  std::array<std::int64_t, 3> dims{1, 1, 1};
  for (int k = 0; k < D; ++k) dims[k] = static_cast<std::int64_t>(std::floor((whole.hi[k] - whole.lo[k]) / side)) + 1;
  auto cell_of = [&](const Vec3& x) {
    std::array<std::int64_t, 3> c{0, 0, 0};
    for (int k = 0; k < D; ++k)
      c[k] =
          std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((x[k] - whole.lo[k]) / side)), 0, dims[k] - 1);
    return c;
  };
  auto index_of = [&](const std::array<std::int64_t, 3>& c) { return (c[2] * dims[1] + c[1]) * dims[0] + c[0]; };
  std::vector<std::int64_t> count(static_cast<std::size_t>(dims[0] * dims[1] * dims[2]), 0);
  for (const Vec3& x : rows.position) ++count[static_cast<std::size_t>(index_of(cell_of(x)))];
  comm.sum(count);
  std::int64_t occupied = 0;
  for (const std::int64_t c : count) occupied += c > 0;
  if (occupied < 16 * static_cast<std::int64_t>(ranks)) return false;  // too few cells to cut: the whole set
  auto t_cut = std::chrono::steady_clock::now();
  std::vector<int> cell_part;
  if (comm.is_root()) cell_part = partition_cells(count, dims, comm.size());
  comm.broadcast(cell_part);
  count = {};
  setup.partition.coarsened = true;
  setup.partition.graph_vertices = static_cast<std::size_t>(occupied);
  setup.partition.seconds = seconds_since(t_cut);
  // Rows to the owners of their cell and of the cells around it; each row as: row, owner, position (3), radius,
  // then the columns the file has (the same on every rank).
  const bool with_material = comm.max(rows.material.empty() ? 0.0 : 1.0) > 0.0;
  const bool with_velocity = comm.max(rows.velocity.empty() ? 0.0 : 1.0) > 0.0;
  const bool with_spin = comm.max(rows.angular_velocity.empty() ? 0.0 : 1.0) > 0.0;
  const bool with_temperature = comm.max(rows.temperature.empty() ? 0.0 : 1.0) > 0.0;
  const std::size_t width = 6 + with_material + 3 * with_velocity + 3 * with_spin + with_temperature;
  std::vector<std::vector<double>> out(ranks);
  std::vector<int> to;
  for (std::size_t a = 0; a < rows.size(); ++a) {
    const std::array<std::int64_t, 3> c = cell_of(rows.position[a]);
    const int owner = cell_part[static_cast<std::size_t>(index_of(c))];
    to.clear();
    for (std::int64_t dz = D == 3 ? -1 : 0; dz <= (D == 3 ? 1 : 0); ++dz)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dx = -1; dx <= 1; ++dx) {
          const std::array<std::int64_t, 3> n{c[0] + dx, c[1] + dy, c[2] + dz};
          if (n[0] < 0 || n[1] < 0 || n[2] < 0 || n[0] >= dims[0] || n[1] >= dims[1] || n[2] >= dims[2]) continue;
          const int r = cell_part[static_cast<std::size_t>(index_of(n))];
          if (r >= 0) to.push_back(r);
        }
    std::sort(to.begin(), to.end());
    to.erase(std::unique(to.begin(), to.end()), to.end());
    for (const int r : to) {
      std::vector<double>& o = out[static_cast<std::size_t>(r)];
      o.insert(o.end(), {double(block.first_row + static_cast<std::int64_t>(a)), double(owner), rows.position[a][0],
                         rows.position[a][1], rows.position[a][2], rows.radius[a]});
      if (with_material) o.push_back(double(rows.material[a]));
      if (with_velocity) o.insert(o.end(), {rows.velocity[a][0], rows.velocity[a][1], rows.velocity[a][2]});
      if (with_spin)
        o.insert(o.end(), {rows.angular_velocity[a][0], rows.angular_velocity[a][1], rows.angular_velocity[a][2]});
      if (with_temperature) o.push_back(rows.temperature[a]);
    }
  }
  block = ParticleBlock{};
  const std::vector<std::vector<double>> in = comm.all_to_all(out);
  out = {};
  std::vector<const double*> received;
  for (const auto& from : in)
    for (std::size_t q = 0; q + width <= from.size(); q += width) received.push_back(&from[q]);
  std::sort(received.begin(), received.end(), [](const double* x, const double* y) { return x[0] < y[0]; });
  ParticleSet subset;
  subset.dimension = D;
  std::vector<std::int64_t> gids;
  std::vector<std::uint8_t> owned;
  std::vector<int> owner;
  for (const double* v : received) {
    gids.push_back(static_cast<std::int64_t>(v[0]));
    owner.push_back(static_cast<int>(v[1]));
    owned.push_back(owner.back() == me);
    subset.position.push_back({v[2], v[3], v[4]});
    subset.radius.push_back(v[5]);
    std::size_t q = 6;
    if (with_material) subset.material.push_back(static_cast<std::uint16_t>(v[q++]));
    if (with_velocity) {
      subset.velocity.push_back({v[q], v[q + 1], v[q + 2]});
      q += 3;
    }
    if (with_spin) {
      subset.angular_velocity.push_back({v[q], v[q + 1], v[q + 2]});
      q += 3;
    }
    if (with_temperature) subset.temperature.push_back(v[q]);
  }
  held = std::max<std::int64_t>(held, static_cast<std::int64_t>(subset.size()));
  Body<D> superset = build_imported_part<D>(scene, subset, gids, owned, whole, all);
  subset = ParticleSet{};
  merge_group_sets(superset, comm);
  auto domain = std::make_unique<Domain<D>>(comm);
  Body<D> part = distribute_body(superset, owner, *domain);
  superset = Body<D>{};
  const Particles<D>& p = part.particles;
  count_group_sizes(scene, part, comm);
  std::int64_t bonds_here = 0, cut = 0;
  for (std::size_t k = 0; k < part.bonds.size(); ++k) {
    const bool i_owned = static_cast<std::size_t>(part.bonds.i[k]) < p.n_owned;
    bonds_here += i_owned;
    cut += i_owned && static_cast<std::size_t>(part.bonds.j[k]) >= p.n_owned;
  }
  domain->global_particles = whole.rows;
  domain->global_bonds = comm.sum(bonds_here);
  assign_global_bond_indices(part, *domain, whole.rows);
  setup.partition.edge_cut = comm.sum(cut);
  setup.setup_particles_held = held;
  setup.build_seconds = seconds_since(t0);
  Scene local_scene = scene;
  if (scene.contacts.enabled && !scene.contacts.stiffness && comm.max(part.bond_law.empty() ? 0.0 : 1.0) > 0.0) {
    std::vector<Beam> mine;
    for (std::size_t k = 0; k < part.bonds.size(); ++k)
      if (static_cast<std::size_t>(part.bonds.i[k]) < p.n_owned) mine.push_back(part.bond_law[k]);
    local_scene.contacts.stiffness = mean_bond_stiffness(mine, comm, static_cast<std::size_t>(domain->global_bonds));
  }
  setup.sim = std::make_unique<Simulation<D>>(local_scene, std::move(part), std::move(domain));
  return true;
}

}  // namespace

template <int D>
DistributedSetup<D> set_up_simulation(const Scene& scene_in, const Communicator& comm, const SetupOptions& options) {
  DistributedSetup<D> setup;
  const bool with_lanczos = options.with_lanczos;
  const bool distributed = options.distributed || comm.size() > 1;
  Scene scene = scene_in;
  auto t0 = std::chrono::steady_clock::now();
  // Lattices on several ranks: every rank builds only its part, and the bound is the distributed body's.
  // Several bodies and periodic scenes are built whole on the root and distributed, as packings are.
  if (distributed && !scene.packing && scene.bodies.empty() && !scene.periodic.any() &&
      set_up_lattice_part<D>(scene, comm, setup)) {
    t0 = std::chrono::steady_clock::now();
    setup.bound = setup.sim->step_bound(with_lanczos, false);
    setup.bound_seconds = seconds_since(t0);
    setup.sim->timers() = PhaseTimers{};  // the bound's ghost updates are set-up, not steps
    return setup;
  }
  report_resident_memory("the start of set-up");
  // Imported sets read by blocks likewise; the bound is the distributed body's, as for lattices.
  if (scene.packing && scene.packing->deferred) {
    if (distributed && scene.bodies.empty() && !scene.periodic.any() && set_up_imported_part<D>(scene, comm, setup)) {
      t0 = std::chrono::steady_clock::now();
      setup.bound = setup.sim->step_bound(with_lanczos, false);
      setup.bound_seconds = seconds_since(t0);
      setup.sim->timers() = PhaseTimers{};
      return setup;
    }
    // Too small to cut by cells (or one rank): the whole set, read as the scene reader reads it.
    const PackingSpec::DeferredFile& file = *scene.packing->deferred;
    auto set = std::make_shared<ParticleSet>(read_particle_file(file.path, D, file.material_names, file.where));
    for (Vec3& x : set->position) x = x + file.offset;
    scene.packing->imported = set;
    scene.packing->deferred = nullptr;
    t0 = std::chrono::steady_clock::now();
  }
  Body<D> body = build_body<D>(scene.packing && scene.packing->imported ? scene : scene_in);
  report_resident_memory("the body built");
  setup.setup_particles_held = static_cast<std::int64_t>(body.particles.size());
  setup.build_seconds = seconds_since(t0);
  if (scene.contacts.enabled && !scene.contacts.stiffness && !body.bond_law.empty()) {
    // The default contact stiffness of a body whose bonds differ is their mean k_n: taken over the whole
    // body here, so that every rank uses the same value.
    // (Every rank holds all of them: summed here, not over ranks.)
    std::vector<double> k_n;
    for (const Beam& b : body.bond_law) k_n.push_back(b.k_n);
    scene.contacts.stiffness = reproducible_sum_local(k_n) / static_cast<double>(body.bond_law.size());
  }
  if (!distributed) {
    setup.sim = std::make_unique<Simulation<D>>(scene, std::move(body));
    report_resident_memory("the parts made");
    t0 = std::chrono::steady_clock::now();
    setup.bound = setup.sim->step_bound(with_lanczos, false);
    report_resident_memory("the step bound taken");
    setup.bound_seconds = seconds_since(t0);
    setup.partition.owner.assign(setup.sim->particles().n_owned, 0);
    return setup;
  }
  t0 = std::chrono::steady_clock::now();
  std::vector<double> bound;
  std::vector<int> owner;
  if (comm.is_root()) {
    Simulation<D> whole(scene, body);
    bound = bound_values(whole.step_bound(with_lanczos, false));
    std::vector<Vec3> positions(body.particles.n_owned);
    for (std::size_t a = 0; a < positions.size(); ++a)
      for (int c = 0; c < D; ++c) positions[a][c] = body.particles.position[a][c];
    PartitionOptions options;
    options.parts = comm.size();
    setup.partition = partition_bond_graph(positions, body.bonds.i, body.origin_ends_j(), options);
    owner = setup.partition.owner;
  }
  comm.broadcast(bound);
  comm.broadcast(owner);
  setup.bound = bound_from(bound);
  setup.partition.owner = owner;
  setup.bound_seconds = seconds_since(t0);
  auto domain = std::make_unique<Domain<D>>(comm);
  Body<D> part = distribute_body(body, owner, *domain);
  body = Body<D>{};
  setup.sim = std::make_unique<Simulation<D>>(scene, std::move(part), std::move(domain));
  setup.sim->set_critical_step(with_lanczos ? setup.bound.lanczos : setup.bound.gershgorin);
  return setup;
}

template <int D>
SnapshotSelection snapshot_selection(const Scene& scene, const Particles<D>& p) {
  SnapshotSelection selection;
  const std::vector<std::string>& fields = scene.output.snapshot_fields;
  selection.columns = fields;
  selection.bonds = fields.empty() || std::find(fields.begin(), fields.end(), "bonds") != fields.end();
  if (scene.output.snapshot_region) {
    const double tolerance = 1e-9 * scene.lattice.spacing;
    selection.keep.resize(p.size());
    for (std::size_t a = 0; a < p.size(); ++a) {
      Vec3 x{};
      for (int c = 0; c < D; ++c) x[c] = p.initial_position[a][c];
      selection.keep[a] = scene.output.snapshot_region->contains(x, tolerance) ? 1 : 0;
    }
  }
  return selection;
}

template <int D>
SnapshotData block_snapshot(const Simulation<D>& sim, const Communicator& comm, const SnapshotSelection& selection) {
  const Particles<D>& p = sim.particles();
  const Bonds<D>& b = sim.bonds();
  if (!sim.domain()) return make_snapshot(p, b, sim.step_index(), sim.time(), selection);
  const auto R = static_cast<std::int64_t>(comm.size());
  const auto N = static_cast<std::int64_t>(sim.total_particles());
  const auto M = static_cast<std::int64_t>(sim.total_bonds());
  auto row_block = [&](std::int64_t gid) { return static_cast<std::size_t>(gid * R / std::max<std::int64_t>(N, 1)); };
  auto bond_block = [&](std::int64_t g) { return static_cast<std::size_t>(g * R / std::max<std::int64_t>(M, 1)); };
  // This rank's rows, as one rank would write them (make_snapshot: the columns from the field declarations),
  // then sent to the rank whose block of global ids holds them: per row its columns' values, in table order.
  SnapshotSelection rows_only = selection;
  rows_only.bonds = false;
  const SnapshotData mine = make_snapshot(p, b, sim.step_index(), sim.time(), rows_only);
  std::vector<const SnapshotColumn*> held;
  std::vector<const ColumnValues*> held_values;
  std::size_t width = 0;
  for (const SnapshotColumn& c : snapshot_columns())
    if (mine.holds(c.name)) {
      held.push_back(&c);
      held_values.push_back(&mine.values(c.name));
      width += c.values_per_row(D);
    }
  std::vector<std::vector<double>> rows_out(static_cast<std::size_t>(R)), bonds_out(static_cast<std::size_t>(R));
  const std::vector<std::int64_t>& my_ids = mine.global_id();
  for (std::size_t q = 0; q < my_ids.size(); ++q) {
    const std::int64_t gid = my_ids[q];
    if (gid < 0 || gid >= N) throw std::logic_error("block_snapshot: global ids are not 0..N-1");
    std::vector<double>& out = rows_out[row_block(gid)];
    for (std::size_t h = 0; h < held.size(); ++h) {
      const std::size_t w = held[h]->values_per_row(D);
      std::visit(
          [&](const auto& values) {
            for (std::size_t k = 0; k < w; ++k) out.push_back(static_cast<double>(values[q * w + k]));
          },
          *held_values[h]);
    }
  }
  if (selection.bonds)
    for (std::size_t k = 0; k < b.size(); ++k) {
      const auto i = static_cast<std::size_t>(b.i[k]), j = static_cast<std::size_t>(b.j[k]);
      if (!b.alive[k] || i >= p.n_owned || !selection.keeps(i) || !selection.keeps(j)) continue;
      const std::int64_t g = sim.domain()->global_bond[k];
      bonds_out[bond_block(g)].insert(bonds_out[bond_block(g)].end(),
                                      {double(g), double(b.gid_i(p, k)), double(b.gid_j(p, k))});
    }
  const std::vector<std::vector<double>> rows_in = comm.all_to_all(rows_out);
  const std::vector<std::vector<double>> bonds_in = comm.all_to_all(bonds_out);

  SnapshotData s;
  s.step = sim.step_index();
  s.time = sim.time();
  s.dimension = D;
  s.omitted = mine.omitted;
  // The rows of this rank's block of global ids, in global-id order (global_id is the first column).
  std::vector<const double*> received;
  for (const auto& from : rows_in)
    for (std::size_t q = 0; q + width <= from.size(); q += width) received.push_back(&from[q]);
  std::sort(received.begin(), received.end(), [](const double* x, const double* y) { return x[0] < y[0]; });
  const auto r = static_cast<std::int64_t>(comm.rank());
  const std::int64_t first = (N * r + R - 1) / R, last = (N * (r + 1) + R - 1) / R;  // gids whose block is r
  const auto count = static_cast<std::int64_t>(received.size());
  // Every particle written: row = global id. A region: rows are the kept particles in global-id order.
  const bool all_rows = selection.keep.empty();
  if (all_rows && count != last - first) throw std::logic_error("block_snapshot: rows missing from a block");
  s.row_offset = all_rows ? first : comm.exclusive_prefix_sum(count);
  s.total_rows = all_rows ? N : comm.sum(count);
  std::vector<ColumnValues*> columns_in;
  for (const SnapshotColumn* c : held) columns_in.push_back(&s.values(c->name));
  for (const double* v : received) {
    const auto gid = static_cast<std::int64_t>(v[0]);
    if (gid < first || gid >= last) throw std::logic_error("block_snapshot: a row reached the wrong block");
    for (std::size_t h = 0; h < held.size(); ++h) {
      const std::size_t w = held[h]->values_per_row(D);
      std::visit(
          [&](auto& values) {
            using T = typename std::decay_t<decltype(values)>::value_type;
            for (std::size_t k = 0; k < w; ++k, ++v) values.push_back(static_cast<T>(*v));
          },
          *columns_in[h]);
    }
  }
  std::vector<std::array<std::int64_t, 3>> bonds;
  for (const auto& from : bonds_in)
    for (std::size_t q = 0; q + 3 <= from.size(); q += 3)
      bonds.push_back({static_cast<std::int64_t>(from[q]), static_cast<std::int64_t>(from[q + 1]),
                       static_cast<std::int64_t>(from[q + 2])});
  std::sort(bonds.begin(), bonds.end());
  if (!all_rows) {
    // Bond ends to rows: asked of the rank whose block holds the end's global id.
    std::vector<std::vector<double>> ask(static_cast<std::size_t>(R));
    for (const auto& bond : bonds)
      for (const std::int64_t gid : {bond[1], bond[2]}) ask[row_block(gid)].push_back(double(gid));
    const std::vector<std::vector<double>> asked = comm.all_to_all(ask);
    std::vector<std::vector<double>> answer(static_cast<std::size_t>(R));
    for (std::size_t from = 0; from < asked.size(); ++from)
      for (const double g : asked[from]) {
        const auto gid = static_cast<std::int64_t>(g);
        const auto at = std::lower_bound(s.global_id().begin(), s.global_id().end(), gid);
        if (at == s.global_id().end() || *at != gid) throw std::logic_error("block_snapshot: a bond end is not a row");
        answer[from].push_back(double(s.row_offset + (at - s.global_id().begin())));
      }
    const std::vector<std::vector<double>> rows_of_ends = comm.all_to_all(answer);
    std::vector<std::size_t> next(static_cast<std::size_t>(R), 0);
    for (auto& bond : bonds)
      for (const int e : {1, 2}) {
        const std::size_t owner = row_block(bond[static_cast<std::size_t>(e)]);
        bond[static_cast<std::size_t>(e)] = static_cast<std::int64_t>(rows_of_ends[owner][next[owner]++]);
      }
  }
  for (const auto& bond : bonds) s.bonds.insert(s.bonds.end(), {bond[1], bond[2]});  // rows (= global ids)
  const auto live_here = static_cast<std::int64_t>(bonds.size());
  s.bond_offset = comm.exclusive_prefix_sum(live_here);
  s.total_bonds = comm.sum(live_here);
  return s;
}

template <int D>
std::vector<double> gather_state(const Simulation<D>& sim, const Communicator& comm) {
  const Particles<D>& p = sim.particles();
  constexpr std::size_t width = 2 * D + (D == 2 ? 2 : 7);
  std::vector<std::int64_t> gids(p.global_id.begin(), p.global_id.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
  std::vector<double> values;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    for (int c = 0; c < D; ++c) values.push_back(p.position[a][c]);
    for (int c = 0; c < D; ++c) values.push_back(p.velocity[a][c]);
    if constexpr (D == 2) {
      values.push_back(p.orientation[a]);
      values.push_back(p.angular_velocity[a]);
    } else {
      const Quat& q = p.orientation[a];
      values.insert(values.end(), {q.w, q.x, q.y, q.z});
      for (int c = 0; c < 3; ++c) values.push_back(p.angular_velocity[a][c]);
    }
  }
  return gather_rows(gids, values, width, comm);
}

template <int D>
std::vector<std::int64_t> gather_broken_bonds(const Simulation<D>& sim, const Communicator& comm) {
  const Bonds<D>& b = sim.bonds();
  std::vector<std::int64_t> local;
  for (std::size_t k = 0; k < b.size(); ++k)
    if (!b.alive[k] && static_cast<std::size_t>(b.i[k]) < sim.particles().n_owned) {
      local.push_back(b.gid_i(sim.particles(), k));
      local.push_back(b.gid_j(sim.particles(), k));
    }
  std::vector<std::int64_t> all = comm.gather_to_root(local);
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
  for (std::size_t e = 0; e + 1 < all.size(); e += 2) pairs.emplace_back(all[e], all[e + 1]);
  std::sort(pairs.begin(), pairs.end());
  std::vector<std::int64_t> flat;
  for (const auto& [i, j] : pairs) flat.insert(flat.end(), {i, j});
  return flat;
}

std::vector<BreakEvent> gather_events(const std::vector<BreakEvent>& local, const Communicator& comm) {
  auto by_step_and_order = [](const BreakEvent& x, const BreakEvent& y) {
    return x.step != y.step ? x.step < y.step : x.order < y.order;
  };
  if (comm.size() == 1) {
    // Already in order, except where a rank's bonds are not in the whole body's order (periodic images
    // put the bonds across the faces after the others).
    std::vector<BreakEvent> events = local;
    std::stable_sort(events.begin(), events.end(), by_step_and_order);
    return events;
  }
  constexpr std::size_t width = 12;
  std::vector<double> values;
  for (const BreakEvent& e : local)
    values.insert(values.end(), {double(e.step), e.time, double(e.gid_i), double(e.gid_j), double(e.bond),
                                 e.position[0], e.position[1], e.position[2], e.tensile ? 1.0 : 0.0, e.normal_stress,
                                 e.shear_stress, double(e.order)});
  const std::vector<double> all = comm.gather_to_root(values);
  std::vector<BreakEvent> events;
  for (std::size_t q = 0; q + width <= all.size(); q += width) {
    const double* v = &all[q];
    BreakEvent e;
    e.step = static_cast<std::int64_t>(v[0]);
    e.time = v[1];
    e.gid_i = static_cast<std::int64_t>(v[2]);
    e.gid_j = static_cast<std::int64_t>(v[3]);
    e.bond = static_cast<std::int64_t>(v[4]);
    e.position = {v[5], v[6], v[7]};
    e.tensile = v[8] != 0.0;
    e.normal_stress = v[9];
    e.shear_stress = v[10];
    e.order = static_cast<std::int64_t>(v[11]);
    events.push_back(e);
  }
  std::stable_sort(events.begin(), events.end(), by_step_and_order);
  return events;
}

template <int D>
Rebalancer<D>::Rebalancer(const Scene& scene, Simulation<D>& sim) : sim_(&sim) {
  const ParallelSpec& spec = scene.parallel;
  every_ = spec.balance_every;
  threshold_ = spec.imbalance_threshold;
  RepartitionOptions options;
  options.method = spec.repartitioner == "rcb"      ? RepartitionMethod::rcb
                   : spec.repartitioner == "scotch" ? RepartitionMethod::scotch
                                                    : RepartitionMethod::graph;
  options.imbalance_tolerance = tolerance_;
  // Zoltan weighs a moved particle against a cut bond over the steps the partition is to serve.
  options.migration_multiplier = static_cast<double>(every_);
  CostModel model;
  model.bond = spec.cost_bond;
  model.contact = spec.cost_contact;
  model.ghost = spec.cost_ghost;
  sim.set_repartitioning(options, model);
  active_ = spec.rebalance && sim.domain() && sim.domain()->ranks() > 1 && !sim.body().cell.any();
}

template <int D>
std::int64_t Rebalancer<D>::repartitions() const {
  std::int64_t n = 0;
  for (const Check& c : checks_) n += c.repartitioned;
  return n;
}

template <int D>
bool Rebalancer<D>::check(std::int64_t n, std::int64_t steps_done, double loop_seconds) {
  if (!active_ || n == 0 || n % every_ != 0) return false;
  const Communicator& comm = sim_->domain()->comm();
  double local = 0.0;
  for (const double c : sim_->particle_costs(sim_->cost_model())) local += c;
  Check c;
  c.step = n;
  c.rank_costs = comm.allgather(std::vector<double>{local});
  std::vector<double> terms;
  for (const CostModel unit :
       {CostModel{1, 0, 0, 0}, CostModel{0, 1, 0, 0}, CostModel{0, 0, 1, 0}, CostModel{0, 0, 0, 1}}) {
    double sum = 0.0;
    for (const double t : sim_->particle_costs(unit)) sum += t;
    terms.push_back(sum);
  }
  c.rank_terms = comm.allgather(terms);
  c.imbalance = imbalance_of(local, comm);
  // The imbalance at the next check if it rises by as much as it rose in the largest of the last
  // `rise_window` intervals (it rises in bursts, as contacts form): acting on that holds it at or below the
  // threshold at the checks instead of letting it cross first. A repartition starts the rises afresh.
  constexpr std::size_t rise_window = 10;
  double largest_rise = last_imbalance_ > 0.0 ? std::max(0.0, c.imbalance - last_imbalance_) : 0.0;
  for (std::size_t k = checks_.size(), seen = 1; k >= 2 && seen < rise_window; --k, ++seen) {
    const Check& later = checks_[k - 1];
    const Check& earlier = checks_[k - 2];
    if (earlier.repartitioned || later.repartitioned) break;
    largest_rise = std::max(largest_rise, later.imbalance - earlier.imbalance);
  }
  c.predicted_imbalance = c.imbalance + largest_rise;
  const std::int64_t steps = steps_done - last_steps_;
  c.step_seconds = steps > 0 ? comm.max(loop_seconds - last_seconds_) / static_cast<double>(steps) : 0.0;
  c.repartition_cost = repartition_seconds_ >= 0.0 ? repartition_seconds_ : 10.0 * c.step_seconds;
  const std::int64_t horizon = end_step_ >= 0 ? std::max<std::int64_t>(0, end_step_ - n) : every_;
  const double reachable = std::max(tolerance_, reached_imbalance_);
  c.predicted_saving = static_cast<double>(horizon) * c.step_seconds * std::max(0.0, 1.0 - reachable / c.imbalance);
  if (c.predicted_imbalance > threshold_ && c.predicted_saving > c.repartition_cost) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto [moved, cut] = sim_->repartition();
    (void)cut;
    repartition_seconds_ = comm.max(seconds_since(t0));
    repartition_seconds_total_ += repartition_seconds_;
    c.repartitioned = true;
    c.moved = moved;
    c.imbalance_after = sim_->last_repartition().imbalance_after;
    reached_imbalance_ = c.imbalance_after;
  }
  last_imbalance_ = c.repartitioned ? c.imbalance_after : c.imbalance;
  checks_.push_back(c);
  // The next interval's step time leaves the repartition out (it is counted as its cost).
  last_steps_ = steps_done;
  last_seconds_ = loop_seconds + (c.repartitioned ? repartition_seconds_ : 0.0);
  return c.repartitioned;
}

template class Rebalancer<2>;
template class Rebalancer<3>;
template DistributedSetup<2> set_up_simulation<2>(const Scene&, const Communicator&, const SetupOptions&);
template DistributedSetup<3> set_up_simulation<3>(const Scene&, const Communicator&, const SetupOptions&);
template SnapshotSelection snapshot_selection<2>(const Scene&, const Particles<2>&);
template SnapshotSelection snapshot_selection<3>(const Scene&, const Particles<3>&);
template SnapshotData block_snapshot<2>(const Simulation<2>&, const Communicator&, const SnapshotSelection&);
template SnapshotData block_snapshot<3>(const Simulation<3>&, const Communicator&, const SnapshotSelection&);
template std::vector<double> gather_state<2>(const Simulation<2>&, const Communicator&);
template std::vector<double> gather_state<3>(const Simulation<3>&, const Communicator&);
template std::vector<std::int64_t> gather_broken_bonds<2>(const Simulation<2>&, const Communicator&);
template std::vector<std::int64_t> gather_broken_bonds<3>(const Simulation<3>&, const Communicator&);

}  // namespace numfrac
