// A rank's part of a distributed body and the communication plans that keep its ghosts current
// (docs/parallel.md). Particles are stored [owned | bond ghosts | contact ghosts]:
//   owned         this rank integrates them (global-id order);
//   bond ghosts   other ranks' particles bonded to an owned one (global-id order; fixed for the run);
//   contact ghosts other ranks' particles near this rank's owned particles (rebuilt with the contact list).
// Three verbs, each a reusable plan: update_ghosts (start / finish: the owners send the state of every ghost),
// rebuild_contact_ghosts (bounding boxes, then cells of side the contact reach, + all-to-all), and distribute_body (the
// set-up migration: every rank keeps its owned particles, their bonds and the ghosts those bonds reach). A bond between
// two ranks is stored and evaluated on both from identical data, so both make the same break decision; every
// per-particle sum runs in partner-global-id order, so a particle's force is bit-identical whatever the partition.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <vector>

#include "model/bonds.hpp"
#include "model/particles.hpp"
#include "model/periodic.hpp"
#include "partition/communicator.hpp"
#include "physics/body.hpp"

namespace numfrac {

template <int D>
class Domain {
 public:
  using Fields = typename Particles<D>::List;
  // Per ghost and update: the state fields (model/particles.hpp: position, velocity, orientation, angular
  // velocity).
  static constexpr std::size_t kStateValues = Fields::record_slots(kFieldState);
  // Per new contact ghost: every field that travels with a particle.
  static constexpr std::size_t kGhostValues = Fields::record_slots(kFieldTravels);

  explicit Domain(const Communicator& comm) : comm_(&comm) {}

  const Communicator& comm() const { return *comm_; }
  int rank() const { return comm_->rank(); }
  int ranks() const { return comm_->size(); }

  std::size_t n_bond_ghosts = 0;
  // Contact ghosts sent by this rank, summed over the rebuilds: by the cell rule (what was sent) and by the
  // owned bounding boxes alone (what that rule would have sent); and the doubles of all ghost updates sent.
  struct ContactGhostStats {
    std::int64_t rebuilds = 0, sent = 0, box_rule_sent = 0;
    double update_doubles = 0.0;
  } contact_stats;
  std::int64_t global_particles = 0;
  std::int64_t global_bonds = 0;
  std::vector<std::int64_t> global_bond;  // per local bond: its index in the whole body
  // Bonds of global index created_from or more were made at run time (freezing at a distance): a migration keeps
  // them after the set-up bonds, in ranges of their own (the whole body's order on one rank). None by default.
  std::int64_t created_from = std::numeric_limits<std::int64_t>::max();

  // The state of every ghost from its owner. start_update packs and posts; finish_update waits and unpacks.
  void start_update(const Particles<D>& p) {
    for (std::size_t k = 0; k < neighbours_.size(); ++k) {
      pack_states(p, send_[k], send_buffer_[k]);
      contact_stats.update_doubles += static_cast<double>(send_buffer_[k].size());
      recv_buffer_[k].resize(recv_[k].size() * kStateValues);
    }
    pending_ = comm_->start_exchange(neighbours_, send_buffer_, recv_buffer_, kUpdateTag);
  }
  // Returns the seconds spent waiting for messages (communication not hidden behind computation).
  double finish_update(Particles<D>& p) {
    if (!pending_.active()) return 0.0;
    const double waited = pending_.wait();
    for (std::size_t k = 0; k < neighbours_.size(); ++k) unpack_states(p, recv_[k], recv_buffer_[k]);
    return waited;
  }
  // One update message: the states (kStateValues each) of the particles `which`, in that order.
  static void pack_states(const Particles<D>& p, const std::vector<std::uint32_t>& which, std::vector<double>& out) {
    out.resize(which.size() * kStateValues);
    double* at = out.data();
    for (const std::uint32_t a : which) at = pack_state(p, a, at);
  }
  static void unpack_states(Particles<D>& p, const std::vector<std::uint32_t>& which, const std::vector<double>& in) {
    if (in.size() != which.size() * kStateValues) throw std::logic_error("Domain::unpack_states: message size");
    const double* at = in.data();
    for (const std::uint32_t a : which) at = unpack_state(p, a, at);
  }
  bool update_pending() const { return pending_.active(); }

  // Replaces the contact ghosts by every other rank's owned particle that can touch one of this rank's owned
  // particles before the next rebuild (and is not a bond ghost here already). reach >= the largest
  // r_i + r_j + skin. The rule is by cells of side reach: every rank allgathers its owned bounding box, sends
  // each rank whose box is within reach of its particles the cells (of side reach) those particles occupy,
  // and then sends a particle to a rank only if one of the 3^D cells around it holds a particle of that rank.
  // Two particles closer than reach lie in neighbouring cells, so every pair that can touch is present on the
  // rank of each owned end; far fewer particles go than by the boxes alone when parts are not compact boxes
  // (docs/parallel.md, measured). With a periodic cell the tests use the owned particles' primary copies
  // (model/periodic.hpp, CellFrame), a particle goes where any copy of its primary copy is near, and each rank
  // sends all its cells (the copies reach beyond the boxes).
  void rebuild_contact_ghosts(Particles<D>& p, double reach, const PeriodicCell* cell = nullptr) {
    finish_update(p);
    const std::size_t ranks_n = static_cast<std::size_t>(ranks());
    std::vector<double> box(2 * D);
    for (int c = 0; c < D; ++c) {
      box[c] = std::numeric_limits<double>::infinity();
      box[D + c] = -std::numeric_limits<double>::infinity();
    }
    // Per owned particle, the positions tested against the other ranks' boxes: itself, or its primary copy
    // and that copy moved by -1, 0, 1 cells along each periodic axis.
    std::vector<Vec<D>> copies;
    std::vector<std::size_t> first_copy(p.n_owned + 1, 0);
    if (cell) {
      const CellFrame<D> frame(*cell, reach);
      for (std::size_t a = 0; a < p.n_owned; ++a) {
        Vec3 s = frame.fractional(p.position[a]);
        const std::array<std::int8_t, 3> n1 = frame.primary(s);
        for (int k = 0; k < D; ++k) s[k] += n1[k];
        frame.for_each_copy(
            s,
            [&](const std::array<std::int8_t, 3>& e) {
              std::array<std::int8_t, 3> t = n1;
              for (int k = 0; k < 3; ++k) t[k] = static_cast<std::int8_t>(t[k] + e[k]);
              copies.push_back(p.position[a] + image_shift<D>(*cell, t));
            },
            true);
        first_copy[a + 1] = copies.size();
      }
    }
    auto primary = [&](std::size_t a) -> const Vec<D>& { return cell ? copies[first_copy[a]] : p.position[a]; };
    for (std::size_t a = 0; a < p.n_owned; ++a)
      for (int c = 0; c < D; ++c) {
        box[c] = std::min(box[c], primary(a)[c]);
        box[D + c] = std::max(box[D + c], primary(a)[c]);
      }
    const std::vector<double> boxes = comm_->allgather(box);
    // Cells a little wider than reach, so that rounding in x / side cannot put two particles closer than
    // reach two cells apart.
    const double side = reach * (1.0 + 1e-9);
    using CellKey = std::array<std::int64_t, 3>;
    auto cell_of = [&](const Vec<D>& x) {
      CellKey k{0, 0, 0};
      for (int c = 0; c < D; ++c) k[c] = static_cast<std::int64_t>(std::floor(x[c] / side));
      return k;
    };
    auto near_box = [&](std::size_t r, const Vec<D>& x) {
      const double* b = &boxes[r * 2 * D];
      bool near = b[0] <= b[D];  // else that rank owns nothing
      for (int c = 0; c < D && near; ++c) near = x[c] >= b[c] - reach && x[c] <= b[D + c] + reach;
      return near;
    };
    // Whether owned particle a (any copy) is within reach of rank r's box.
    auto near_rank = [&](std::size_t r, std::size_t a) {
      if (!cell) return near_box(r, p.position[a]);
      for (std::size_t q = first_copy[a]; q < first_copy[a + 1]; ++q)
        if (near_box(r, copies[q])) return true;
      return false;
    };
    // To each other rank, the cells of this rank's particles near that rank's box (periodic: of every primary
    // copy), as coordinates; then each rank holds the cells of the other ranks' particles near its own box.
    std::vector<std::vector<double>> cells_out(ranks_n);
    for (std::size_t r = 0; r < ranks_n; ++r) {
      if (static_cast<int>(r) == rank()) continue;
      std::vector<CellKey> mine;
      for (std::size_t a = 0; a < p.n_owned; ++a)
        if (cell ? boxes[r * 2 * D] <= boxes[r * 2 * D + D] : near_box(r, p.position[a]))
          mine.push_back(cell_of(primary(a)));
      std::sort(mine.begin(), mine.end());
      mine.erase(std::unique(mine.begin(), mine.end()), mine.end());
      for (const CellKey& k : mine)
        for (int c = 0; c < D; ++c) cells_out[r].push_back(static_cast<double>(k[c]));
    }
    const std::vector<std::vector<double>> cells_in = comm_->all_to_all(cells_out);
    std::vector<std::vector<double>> outgoing(ranks_n);
    std::vector<std::vector<std::uint32_t>> contact_send(ranks_n);
    for (std::size_t r = 0; r < ranks_n; ++r) {
      if (static_cast<int>(r) == rank() || cells_in[r].empty()) continue;
      std::vector<CellKey> theirs;
      for (std::size_t q = 0; q + D <= cells_in[r].size(); q += D) {
        CellKey k{0, 0, 0};
        for (int c = 0; c < D; ++c) k[c] = static_cast<std::int64_t>(cells_in[r][q + static_cast<std::size_t>(c)]);
        theirs.push_back(k);
      }
      std::sort(theirs.begin(), theirs.end());
      auto touches_theirs = [&](const Vec<D>& x) {
        const CellKey home = cell_of(x);
        const std::int64_t reach_z = D == 3 ? 1 : 0;
        for (std::int64_t dz = -reach_z; dz <= reach_z; ++dz)
          for (std::int64_t dy = -1; dy <= 1; ++dy)
            for (std::int64_t dx = -1; dx <= 1; ++dx)
              if (std::binary_search(theirs.begin(), theirs.end(), CellKey{home[0] + dx, home[1] + dy, home[2] + dz}))
                return true;
        return false;
      };
      const std::vector<std::uint32_t>* bonded = nullptr;
      for (std::size_t k = 0; k < neighbours_.size(); ++k)
        if (neighbours_[k] == static_cast<int>(r)) bonded = &static_send_[k];
      for (std::size_t a = 0; a < p.n_owned; ++a) {
        if (!near_rank(r, a)) continue;
        if (bonded && std::binary_search(bonded->begin(), bonded->end(), static_cast<std::uint32_t>(a))) continue;
        ++contact_stats.box_rule_sent;
        bool near = false;
        if (cell) {
          for (std::size_t q = first_copy[a]; q < first_copy[a + 1] && !near; ++q) near = touches_theirs(copies[q]);
        } else {
          near = touches_theirs(p.position[a]);
        }
        if (!near) continue;
        contact_send[r].push_back(static_cast<std::uint32_t>(a));
        const std::size_t at = outgoing[r].size();
        outgoing[r].resize(at + kGhostValues);
        Fields::pack(p, a, kFieldTravels, &outgoing[r][at]);
      }
      contact_stats.sent += contact_send[r].size();
    }
    ++contact_stats.rebuilds;
    const std::vector<std::vector<double>> incoming = comm_->all_to_all(outgoing);
    std::size_t total = 0;
    for (const auto& in : incoming) total += in.size() / kGhostValues;
    const std::size_t first = p.n_owned + n_bond_ghosts;
    p.n_ghost = n_bond_ghosts + total;
    p.resize(p.size());
    std::vector<std::vector<std::uint32_t>> contact_recv(ranks_n);
    std::size_t slot = first;
    for (std::size_t r = 0; r < ranks_n; ++r) {
      const double* in = incoming[r].data();
      for (std::size_t q = 0; q < incoming[r].size() / kGhostValues; ++q, ++slot) {
        const auto a = static_cast<std::uint32_t>(slot);
        in = Fields::unpack(p, a, kFieldTravels, in);
        Fields::zero(p, a, kFieldScratch);
        contact_recv[r].push_back(a);
      }
    }
    // Plans: the bond-ghost lists, then the contact-ghost lists, per neighbour rank.
    std::vector<int> neighbours;
    std::vector<std::vector<std::uint32_t>> send, recv, static_send, static_recv;
    for (std::size_t r = 0; r < ranks_n; ++r) {
      std::vector<std::uint32_t> s, v;
      for (std::size_t k = 0; k < neighbours_.size(); ++k)
        if (neighbours_[k] == static_cast<int>(r)) {
          s = static_send_[k];
          v = static_recv_[k];
        }
      std::vector<std::uint32_t> ss = s, sv = v;
      s.insert(s.end(), contact_send[r].begin(), contact_send[r].end());
      v.insert(v.end(), contact_recv[r].begin(), contact_recv[r].end());
      if (s.empty() && v.empty()) continue;
      neighbours.push_back(static_cast<int>(r));
      send.push_back(std::move(s));
      recv.push_back(std::move(v));
      static_send.push_back(std::move(ss));
      static_recv.push_back(std::move(sv));
    }
    set_plan(std::move(neighbours), std::move(send), std::move(recv), std::move(static_send), std::move(static_recv));
  }

  // Per local particle (n of them: owned, then ghosts), the rank that owns it now.
  std::vector<int> owners(std::size_t n) const {
    std::vector<int> owner(n, rank());
    for (std::size_t k = 0; k < neighbours_.size(); ++k)
      for (const std::uint32_t a : recv_[k]) owner[a] = neighbours_[k];
    return owner;
  }
  // ghosts[a] += the ranks owned particle a is sent to at every update (as a bond or contact ghost).
  void count_sends(std::size_t n_owned, std::vector<double>& ghosts) const {
    for (const auto& send : send_)
      for (const std::uint32_t a : send)
        if (a < n_owned) ghosts[a] += 1.0;
  }

  // values[a] for the owned particles a; returns them for every local particle, ghosts from their owners.
  std::vector<double> share_with_ghosts(const Particles<D>& p, std::vector<double> values) {
    values.resize(p.size());
    std::vector<std::vector<double>> out(neighbours_.size()), in(neighbours_.size());
    for (std::size_t k = 0; k < neighbours_.size(); ++k) {
      for (const std::uint32_t a : send_[k]) out[k].push_back(values[a]);
      in[k].resize(recv_[k].size());
    }
    comm_->start_exchange(neighbours_, out, in, kShareTag).wait();
    for (std::size_t k = 0; k < neighbours_.size(); ++k)
      for (std::size_t q = 0; q < recv_[k].size(); ++q) values[recv_[k][q]] = in[k][q];
    return values;
  }

  void set_plan(std::vector<int> neighbours, std::vector<std::vector<std::uint32_t>> send,
                std::vector<std::vector<std::uint32_t>> recv, std::vector<std::vector<std::uint32_t>> static_send,
                std::vector<std::vector<std::uint32_t>> static_recv) {
    neighbours_ = std::move(neighbours);
    send_ = std::move(send);
    recv_ = std::move(recv);
    static_send_ = std::move(static_send);
    static_recv_ = std::move(static_recv);
    send_buffer_.assign(neighbours_.size(), {});
    recv_buffer_.assign(neighbours_.size(), {});
  }

 private:
  static constexpr int kUpdateTag = 7101;
  static constexpr int kShareTag = 7102;

  static double* pack_state(const Particles<D>& p, std::uint32_t a, double* out) {
    return Fields::pack(p, a, kFieldState, out);
  }
  static const double* unpack_state(Particles<D>& p, std::uint32_t a, const double* in) {
    return Fields::unpack(p, a, kFieldState, in);
  }

  const Communicator* comm_;
  std::vector<int> neighbours_;
  std::vector<std::vector<std::uint32_t>> send_, recv_;                // what each update moves
  std::vector<std::vector<std::uint32_t>> static_send_, static_recv_;  // the bond-ghost part of them
  std::vector<std::vector<double>> send_buffer_, recv_buffer_;
  PendingExchange pending_;
};

// This rank's part of `whole` (built identically on every rank) under `owner` (per particle, global-id
// order): owned particles, bond ghosts, and every bond with an owned end. Within each bond type, bonds with
// both ends owned come first (they need no ghost data: evaluated while the ghost messages travel).
template <int D>
Body<D> distribute_body(const Body<D>& whole, const std::vector<int>& owner, Domain<D>& domain) {
  const int me = domain.rank();
  const Particles<D>& all = whole.particles;
  const Bonds<D>& wb = whole.bonds;
  const std::size_t n = all.n_owned;
  if (owner.size() != n) throw std::logic_error("distribute_body: one owner per particle");
  // A bond's end j may be a periodic image (model/periodic.hpp): its origin's owner decides, and the rank
  // makes its own image slot from the origin (owned or a bond ghost here).
  const std::vector<std::int32_t> origin_ends_j = whole.origin_ends_j();
  auto end_j = [&](std::size_t k) { return static_cast<std::size_t>(origin_ends_j[k]); };
  auto is_image = [&](std::size_t k) { return static_cast<std::size_t>(wb.j[k]) >= n; };
  std::vector<std::int32_t> local(all.size(), -1);
  std::vector<std::size_t> order;
  for (std::size_t a = 0; a < n; ++a)
    if (owner[a] == me) order.push_back(a);
  const std::size_t n_owned = order.size();
  std::vector<std::size_t> ghosts;
  for (std::size_t k = 0; k < wb.size(); ++k) {
    const bool oi = owner[wb.i[k]] == me, oj = owner[end_j(k)] == me;
    if (oi && !oj) ghosts.push_back(end_j(k));
    if (oj && !oi) ghosts.push_back(static_cast<std::size_t>(wb.i[k]));
  }
  auto by_gid = [&](std::size_t x, std::size_t y) { return all.global_id[x] < all.global_id[y]; };
  std::sort(order.begin(), order.end(), by_gid);
  std::sort(ghosts.begin(), ghosts.end(), by_gid);
  ghosts.erase(std::unique(ghosts.begin(), ghosts.end()), ghosts.end());
  order.insert(order.end(), ghosts.begin(), ghosts.end());
  // The images this rank's bonds reach, after the ghosts, in the whole body's image order.
  std::vector<std::size_t> images;
  for (std::size_t k = 0; k < wb.size(); ++k)
    if (is_image(k) && (owner[wb.i[k]] == me || owner[end_j(k)] == me))
      images.push_back(static_cast<std::size_t>(wb.j[k]));
  std::sort(images.begin(), images.end());
  images.erase(std::unique(images.begin(), images.end()), images.end());
  const std::size_t n_real = order.size();
  order.insert(order.end(), images.begin(), images.end());
  for (std::size_t q = 0; q < order.size(); ++q) local[order[q]] = static_cast<std::int32_t>(q);

  Body<D> part;
  Particles<D>& p = part.particles;
  p.n_owned = n_owned;
  p.n_ghost = order.size() - n_owned;
  p.resize(order.size());
  for (std::size_t q = 0; q < order.size(); ++q) {
    Particles<D>::List::copy(p, q, all, order[q], kFieldTravels);
  }
  part.cell = whole.cell;
  for (const PeriodicImage& image : whole.images) {
    const std::int32_t slot = local[static_cast<std::size_t>(image.slot)];
    if (slot >= 0) part.images.push_back({slot, local[static_cast<std::size_t>(image.origin)], image.cells});
  }
  if (!whole.particle_strength_factor.empty())
    for (const std::size_t a : order) part.particle_strength_factor.push_back(whole.particle_strength_factor[a]);

  // Bonds: per type range (bonds are grouped by type), interior ones first, then those reaching a ghost.
  std::vector<std::size_t> kept;
  for (std::size_t k = 0; k < wb.size();) {
    std::size_t end = k;
    while (end < wb.size() && wb.type[end] == wb.type[k]) ++end;
    for (int boundary = 0; boundary < 2; ++boundary)
      for (std::size_t q = k; q < end; ++q) {
        const bool oi = owner[wb.i[q]] == me, oj = owner[end_j(q)] == me;
        if (!oi && !oj) continue;
        if ((oi && oj && !is_image(q)) == (boundary == 0)) kept.push_back(q);
      }
    k = end;
  }
  Bonds<D>& b = part.bonds;
  for (const std::size_t k : kept) {
    b.add(local[wb.i[k]], local[wb.j[k]], wb.type[k], wb.rest_length[k], wb.frame_of(k));
    b.alive.back() = wb.alive[k];
    if (!wb.strength_factor.empty()) b.strength_factor.push_back(wb.strength_factor[k]);
    if (!whole.bond_law.empty()) part.bond_law.push_back(whole.bond_law[k]);
    if (!whole.bond_section.empty()) part.bond_section.push_back(whole.bond_section[k]);
    if (!whole.bond_strength.empty()) part.bond_strength.push_back(whole.bond_strength[k]);
    if (!whole.bond_temperature.empty()) part.bond_temperature.push_back(whole.bond_temperature[k]);
    domain.global_bond.push_back(static_cast<std::int64_t>(k));
  }
  part.bond_types = whole.bond_types;
  part.calibration = whole.calibration;
  part.group_size = whole.group_size;
  part.group_sets = whole.group_sets;
  part.packing = whole.packing;
  part.length_scale = whole.length_scale;
  part.bodies = whole.bodies;

  // Plans: to rank r go the owned particles bonded to one of r's; from r come the ghosts r owns. Both sides
  // list them in global-id order, so the lists match without a handshake.
  const std::size_t ranks_n = static_cast<std::size_t>(domain.ranks());
  std::vector<std::vector<std::uint32_t>> send(ranks_n), recv(ranks_n);
  for (std::size_t k = 0; k < wb.size(); ++k) {
    const int oi = owner[wb.i[k]], oj = owner[end_j(k)];
    if (oi == oj) continue;
    if (oi == me) send[static_cast<std::size_t>(oj)].push_back(static_cast<std::uint32_t>(local[wb.i[k]]));
    if (oj == me) send[static_cast<std::size_t>(oi)].push_back(static_cast<std::uint32_t>(local[end_j(k)]));
  }
  for (std::size_t q = n_owned; q < n_real; ++q)
    recv[static_cast<std::size_t>(owner[order[q]])].push_back(static_cast<std::uint32_t>(q));
  std::vector<int> neighbours;
  std::vector<std::vector<std::uint32_t>> s_list, r_list;
  for (std::size_t r = 0; r < ranks_n; ++r) {
    std::sort(send[r].begin(), send[r].end());  // owned local order = global-id order
    send[r].erase(std::unique(send[r].begin(), send[r].end()), send[r].end());
    if (send[r].empty() && recv[r].empty()) continue;
    neighbours.push_back(static_cast<int>(r));
    s_list.push_back(send[r]);
    r_list.push_back(recv[r]);
  }
  domain.set_plan(neighbours, s_list, r_list, s_list, r_list);
  domain.n_bond_ghosts = p.n_ghost;  // the images too: contact ghosts go after them
  domain.global_particles = static_cast<std::int64_t>(n);
  domain.global_bonds = static_cast<std::int64_t>(wb.size());
  return part;
}

}  // namespace numfrac
