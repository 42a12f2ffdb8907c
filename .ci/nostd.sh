#!/bin/sh
# no_std proof (issue 4, item 4). Builds nostd-check/ — a #![no_std] staticlib with its own panic
# handler and panic = "abort" that links the kernel — in both profiles; the build itself fails if
# std (duplicate `panic_impl`) or alloc (no global allocator) leaks into the kernel. Then checks
# with nm that the archive references no allocator symbol, links it into a C program, checks that
# program's imports, and runs it.
#
# Usage: .ci/nostd.sh   (honours CARGO_TARGET_DIR and CC; builds into $CARGO_TARGET_DIR/nostd-check)
set -eu

root=$(cd "$(dirname "$0")/.." && pwd)
target=${CARGO_TARGET_DIR:-$root/target}/nostd-check
cc=${CC:-cc}
forbidden='malloc|calloc|realloc|free|posix_memalign|aligned_alloc|__rust_alloc|__rust_dealloc|__rust_realloc|__rust_alloc_zeroed|__rust_alloc_error_handler'

for profile in dev release; do
    cargo build --locked --quiet --manifest-path "$root/nostd-check/Cargo.toml" \
        --target-dir "$target" --profile "$profile"
done

lib=$target/release/libtapsim_nostd_check.a
debug_lib=$target/debug/libtapsim_nostd_check.a
for a in "$lib" "$debug_lib"; do
    symbols=$(nm -A "$a" 2>/dev/null)
    if ! printf '%s\n' "$symbols" | grep -q ' T tapsim_nostd_check_run$'; then
        echo "nostd: $a does not define tapsim_nostd_check_run" >&2
        exit 1
    fi
    if ! printf '%s\n' "$symbols" | grep -q 'tapsim_kernel'; then
        echo "nostd: $a does not contain the kernel" >&2
        exit 1
    fi
    leaks=$(printf '%s\n' "$symbols" | grep -E " [A-Za-z] ($forbidden)\$" || true)
    if [ -n "$leaks" ]; then
        echo "nostd: $a references allocator symbols:" >&2
        printf '%s\n' "$leaks" >&2
        exit 1
    fi
done

# Link into a C program. --gc-sections drops the unwinding personality reference of the host's
# precompiled core, which a panic = "abort" build never reaches (bare-metal targets have none).
exe=$target/nostd-check-main
"$cc" -std=c99 -Wall -Wextra -Wpedantic -Werror -O2 -Wl,--gc-sections \
    -o "$exe" "$root/nostd-check/main.c" "$lib"
leaks=$(nm -u "$exe" | grep -E " ($forbidden)(@|\$)" || true)
if [ -n "$leaks" ]; then
    echo "nostd: the linked program imports allocator symbols:" >&2
    printf '%s\n' "$leaks" >&2
    exit 1
fi
"$exe"
echo "nostd: ok (no std, no alloc, no allocator symbols)"
