// Bond store (structure of arrays) and the per-particle CSR adjacency built from it.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

#include "model/particles.hpp"

namespace numfrac {

// Reference frame of a bond at each end, in that particle's body frame, recorded at set-up.
template <int D>
struct BondFrame;

template <>
struct BondFrame<2> {
  // Bond angle at set-up minus the particle's orientation angle, for end i and end j.
  double arm_angle_i = 0.0, arm_angle_j = 0.0;
};

template <>
struct BondFrame<3> {
  // Unit vectors in each body frame: the arm pointing along the bond towards the partner, and a fixed
  // perpendicular used to measure relative twist (the two perpendiculars coincide in space at set-up).
  Vec3 arm_i, arm_j, perp_i, perp_j;
};

template <int D>
struct Bonds {
  std::vector<std::int32_t> i, j;   // local particle indices
  std::vector<std::uint16_t> type;  // index into the bond-type table of law parameters
  std::vector<double> rest_length;  // m
  // Each bond's frame is an index into a table of distinct frames: a lattice's bonds share a dozen (12
  // doubles each in 3D), so the table replaces 96 bytes per bond by 4 (docs/performance.md, memory).
  std::vector<std::uint32_t> frame_index;
  std::vector<BondFrame<D>> frames;
  std::vector<std::uint8_t> alive;
  std::vector<double> strength_factor;  // per-bond disorder of both strengths; empty = 1 for every bond

  // The per-bond fields, declared once (model/fields.hpp); migration iterates them. The ends travel as their
  // particles' global ids and the frame index as the frame itself; strength_factor, present only where
  // strengths are disordered, travels where it is present.
  static constexpr auto fields() {
    using B = Bonds;
    constexpr unsigned kept = kFieldCheckpointed, travels = kFieldTravels | kept;
    constexpr unsigned end = kFieldIndex | kFieldParticleIndex | kept;
    return std::make_tuple(
        Field<B, std::int32_t>{"i", "", end, &B::i}, Field<B, std::int32_t>{"j", "", end, &B::j},
        Field<B, std::uint16_t>{"type", "", travels, &B::type},
        Field<B, double>{"rest_length", "m", travels, &B::rest_length},
        Field<B, std::uint32_t>{"frame_index", "", kFieldIndex | kFieldSharedIndex | kept, &B::frame_index},
        Field<B, std::uint8_t>{"alive", "", travels, &B::alive},
        Field<B, double>{"strength_factor", "", travels | kFieldOptional, &B::strength_factor});
  }
  using List = FieldList<Bonds>;

  std::size_t size() const { return i.size(); }
  const BondFrame<D>& frame_of(std::size_t k) const { return frames[frame_index[k]]; }
  // The table of shared values behind frame_index (kFieldSharedIndex): a frame's index, and a frame made an index.
  using shared_type = BondFrame<D>;
  const BondFrame<D>& shared_value(std::uint32_t index) const { return frames[index]; }
  std::uint32_t share(const BondFrame<D>& f) { return shared_frame(f); }

  // The global ids of bond k's ends, through the particles that hold them: every end, owned or ghost, carries
  // its id, so keeping them per bond as well would cost 16 bytes a bond (docs/performance.md, memory).
  std::int64_t gid_i(const Particles<D>& p, std::size_t k) const { return p.global_id[static_cast<std::size_t>(i[k])]; }
  std::int64_t gid_j(const Particles<D>& p, std::size_t k) const { return p.global_id[static_cast<std::size_t>(j[k])]; }

  // Room for n bonds in every field that each bond has (the optional ones stay as they are).
  void reserve(std::size_t n) {
    List::for_each([&](const auto& field) {
      if (!(field.use & kFieldOptional)) (this->*field.member).reserve(n);
    });
  }

  void add(std::int32_t a, std::int32_t b, std::uint16_t bond_type, double length, const BondFrame<D>& f) {
    i.push_back(a);
    j.push_back(b);
    type.push_back(bond_type);
    rest_length.push_back(length);
    frame_index.push_back(shared_frame(f));
    alive.push_back(1);
  }

  // Rebuilds the frame table from the frames the bonds use, each bond keeping its own frame's bits (melting
  // gives bonds new frames, which would otherwise accumulate). Frames are no longer shared afterwards.
  void compact_frames() {
    std::vector<BondFrame<D>> used;
    used.reserve(size());
    for (std::uint32_t& f : frame_index) {
      used.push_back(frames[f]);
      f = static_cast<std::uint32_t>(used.size() - 1);
    }
    frames = std::move(used);
    frame_lookup_ = {};
    share_frames_ = false;
  }

  // Bytes per bond, the frame table apart.
  static constexpr std::size_t bytes_per_bond() { return List::bytes_per_item(); }

 private:
  // Frames are shared when their bits are equal. Bodies whose frames are all different (random packings) stop
  // looking after kMaxShared and store one frame per bond, so the lookup never costs more than it saves.
  static constexpr std::size_t kMaxShared = 4096;
  struct FrameHash {
    std::size_t operator()(const BondFrame<D>& f) const {
      std::array<std::uint64_t, sizeof(BondFrame<D>) / 8> bits;
      std::memcpy(bits.data(), &f, sizeof f);
      std::uint64_t h = 0x9e3779b97f4a7c15ull;
      for (const std::uint64_t w : bits) h = (h ^ w) * 0x100000001b3ull;
      return static_cast<std::size_t>(h ^ (h >> 29));
    }
  };
  struct FrameEqual {
    bool operator()(const BondFrame<D>& x, const BondFrame<D>& y) const { return std::memcmp(&x, &y, sizeof x) == 0; }
  };
  std::unordered_map<BondFrame<D>, std::uint32_t, FrameHash, FrameEqual> frame_lookup_;
  bool share_frames_ = true;

  std::uint32_t shared_frame(const BondFrame<D>& f) {
    if (share_frames_) {
      const auto [it, inserted] = frame_lookup_.try_emplace(f, static_cast<std::uint32_t>(frames.size()));
      if (!inserted) return it->second;
      if (frames.size() >= kMaxShared) {
        share_frames_ = false;
        frame_lookup_ = {};
      }
    }
    frames.push_back(f);
    return static_cast<std::uint32_t>(frames.size() - 1);
  }
};

// Per-particle quantities written to snapshots like the fields but derived from the stores, declared once
// next to them: snapshots write the fields marked kFieldWritten and these, each as the column of its name,
// its width and element type taken from T as for a field (io/snapshot_writer.hpp). A new one is one entry
// in derived_fields().
template <int D, class T>
struct DerivedField {
  using value_type = T;
  const char* name;
  const char* unit;
  const char* after;  // the snapshot column it follows in the file's order; nullptr: after all the others
  // The owned particles' values, one per particle, into out.
  void (*evaluate)(const Particles<D>& p, const Bonds<D>& b, std::vector<T>& out);
};

template <int D>
auto derived_fields() {
  return std::make_tuple(
      DerivedField<D, Vec<D>>{"displacement", "m", "velocity",
                              [](const Particles<D>& p, const Bonds<D>&, std::vector<Vec<D>>& out) {
                                out.resize(p.n_owned);
                                for (std::size_t a = 0; a < p.n_owned; ++a)
                                  out[a] = p.position[a] - p.initial_position[a];
                              }},
      // Broken bonds at each owned end (a bond to another rank's particle counts at this rank's end).
      DerivedField<D, std::int32_t>{"broken_bonds", "", "orientation",
                                    [](const Particles<D>& p, const Bonds<D>& b, std::vector<std::int32_t>& out) {
                                      out.assign(p.n_owned, 0);
                                      for (std::size_t k = 0; k < b.size(); ++k) {
                                        if (b.alive[k]) continue;
                                        for (const std::int32_t end : {b.i[k], b.j[k]})
                                          if (end >= 0 && static_cast<std::size_t>(end) < p.n_owned)
                                            ++out[static_cast<std::size_t>(end)];
                                      }
                                    }});
}

// particle -> its bonds, each particle's list sorted by partner global id so that per-particle sums run in
// a fixed order whatever the storage order of the bonds (determinism contract).
// Counts adjacency builds over the whole process (both dimensions).
inline std::atomic<std::uint64_t> g_adjacency_builds{0};

struct BondAdjacency {
  std::vector<std::size_t> offset;     // size n_particles + 1
  std::vector<std::int32_t> bond;      // bond index
  std::vector<std::uint8_t> is_end_j;  // 1 when the particle is end j of that bond
  // Distinct for every build (process-wide), so that what is derived from an adjacency can be cached. What is
  // derived from it and the bonds (the streamed pass's window) assumes the bonds' ends change only with a
  // new build, as they do (breaks keep the ends; migration builds again).
  std::uint64_t generation = 0;

  // origin (empty, or one entry per particle): the particle a bond end is listed under, for periodic
  // images their origin (model/periodic.hpp); images then have no list of their own.
  template <int D>
  void build(const Particles<D>& p, const Bonds<D>& b, const std::vector<std::int32_t>& origin = {}) {
    generation = ++g_adjacency_builds;
    const std::size_t n = p.size();
    offset.assign(n + 1, 0);
    // The particle an end is listed under: itself, or its origin.
    const bool mapped = !origin.empty();
    auto at = [&](std::int32_t end) {
      return static_cast<std::size_t>(mapped ? origin[static_cast<std::size_t>(end)] : end);
    };
    for (std::size_t k = 0; k < b.size(); ++k) {
      ++offset[at(b.i[k]) + 1];
      ++offset[at(b.j[k]) + 1];
    }
    std::partial_sum(offset.begin(), offset.end(), offset.begin());
    bond.resize(offset[n]);
    is_end_j.resize(offset[n]);
    std::vector<std::size_t> fill(offset.begin(), offset.end() - 1);
    for (std::size_t k = 0; k < b.size(); ++k) {
      bond[fill[at(b.i[k])]] = static_cast<std::int32_t>(k);
      is_end_j[fill[at(b.i[k])]++] = 0;
      bond[fill[at(b.j[k])]] = static_cast<std::int32_t>(k);
      is_end_j[fill[at(b.j[k])]++] = 1;
    }
    // Each list by partner global id (an image carries its origin's id).
    std::vector<std::pair<std::int64_t, std::size_t>> order;
    std::vector<std::int32_t> sorted_bond;
    std::vector<std::uint8_t> sorted_end;
    for (std::size_t a = 0; a < n; ++a) {
      order.clear();
      for (std::size_t s = offset[a]; s < offset[a + 1]; ++s) {
        const std::int32_t k = bond[s];
        order.emplace_back(is_end_j[s] ? b.gid_i(p, k) : b.gid_j(p, k), s);
      }
      std::sort(order.begin(), order.end());
      sorted_bond.resize(order.size());
      sorted_end.resize(order.size());
      for (std::size_t q = 0; q < order.size(); ++q) {
        sorted_bond[q] = bond[order[q].second];
        sorted_end[q] = is_end_j[order[q].second];
      }
      std::copy(sorted_bond.begin(), sorted_bond.end(), bond.begin() + offset[a]);
      std::copy(sorted_end.begin(), sorted_end.end(), is_end_j.begin() + offset[a]);
    }
  }
};

}  // namespace numfrac
