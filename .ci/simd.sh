#!/usr/bin/env bash
# Issue 18: the DMD law's packed roots and divisions (kernel/src/dmd/simd.rs) have a lane-by-lane
# fallback for targets without SSE2/AVX2. Only x86-64's std is installed here, so the fallback is
# forced with --cfg tapsim_scalar and must give the same bits: the DMD digests, the batched-vs-
# scalar law and the packed-vs-scalar unit test. (The baseline build runs them in the test step,
# the AVX2 build in the target-cpu=native step.) A non-x86 target is also checked where its std
# is installed.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export CARGO_TARGET_DIR=target/scalar RUSTFLAGS="--cfg tapsim_scalar"
cargo test --release -p tapsim-kernel --lib dmd:: 2>&1 | grep -E '^test result'
cargo test --release --test dmd_bitexact --test dmd_contact 2>&1 | grep -E '^test result'
unset RUSTFLAGS
if rustup target list --installed 2>/dev/null | grep -q '^aarch64-unknown-linux-gnu$'; then
    CARGO_TARGET_DIR=target/aarch64 cargo check -p tapsim-kernel --target aarch64-unknown-linux-gnu
else
    echo "aarch64-unknown-linux-gnu not installed: the fallback was checked on x86 only"
fi
