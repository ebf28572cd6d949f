// Fields declared once: a store (Particles, ...) lists its per-item arrays as Field entries (name, unit, what
// the field is used for, the member), and everything that has to handle "every field" - resizing, the memory
// budget, migration, ghost updates, new ghosts, snapshots and checkpoints - iterates over that list
// instead of naming the fields by hand. A new field is one line in the list.
#pragma once

#include <cstddef>
#include <cstring>
#include <tuple>
#include <type_traits>
#include <vector>

namespace numfrac {

// What a field is used for (bits).
enum FieldUse : unsigned {
  kFieldTravels = 1u << 0,        // moves with its item: migration, distribution over ranks, new ghosts
  kFieldState = 1u << 1,          // changes every step: sent to the ghosts by every ghost update
  kFieldScratch = 1u << 2,        // recomputed every step (forces): never sent; zero where an item arrives
  kFieldIndex = 1u << 3,          // an index into another store or table: travels translated (bond ends as global
                                  // ids, frames by value), so a plain record leaves it out
  kFieldWritten = 1u << 4,        // written to snapshots, as the column of the field's name (io/snapshot_writer)
  kFieldOptional = 1u << 5,       // present only where a body needs it (empty: a default for every item); travels
                                  // where any rank has it; not in bytes_per_item (the memory report adds it where held)
  kFieldParticleIndex = 1u << 6,  // with kFieldIndex: a local particle index, travels as that particle's global id
  kFieldSharedIndex = 1u << 7,    // with kFieldIndex: an index into the store's table of shared values
                                  // (Store::shared_value, Store::share), travels as the value itself
  kFieldCheckpointed = 1u << 8,   // part of the run's state in a checkpoint (src/run/checkpoint.hpp): written by
                                  // global id and restored; scratch fields are recomputed instead
};

template <class Store, class T>
struct Field {
  using store_type = Store;
  using value_type = T;
  const char* name;
  const char* unit;  // SI; "" for dimensionless, ids and flags
  unsigned use;
  std::vector<T> Store::*member;
  // Doubles one value takes in a message: its bytes, rounded up (integers travel as their bits, not converted).
  static constexpr std::size_t slots = (sizeof(T) + sizeof(double) - 1) / sizeof(double);
  static_assert(std::is_trivially_copyable_v<T>, "a field's values travel as bytes");
  // Whether this field is the store's member m (false for a member of another type or store).
  template <class S, class U>
  constexpr bool member_is(std::vector<U> S::*m) const {
    if constexpr (std::is_same_v<S, Store> && std::is_same_v<U, T>) return member == m;
    else return false;
  }
};

// A value's bytes into `slots` doubles (the padding zeroed) and back.
template <class T>
double* pack_value(const T& value, double* out) {
  constexpr std::size_t slots = (sizeof(T) + sizeof(double) - 1) / sizeof(double);
  static_assert(std::is_trivially_copyable_v<T>);
  if constexpr (sizeof(T) % sizeof(double) != 0) std::memset(static_cast<void*>(out), 0, slots * sizeof(double));
  std::memcpy(static_cast<void*>(out), static_cast<const void*>(&value), sizeof(T));
  return out + slots;
}
template <class T>
const double* unpack_value(T& value, const double* in) {
  constexpr std::size_t slots = (sizeof(T) + sizeof(double) - 1) / sizeof(double);
  static_assert(std::is_trivially_copyable_v<T>);
  std::memcpy(static_cast<void*>(&value), static_cast<const void*>(in), sizeof(T));
  return in + slots;
}

// Operations over a store's field list (Store::fields(): a tuple of Field<Store, ...>).
template <class Store>
struct FieldList {
  template <class F>
  static void for_each(F&& f) {
    std::apply([&](const auto&... field) { (f(field), ...); }, Store::fields());
  }
  // Whether a field with these use bits is in a record of `use` (every bit of use set in the field's; an
  // optional field only where use asks for optional ones).
  static constexpr bool selected(unsigned field_use, unsigned use) {
    return (field_use & use) == use && ((field_use & kFieldOptional) == 0 || (use & kFieldOptional) != 0);
  }
  // Doubles per item in a record of the fields selected by `use`.
  static constexpr std::size_t record_slots(unsigned use) {
    return std::apply(
        [&](const auto&... field) { return ((selected(field.use, use) ? field.slots : std::size_t{0}) + ... + 0); },
        Store::fields());
  }
  // Bytes per item over the fields every item has (optional ones apart).
  static constexpr std::size_t bytes_per_item() {
    return std::apply(
        [](const auto&... field) {
          return (((field.use & kFieldOptional) ? std::size_t{0}
                                                : sizeof(typename std::decay_t<decltype(field)>::value_type)) +
                  ... + 0);
        },
        Store::fields());
  }
  // Item a's selected fields into out (record_slots(use) doubles); returns the end.
  static double* pack(const Store& s, std::size_t a, unsigned use, double* out) {
    for_each([&](const auto& field) {
      if (selected(field.use, use)) out = pack_value((s.*field.member)[a], out);
    });
    return out;
  }
  static const double* unpack(Store& s, std::size_t a, unsigned use, const double* in) {
    for_each([&](const auto& field) {
      if (selected(field.use, use)) in = unpack_value((s.*field.member)[a], in);
    });
    return in;
  }
  // Item `from` of `source` into item `to` of `s`, for the selected fields.
  static void copy(Store& s, std::size_t to, const Store& source, std::size_t from, unsigned use) {
    for_each([&](const auto& field) {
      if (selected(field.use, use)) (s.*field.member)[to] = (source.*field.member)[from];
    });
  }
  // Item a's selected fields set to zero (value-initialised).
  static void zero(Store& s, std::size_t a, unsigned use) {
    for_each([&](const auto& field) {
      if (selected(field.use, use)) (s.*field.member)[a] = typename std::decay_t<decltype(field)>::value_type{};
    });
  }
  // Where a record of `use` holds `member` (in doubles), for reading one field of a record in place.
  template <class T>
  static std::size_t offset_of(unsigned use, std::vector<T> Store::*member) {
    std::size_t at = 0, found = record_slots(use);
    for_each([&](const auto& field) {
      if (!selected(field.use, use)) return;
      if constexpr (std::is_same_v<typename std::decay_t<decltype(field)>::value_type, T>)
        if (field.member == member) found = at;
      at += field.slots;
    });
    return found;
  }
};

}  // namespace numfrac
