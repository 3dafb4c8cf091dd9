// The split of the body and contact loops over the threads (solver/core/partition.hpp): every
// item goes to exactly one part, in order, and the parts' costs differ by at most one item's.
#include "solver/core/partition.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

namespace boxdem {
namespace {

std::vector<double> prefix_of(const std::vector<double>& costs) {
  std::vector<double> prefix;
  cost_prefix(prefix, costs.size(), [&](std::size_t i) { return costs[i]; });
  return prefix;
}

// Checks that the parts tile [0, n) in order and returns their costs.
std::vector<double> part_costs(const std::vector<double>& costs, std::size_t parts) {
  const auto prefix = prefix_of(costs);
  std::vector<double> out;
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
  std::vector<double> costs(1000, 1);
  std::fill(costs.begin(), costs.begin() + 200, 41);
  const auto two = part_costs(costs, 2);
  EXPECT_LE(std::max(two[0], two[1]) - std::min(two[0], two[1]), 41.0);
  // Of 200 * 41 + 800 = 9000, the first part ends where its cost first reaches 4500: 110 * 41.
  EXPECT_EQ(balanced_part(prefix_of(costs), costs.size(), 0, 2).end, 110u);
  const auto three = part_costs(costs, 3);
  for (auto c : three) EXPECT_NEAR(c, 3000.0, 41.0);
}

TEST(BalancedPart, EveryPartStaysWithinOneItemOfItsShare) {
  std::vector<double> costs;
  std::uint64_t x = 12345;
  for (int i = 0; i < 777; ++i) {
    x = x * 6364136223846793005ull + 1442695040888963407ull;
    costs.push_back(static_cast<double>((x >> 33) % 50));  // zeros included
  }
  const double total = prefix_of(costs).back();
  const double biggest = *std::max_element(costs.begin(), costs.end());
  for (std::size_t parts : {1, 2, 3, 4, 7, 16}) {
    const auto got = part_costs(costs, parts);
    for (auto c : got) {
      EXPECT_LE(c, total / static_cast<double>(parts) + biggest) << parts;
    }
  }
}

TEST(BalancedPart, EqualCountsWhenCostsAreUnknownOrZero) {
  const std::vector<double> stale(5, 1);  // a prefix for 4 items, read for 10
  EXPECT_EQ(balanced_part(stale, 10, 0, 2).end, 5u);
  EXPECT_EQ(balanced_part(stale, 10, 1, 2).begin, 5u);
  EXPECT_EQ(balanced_part(stale, 10, 1, 2).end, 10u);
  const std::vector<double> zeros(11, 0);
  EXPECT_EQ(balanced_part(zeros, 10, 0, 3).end, 3u);
  EXPECT_EQ(balanced_part(zeros, 10, 2, 3).begin, 6u);
}

TEST(BalancedPart, MorePartsThanItemsLeaveSomeEmpty) {
  const std::vector<double> costs{5, 5};
  const auto got = part_costs(costs, 8);
  double sum = 0;
  for (auto c : got) sum += c;
  EXPECT_EQ(sum, 10.0);
  const IndexRange none = balanced_part(prefix_of(costs), 2, 8, 8);  // no such part
  EXPECT_EQ(none.begin, none.end);
}

}  // namespace
}  // namespace boxdem

namespace boxdem {
namespace {

// Seconds each of nt simulated threads takes over its part, given the blocks' true costs and
// each thread's speed; every block's time is recorded into the split as a parallel pass would.
std::vector<double> simulate_pass(AdaptiveSplit& split, const std::vector<double>& model,
                                  const std::vector<double>& truth,
                                  const std::vector<double>& speed) {
  const std::size_t nt = speed.size();
  split.begin(model.size(), [&](std::size_t b) { return model[b]; });
  std::vector<double> seconds(nt, 0.0);
  for (std::size_t t = 0; t < nt; ++t) {
    const IndexRange r = split.part(t, nt);
    for (std::size_t b = r.begin; b < r.end; ++b) {
      seconds[t] += truth[b] / speed[t];
      split.record(b, truth[b] / speed[t]);
    }
  }
  split.learn();
  return seconds;
}

double imbalance(const std::vector<double>& seconds) {
  return *std::max_element(seconds.begin(), seconds.end()) /
         *std::min_element(seconds.begin(), seconds.end());
}

// The box test's shape: the model weighs every block alike, but the first fifth (the clumps)
// truly costs four times the rest. The first pass, at equal counts, gives the first thread
// 2.2x the second's time; the next is balanced to one block. (A correction per thread's part
// instead of per block settled at 1.078 here: it explained the times without finding the cut.)
TEST(AdaptiveSplit, LearnsWhatTheModelMisses) {
  const std::vector<double> model(100, 1.0);
  std::vector<double> truth(100, 1.0);
  std::fill(truth.begin(), truth.begin() + 20, 4.0);
  AdaptiveSplit split;
  const auto first = simulate_pass(split, model, truth, {1.0, 1.0});
  EXPECT_NEAR(first[0] / first[1], 2.2, 1e-12);  // (20 * 4 + 30) / 50
  const auto second = simulate_pass(split, model, truth, {1.0, 1.0});
  EXPECT_NEAR(second[0], 80.0, 1e-9);  // the cut at block 20
  EXPECT_NEAR(second[1], 80.0, 1e-9);
  std::vector<double> last;
  for (int pass = 0; pass < 5; ++pass) last = simulate_pass(split, model, truth, {1, 1, 1});
  for (double sec : last) EXPECT_NEAR(sec, 160.0 / 3.0, 4.0);  // three: within one costly block
}

// A thread that runs at half speed (a core shared with another tenant) ends with a third of
// the work, and the cuts then stay put.
TEST(AdaptiveSplit, ASlowThreadShedsWorkAndTheSplitSettles) {
  const std::vector<double> model(120, 1.0), truth(120, 1.0);
  AdaptiveSplit split;
  for (int pass = 0; pass < 40; ++pass) simulate_pass(split, model, truth, {1.0, 0.5});
  const IndexRange settled = split.part(1, 2);
  EXPECT_LT(imbalance(simulate_pass(split, model, truth, {1.0, 0.5})), 1.05);
  EXPECT_NEAR(static_cast<double>(settled.end - settled.begin), 40.0, 2.0);
  for (int pass = 0; pass < 20; ++pass) simulate_pass(split, model, truth, {1.0, 0.5});
  EXPECT_NEAR(static_cast<double>(split.part(1, 2).begin), static_cast<double>(settled.begin), 1.0);
}

// The model's changes act at once: a block whose touching contacts double weighs twice as much
// at its next pass, at the rate learnt for it. Blocks never timed count at the mean rate.
TEST(AdaptiveSplit, TheModelScalesWhatWasLearnt) {
  AdaptiveSplit split;
  split.begin(4, [](std::size_t) { return 1.0; });
  for (std::size_t b = 0; b < 3; ++b) split.record(b, 2.0);  // block 3 not timed
  split.learn();
  EXPECT_EQ(split.rates()[0], 2.0);
  EXPECT_EQ(split.rates()[3], 0.0);
  split.begin(4, [](std::size_t b) { return b == 0 ? 2.0 : 1.0; });
  // Weights 4, 2, 2, 2 (the untimed block at the mean rate 2): half of 10 is reached at block 1.
  EXPECT_EQ(split.part(0, 2).end, 2u);
}

}  // namespace
}  // namespace boxdem
