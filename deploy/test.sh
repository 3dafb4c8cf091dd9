#!/usr/bin/env bash
# The README's test command: install what is missing, configure, build from scratch, run ctest.
# Usage: deploy/test.sh [build-dir]     (BOXDEM_SANITIZE=1 adds an ASan+UBSan build of the unit tests)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
jobs=$(nproc 2>/dev/null || echo 2)
deploy/install-deps.sh --with-browser
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j "$jobs"
(cd "$build" && ctest --output-on-failure -j "$jobs" --timeout 900)
if [[ "${BOXDEM_SANITIZE:-0}" == "1" ]]; then
  cmake -S . -B "$build-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBOXDEM_SANITIZE=ON -DBOXDEM_BENCH=OFF
  cmake --build "$build-asan" -j "$jobs" --target test_engine test_laws test_geometry test_io test_scene test_pinned
  # The unit-test labels only: the scenario, pad, prepare and breakage runs take minutes in Release
  # and would take tens of minutes under the sanitizers.
  (cd "$build-asan" && ctest --output-on-failure -j "$jobs" --timeout 900 -L '^(engine|laws|geometry|io|scene|pinned)$')
fi
