// A checksum of a world's trajectory for the benchmarks: two builds (or thread counts) that print
// the same hash computed the same positions and velocities, bit for bit.
#pragma once
#include <cstdint>

#include "solver/core/fnv.hpp"
#include "solver/model/world.hpp"

namespace boxdem::bench {

// Every body's position, then velocity (an orientation that differs shows in them within a few
// steps).
inline std::uint64_t state_hash(const World& w) {
  Fnv1a h;
  const auto& bd = w.bodies();
  for (std::size_t b = 0; b < bd.size(); ++b) {
    h.add_bytes(bd.x[b].data(), 3 * sizeof(double));
    h.add_bytes(bd.v[b].data(), 3 * sizeof(double));
  }
  return h.value();
}

}  // namespace boxdem::bench
