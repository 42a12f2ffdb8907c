//! The exported `tapsim_mc_*` functions: a hard-sphere Monte Carlo simulation for C hosts.
//!
//! Each body is one `ffi_boundary!` over the kernel's [`Mc`]: check every pointer (module `ptr`),
//! convert the integers that stand for enums (module [`crate::types`]), call the kernel, and write
//! the outputs only once the call has succeeded.

use core::ffi::{c_char, c_void};

use tapsim_kernel::mc::{Mc, McConfig};

use crate::engine::{self, kernel};
use crate::ptr;
use crate::status::*;
use crate::types::{
    self, tapsim_mc_config, tapsim_mc_info, tapsim_mc_measures, tapsim_mc_progress,
};

/// A Monte Carlo simulation (opaque). Made by `tapsim_mc_init` in caller memory or by
/// `tapsim_mc_create` on the heap. No global state: any number may exist side by side, but one
/// simulation must be used by one thread at a time.
pub struct tapsim_mc {
    _private: [u8; 0],
}

/// The default configuration: the paper's bed (3456 spheres of diameter d = 1 in a 12 × 12 box,
/// β* = ∞, gravity on, seed 1, stream 0; every field's default is in its comment), with
/// `struct_size` and `magic` set. Start every configuration here.
#[no_mangle]
pub extern "C" fn tapsim_mc_config_default() -> tapsim_mc_config {
    ffi_boundary!(fallback = types::ZEROED_CONFIG, {
        tapsim_mc_config::from_kernel(&McConfig::default())
    })
}

/// Writes to `*size` the number of bytes `tapsim_mc_init` needs for `config`: the handle, the
/// arrays and any alignment padding. A pure function of the configuration: a firmware host can
/// compute it once and size a static buffer. The buffer must also be aligned to
/// `TAPSIM_STORAGE_ALIGN` bytes.
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_CONFIG_VERSION`,
/// `TAPSIM_ERR_UNKNOWN_ENUM`, `TAPSIM_ERR_INVALID_CONFIG`, `TAPSIM_ERR_BOX_TOO_SMALL`,
/// `TAPSIM_ERR_CAPACITY` (the size does not fit a `size_t`).
///
/// # Safety
/// `config` is NULL or points at a readable `tapsim_mc_config`; `size` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_storage_size(
    config: *const tapsim_mc_config,
    size: *mut usize,
) -> tapsim_status {
    ffi_boundary!({
        // SAFETY: the function's contract.
        unsafe { engine::storage_size::<Mc<'static>>(config, size) }
    })
}

/// Writes to `*field` which field makes `config` invalid (`TAPSIM_ERR_INVALID_CONFIG` from
/// `tapsim_mc_storage_size`, `tapsim_mc_init` or `tapsim_mc_create`), as a `TAPSIM_FIELD_*` value,
/// or `TAPSIM_FIELD_NONE` when no field is out of range. Use it to explain a refusal;
/// `tapsim_mc_config_field_str` gives the field's name.
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_CONFIG_VERSION`,
/// `TAPSIM_ERR_UNKNOWN_ENUM` (the struct cannot be read as a configuration at all).
///
/// # Safety
/// `config` as in `tapsim_mc_storage_size`; `field` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_config_field(
    config: *const tapsim_mc_config,
    field: *mut u32,
) -> tapsim_status {
    ffi_boundary!({
        // SAFETY: the function's contract.
        unsafe { engine::config_field::<Mc<'static>>(config, field) }
    })
}

/// The name of a `TAPSIM_FIELD_*` value as in `tapsim_mc_config` ("box_x", …; "none" for
/// `TAPSIM_FIELD_NONE`, "unknown field" for any other value): a static NUL-terminated string,
/// never NULL; do not free it.
#[no_mangle]
pub extern "C" fn tapsim_mc_config_field_str(field: u32) -> *const c_char {
    ffi_boundary!(fallback = c"panic".as_ptr(), {
        types::field_name(field).as_ptr()
    })
}

/// Makes a simulation of `config` inside `buffer` (`len` bytes, aligned to `TAPSIM_STORAGE_ALIGN`,
/// at least `tapsim_mc_storage_size` bytes) and writes its handle to `*sim`. Allocates nothing:
/// the simulation lives entirely in the buffer, which the caller owns. Keep the buffer alive and
/// untouched while the simulation is used; to end it, just stop using it (no destroy). The buffer's
/// old contents do not matter (it is zeroed); re-initialising a buffer starts a new simulation.
/// No particles are placed yet: pour (`tapsim_mc_pour`) or import (`tapsim_mc_set_positions`).
///
/// # Errors
/// As `tapsim_mc_storage_size`, and `TAPSIM_ERR_MISALIGNED` (buffer), `TAPSIM_ERR_STORAGE_TOO_SMALL`
/// (`len`), `TAPSIM_ERR_ALIASED` (`sim` inside the buffer).
///
/// # Safety
/// `buffer` is NULL or valid for reads and writes of `len` bytes, and stays valid and otherwise
/// unused while the simulation is used; `config` as in `tapsim_mc_storage_size`; `sim` is NULL or
/// writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_init(
    buffer: *mut c_void,
    len: usize,
    config: *const tapsim_mc_config,
    sim: *mut *mut tapsim_mc,
) -> tapsim_status {
    ffi_boundary!({
        // SAFETY: the function's contract.
        unsafe { engine::init::<Mc<'static>>(buffer, len, config, sim) }
    })
}

/// Like `tapsim_mc_init`, but allocates the buffer itself (once, with the system allocator) and
/// writes the handle to `*sim`. Free it with `tapsim_mc_destroy`. Nothing else in tapsim
/// allocates. (Present in builds with the `std` feature, the default; a no_std build has only
/// `tapsim_mc_init`.)
///
/// # Errors
/// As `tapsim_mc_storage_size`, and `TAPSIM_ERR_OUT_OF_MEMORY`.
///
/// # Safety
/// `config` as in `tapsim_mc_storage_size`; `sim` is NULL or writable.
#[cfg(feature = "std")]
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_create(
    config: *const tapsim_mc_config,
    sim: *mut *mut tapsim_mc,
) -> tapsim_status {
    ffi_boundary!({
        // SAFETY: the function's contract.
        unsafe { engine::create::<Mc<'static>>(config, sim) }
    })
}

/// Frees a simulation made by `tapsim_mc_create` (poisoned or not); `sim` is invalid afterwards
/// (`std` builds only, as `tapsim_mc_create`).
/// `sim` may be NULL: then nothing happens and `TAPSIM_OK` is returned, as with `free(NULL)`.
///
/// # Errors
/// `TAPSIM_ERR_BAD_HANDLE` (not a live simulation), `TAPSIM_ERR_NOT_OWNED` (made by
/// `tapsim_mc_init`: the caller owns that memory), `TAPSIM_ERR_MISALIGNED`.
///
/// # Safety
/// `sim` is NULL or a handle from `tapsim_mc_create` / `tapsim_mc_init` not yet destroyed, used
/// by no other thread.
#[cfg(feature = "std")]
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_destroy(sim: *mut tapsim_mc) -> tapsim_status {
    ffi_boundary!({
        // SAFETY: the function's contract.
        unsafe { engine::destroy::<Mc<'static>>(sim) }
    })
}

/// Starts a pour: N centers placed uniformly at random without overlap, then a settle from
/// δ = `delta_pour`. Any previous bed is discarded and the tap count reset. Run it with
/// `tapsim_mc_advance`; `progress` (may be NULL) receives the progress so far.
///
/// # Errors
/// `TAPSIM_ERR_BUSY` while another operation runs; handle errors (`TAPSIM_ERR_NULL`,
/// `TAPSIM_ERR_BAD_HANDLE`, `TAPSIM_ERR_POISONED`, `TAPSIM_ERR_MISALIGNED`);
/// `TAPSIM_ERR_ALIASED` if `progress` lies inside the simulation's storage.
///
/// # Safety
/// `sim` is NULL or a live handle used by no other thread; `progress` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_begin_pour(
    sim: *mut tapsim_mc,
    progress: *mut tapsim_mc_progress,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::reporting(h, progress, |sim| sim.begin_pour()) }
    })
}

/// Starts a tap of kind `kind` (`TAPSIM_TAP_LIFT`: amount = γ > 0 in d; `TAPSIM_TAP_DILATE`:
/// amount = λ > 1), then a settle from δ = `delta_tap`. Run it with `tapsim_mc_advance`;
/// `progress` (may be NULL) receives the progress so far.
///
/// # Errors
/// `TAPSIM_ERR_UNKNOWN_ENUM` (kind), `TAPSIM_ERR_INVALID_ARGUMENT` (γ ≤ 0, λ ≤ 1, NaN or infinite),
/// `TAPSIM_ERR_BUSY`, `TAPSIM_ERR_EMPTY` (nothing poured or imported yet),
/// `TAPSIM_ERR_OUTSIDE_BOX` (the tapped bed would pass the ceiling, or the height limit of 2²⁰ d),
/// `TAPSIM_ERR_GRID_TOO_LOW` (raise `grid_height`); handle errors as `tapsim_mc_begin_pour`.
///
/// # Safety
/// As `tapsim_mc_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_begin_tap(
    sim: *mut tapsim_mc,
    kind: u32,
    amount: f64,
    progress: *mut tapsim_mc_progress,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        let tap = types::tap(kind, amount)?;
        // SAFETY: the function's contract.
        unsafe { engine::reporting(h, progress, |sim| sim.begin_tap(tap)) }
    })
}

/// Starts a settle of the bed as it is, from δ = `delta_pour`: what an imported loose bed needs
/// before its first tap (a tap's smaller δ would freeze it mid-air). Run it with
/// `tapsim_mc_advance`; `progress` (may be NULL) receives the progress so far.
///
/// # Errors
/// `TAPSIM_ERR_BUSY`, `TAPSIM_ERR_EMPTY` (nothing poured or imported yet); handle errors as
/// `tapsim_mc_begin_pour`.
///
/// # Safety
/// As `tapsim_mc_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_begin_settle(
    sim: *mut tapsim_mc,
    progress: *mut tapsim_mc_progress,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::reporting(h, progress, |sim| sim.begin_settle()) }
    })
}

/// Runs the pour or tap in progress for at most `budget` work units (trial moves, or placement
/// attempts while a pour places its particles) and writes the progress to `*progress` (may be
/// NULL). Call it from a host's main loop until `progress.done` is 1: any slicing of a run gives
/// bit-identical results to the blocking `tapsim_mc_pour` / `tapsim_mc_tap`. About 70 ns per unit.
///
/// # Errors
/// `TAPSIM_ERR_INVALID_ARGUMENT` (budget 0), `TAPSIM_ERR_IDLE` (nothing in progress),
/// `TAPSIM_ERR_CAPACITY` (a cell of the open top layer would overflow: the simulation stays just
/// before that trial, the operation still open); handle errors as `tapsim_mc_begin_pour`.
///
/// # Safety
/// As `tapsim_mc_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_advance(
    sim: *mut tapsim_mc,
    budget: u64,
    progress: *mut tapsim_mc_progress,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::advance(h, budget, progress) }
    })
}

/// Stops the pour or tap in progress; the bed stays as it is (outcome `TAPSIM_OUTCOME_CANCELLED`).
/// Does nothing when idle.
///
/// # Errors
/// Handle errors as `tapsim_mc_begin_pour`.
///
/// # Safety
/// `sim` is NULL or a live handle used by no other thread.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_cancel(sim: *mut tapsim_mc) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| { engine::cancel(h) })
}

/// Pours and settles, blocking until done (the paper's bed: about 1.5 s). `progress` (may be NULL)
/// receives the final progress: check its `outcome`.
///
/// # Errors
/// As `tapsim_mc_begin_pour` and `tapsim_mc_advance`.
///
/// # Safety
/// As `tapsim_mc_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_pour(
    sim: *mut tapsim_mc,
    progress: *mut tapsim_mc_progress,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::reporting(h, progress, |sim| sim.pour()) }
    })
}

/// Taps and settles, blocking until done (a γ = 0.25 tap of the paper's bed: about 1 s). Arguments
/// as `tapsim_mc_begin_tap`; `progress` (may be NULL) receives the final progress.
///
/// # Errors
/// As `tapsim_mc_begin_tap` and `tapsim_mc_advance`.
///
/// # Safety
/// As `tapsim_mc_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_tap(
    sim: *mut tapsim_mc,
    kind: u32,
    amount: f64,
    progress: *mut tapsim_mc_progress,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        let tap = types::tap(kind, amount)?;
        // SAFETY: the function's contract.
        unsafe { engine::reporting(h, progress, |sim| sim.tap(tap)) }
    })
}

/// Settles the bed as it is, blocking until done; `progress` (may be NULL) receives the final
/// progress.
///
/// # Errors
/// As `tapsim_mc_begin_settle` and `tapsim_mc_advance`.
///
/// # Safety
/// As `tapsim_mc_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_settle(
    sim: *mut tapsim_mc,
    progress: *mut tapsim_mc_progress,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::reporting(h, progress, |sim| sim.settle()) }
    })
}

/// Measures the bed (O(N)) into `*measures` (required).
///
/// # Errors
/// `TAPSIM_ERR_EMPTY` before a pour or import has placed every particle; `TAPSIM_ERR_NULL`,
/// `TAPSIM_ERR_ALIASED`; handle errors as `tapsim_mc_begin_pour`.
///
/// # Safety
/// `sim` as in `tapsim_mc_begin_pour`; `measures` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_measure(
    sim: *mut tapsim_mc,
    measures: *mut tapsim_mc_measures,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::measure(h, measures) }
    })
}

/// Writes to `*len` the number of bins the density profile at bin width `bin` (in d) needs.
///
/// # Errors
/// `TAPSIM_ERR_INVALID_ARGUMENT` (`bin` not positive and finite, or more than 2^32 bins),
/// `TAPSIM_ERR_EMPTY`; `TAPSIM_ERR_NULL`, `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// `sim` as in `tapsim_mc_begin_pour`; `len` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_profile_len(
    sim: *mut tapsim_mc,
    bin: f64,
    len: *mut usize,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::profile_len(h, bin, len) }
    })
}

/// Density profile n̄(y/d): the fraction of all centers in each bin `[k bin, (k + 1) bin)` (bin
/// width in d), written to `out[0 .. *written]`; the values sum to 1. `out` holds `len` doubles;
/// `tapsim_mc_profile_len` says how many are needed. Nothing is written on error.
///
/// # Errors
/// `TAPSIM_ERR_BUFFER_TOO_SMALL` (`len` too small), `TAPSIM_ERR_INVALID_ARGUMENT` (`bin`),
/// `TAPSIM_ERR_EMPTY`; `TAPSIM_ERR_NULL` (`out` or `written`), `TAPSIM_ERR_MISALIGNED`,
/// `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// `sim` as in `tapsim_mc_begin_pour`; `out` is NULL or writable for `len` doubles; `written` is
/// NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_profile(
    sim: *mut tapsim_mc,
    bin: f64,
    out: *mut f64,
    len: usize,
    written: *mut usize,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::profile(h, bin, out, len, written) }
    })
}

/// Copies the centers of the placed particles (N once poured or imported; fewer during a pour's
/// placement, 0 before) to `out` as x0, y0, z0, x1, … in d, and writes the number of doubles
/// written (3 × placed) to `*written`. `out` holds `len` doubles: 3 N always suffice
/// (`tapsim_mc_info`).
///
/// # Errors
/// `TAPSIM_ERR_BUFFER_TOO_SMALL`; `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED`;
/// handle errors.
///
/// # Safety
/// As `tapsim_mc_profile`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_positions(
    sim: *mut tapsim_mc,
    out: *mut f64,
    len: usize,
    written: *mut usize,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |handle| {
        // SAFETY: the function's contract.
        let written = unsafe { ptr::output(written, &handle.region) }?;
        // SAFETY: the function's contract.
        let out = unsafe { ptr::output_slice(out, len, &handle.region) }?;
        let positions = handle.sim.positions().as_flattened();
        let out = out
            .get_mut(..positions.len())
            .ok_or(TAPSIM_ERR_BUFFER_TOO_SMALL)?;
        out.copy_from_slice(positions);
        written.write(positions.len());
        Ok(())
    })
}

/// Replaces the bed with `len / 3` centers read from `positions` (x0, y0, z0, x1, … in d; `len`
/// counts doubles and must be exactly 3 N). Each center needs 0 ≤ x < box_x, 0 ≤ z < box_z,
/// 0.5 ≤ y ≤ ceiling − 0.5 and y ≤ 1048576 (2²⁰ d, the height limit of every center: an open
/// top's implicit ceiling), and no two spheres may overlap. Nothing changes on error.
///
/// # Errors
/// `TAPSIM_ERR_WRONG_LENGTH`, `TAPSIM_ERR_NOT_FINITE`, `TAPSIM_ERR_OUTSIDE_BOX`,
/// `TAPSIM_ERR_OVERLAP`, `TAPSIM_ERR_CAPACITY`, `TAPSIM_ERR_BUSY`; `TAPSIM_ERR_NULL`,
/// `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// `sim` as in `tapsim_mc_begin_pour`; `positions` is NULL or readable for `len` doubles.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_set_positions(
    sim: *mut tapsim_mc,
    positions: *const f64,
    len: usize,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |handle| {
        // SAFETY: the function's contract.
        let flat = unsafe { ptr::input_slice(positions, len, &handle.region) }?;
        let (centers, rest) = flat.as_chunks::<3>();
        if !rest.is_empty() {
            return Err(TAPSIM_ERR_WRONG_LENGTH);
        }
        kernel(handle.sim.set_positions(centers))
    })
}

/// Writes the simulation's figures and state (particle count, box, grid height, intervals, δ,
/// busy) to `*info` (required).
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// `sim` as in `tapsim_mc_begin_pour`; `info` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_get_info(
    sim: *mut tapsim_mc,
    info: *mut tapsim_mc_info,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |handle| {
        // SAFETY: the function's contract.
        let out = unsafe { ptr::output(info, &handle.region) }?;
        let mc = &handle.sim;
        out.write(tapsim_mc_info {
            box_x: mc.world().lx,
            box_z: mc.world().lz,
            grid_height: mc.grid_height(),
            delta: mc.delta(),
            adapt_every: mc.adapt_every(),
            sample_every: mc.sample_every(),
            particles: mc.config().particles,
            placed: mc.positions().len() as u32,
            busy: u32::from(mc.busy()),
        });
        Ok(())
    })
}

/// Writes the simulation's configuration (as given at creation, `struct_size` and `magic` set) to
/// `*config` (required).
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// `sim` as in `tapsim_mc_begin_pour`; `config` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_get_config(
    sim: *mut tapsim_mc,
    config: *mut tapsim_mc_config,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::get_config(h, config) }
    })
}

/// Writes to `*hash` the state hash: FNV-1a 64 over the bits of everything that decides the
/// simulation's future (the configuration's digest, the placed centers, δ, the operation in
/// progress and its settle record, the counters and the random stream), in the fixed order the
/// kernel documents (`Mc::state_hash`). Equal hashes mean equal futures: the same configuration and
/// calls give the same hash in every build, through C or Rust, and a restored snapshot has the hash
/// of the state it was written from. Cheap (O(N)); works at any time, also during a pour or tap.
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED` (`hash`); handle errors as
/// `tapsim_mc_begin_pour`.
///
/// # Safety
/// `sim` as in `tapsim_mc_begin_pour`; `hash` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_state_hash(
    sim: *mut tapsim_mc,
    hash: *mut u64,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::state_hash(h, hash) }
    })
}

/// Writes to `*size` the bytes a snapshot of the current state takes (`204 + 24 × placed`): the
/// `len` `tapsim_mc_snapshot_write` needs now. At most `tapsim_mc_snapshot_max_size`.
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED` (`size`); handle errors.
///
/// # Safety
/// `sim` as in `tapsim_mc_begin_pour`; `size` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_snapshot_size(
    sim: *mut tapsim_mc,
    size: *mut usize,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::snapshot_size(h, size) }
    })
}

/// Writes to `*size` the largest snapshot a simulation of `config` can write (all N spheres
/// placed: `204 + 24 N` bytes). A pure function of the configuration: a firmware host sizes a
/// static snapshot buffer with it once.
///
/// # Errors
/// As `tapsim_mc_storage_size`.
///
/// # Safety
/// `config` as in `tapsim_mc_storage_size`; `size` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_snapshot_max_size(
    config: *const tapsim_mc_config,
    size: *mut usize,
) -> tapsim_status {
    ffi_boundary!({
        // SAFETY: the function's contract.
        unsafe { engine::snapshot_max_size::<Mc<'static>>(config, size) }
    })
}

/// Writes a snapshot of the whole state into `out[0 .. *written]` (`out` holds `len` bytes;
/// `tapsim_mc_snapshot_size` says how many are needed now, `tapsim_mc_snapshot_max_size` how many
/// ever). Works at any time, also in the middle of a pour or a settle: reading the snapshot back
/// (here, in another simulation or in another process) continues exactly as this one would, bit
/// for bit. The format is versioned, little-endian and checksummed (FNV-1a 64); it is portable
/// between builds and machines. Nothing is written on error.
///
/// # Errors
/// `TAPSIM_ERR_BUFFER_TOO_SMALL` (`len`), `TAPSIM_ERR_INVALID_ARGUMENT` (`len` too large to
/// address); `TAPSIM_ERR_NULL` (`out` or `written`), `TAPSIM_ERR_MISALIGNED` (`written`),
/// `TAPSIM_ERR_ALIASED` (either inside the simulation's storage); handle errors.
///
/// # Safety
/// `sim` as in `tapsim_mc_begin_pour`; `out` is NULL or writable for `len` bytes; `written` is
/// NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_snapshot_write(
    sim: *mut tapsim_mc,
    out: *mut u8,
    len: usize,
    written: *mut usize,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::snapshot_write(h, out, len, written) }
    })
}

/// Replaces the whole state of `sim` with the snapshot in `bytes` (exactly the `len` bytes
/// `tapsim_mc_snapshot_write` wrote), written by a simulation of a compatible configuration: every
/// field of `tapsim_mc_config` equal except `seed` and `stream`, which are taken from the snapshot.
/// An operation in progress in the snapshot continues on the next `tapsim_mc_advance`; one in
/// progress in `sim` is replaced. Everything is checked before anything changes: a refused
/// snapshot leaves `sim` exactly as it was (same state hash).
///
/// # Errors
/// `TAPSIM_ERR_SNAPSHOT_TRUNCATED` (shorter than its header says), `TAPSIM_ERR_SNAPSHOT_CORRUPT`
/// (wrong magic, length or checksum, or a value out of range), `TAPSIM_ERR_SNAPSHOT_VERSION`
/// (a format this library does not read), `TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE` (another engine or
/// configuration); `TAPSIM_ERR_NULL`, `TAPSIM_ERR_INVALID_ARGUMENT` (`len` too large to address),
/// `TAPSIM_ERR_ALIASED` (`bytes` inside the simulation's storage); handle errors.
///
/// # Safety
/// `sim` as in `tapsim_mc_begin_pour`; `bytes` is NULL or readable for `len` bytes.
#[no_mangle]
pub unsafe extern "C" fn tapsim_mc_snapshot_read(
    sim: *mut tapsim_mc,
    bytes: *const u8,
    len: usize,
) -> tapsim_status {
    ffi_boundary!(sim = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::snapshot_read(h, bytes, len) }
    })
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use core::ptr::null_mut;

    fn small() -> tapsim_mc_config {
        tapsim_mc_config::from_kernel(&McConfig {
            particles: 60,
            box_x: 4.0,
            box_z: 4.0,
            ..McConfig::default()
        })
    }

    /// An exported-style body that panics, standing in for a bug in the kernel.
    unsafe fn buggy_call(sim: *mut tapsim_mc) -> tapsim_status {
        ffi_boundary!(sim = sim, |handle| {
            if handle.sim.config().particles > 0 {
                panic!("a bug");
            }
            Ok(())
        })
    }

    #[test]
    fn a_panic_is_caught_and_poisons_only_its_simulation() {
        let config = small();
        let (mut sim, mut other) = (null_mut(), null_mut());
        unsafe {
            assert_eq!(tapsim_mc_create(&config, &mut sim), TAPSIM_OK);
            assert_eq!(tapsim_mc_create(&config, &mut other), TAPSIM_OK);
            assert_eq!(tapsim_mc_pour(sim, null_mut()), TAPSIM_OK);
            assert_eq!(buggy_call(sim), TAPSIM_ERR_PANIC);
            let mut info = core::mem::MaybeUninit::<tapsim_mc_info>::uninit();
            assert_eq!(
                tapsim_mc_get_info(sim, info.as_mut_ptr()),
                TAPSIM_ERR_POISONED
            );
            assert_eq!(tapsim_mc_pour(sim, null_mut()), TAPSIM_ERR_POISONED);
            assert_eq!(buggy_call(sim), TAPSIM_ERR_POISONED);
            // The other simulation is untouched, and a poisoned one can still be freed.
            assert_eq!(tapsim_mc_pour(other, null_mut()), TAPSIM_OK);
            assert_eq!(tapsim_mc_destroy(sim), TAPSIM_OK);
            assert_eq!(tapsim_mc_destroy(other), TAPSIM_OK);
        }
    }

    #[test]
    fn a_panic_in_a_plain_body_is_caught() {
        let status = ffi_boundary!({
            if TAPSIM_OK == 0 {
                panic!("a bug");
            }
            Ok(())
        });
        assert_eq!(status, TAPSIM_ERR_PANIC);
    }

    #[test]
    fn any_buffer_aligned_for_doubles_works() {
        let config = small();
        let mut need = 0;
        assert_eq!(
            unsafe { tapsim_mc_storage_size(&config, &mut need) },
            TAPSIM_OK
        );
        let mut buffer = vec![0u64; need / 8 + 2];
        let mut results = Vec::new();
        for offset in [0usize, 1] {
            // Offsets of 0 and 8 bytes: one of them is not 16-aligned, which the handle needs.
            let start = buffer[offset..].as_mut_ptr().cast::<c_void>();
            let mut sim = null_mut();
            let mut m = core::mem::MaybeUninit::<tapsim_mc_measures>::uninit();
            unsafe {
                assert_eq!(tapsim_mc_init(start, need, &config, &mut sim), TAPSIM_OK);
                assert_eq!(tapsim_mc_pour(sim, null_mut()), TAPSIM_OK);
                assert_eq!(tapsim_mc_measure(sim, m.as_mut_ptr()), TAPSIM_OK);
                results.push(m.assume_init());
                assert_eq!(tapsim_mc_destroy(sim), TAPSIM_ERR_NOT_OWNED);
            }
        }
        assert_eq!(results[0], results[1]);
    }

    /// Pours and taps a small bed of `seed` through the C functions; returns the positions' bits.
    fn run(seed: u64) -> Vec<u64> {
        let mut config = small();
        config.seed = seed;
        let mut sim = null_mut();
        let mut out = vec![0.0; 3 * 60];
        let mut written = 0;
        unsafe {
            assert_eq!(tapsim_mc_create(&config, &mut sim), TAPSIM_OK);
            assert_eq!(tapsim_mc_pour(sim, null_mut()), TAPSIM_OK);
            assert_eq!(
                tapsim_mc_tap(sim, types::TAPSIM_TAP_LIFT, 0.25, null_mut()),
                TAPSIM_OK
            );
            assert_eq!(
                tapsim_mc_positions(sim, out.as_mut_ptr(), out.len(), &mut written),
                TAPSIM_OK
            );
            assert_eq!(tapsim_mc_destroy(sim), TAPSIM_OK);
        }
        assert_eq!(written, out.len());
        out.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn simulations_on_threads_share_nothing() {
        let alone: Vec<Vec<u64>> = (1..=4).map(run).collect();
        let threads: Vec<_> = (1..=4)
            .map(|seed| std::thread::spawn(move || run(seed)))
            .collect();
        let together: Vec<Vec<u64>> = threads.into_iter().map(|t| t.join().unwrap()).collect();
        assert_eq!(alone, together);
        assert_ne!(alone[0], alone[1]);
    }

    #[test]
    fn storage_size_is_exact() {
        let config = small();
        let mut need = 0;
        unsafe {
            assert_eq!(tapsim_mc_storage_size(&config, &mut need), TAPSIM_OK);
            let mut buffer = vec![0u64; need / 8 + 1];
            let mut sim = null_mut();
            let start = buffer.as_mut_ptr().cast::<c_void>();
            assert_eq!(
                tapsim_mc_init(start, need - 1, &config, &mut sim),
                TAPSIM_ERR_STORAGE_TOO_SMALL
            );
            assert_eq!(tapsim_mc_init(start, need, &config, &mut sim), TAPSIM_OK);
        }
    }
}
