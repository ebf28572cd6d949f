// The table of the sets of groups particles are in (src/model/group_sets.hpp): indices found in any order give
// the same sorted table; two ranks' tables merged and renumbered give each particle the index of its own set.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "model/group_sets.hpp"

using namespace numfrac;

TEST(GroupSets, SortedTableDoesNotDependOnTheOrderSetsWereFound) {
  const std::vector<std::vector<std::uint32_t>> found = {{3, 70}, {}, {1}, {3}, {0, 1, 2}, {99}};
  GroupSets forward, backward;
  std::vector<std::uint32_t> of_forward, of_backward;
  for (const auto& s : found) of_forward.push_back(forward.index_of(s));
  for (auto s = found.rbegin(); s != found.rend(); ++s) of_backward.push_back(backward.index_of(*s));
  EXPECT_EQ(forward.index_of({3, 70}), of_forward[0]);  // found again: the same index
  EXPECT_EQ(forward.size(), 6u);
  sort_and_renumber(forward, of_forward);
  sort_and_renumber(backward, of_backward);
  EXPECT_EQ(forward.flatten(), backward.flatten());
  // Lexicographic: {}, {0, 1, 2}, {1}, {3}, {3, 70}, {99}.
  EXPECT_EQ(forward.flatten(), (std::vector<std::int64_t>{0, 3, 0, 1, 2, 1, 1, 1, 3, 2, 3, 70, 1, 99}));
  for (std::size_t k = 0; k < found.size(); ++k) {
    EXPECT_EQ(forward.groups(of_forward[k]), found[k]);
    EXPECT_EQ(backward.groups(of_backward[found.size() - 1 - k]), found[k]);
  }
  EXPECT_TRUE(forward.contains(of_forward[0], 70));
  EXPECT_FALSE(forward.contains(of_forward[0], 69));
  EXPECT_FALSE(forward.contains(0, 0));  // the empty set
}

TEST(GroupSets, MergedTableKeepsEachParticlesSet) {
  GroupSets a, b;
  std::vector<std::uint32_t> in_a = {a.index_of({5}), a.index_of({}), a.index_of({2, 5})};
  std::vector<std::uint32_t> in_b = {b.index_of({7}), b.index_of({2, 5}), b.index_of({5})};
  GroupSets merged;
  merged.add_flattened(a.flatten());
  merged.add_flattened(b.flatten());
  merged.sort();
  const GroupSets a_before = a, b_before = b;
  const std::vector<std::uint32_t> a_old = in_a, b_old = in_b;
  renumber_into(a, merged, in_a);
  renumber_into(b, merged, in_b);
  EXPECT_EQ(a.flatten(), b.flatten());
  EXPECT_EQ(a.size(), 4u);  // {}, {2, 5}, {5}, {7}
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(a.groups(in_a[k]), a_before.groups(a_old[k]));
    EXPECT_EQ(b.groups(in_b[k]), b_before.groups(b_old[k]));
  }
  EXPECT_EQ(in_a[2], in_b[1]);  // {2, 5}: one index on both
}
