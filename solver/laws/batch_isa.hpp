// The instruction sets the batched kernels (bond_batch.hpp, hertz_batch.hpp) are built for. Each
// kernel is compiled once per set from the same source and runs the widest one the CPU has; the
// tests run every one it has, since IEEE rounding makes them agree only if the source is right.
#pragma once

namespace boxdem::laws {

enum class BatchIsa { kBaseline = 0, kAvx2 = 1, kAvx512 = 2 };  // narrowest first

// The widest set this CPU (and its operating system) supports.
BatchIsa best_batch_isa();
bool batch_isa_supported(BatchIsa isa);
const char* batch_isa_name(BatchIsa isa);

}  // namespace boxdem::laws
