// What the batched kernels' tests share: the builds this CPU can run, for the tests to run each
// one, and a pair's motion into a batch's lanes.
#pragma once
#include <vector>

#include "solver/laws/batch_isa.hpp"
#include "solver/laws/lane_io.hpp"

namespace boxdem::laws {

inline std::vector<BatchIsa> runnable_batch_isas() {
  std::vector<BatchIsa> out;
  for (BatchIsa isa : {BatchIsa::kBaseline, BatchIsa::kAvx2, BatchIsa::kAvx512})
    if (batch_isa_supported(isa)) out.push_back(isa);
  return out;
}

// Pebble centres, each side's body centre of mass, velocity and spin: the fields both batches
// (PadBondBatch, HertzPairBatch) and both tests' pairs name alike.
template <class Batch, class Pair>
void put_motion(Batch& b, int l, const Pair& p) {
  put_lane(b.xa, l, p.xa);
  put_lane(b.xb, l, p.xb);
  put_lane(b.com_a, l, p.com_a);
  put_lane(b.com_b, l, p.com_b);
  put_lane(b.va, l, p.va);
  put_lane(b.vb, l, p.vb);
  put_lane(b.wa, l, p.wa);
  put_lane(b.wb, l, p.wb);
}

}  // namespace boxdem::laws
