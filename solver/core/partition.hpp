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
// prefix[i + 1] - prefix[i] the cost of item i. The parts are contiguous, in order, cover
// [0, n) exactly, and each ends at the first item whose running cost reaches its share. A
// prefix of the wrong size (costs not yet known, or items added since) gives equal counts.
inline IndexRange balanced_part(const std::vector<std::uint64_t>& prefix, std::size_t n,
                                std::size_t part, std::size_t parts) {
  if (parts == 0 || part >= parts) return {n, n};
  const auto cut = [&](std::size_t k) -> std::size_t {
    if (k == 0) return 0;
    if (k >= parts) return n;
    if (prefix.size() != n + 1 || prefix.back() == 0) return n * k / parts;
    // floor(total * k / parts), without the product's overflow.
    const std::uint64_t target = prefix.back() / parts * k + prefix.back() % parts * k / parts;
    const auto it = std::lower_bound(prefix.begin(), prefix.end(), target);
    return static_cast<std::size_t>(it - prefix.begin());
  };
  return {cut(part), cut(part + 1)};
}

// Running sums of per-item costs, in the form balanced_part reads.
template <class Cost>
void cost_prefix(std::vector<std::uint64_t>& prefix, std::size_t n, const Cost& cost) {
  prefix.resize(n + 1);
  prefix[0] = 0;
  for (std::size_t i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + cost(i);
}

}  // namespace boxdem
