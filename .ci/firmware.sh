#!/bin/sh
# Firmware build of the C library (issue 4, item 5). Builds tapsim-capi without its default `std`
# feature and with panic = "abort" — a no_std libtapsim.a with no tapsim_mc_create/destroy, whose
# panics abort through the crate's own panic handler (capi/src/abort.rs) — into its own target
# directory, so the root profiles keep panic = "unwind" for the std build's catch_unwind. Then:
#   - lints that configuration (clippy, warnings as errors);
#   - checks with nm that the archive defines the C API, no create/destroy, and references no
#     malloc, free or Rust allocator symbol (so neither std nor alloc leaked in);
#   - links examples_c/static_storage.c (a host that never calls create/destroy) against it,
#     checks the program imports no Rust allocator symbol, and runs it: its wrapped heap
#     functions must count zero calls from init to the last tapsim call.
#
# Usage: .ci/firmware.sh   (honours CARGO_TARGET_DIR and CC; builds into $CARGO_TARGET_DIR/firmware)
# A cross build for a bare-metal target is the same cargo command with --target (e.g.
# thumbv7em-none-eabihf; Cargo then skips the cdylib).
set -eu

root=$(cd "$(dirname "$0")/.." && pwd)
target=${CARGO_TARGET_DIR:-$root/target}/firmware
cc=${CC:-cc}
forbidden='malloc|calloc|realloc|free|posix_memalign|aligned_alloc|__rust_alloc|__rust_dealloc|__rust_realloc|__rust_alloc_zeroed|__rust_alloc_error_handler|__rust_no_alloc_shim_is_unstable.*'

CARGO_PROFILE_RELEASE_PANIC=abort CARGO_PROFILE_DEV_PANIC=abort \
    cargo clippy --locked --quiet --manifest-path "$root/Cargo.toml" --target-dir "$target" \
    -p tapsim-capi --no-default-features -- -D warnings
CARGO_PROFILE_RELEASE_PANIC=abort \
    cargo build --locked --quiet --manifest-path "$root/Cargo.toml" --target-dir "$target" \
    --release -p tapsim-capi --no-default-features
lib=$target/release/libtapsim.a

# The archive's members carry embedded LLVM bitcode, which a binutils LTO plugin may fail to read
# ("no symbols"): name the object format so that nm reads every member's ELF symbol table.
format=$(objdump -f "$lib" 2>/dev/null | awk '/file format/ { print $NF; exit }')
symbols=$(nm -A --target="$format" "$lib" 2>&1)
if printf '%s\n' "$symbols" | grep -q 'no symbols'; then
    echo "firmware: nm cannot read every member of $lib" >&2
    exit 1
fi
for f in tapsim_mc_init tapsim_mc_pour tapsim_mc_state_hash tapsim_mc_snapshot_write \
    tapsim_mc_snapshot_read tapsim_mc_snapshot_max_size tapsim_version_number; do
    if ! printf '%s\n' "$symbols" | grep -q " T $f\$"; then
        echo "firmware: $lib does not define $f" >&2
        exit 1
    fi
done
if printf '%s\n' "$symbols" | grep -E -q ' T tapsim_mc_(create|destroy)$'; then
    echo "firmware: $lib defines tapsim_mc_create/destroy (std leaked in)" >&2
    exit 1
fi
leaks=$(printf '%s\n' "$symbols" | grep -E " [A-Za-z] ($forbidden)\$" || true)
if [ -n "$leaks" ]; then
    echo "firmware: $lib references allocator symbols:" >&2
    printf '%s\n' "$leaks" >&2
    exit 1
fi

# Link the firmware-style host. --gc-sections drops the unwinding personality reference of the
# host's precompiled core, which a panic = "abort" build never reaches. The program's own
# malloc/free are its counting wrappers (and the probe that proves them live).
exe=$target/static_storage
"$cc" -std=c99 -Wall -Wextra -Wpedantic -Werror -O2 -I"$root/include" -Wl,--gc-sections \
    -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free,--wrap=posix_memalign,--wrap=aligned_alloc \
    -o "$exe" "$root/examples_c/static_storage.c" "$lib" -lm
leaks=$(nm -u "$exe" | grep -E " (__rust_[a-z_]*alloc[a-z_]*)(@|\$)" || true)
if [ -n "$leaks" ]; then
    echo "firmware: the linked program imports Rust allocator symbols:" >&2
    printf '%s\n' "$leaks" >&2
    exit 1
fi
out=$("$exe")
printf '%s\n' "$out"
printf '%s\n' "$out" | grep -q '^heap allocations 0 frees 0$'
printf '%s\n' "$out" | grep -q 'restored_hash_equal 1$'
echo "firmware: ok (no_std libtapsim.a: no std, no create/destroy, no allocator symbols; static_storage runs)"
