#!/usr/bin/env bash
# The random-sequence test of the C ABI (tests/capi_fuzz.rs) under valgrind: a seeded sequence of
# every tapsim_mc_* / tapsim_dmd_* call, with the same flags as the C examples (any memory error
# or leak fails). Called by .ci/run after the tests (which built the debug test binary).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
calls="${TAPSIM_FUZZ_CALLS:-3000}"
exe="$(cargo test --test capi_fuzz --no-run 2>&1 | grep -o 'target/[^)]*deps/capi_fuzz-[0-9a-f]*' | tail -n 1)"
test -x "$exe" || { echo "capi_fuzz test binary not found" >&2; exit 1; }
TAPSIM_FUZZ_CALLS="$calls" TAPSIM_FUZZ_SEED=7 valgrind --quiet --error-exitcode=1 --leak-check=full \
    --errors-for-leak-kinds=definite,indirect --show-possibly-lost=no "$exe" --ignored --exact \
    a_long_random_sequence_of_every_call_keeps_every_rule --nocapture | grep -E 'fuzz seed|test result'
