// Contiguous, cost-balanced splits of an index range over the threads of a parallel region.
//
// Why not OpenMP's dynamic schedule: chunks handed out first-come change owner from step to
// step, so each step a thread works on bodies and contacts whose cache lines the other core
// wrote last. On this 2-core machine that doubled the CPU time of every loop of the 20k-sphere
// benchmark (2 threads ran no faster than 1). Equal static halves keep each item on one core
// but are far from equal work: contacts and clumps bunch at the start of the lists (the bed's
// bottom layers are created first). A split at equal shares of a per-item cost keeps both.
// Which thread computes an item never changes a number: every item writes only its own slots.
#pragma once
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace boxdem {

struct IndexRange {
  std::size_t begin = 0;
  std::size_t end = 0;
};

// Part `part` of `parts` of [0, n). `prefix` holds the running cost sums: prefix[0] = 0 and
// prefix[i + 1] - prefix[i] the cost of item i >= 0. The parts are contiguous, in order, cover
// [0, n) exactly, and each ends at the first item whose running cost reaches its share. A
// prefix of the wrong size (costs not yet known, or items added since) gives equal counts.
inline IndexRange balanced_part(const std::vector<double>& prefix, std::size_t n, std::size_t part,
                                std::size_t parts) {
  if (parts == 0 || part >= parts) return {n, n};
  const auto cut = [&](std::size_t k) -> std::size_t {
    if (k == 0) return 0;
    if (k >= parts) return n;
    if (prefix.size() != n + 1 || !(prefix.back() > 0.0)) return n * k / parts;
    const double target = prefix.back() * static_cast<double>(k) / static_cast<double>(parts);
    const auto it = std::lower_bound(prefix.begin(), prefix.end(), target);
    return static_cast<std::size_t>(it - prefix.begin());
  };
  return {cut(part), cut(part + 1)};
}

// Running sums of per-item costs, in the form balanced_part reads.
template <class Cost>
void cost_prefix(std::vector<double>& prefix, std::size_t n, const Cost& cost) {
  prefix.resize(n + 1);
  prefix[0] = 0.0;
  for (std::size_t i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + static_cast<double>(cost(i));
}

// A split of blocks over the threads that learns from the blocks' measured times. A cost model
// never fits every loop and every scene: in the paper-scale soft-pad box test, costs tuned on
// the sphere benchmark gave one thread twice the other's gather and pebble placement, and the
// run went 0.9x as fast as with first-come chunks. Each block's weight is its modelled cost
// (which follows the contacts from step to step) times the seconds per unit of cost that its
// own passes took, smoothed over a few steps; a block on a thread slowed by another tenant
// weighs more, so that thread sheds work. Timing each block, not each thread's part, is what
// lets the cuts find the work inside a part: a per-part correction settles where it explains
// the times it sees (7.8 % out of balance, simulated, in AdaptiveSplit.LearnsWhatTheModelMisses's
// case). Only which thread computes a block
// depends on this, never a result.
class AdaptiveSplit {
 public:
  // Before a pass, outside the parallel region: the blocks' modelled costs for it.
  template <class Cost>
  void begin(std::size_t nblocks, const Cost& cost) {
    if (rate_.size() != nblocks) {
      rate_.assign(nblocks, 0.0);
      seen_.assign(nblocks, 0);
    }
    model_.resize(nblocks);
    seconds_.assign(nblocks, -1.0);
    double mean_rate = 0.0, n = 0.0;
    for (std::size_t b = 0; b < nblocks; ++b) {
      if (seen_[b]) mean_rate += rate_[b], n += 1.0;
    }
    mean_rate = n > 0.0 ? mean_rate / n : 1.0;  // a block never timed counts at the mean rate
    cost_prefix(prefix_, nblocks, [&](std::size_t b) {
      model_[b] = std::max(0.0, static_cast<double>(cost(b)));
      return model_[b] * (seen_[b] ? rate_[b] : mean_rate);
    });
  }
  // Inside the region: thread t's blocks in a team of nt, and the seconds each block took.
  IndexRange part(std::size_t t, std::size_t nt) const {
    return balanced_part(prefix_, rate_.size(), t, nt);
  }
  void record(std::size_t block, double seconds) {
    if (block < seconds_.size()) seconds_[block] = seconds;
  }
  // After the region, on one thread.
  void learn() {
    constexpr double kKeep = 0.75;  // smoothing of the timer's noise over about four steps
    for (std::size_t b = 0; b < rate_.size(); ++b) {
      if (!(seconds_[b] >= 0.0) || !(model_[b] > 0.0)) continue;
      const double r = seconds_[b] / model_[b];
      rate_[b] = seen_[b] ? kKeep * rate_[b] + (1.0 - kKeep) * r : r;
      seen_[b] = 1;
    }
  }
  // Seconds per unit of modelled cost, per block, as learnt so far (0 where never timed).
  const std::vector<double>& rates() const { return rate_; }

 private:
  std::vector<double> rate_, model_, prefix_, seconds_;
  std::vector<std::uint8_t> seen_;
};

}  // namespace boxdem
