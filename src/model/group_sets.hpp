// The distinct sets of scene groups that particles belong to. A particle holds the index of its set
// (Particles::group_set), so its memory does not grow with the number of groups; each distinct set is stored
// once, as its sorted group indices. Set 0 is the empty set. The table is the same on every rank (sorted, and
// merged over the ranks where each builds a part of the body), so an index travels with its particle as a
// plain value.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

namespace numfrac {

class GroupSets {
 public:
  GroupSets() { add({}); }

  // The index of the set of `groups` (ascending, distinct), added if new.
  std::uint32_t index_of(const std::vector<std::uint32_t>& groups) {
    const auto found = index_.find(groups);
    return found != index_.end() ? found->second : add(groups);
  }

  std::size_t size() const { return sets_.size(); }
  // The groups of set s, ascending.
  const std::vector<std::uint32_t>& groups(std::uint32_t s) const { return sets_[s]; }
  bool contains(std::uint32_t s, std::size_t group) const {
    const std::vector<std::uint32_t>& g = sets_[s];
    return std::binary_search(g.begin(), g.end(), static_cast<std::uint32_t>(group));
  }

  // Puts the sets in lexicographic order of their groups (the empty set stays first), so that the table depends
  // on which sets exist and not on the order they were found in. Returns each old index's new one.
  std::vector<std::uint32_t> sort() {
    std::vector<std::uint32_t> renumber(sets_.size());
    std::uint32_t k = 0;
    for (auto& [groups, index] : index_) {  // std::map: lexicographic order, the empty set first
      renumber[index] = k;
      index = k++;
    }
    std::vector<std::vector<std::uint32_t>> sorted(sets_.size());
    for (std::size_t s = 0; s < sets_.size(); ++s) sorted[renumber[s]] = std::move(sets_[s]);
    sets_ = std::move(sorted);
    return renumber;
  }

  // The table as one list, each set as its size then its groups (for messages between ranks), and back.
  std::vector<std::int64_t> flatten() const {
    std::vector<std::int64_t> out;
    for (const std::vector<std::uint32_t>& g : sets_) {
      out.push_back(static_cast<std::int64_t>(g.size()));
      out.insert(out.end(), g.begin(), g.end());
    }
    return out;
  }
  // Adds every set of a flattened table (entries are read as they come: sizes, then groups).
  template <class Int>
  void add_flattened(const std::vector<Int>& flat) {
    std::vector<std::uint32_t> g;
    for (std::size_t k = 0; k < flat.size();) {
      const auto n = static_cast<std::size_t>(flat[k++]);
      g.assign(flat.begin() + static_cast<std::ptrdiff_t>(k), flat.begin() + static_cast<std::ptrdiff_t>(k + n));
      k += n;
      index_of(g);
    }
  }

  // Bytes the table holds (each set's groups; the lookup map about doubles it).
  std::size_t bytes() const {
    std::size_t b = 0;
    for (const std::vector<std::uint32_t>& g : sets_) b += sizeof g + g.size() * sizeof(std::uint32_t);
    return 2 * b;
  }

 private:
  std::uint32_t add(const std::vector<std::uint32_t>& groups) {
    const auto s = static_cast<std::uint32_t>(sets_.size());
    sets_.push_back(groups);
    index_.emplace(groups, s);
    return s;
  }

  std::vector<std::vector<std::uint32_t>> sets_;
  std::map<std::vector<std::uint32_t>, std::uint32_t> index_;
};

// Sorts `sets` (GroupSets::sort) and renumbers the particles' indices into it to match.
inline void sort_and_renumber(GroupSets& sets, std::vector<std::uint32_t>& group_set) {
  const std::vector<std::uint32_t> renumber = sets.sort();
  for (std::uint32_t& s : group_set) s = renumber[s];
}

// Replaces `sets` by `merged`, a table that holds each of its sets, and renumbers the particles' indices.
inline void renumber_into(GroupSets& sets, GroupSets merged, std::vector<std::uint32_t>& group_set) {
  std::vector<std::uint32_t> renumber(sets.size());
  for (std::uint32_t s = 0; s < sets.size(); ++s) renumber[s] = merged.index_of(sets.groups(s));
  for (std::uint32_t& s : group_set) s = renumber[s];
  sets = std::move(merged);
}

}  // namespace numfrac
