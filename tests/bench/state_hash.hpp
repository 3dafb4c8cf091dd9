// A checksum of a world's trajectory for the benchmarks: two builds (or thread counts) that print
// the same hash computed the same positions and velocities, bit for bit.
#pragma once
#include <cstdint>
#include <cstring>

#include "solver/model/world.hpp"

namespace boxdem::bench {

// FNV-1a over the bits of every body's position and velocity (an orientation that differs shows in
// them within a few steps).
inline std::uint64_t state_hash(const World& w) {
  std::uint64_t hash = 1469598103934665603ull;
  const auto mix = [&hash](double x) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &x, sizeof bits);
    for (int byte = 0; byte < 8; ++byte) {
      hash ^= (bits >> (8 * byte)) & 0xffu;
      hash *= 1099511628211ull;
    }
  };
  const auto& bd = w.bodies();
  for (std::size_t b = 0; b < bd.size(); ++b) {
    for (int c = 0; c < 3; ++c) mix(bd.x[b][c]);
    for (int c = 0; c < 3; ++c) mix(bd.v[b][c]);
  }
  return hash;
}

}  // namespace boxdem::bench
