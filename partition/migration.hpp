// Migration: particles move to new owner ranks with everything that lives with them (docs/parallel.md).
// Owned particles travel with every field that travels (model/particles.hpp) and their per-particle extras
// (wall springs); each bond goes, with every bond field that travels (BondRecord: Bonds::fields() and
// Body::bond_fields()), to the new owners of both its ends (sent once by the rank that owns its end i); each contact
// spring goes likewise to both ends' new owners. Then every rank asks the owners of its new bond ghosts for them, and
// the ghost-update plan is rebuilt from the requests. No rank ever holds more than its part.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <tuple>
#include <type_traits>
#include <unordered_map>
#include <vector>

#include "partition/domain.hpp"
#include "physics/contact.hpp"

namespace numfrac {

namespace migration_detail {

template <class T>
void put(std::vector<double>& out, const T& value) {
  static_assert(std::is_trivially_copyable_v<T> && sizeof(T) % sizeof(double) == 0);
  const std::size_t at = out.size();
  out.resize(at + sizeof(T) / sizeof(double));
  std::memcpy(&out[at], &value, sizeof(T));
}
template <class T>
T take(const double*& in) {
  static_assert(std::is_trivially_copyable_v<T> && sizeof(T) % sizeof(double) == 0);
  T value;
  std::memcpy(static_cast<void*>(&value), in, sizeof(T));
  in += sizeof(T) / sizeof(double);
  return value;
}

}  // namespace migration_detail

// One bond's migration record, from the field declarations: every field of Bonds::fields() and of
// Body::bond_fields() that travels (optional ones where the body has them), the ends as their global ids and
// the frame by value (model/fields.hpp, kFieldParticleIndex and kFieldSharedIndex).
template <int D>
class BondRecord {
 public:
  // Collective: an optional field travels when any rank has it (a rank with no bonds has it empty either way).
  BondRecord(const Body<D>& part, const Communicator& comm) {
    for_each_field([&](const auto& field, auto store_tag) {
      const auto& store = store_of(part, store_tag);
      const bool optional = (field.use & kFieldOptional) != 0;
      const bool present = !optional || comm.max((store.*field.member).empty() ? 0.0 : 1.0) > 0.0;
      present_.push_back(present);
      if (field.member_is(&Bonds<D>::type)) type_at_ = slots_;
      if (field.member_is(&Bonds<D>::i)) gid_i_at_ = slots_;
      if (field.member_is(&Bonds<D>::j)) gid_j_at_ = slots_;
      slots_ += present ? record_slots_of(field) : 0;
    });
  }
  std::size_t slots() const { return slots_; }

  // Bond k of `part` into out (slots() doubles).
  void pack(const Body<D>& part, std::size_t k, double* out) const {
    std::size_t f = 0;
    for_each_field([&](const auto& field, auto store_tag) {
      if (!present_[f++]) return;
      const auto& store = store_of(part, store_tag);
      const auto& value = (store.*field.member)[k];
      using T = std::decay_t<decltype(value)>;
      if constexpr (std::is_integral_v<T>) {
        if (field.use & kFieldParticleIndex) {
          out = pack_value(part.particles.global_id[static_cast<std::size_t>(value)], out);
          return;
        }
        if constexpr (requires { store.shared_value(value); })
          if (field.use & kFieldSharedIndex) {
            out = pack_value(store.shared_value(value), out);
            return;
          }
      }
      if (field.use & kFieldTravels) out = pack_value(value, out);
    });
  }
  // A record appended to `next` as its last bond; local_of: a global id's local index in next.particles.
  template <class LocalOf>
  void unpack(Body<D>& next, const double* in, LocalOf&& local_of) const {
    std::size_t f = 0;
    for_each_field([&](const auto& field, auto store_tag) {
      if (!present_[f++]) return;
      auto& store = store_of(next, store_tag);
      using T = typename std::decay_t<decltype(field)>::value_type;
      T value{};
      bool translated = false;
      if constexpr (std::is_integral_v<T>) {
        if (field.use & kFieldParticleIndex) {
          std::int64_t gid = 0;
          in = unpack_value(gid, in);
          value = static_cast<T>(local_of(gid));
          translated = true;
        }
        if constexpr (requires { store.share(store.shared_value(0)); })
          if (field.use & kFieldSharedIndex) {
            typename std::decay_t<decltype(store)>::shared_type shared{};
            in = unpack_value(shared, in);
            value = static_cast<T>(store.share(shared));
            translated = true;
          }
      }
      if (!translated && (field.use & kFieldTravels)) in = unpack_value(value, in);
      (store.*field.member).push_back(value);
    });
  }
  // A record into the existing bond k of `body` (a checkpoint's restore): every field that travels overwritten, the
  // frame shared anew; false (and nothing changed) when the record's ends are not bond k's ends.
  bool restore(Body<D>& body, std::size_t k, const double* record) const {
    if (gid_i(record) != body.bonds.gid_i(body.particles, k) || gid_j(record) != body.bonds.gid_j(body.particles, k))
      return false;
    std::size_t f = 0;
    const double* in = record;
    for_each_field([&](const auto& field, auto store_tag) {
      if (!present_[f++]) return;
      auto& store = store_of(body, store_tag);
      using T = typename std::decay_t<decltype(field)>::value_type;
      if (field.use & kFieldParticleIndex) {
        in += 1;
        return;
      }
      if constexpr (std::is_integral_v<T> && requires { store.share(store.shared_value(0)); })
        if (field.use & kFieldSharedIndex) {
          typename std::decay_t<decltype(store)>::shared_type shared{};
          in = unpack_value(shared, in);
          (store.*field.member)[k] = static_cast<T>(store.share(shared));
          return;
        }
      if (field.use & kFieldTravels) in = unpack_value((store.*field.member)[k], in);
    });
    return true;
  }
  // The record's layout: each present field's name and doubles, "name:slots" joined by commas.
  std::string layout() const {
    std::string text;
    std::size_t f = 0;
    for_each_field([&](const auto& field, auto) {
      if (!present_[f++]) return;
      text += (text.empty() ? "" : ",") + std::string(field.name) + ":" + std::to_string(record_slots_of(field));
    });
    return text;
  }
  std::uint16_t type(const double* record) const { return read<std::uint16_t>(record, type_at_); }
  std::int64_t gid_i(const double* record) const { return read<std::int64_t>(record, gid_i_at_); }
  std::int64_t gid_j(const double* record) const { return read<std::int64_t>(record, gid_j_at_); }

 private:
  struct BondsTag {};
  struct BodyTag {};
  template <class F>
  static void for_each_field(F&& f) {
    std::apply([&](const auto&... field) { (f(field, BondsTag{}), ...); }, Bonds<D>::fields());
    std::apply([&](const auto&... field) { (f(field, BodyTag{}), ...); }, Body<D>::bond_fields());
  }
  template <class B>
  static auto& store_of(B& body, BondsTag) {
    return body.bonds;
  }
  template <class B>
  static auto& store_of(B& body, BodyTag) {
    return body;
  }
  template <class FieldT>
  static std::size_t record_slots_of(const FieldT& field) {
    if (field.use & kFieldParticleIndex) return 1;
    if (field.use & kFieldSharedIndex) return (sizeof(typename Bonds<D>::shared_type) + 7) / 8;
    return (field.use & kFieldTravels) ? FieldT::slots : 0;
  }
  template <class T>
  static T read(const double* record, std::size_t at) {
    T value{};
    unpack_value(value, record + at);
    return value;
  }
  std::vector<bool> present_;
  std::size_t slots_ = 0, type_at_ = 0, gid_i_at_ = 0, gid_j_at_ = 0;
};

// One contact's spring, keyed by its ends' global ids (gid_i < gid_j).
template <int D>
struct ContactSpring {
  std::int64_t gid_i = 0, gid_j = 0;
  ContactState<D> history{};
  std::uint8_t touching = 0;
};

// A bond that a migration adds (a checkpoint's bond made at run time whose end j this rank does not hold): sent by
// this rank as if it held it, to the ranks owner_i and owner_j that will own its ends; record: BondRecord's.
struct AddedBond {
  std::int64_t global = 0;
  int owner_i = 0, owner_j = 0;
  std::vector<double> record;
};

// extras: per owned particle, `extra_values` doubles that travel with it (in: the old owned order; out: the
// new). springs_out: the contacts whose end i is owned here; springs_in (out): every contact with an end owned
// here after the move. destination: per owned particle. Returns this rank's new part; the domain's plan, bond
// ghosts and global bond indices are replaced. Collective.
template <int D>
Body<D> migrate(const Body<D>& part, Domain<D>& domain, const std::vector<int>& destination,
                std::vector<double>& extras, std::size_t extra_values, const std::vector<ContactSpring<D>>& springs_out,
                std::vector<ContactSpring<D>>& springs_in, const std::vector<AddedBond>& added = {}) {
  using namespace migration_detail;
  const Communicator& comm = domain.comm();
  const auto P = static_cast<std::size_t>(comm.size());
  const Particles<D>& p = part.particles;
  const Bonds<D>& b = part.bonds;
  const std::size_t n_owned = p.n_owned;
  // Whether the body has per-particle / per-bond arrays: a rank with no bonds has them empty either way.
  const bool has_particle_strength = comm.max(part.particle_strength_factor.empty() ? 0.0 : 1.0) > 0.0;

  std::vector<double> owned_destination(destination.begin(), destination.end());
  const std::vector<double> new_owner = domain.share_with_ghosts(p, owned_destination);

  // One particle's record (without extras): every field that travels (model/particles.hpp), then its strength
  // factor where the body has them.
  using Fields = typename Particles<D>::List;
  const std::size_t field_values = Fields::record_slots(kFieldTravels);
  const std::size_t gid_at = Fields::offset_of(kFieldTravels, &Particles<D>::global_id);
  auto record_gid = [gid_at](const double* record) {
    std::int64_t gid = 0;
    unpack_value(gid, record + gid_at);
    return gid;
  };
  auto pack_particle = [&](std::vector<double>& out, const Particles<D>& from, const std::vector<double>& strength,
                           std::size_t a) {
    const std::size_t at = out.size();
    out.resize(at + field_values);
    Fields::pack(from, a, kFieldTravels, out.data() + at);
    if (has_particle_strength) out.push_back(strength[a]);
  };
  struct Incoming {
    std::int64_t gid;
    const double* record;
  };
  auto unpack_particle = [&](Particles<D>& q, std::vector<double>& strength, std::size_t at, const double*& in) {
    in = Fields::unpack(q, at, kFieldTravels, in);
    Fields::zero(q, at, kFieldScratch);
    if (has_particle_strength) strength[at] = *in++;
  };
  const std::size_t particle_values = field_values + (has_particle_strength ? 1 : 0);
  // One bond's record: its global index and its ends' new owners (kBondHead doubles), then its fields
  // (BondRecord).
  const BondRecord<D> bond_record(part, comm);
  constexpr std::size_t kBondHead = 3;

  // 1. Owned particles to their destinations.
  std::vector<std::vector<double>> send(P);
  for (std::size_t a = 0; a < n_owned; ++a) {
    std::vector<double>& out = send[static_cast<std::size_t>(destination[a])];
    pack_particle(out, p, part.particle_strength_factor, a);
    out.insert(out.end(), extras.begin() + static_cast<std::ptrdiff_t>(a * extra_values),
               extras.begin() + static_cast<std::ptrdiff_t>((a + 1) * extra_values));
  }
  const std::vector<std::vector<double>> particles_in = comm.all_to_all(send);

  // 2. Bonds (sent by the owner of end i) to the new owners of both ends.
  for (auto& s : send) s.clear();
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (static_cast<std::size_t>(b.i[k]) >= n_owned) continue;
    const int di = static_cast<int>(new_owner[static_cast<std::size_t>(b.i[k])]);
    const int dj = static_cast<int>(new_owner[static_cast<std::size_t>(b.j[k])]);
    for (const int d : {di, dj}) {
      std::vector<double>& out = send[static_cast<std::size_t>(d)];
      out.insert(out.end(), {double(domain.global_bond[k]), double(di), double(dj)});
      const std::size_t at = out.size();
      out.resize(at + bond_record.slots());
      bond_record.pack(part, k, out.data() + at);
      if (di == dj) break;
    }
  }
  for (const AddedBond& bond : added)
    for (const int d : {bond.owner_i, bond.owner_j}) {
      std::vector<double>& out = send[static_cast<std::size_t>(d)];
      out.insert(out.end(), {double(bond.global), double(bond.owner_i), double(bond.owner_j)});
      out.insert(out.end(), bond.record.begin(), bond.record.end());
      if (bond.owner_i == bond.owner_j) break;
    }
  const std::vector<std::vector<double>> bonds_in = comm.all_to_all(send);

  // 3. Contact springs to the new owners of both ends.
  for (auto& s : send) s.clear();
  {
    std::unordered_map<std::int64_t, std::size_t> local_of;
    for (std::size_t a = 0; a < p.size(); ++a) local_of.emplace(p.global_id[a], a);
    for (const ContactSpring<D>& spring : springs_out) {
      const int di = static_cast<int>(new_owner[local_of.at(spring.gid_i)]);
      const int dj = static_cast<int>(new_owner[local_of.at(spring.gid_j)]);
      for (const int d : {di, dj}) {
        std::vector<double>& out = send[static_cast<std::size_t>(d)];
        out.insert(out.end(), {double(spring.gid_i), double(spring.gid_j), double(spring.touching)});
        put(out, spring.history);
        if (di == dj) break;
      }
    }
  }
  const std::vector<std::vector<double>> springs_received = comm.all_to_all(send);

  // The new owned set, in global-id order.
  std::vector<Incoming> owned_in;
  const std::size_t owned_record = particle_values + extra_values;
  for (const auto& from : particles_in)
    for (std::size_t q = 0; q + owned_record <= from.size(); q += owned_record)
      owned_in.push_back({record_gid(&from[q]), &from[q]});
  std::sort(owned_in.begin(), owned_in.end(), [](const Incoming& x, const Incoming& y) { return x.gid < y.gid; });

  // The new bonds, in the whole body's bond order (type-grouped), each with its ends' owners.
  struct BondIn {
    std::int64_t global;
    const double* record;
  };
  const std::size_t bond_values = kBondHead + bond_record.slots();
  std::vector<BondIn> bonds;
  for (const auto& from : bonds_in)
    for (std::size_t q = 0; q + bond_values <= from.size(); q += bond_values)
      bonds.push_back({static_cast<std::int64_t>(from[q]), &from[q]});
  std::sort(bonds.begin(), bonds.end(), [](const BondIn& x, const BondIn& y) { return x.global < y.global; });

  // Ghosts: the ends of the new bonds that another rank owns, by owner.
  const int me = comm.rank();
  std::vector<std::vector<double>> request(P);
  {
    std::vector<std::pair<int, std::int64_t>> wanted;
    for (const BondIn& bond : bonds) {
      const double* r = bond.record;
      const int di = static_cast<int>(r[1]), dj = static_cast<int>(r[2]);
      if (di != me) wanted.emplace_back(di, bond_record.gid_i(r + kBondHead));
      if (dj != me) wanted.emplace_back(dj, bond_record.gid_j(r + kBondHead));
    }
    std::sort(wanted.begin(), wanted.end());
    wanted.erase(std::unique(wanted.begin(), wanted.end()), wanted.end());
    for (const auto& [owner, gid] : wanted) request[static_cast<std::size_t>(owner)].push_back(double(gid));
  }
  const std::vector<std::vector<double>> requested = comm.all_to_all(request);

  // The new owned particles are what this rank sends in reply: pack them from the new owned records.
  Body<D> next;
  Particles<D>& q = next.particles;
  q.n_owned = owned_in.size();
  std::size_t n_ghost = 0;
  for (const auto& r : request) n_ghost += r.size();
  q.n_ghost = n_ghost;
  q.resize(q.n_owned + n_ghost);
  if (has_particle_strength) next.particle_strength_factor.assign(q.size(), 1.0);
  std::vector<double> new_extras(q.n_owned * extra_values);
  for (std::size_t a = 0; a < q.n_owned; ++a) {
    const double* in = owned_in[a].record;
    unpack_particle(q, next.particle_strength_factor, a, in);
    std::copy(in, in + extra_values, new_extras.begin() + static_cast<std::ptrdiff_t>(a * extra_values));
  }
  std::vector<std::vector<std::uint32_t>> send_list(P), recv_list(P);
  std::vector<std::vector<double>> reply(P);
  for (std::size_t r = 0; r < P; ++r)
    for (const double g : requested[r]) {
      const auto gid = static_cast<std::int64_t>(g);
      const auto it = std::lower_bound(owned_in.begin(), owned_in.end(), gid,
                                       [](const Incoming& x, std::int64_t v) { return x.gid < v; });
      if (it == owned_in.end() || it->gid != gid)
        throw std::logic_error("migrate: a ghost was requested from a rank that does not own it");
      const auto a = static_cast<std::size_t>(it - owned_in.begin());
      send_list[r].push_back(static_cast<std::uint32_t>(a));
    }
  // Reply with the state as it is on the new owner (identical: the record travelled bit for bit).
  for (std::size_t r = 0; r < P; ++r)
    for (const std::uint32_t a : send_list[r]) pack_particle(reply[r], q, next.particle_strength_factor, a);
  const std::vector<std::vector<double>> ghosts_in = comm.all_to_all(reply);
  std::size_t slot = q.n_owned;
  for (std::size_t r = 0; r < P; ++r) {
    const double* in = ghosts_in[r].data();
    for (std::size_t g = 0; g < request[r].size(); ++g, ++slot) {
      unpack_particle(q, next.particle_strength_factor, slot, in);
      recv_list[r].push_back(static_cast<std::uint32_t>(slot));
    }
  }
  // Ghost slots are grouped by owner, each group in global-id order; the owner's send list is in the same order.
  std::unordered_map<std::int64_t, std::int32_t> local;
  for (std::size_t a = 0; a < q.size(); ++a) local.emplace(q.global_id[a], static_cast<std::int32_t>(a));

  // Bonds: per type range, both ends owned first; the bonds made at run time in ranges of their own.
  domain.global_bond.clear();
  for (std::size_t k = 0; k < bonds.size();) {
    std::size_t end = k;
    const auto type_of = [&](std::size_t e) { return bond_record.type(bonds[e].record + kBondHead); };
    const auto created = [&](std::size_t e) { return bonds[e].global >= domain.created_from; };
    while (end < bonds.size() && type_of(end) == type_of(k) && created(end) == created(k)) ++end;
    for (int boundary = 0; boundary < 2; ++boundary)
      for (std::size_t e = k; e < end; ++e) {
        const double* r = bonds[e].record;
        const bool interior = static_cast<int>(r[1]) == me && static_cast<int>(r[2]) == me;
        if (interior != (boundary == 0)) continue;
        bond_record.unpack(next, r + kBondHead, [&](std::int64_t gid) { return local.at(gid); });
        domain.global_bond.push_back(bonds[e].global);
      }
    k = end;
  }
  next.bond_types = part.bond_types;
  next.calibration = part.calibration;
  next.group_size = part.group_size;
  next.group_sets = part.group_sets;  // the same table on every rank; the particles' indices into it travel
  next.packing = part.packing;
  next.length_scale = part.length_scale;
  next.bodies = part.bodies;

  std::vector<int> neighbours;
  std::vector<std::vector<std::uint32_t>> s_list, r_list;
  for (std::size_t r = 0; r < P; ++r) {
    if (send_list[r].empty() && recv_list[r].empty()) continue;
    neighbours.push_back(static_cast<int>(r));
    s_list.push_back(send_list[r]);
    r_list.push_back(recv_list[r]);
  }
  domain.set_plan(neighbours, s_list, r_list, s_list, r_list);
  domain.n_bond_ghosts = n_ghost;

  springs_in.clear();
  constexpr std::size_t spring_values = 3 + sizeof(ContactState<D>) / sizeof(double);
  for (const auto& from : springs_received)
    for (std::size_t e = 0; e + spring_values <= from.size(); e += spring_values) {
      const double* in = &from[e];
      ContactSpring<D> spring;
      spring.gid_i = static_cast<std::int64_t>(in[0]);
      spring.gid_j = static_cast<std::int64_t>(in[1]);
      spring.touching = static_cast<std::uint8_t>(in[2]);
      in += 3;
      spring.history = take<ContactState<D>>(in);
      springs_in.push_back(spring);
    }
  extras = std::move(new_extras);
  return next;
}

}  // namespace numfrac
