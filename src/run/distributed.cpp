#include "run/distributed.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <numeric>

namespace numfrac {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<double> bound_values(const StepBound& b) {
  return {b.gershgorin, b.gershgorin_translation, b.gershgorin_rotation, b.lanczos, b.lanczos_translation,
          double(b.lanczos_iterations), b.contact};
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
std::vector<double> gather_rows(const std::vector<std::int64_t>& gids, const std::vector<double>& values, std::size_t width,
                                const Communicator& comm, std::vector<std::int64_t>* sorted_gids = nullptr) {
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

}  // namespace

template <int D>
DistributedSetup<D> set_up_simulation(const Scene& scene_in, const Communicator& comm, bool with_lanczos) {
  DistributedSetup<D> setup;
  auto t0 = std::chrono::steady_clock::now();
  Body<D> body = build_body<D>(scene_in);
  setup.build_seconds = seconds_since(t0);
  Scene scene = scene_in;
  if (scene.contacts.enabled && !scene.contacts.stiffness && !body.bond_law.empty()) {
    // The default contact stiffness of a body whose bonds differ is their mean k_n: taken over the whole
    // body here, so that every rank uses the same value.
    double sum = 0.0;
    for (const Beam& b : body.bond_law) sum += b.k_n;
    scene.contacts.stiffness = sum / static_cast<double>(body.bond_law.size());
  }
  if (comm.size() == 1) {
    setup.sim = std::make_unique<Simulation<D>>(scene, std::move(body));
    t0 = std::chrono::steady_clock::now();
    setup.bound = setup.sim->step_bound(with_lanczos);
    setup.bound_seconds = seconds_since(t0);
    setup.partition.owner.assign(setup.sim->particles().n_owned, 0);
    return setup;
  }
  t0 = std::chrono::steady_clock::now();
  std::vector<double> bound;
  std::vector<int> owner;
  if (comm.is_root()) {
    Simulation<D> whole(scene, body);
    bound = bound_values(whole.step_bound(with_lanczos));
    std::vector<Vec3> positions(body.particles.n_owned);
    for (std::size_t a = 0; a < positions.size(); ++a)
      for (int c = 0; c < D; ++c) positions[a][c] = body.particles.position[a][c];
    PartitionOptions options;
    options.parts = comm.size();
    setup.partition = partition_bond_graph(positions, body.bonds.i, body.bonds.j, options);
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
SnapshotData block_snapshot(const Simulation<D>& sim, const Communicator& comm) {
  const Particles<D>& p = sim.particles();
  const Bonds<D>& b = sim.bonds();
  if (!sim.domain()) return make_snapshot(p, b, sim.step_index(), sim.time());
  const auto R = static_cast<std::int64_t>(comm.size());
  const auto N = static_cast<std::int64_t>(sim.total_particles());
  const auto M = static_cast<std::int64_t>(sim.total_bonds());
  auto row_block = [&](std::int64_t gid) { return static_cast<std::size_t>(gid * R / std::max<std::int64_t>(N, 1)); };
  auto bond_block = [&](std::int64_t g) { return static_cast<std::size_t>(g * R / std::max<std::int64_t>(M, 1)); };
  // Per owned particle: gid, position 3, velocity 3, displacement 3, orientation 1|4, broken bonds, mass.
  constexpr std::size_t kOrient = D == 2 ? 1 : 4;
  constexpr std::size_t width = 10 + kOrient + 2;
  const std::size_t n = p.n_owned;
  std::vector<double> broken(n, 0.0);
  std::vector<std::vector<double>> rows_out(static_cast<std::size_t>(R)), bonds_out(static_cast<std::size_t>(R));
  for (std::size_t k = 0; k < b.size(); ++k) {
    const auto i = static_cast<std::size_t>(b.i[k]), j = static_cast<std::size_t>(b.j[k]);
    if (!b.alive[k]) {
      if (i < n) broken[i] += 1.0;
      if (j < n) broken[j] += 1.0;
    } else if (i < n) {
      const std::int64_t g = sim.domain()->global_bond[k];
      bonds_out[bond_block(g)].insert(bonds_out[bond_block(g)].end(), {double(g), double(b.gid_i[k]), double(b.gid_j[k])});
    }
  }
  for (std::size_t a = 0; a < n; ++a) {
    if (p.global_id[a] < 0 || p.global_id[a] >= N) throw std::logic_error("block_snapshot: global ids are not 0..N-1");
    std::vector<double>& out = rows_out[row_block(p.global_id[a])];
    out.push_back(double(p.global_id[a]));
    for (int c = 0; c < 3; ++c) out.push_back(c < D ? p.position[a][c] : 0.0);
    for (int c = 0; c < 3; ++c) out.push_back(c < D ? p.velocity[a][c] : 0.0);
    for (int c = 0; c < 3; ++c) out.push_back(c < D ? p.position[a][c] - p.initial_position[a][c] : 0.0);
    if constexpr (D == 2) {
      out.push_back(p.orientation[a]);
    } else {
      const Quat& q = p.orientation[a];
      out.insert(out.end(), {q.w, q.x, q.y, q.z});
    }
    out.push_back(broken[a]);
    out.push_back(p.mass[a]);
  }
  const std::vector<std::vector<double>> rows_in = comm.all_to_all(rows_out);
  const std::vector<std::vector<double>> bonds_in = comm.all_to_all(bonds_out);

  SnapshotData s;
  s.step = sim.step_index();
  s.time = sim.time();
  s.dimension = D;
  const auto r = static_cast<std::int64_t>(comm.rank());
  const std::int64_t first = (N * r + R - 1) / R, last = (N * (r + 1) + R - 1) / R;  // rows whose block is r
  s.row_offset = first;
  s.total_rows = N;
  const auto count = static_cast<std::size_t>(last - first);
  s.global_id.resize(count);
  s.position.resize(3 * count);
  s.velocity.resize(3 * count);
  s.displacement.resize(3 * count);
  s.orientation.resize(kOrient * count);
  s.broken_bonds.resize(count);
  s.mass.resize(count);
  std::size_t filled = 0;
  for (const auto& from : rows_in)
    for (std::size_t q = 0; q + width <= from.size(); q += width, ++filled) {
      const double* v = &from[q];
      const auto gid = static_cast<std::int64_t>(v[0]);
      if (gid < first || gid >= last) throw std::logic_error("block_snapshot: a row reached the wrong block");
      const auto row = static_cast<std::size_t>(gid - first);
      s.global_id[row] = gid;
      std::copy_n(v + 1, 3, &s.position[3 * row]);
      std::copy_n(v + 4, 3, &s.velocity[3 * row]);
      std::copy_n(v + 7, 3, &s.displacement[3 * row]);
      std::copy_n(v + 10, kOrient, &s.orientation[kOrient * row]);
      s.broken_bonds[row] = static_cast<std::int32_t>(v[10 + kOrient]);
      s.mass[row] = v[11 + kOrient];
    }
  if (filled != count) throw std::logic_error("block_snapshot: rows missing from a block");
  std::vector<std::array<std::int64_t, 3>> bonds;
  for (const auto& from : bonds_in)
    for (std::size_t q = 0; q + 3 <= from.size(); q += 3)
      bonds.push_back({static_cast<std::int64_t>(from[q]), static_cast<std::int64_t>(from[q + 1]), static_cast<std::int64_t>(from[q + 2])});
  std::sort(bonds.begin(), bonds.end());
  for (const auto& bond : bonds) s.bonds.insert(s.bonds.end(), {bond[1], bond[2]});  // rows = global ids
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
      local.push_back(b.gid_i[k]);
      local.push_back(b.gid_j[k]);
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
  if (comm.size() == 1) return local;
  constexpr std::size_t width = 11;
  std::vector<double> values;
  for (const BreakEvent& e : local)
    values.insert(values.end(), {double(e.step), e.time, double(e.gid_i), double(e.gid_j), double(e.bond), e.position[0],
                                 e.position[1], e.position[2], e.tensile ? 1.0 : 0.0, e.normal_stress, e.shear_stress});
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
    events.push_back(e);
  }
  std::stable_sort(events.begin(), events.end(), [](const BreakEvent& x, const BreakEvent& y) {
    return x.step != y.step ? x.step < y.step : x.bond < y.bond;
  });
  return events;
}

template DistributedSetup<2> set_up_simulation<2>(const Scene&, const Communicator&, bool);
template DistributedSetup<3> set_up_simulation<3>(const Scene&, const Communicator&, bool);
template SnapshotData block_snapshot<2>(const Simulation<2>&, const Communicator&);
template SnapshotData block_snapshot<3>(const Simulation<3>&, const Communicator&);
template std::vector<double> gather_state<2>(const Simulation<2>&, const Communicator&);
template std::vector<double> gather_state<3>(const Simulation<3>&, const Communicator&);
template std::vector<std::int64_t> gather_broken_bonds<2>(const Simulation<2>&, const Communicator&);
template std::vector<std::int64_t> gather_broken_bonds<3>(const Simulation<3>&, const Communicator&);

}  // namespace numfrac
