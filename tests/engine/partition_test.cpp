// The split of the body and contact loops over the threads (solver/core/partition.hpp): every
// item goes to exactly one part, in order, and the parts' costs differ by at most one item's.
#include "solver/core/partition.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

namespace boxdem {
namespace {

std::vector<std::uint64_t> prefix_of(const std::vector<std::uint64_t>& costs) {
  std::vector<std::uint64_t> prefix;
  cost_prefix(prefix, costs.size(), [&](std::size_t i) { return costs[i]; });
  return prefix;
}

// Checks that the parts tile [0, n) in order and returns their costs.
std::vector<std::uint64_t> part_costs(const std::vector<std::uint64_t>& costs, std::size_t parts) {
  const auto prefix = prefix_of(costs);
  std::vector<std::uint64_t> out;
  std::size_t next = 0;
  for (std::size_t p = 0; p < parts; ++p) {
    const IndexRange r = balanced_part(prefix, costs.size(), p, parts);
    EXPECT_EQ(r.begin, next) << "part " << p << " of " << parts;
    EXPECT_LE(r.begin, r.end);
    next = r.end;
    out.push_back(prefix[r.end] - prefix[r.begin]);
  }
  EXPECT_EQ(next, costs.size());
  return out;
}

TEST(BalancedPart, CostsBunchedAtTheStartAreSplitByCostNotByCount) {
  // The 20k-sphere benchmark's shape: the touching contacts (cost 41) in the first fifth of the
  // list, the rest cost 1. Equal halves by count would give the first part 94 % of the work.
  std::vector<std::uint64_t> costs(1000, 1);
  std::fill(costs.begin(), costs.begin() + 200, 41);
  const auto two = part_costs(costs, 2);
  EXPECT_LE(std::max(two[0], two[1]) - std::min(two[0], two[1]), 41u);
  // Of 200 * 41 + 800 = 9000, the first part ends where its cost first reaches 4500: 110 * 41.
  EXPECT_EQ(balanced_part(prefix_of(costs), costs.size(), 0, 2).end, 110u);
  const auto three = part_costs(costs, 3);
  for (auto c : three) EXPECT_NEAR(static_cast<double>(c), 3000.0, 41.0);
}

TEST(BalancedPart, EveryPartStaysWithinOneItemOfItsShare) {
  std::vector<std::uint64_t> costs;
  std::uint64_t x = 12345;
  for (int i = 0; i < 777; ++i) {
    x = x * 6364136223846793005ull + 1442695040888963407ull;
    costs.push_back((x >> 33) % 50);  // zeros included
  }
  const std::uint64_t total = prefix_of(costs).back();
  const std::uint64_t biggest = *std::max_element(costs.begin(), costs.end());
  for (std::size_t parts : {1, 2, 3, 4, 7, 16}) {
    const auto got = part_costs(costs, parts);
    for (auto c : got) {
      EXPECT_LE(static_cast<double>(c), static_cast<double>(total) / parts + biggest) << parts;
    }
  }
}

TEST(BalancedPart, EqualCountsWhenCostsAreUnknownOrZero) {
  const std::vector<std::uint64_t> stale(5, 1);  // a prefix for 4 items, read for 10
  EXPECT_EQ(balanced_part(stale, 10, 0, 2).end, 5u);
  EXPECT_EQ(balanced_part(stale, 10, 1, 2).begin, 5u);
  EXPECT_EQ(balanced_part(stale, 10, 1, 2).end, 10u);
  const std::vector<std::uint64_t> zeros(11, 0);
  EXPECT_EQ(balanced_part(zeros, 10, 0, 3).end, 3u);
  EXPECT_EQ(balanced_part(zeros, 10, 2, 3).begin, 6u);
}

TEST(BalancedPart, MorePartsThanItemsLeaveSomeEmpty) {
  const std::vector<std::uint64_t> costs{5, 5};
  const auto got = part_costs(costs, 8);
  std::uint64_t sum = 0;
  for (auto c : got) sum += c;
  EXPECT_EQ(sum, 10u);
  const IndexRange none = balanced_part(prefix_of(costs), 2, 8, 8);  // no such part
  EXPECT_EQ(none.begin, none.end);
}

}  // namespace
}  // namespace boxdem
