// The builds of the batched kernels that this CPU can run, for the tests to run each one.
#pragma once
#include <vector>

#include "solver/laws/batch_isa.hpp"

namespace boxdem::laws {

inline std::vector<BatchIsa> runnable_batch_isas() {
  std::vector<BatchIsa> out;
  for (BatchIsa isa : {BatchIsa::kBaseline, BatchIsa::kAvx2, BatchIsa::kAvx512})
    if (batch_isa_supported(isa)) out.push_back(isa);
  return out;
}

}  // namespace boxdem::laws
