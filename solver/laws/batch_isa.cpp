#include "solver/laws/batch_isa.hpp"

namespace boxdem::laws {

namespace {

BatchIsa detect() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) return BatchIsa::kAvx512;
  if (__builtin_cpu_supports("avx2")) return BatchIsa::kAvx2;
  return BatchIsa::kBaseline;
}

}  // namespace

BatchIsa best_batch_isa() {
  static const BatchIsa best = detect();  // set once; the CPU does not change under a run
  return best;
}

bool batch_isa_supported(BatchIsa isa) {
  return static_cast<int>(isa) <= static_cast<int>(best_batch_isa());
}

const char* batch_isa_name(BatchIsa isa) {
  switch (isa) {
    case BatchIsa::kAvx512:
      return "avx512";
    case BatchIsa::kAvx2:
      return "avx2";
    case BatchIsa::kBaseline:
      return "baseline";
  }
  return "unknown";
}

}  // namespace boxdem::laws
