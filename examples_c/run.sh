#!/usr/bin/env bash
# Builds libtapsim.a (release) and one C example against it, then runs the example.
#
#   bash examples_c/run.sh [--valgrind | --helgrind] NAME [ARGS...]
#
# NAME is pour_and_tap, static_storage, stepping, bad_input, replay, dmd_tap, dmd_path,
# dmd_bad_input or dmd_threads. With --valgrind the example runs under valgrind and fails on any
# memory error or leak; with --helgrind under valgrind's thread checker, failing on any data race
# or misuse of the pthreads API. The flags are the ones the tests use
# (tests/capi_examples.rs).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
valgrind=()
if [[ "${1:-}" == "--valgrind" ]]; then
    valgrind=(valgrind --quiet --error-exitcode=1 --leak-check=full
        --errors-for-leak-kinds=definite,indirect)
    shift
elif [[ "${1:-}" == "--helgrind" ]]; then
    valgrind=(valgrind --tool=helgrind --quiet --error-exitcode=1)
    shift
fi
name="${1:?usage: run.sh [--valgrind | --helgrind] NAME [ARGS...]}"
shift
src="$root/examples_c/$name.c"
[[ -f "$src" ]] || { echo "no example $src" >&2; exit 2; }

cargo build --quiet --release -p tapsim-capi --manifest-path "$root/Cargo.toml"
lib="${CARGO_TARGET_DIR:-$root/target}/release/libtapsim.a"
out="$root/examples_c/build"
mkdir -p "$out"
extra=()
if [[ "$name" == static_storage ]]; then
    extra=(-Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free,--wrap=posix_memalign,--wrap=aligned_alloc)
fi
gcc -std=c99 -Wall -Wextra -Wpedantic -Werror -O2 -g -I"$root/include" \
    "$src" "$lib" "${extra[@]}" -lpthread -ldl -lm -o "$out/$name"
exec "${valgrind[@]}" "$out/$name" "$@"
