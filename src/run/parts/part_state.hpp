// A part's state between steps as a record of whole doubles (each value's bits, model/fields.hpp's
// pack_value), for checkpoints (src/run/checkpoint.hpp): a part that keeps state of its own beyond the
// particle and bond fields writes it with save_state and reads it back with restore_state, in the same order.
// A part lists its state once, in a template `state_fields(self, state)` calling state.field(value) for each
// value: called with a PartStateOut it writes, with a PartStateIn it reads, so the two orders cannot drift.
#pragma once

#include <stdexcept>
#include <vector>

#include "model/fields.hpp"

namespace numfrac {

struct PartStateOut {
  std::vector<double> values;
  template <class T>
  void put(const T& value) {
    const std::size_t at = values.size();
    values.resize(at + (sizeof(T) + sizeof(double) - 1) / sizeof(double));
    pack_value(value, values.data() + at);
  }
  template <class T>
  void field(const T& value) {
    put(value);
  }
};

struct PartStateIn {
  const double* at = nullptr;
  const double* end = nullptr;
  template <class T>
  void get(T& value) {
    constexpr std::size_t slots = (sizeof(T) + sizeof(double) - 1) / sizeof(double);
    if (at + slots > end)
      throw std::runtime_error("checkpoint: a part's state is shorter than this scene's part needs");
    at = unpack_value(value, at);
  }
  template <class T>
  void field(T& value) {
    get(value);
  }
};

}  // namespace numfrac
