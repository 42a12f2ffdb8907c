#!/usr/bin/env bash
# The Rust examples of examples/ (see the kernel crate docs): each must run and exit 0.
# Small beds, seconds each; run from anywhere: bash .ci/examples.sh
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
cargo run -q --example pour_and_tap -- 300 3 0.25
cargo run -q --example no_heap
cargo run -q --example dmd_floor_path
