// FNV-1a, 64-bit: a cheap checksum where only equality matters (a bed's creation, an ETag, a
// benchmark's trajectory). Bytes in memory order, so a value depends on the host's endianness.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

namespace boxdem {

class Fnv1a {
 public:
  void add_bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
      h_ ^= p[i];
      h_ *= 1099511628211ull;
    }
  }
  template <class T>
  void add(const std::vector<T>& v) {
    add_bytes(v.data(), v.size() * sizeof(T));
  }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 1469598103934665603ull;
};

}  // namespace boxdem
