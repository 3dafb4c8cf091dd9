// Removes the files of attempts that will never be read: a worker killed between writing and
// publishing (kill -9, a lost node) leaves its partial result (`<attempt>.h5`), the XDMF view
// and the temporaries of atomic writes (`<attempt>.xdmf.tmp-*`) behind, and an attempt whose
// lease was fenced or which stopped leaves its unpublished output; nothing else removes them.
#pragma once
#include <cstddef>

#include "service/data_dir.hpp"
#include "service/store/store.hpp"

namespace boxdem::service {

// Removes, under DATA/results/<job>/ and DATA/samples/<sample>/, the files named after an
// attempt that ended more than `grace_s` ago and whose files nobody reads
// (Store::attempts_with_dead_files: not published, no lease, its batch job known gone since
// as long). Checkpoints are never touched: the next attempt resumes from them, and a job's
// are removed when it succeeds. Returns how many files were removed.
size_t sweep_dead_attempt_files(Store& store, const DataDir& data, double grace_s);

}  // namespace boxdem::service
