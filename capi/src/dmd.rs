//! The exported `tapsim_dmd_*` functions: a soft-sphere DMD simulation for C hosts, with the
//! same conventions as `tapsim_mc_*` (module [`crate::mc`]).
//!
//! Each body is one `ffi_boundary!` over the kernel's [`Dmd`]: check every pointer (module `ptr`),
//! call the kernel, and write the outputs only once the call has succeeded. Units are SI (m, kg,
//! s), except the box sides and profile bins, which are in sphere diameters d.

use core::ffi::c_void;

use tapsim_kernel::dmd::{Dmd, DmdConfig, FloorDrive, FloorTable, HalfSine};

use crate::engine::{self, kernel};
use crate::ptr;
use crate::status::*;
use crate::tasks::{tapsim_enqueue_fn, tapsim_finish_fn, Host, Tasks};
use crate::types::{self, tapsim_dmd_config, tapsim_dmd_measures, tapsim_dmd_progress};

/// A soft-sphere DMD simulation (opaque). Made by `tapsim_dmd_init` in caller memory or by
/// `tapsim_dmd_create` on the heap. No global state: any number may exist side by side, but one
/// simulation must be used by one thread at a time.
pub struct tapsim_dmd {
    _private: [u8; 0],
}

/// The default configuration: the paper's DMD preset (3456 acrylic spheres, d = 25.6 mm,
/// ρ = 1200 kg/m³, K1 = 2.8e5 N/m, e = 0.9, μ = 0.1, in a 12 d × 12 d box; the half-sine tap
/// a = 8.97 mm, τ = 1/15 s, t_r = 0.3 s; seed 1, stream 0; every field's default is in its
/// comment), with `struct_size` and `magic` set. Start every configuration here.
#[no_mangle]
pub extern "C" fn tapsim_dmd_config_default() -> tapsim_dmd_config {
    ffi_boundary!(fallback = types::ZEROED_DMD_CONFIG, {
        tapsim_dmd_config::from_kernel(&DmdConfig::default())
    })
}

/// Writes to `*size` the number of bytes `tapsim_dmd_init` needs for `config` (handle, arrays,
/// contact slots and alignment padding). A pure function of the configuration. The buffer must
/// also be aligned to `TAPSIM_STORAGE_ALIGN` bytes.
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_CONFIG_VERSION`,
/// `TAPSIM_ERR_INVALID_CONFIG`, `TAPSIM_ERR_BOX_TOO_SMALL`, `TAPSIM_ERR_CAPACITY` (the size does
/// not fit a `size_t`).
///
/// # Safety
/// `config` is NULL or points at a readable `tapsim_dmd_config`; `size` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_storage_size(
    config: *const tapsim_dmd_config,
    size: *mut usize,
) -> tapsim_status {
    ffi_boundary!({
        // SAFETY: the function's contract.
        unsafe { engine::storage_size::<Dmd<'static>>(config, size) }
    })
}

/// Writes to `*field` which field makes `config` invalid, as a `TAPSIM_FIELD_*` value
/// (`tapsim_mc_config_field_str` names it), or `TAPSIM_FIELD_NONE` when no field is out of range.
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_CONFIG_VERSION`.
///
/// # Safety
/// `config` as in `tapsim_dmd_storage_size`; `field` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_config_field(
    config: *const tapsim_dmd_config,
    field: *mut u32,
) -> tapsim_status {
    ffi_boundary!({
        // SAFETY: the function's contract.
        unsafe { engine::config_field::<Dmd<'static>>(config, field) }
    })
}

/// Makes a simulation of `config` inside `buffer` (`len` bytes, aligned to `TAPSIM_STORAGE_ALIGN`,
/// at least `tapsim_dmd_storage_size` bytes) and writes its handle to `*sim`. Allocates nothing;
/// the caller owns the buffer (no destroy: just stop using it). No particles are placed yet: pour
/// (`tapsim_dmd_pour`) or import (`tapsim_dmd_set_state`). The floor is at rest at y = 0.
///
/// # Errors
/// As `tapsim_dmd_storage_size`, and `TAPSIM_ERR_MISALIGNED` (buffer),
/// `TAPSIM_ERR_STORAGE_TOO_SMALL` (`len`), `TAPSIM_ERR_ALIASED` (`sim` inside the buffer).
///
/// # Safety
/// `buffer` is NULL or valid for reads and writes of `len` bytes, and stays valid and otherwise
/// unused while the simulation is used; `config` as in `tapsim_dmd_storage_size`; `sim` is NULL or
/// writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_init(
    buffer: *mut c_void,
    len: usize,
    config: *const tapsim_dmd_config,
    sim: *mut *mut tapsim_dmd,
) -> tapsim_status {
    ffi_boundary!({
        // SAFETY: the function's contract.
        unsafe { engine::init::<Dmd<'static>>(buffer, len, config, sim) }
    })
}

/// Like `tapsim_dmd_init`, but allocates the buffer itself (once) and writes the handle to
/// `*sim`. Free it with `tapsim_dmd_destroy` (`std` builds only).
///
/// # Errors
/// As `tapsim_dmd_storage_size`, and `TAPSIM_ERR_OUT_OF_MEMORY`.
///
/// # Safety
/// `config` as in `tapsim_dmd_storage_size`; `sim` is NULL or writable.
#[cfg(feature = "std")]
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_create(
    config: *const tapsim_dmd_config,
    sim: *mut *mut tapsim_dmd,
) -> tapsim_status {
    ffi_boundary!({
        // SAFETY: the function's contract.
        unsafe { engine::create::<Dmd<'static>>(config, sim) }
    })
}

/// Frees a simulation made by `tapsim_dmd_create` (poisoned or not); `sim` is invalid afterwards.
/// NULL is fine (nothing happens, `TAPSIM_OK`).
///
/// # Errors
/// `TAPSIM_ERR_BAD_HANDLE`, `TAPSIM_ERR_NOT_OWNED` (made by `tapsim_dmd_init`),
/// `TAPSIM_ERR_MISALIGNED`.
///
/// # Safety
/// `sim` is NULL or a handle from `tapsim_dmd_create` / `tapsim_dmd_init` not yet destroyed, used
/// by no other thread.
#[cfg(feature = "std")]
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_destroy(sim: *mut tapsim_dmd) -> tapsim_status {
    ffi_boundary!({
        // SAFETY: the function's contract.
        unsafe { engine::destroy::<Dmd<'static>>(sim) }
    })
}

/// Starts a pour: N centers placed at random without overlap, at rest, the floor at rest at 0, all
/// contact history cleared; then the bed falls and settles (friction `pour_friction`) until the
/// kinetic energy per particle is below `settle_energy`, or `max_pour_steps`. The tap count is
/// reset. Run it with `tapsim_dmd_advance`; `progress` (may be NULL) receives the progress so far.
///
/// # Errors
/// `TAPSIM_ERR_BUSY` while another operation runs; `TAPSIM_ERR_CAPACITY` (the spheres cannot be
/// placed within `pour_attempts` tries each); handle errors (`TAPSIM_ERR_NULL`,
/// `TAPSIM_ERR_BAD_HANDLE`, `TAPSIM_ERR_POISONED`, `TAPSIM_ERR_MISALIGNED`);
/// `TAPSIM_ERR_ALIASED` if `progress` lies inside the simulation's storage.
///
/// # Safety
/// `sim` is NULL or a live handle used by no other thread; `progress` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_begin_pour(
    sim: *mut tapsim_dmd,
    progress: *mut tapsim_dmd_progress,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::reporting(h, progress, |sim| sim.begin_pour()) }
    })
}

/// Starts the configured half-sine tap (`tap_amplitude`, `tap_duration`, `tap_rest`): for steps
/// k = 1 ..= round((τ + t_r)/Δt) the floor is at `a sin(π kΔt/τ)` while kΔt ≤ τ and at rest at
/// 0 after. Run it with `tapsim_dmd_advance`; `progress` (may be NULL) receives the progress.
/// `tapsim_dmd_begin_tap_with` and `tapsim_dmd_begin_tap_gamma` start a tap of other parameters.
///
/// # Errors
/// `TAPSIM_ERR_BUSY`, `TAPSIM_ERR_EMPTY` (nothing poured or imported yet),
/// `TAPSIM_ERR_INVALID_ARGUMENT` (the floor is not at rest at 0); handle errors as
/// `tapsim_dmd_begin_pour`.
///
/// # Safety
/// As `tapsim_dmd_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_begin_tap(
    sim: *mut tapsim_dmd,
    progress: *mut tapsim_dmd_progress,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::reporting(h, progress, |sim| sim.begin_tap()) }
    })
}

/// Starts a free run of `steps` steps with the floor held where it is, at rest. Run it with
/// `tapsim_dmd_advance`.
///
/// # Errors
/// `TAPSIM_ERR_INVALID_ARGUMENT` (0 steps), `TAPSIM_ERR_BUSY`, `TAPSIM_ERR_EMPTY`; handle errors
/// as `tapsim_dmd_begin_pour`.
///
/// # Safety
/// As `tapsim_dmd_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_begin_run(
    sim: *mut tapsim_dmd,
    steps: u64,
    progress: *mut tapsim_dmd_progress,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::reporting(h, progress, |sim| sim.begin_run(steps)) }
    })
}

/// Starts a half-sine tap of amplitude `amplitude` (a, in m, 0 ..= 1000), duration `duration`
/// (τ, in s, > 0 and ≤ 10⁶) and rest `rest` (t_r, in s, 0 ..= 10⁶), in place of the configured
/// one: for steps k = 1 ..= round((τ + t_r)/Δt) the floor is at `a sin(π kΔt/τ)` while kΔt ≤ τ
/// and at rest at 0 after (the last step always at 0). It counts as a tap (`taps` in the measures)
/// exactly like `tapsim_dmd_begin_tap`, which it equals bit for bit when given the configured
/// `tap_amplitude`, `tap_duration` and `tap_rest`. Run it with `tapsim_dmd_advance`; `progress`
/// (may be NULL) receives the progress.
///
/// # Errors
/// `TAPSIM_ERR_INVALID_ARGUMENT` (a NaN or infinite value, a < 0, τ ≤ 0, t_r < 0, a value above
/// its limit, a tap shorter than one step or longer than 2⁵³ steps, or the floor not at rest at
/// 0), `TAPSIM_ERR_OUT_OF_RANGE` (the floor's peak speed a π/τ above `tapsim_dmd_get_limits`'
/// `speed`, or a above its `height`), `TAPSIM_ERR_BUSY`, `TAPSIM_ERR_EMPTY`; handle errors as
/// `tapsim_dmd_begin_pour`.
///
/// # Safety
/// As `tapsim_dmd_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_begin_tap_with(
    sim: *mut tapsim_dmd,
    amplitude: f64,
    duration: f64,
    rest: f64,
    progress: *mut tapsim_dmd_progress,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        let tap = HalfSine {
            amplitude,
            duration,
            rest,
        };
        // SAFETY: the function's contract.
        unsafe { engine::reporting(h, progress, |sim| sim.begin_tap_with(tap)) }
    })
}

/// Starts a half-sine tap of peak acceleration Γ g (`gamma` = Γ ≥ 0, g the configured gravity),
/// duration `duration` (τ, in s) and rest `rest` (t_r, in s): `tapsim_dmd_begin_tap_with` with
/// amplitude a = Γ g (τ/π)², in m (Γ = 2.03 with the paper's τ = 1/15 s gives its a = 8.97 mm).
///
/// # Errors
/// `TAPSIM_ERR_INVALID_ARGUMENT` (Γ NaN, infinite or negative, gravity 0 — Γ is in units of g —
/// or the tap `tapsim_dmd_begin_tap_with` refuses), `TAPSIM_ERR_BUSY`, `TAPSIM_ERR_EMPTY`; handle
/// errors as `tapsim_dmd_begin_pour`.
///
/// # Safety
/// As `tapsim_dmd_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_begin_tap_gamma(
    sim: *mut tapsim_dmd,
    gamma: f64,
    duration: f64,
    rest: f64,
    progress: *mut tapsim_dmd_progress,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |handle| {
        let dmd = &mut handle.sim;
        let begin = || {
            let gravity = dmd.config().gravity;
            if !(gamma.is_finite() && gamma >= 0.0 && gravity > 0.0) {
                return Err(TAPSIM_ERR_INVALID_ARGUMENT);
            }
            kernel(dmd.begin_tap_with(HalfSine::from_gamma(gamma, duration, rest, gravity)))
        };
        // SAFETY: the function's contract.
        unsafe { ptr::run_reporting(progress, handle.region, begin) }
    })
}

/// Writes to `*y` (m) and `*ydot` (m/s) the floor a half-sine tap of `amplitude`, `duration` and
/// `rest` (as in `tapsim_dmd_begin_tap_with`) sets at the end of its step `step` (1 ..= its
/// round((τ + t_r)/Δt) steps), computed by tapsim itself: the same bits the built-in tap uses.
/// For a host that builds a floor path from the built-in tap (a table, or a callback that
/// changes part of it): the host's own `sin` and `cos` may differ from tapsim's in the last bit at
/// some step times, and the bed then follows another trajectory. Changes nothing.
///
/// # Errors
/// `TAPSIM_ERR_INVALID_ARGUMENT` (a tap `tapsim_dmd_begin_tap_with` refuses, or `step` outside
/// 1 ..= the tap's steps); `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED`;
/// handle errors as `tapsim_dmd_begin_pour`.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `y` and `ydot` are NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_tap_floor(
    sim: *mut tapsim_dmd,
    amplitude: f64,
    duration: f64,
    rest: f64,
    step: u64,
    y: *mut f64,
    ydot: *mut f64,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |handle| {
        // SAFETY: the function's contract.
        let y = unsafe { ptr::output(y, &handle.region) }?;
        // SAFETY: the function's contract.
        let ydot = unsafe { ptr::output(ydot, &handle.region) }?;
        let d = &handle.sim;
        let tap = HalfSine {
            amplitude,
            duration,
            rest,
        };
        // The kernel's own check of a tap (the one `begin_tap_with` makes): the simulation's
        // configuration with this tap in it.
        let config = DmdConfig { tap, ..*d.config() };
        Dmd::storage_size(&config).map_err(|_| TAPSIM_ERR_INVALID_ARGUMENT)?;
        let steps = d.tap_steps(&tap);
        if !(1..=steps).contains(&step) {
            return Err(TAPSIM_ERR_INVALID_ARGUMENT);
        }
        let (height, velocity) = tap.floor_at_step(step, d.time_step());
        y.write(height);
        ydot.write(velocity);
        Ok(())
    })
}

/// Starts a host-given floor path of `steps` steps (≥ 1): the host moves the floor, one position
/// and velocity per step, through `tapsim_dmd_advance_path_table` or
/// `tapsim_dmd_advance_path_callback` (`tapsim_dmd_advance` refuses a path). The floor starts
/// where it is; it is not a tap (the tap count is unchanged). `progress` (may be NULL) receives
/// the progress.
///
/// # Errors
/// `TAPSIM_ERR_INVALID_ARGUMENT` (0 steps), `TAPSIM_ERR_BUSY`, `TAPSIM_ERR_EMPTY`; handle errors
/// as `tapsim_dmd_begin_pour`.
///
/// # Safety
/// As `tapsim_dmd_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_begin_path(
    sim: *mut tapsim_dmd,
    steps: u64,
    progress: *mut tapsim_dmd_progress,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::reporting(h, progress, |sim| sim.begin_path(steps)) }
    })
}

/// Runs the host path in progress for at most `budget` steps, the floor read from `table`: `rows`
/// rows of two doubles, y_f (m) then ẏ_f (m/s), row k − 1 the floor at the end of step k of the
/// path (k = 1 ..= the path's steps). The table is the whole path from its first step, indexed by
/// the path's own step counter (not a window starting where the last call stopped): pass the same
/// table to every call until `progress.done` is 1. Rows a call does not reach are not read, so a
/// host may fill the table as it goes. Any slicing gives the same bits, and a table equal to the
/// rows `tapsim_dmd_tap_floor` gives reproduces the built-in tap's bed bit for bit. ẏ_f enters the
/// floor's dashpot and the measures; the position alone sets the overlaps, so a jump of the floor
/// acts at once. `progress` (may be NULL) receives the progress.
///
/// Before any step the call checks the rows it will read, those of steps done + 1 ..=
/// min(done + budget, the path's steps): too few rows is `TAPSIM_ERR_WRONG_LENGTH`, a NaN or
/// infinite value among them `TAPSIM_ERR_NOT_FINITE`, a floor outside `tapsim_dmd_get_limits`
/// (|y_f| above `height`, |ẏ_f| above `speed`) `TAPSIM_ERR_OUT_OF_RANGE`, and the simulation is
/// left unchanged.
///
/// # Errors
/// `TAPSIM_ERR_INVALID_ARGUMENT` (budget 0, `rows` too large to address, or the operation in
/// progress is not a path), `TAPSIM_ERR_IDLE` (nothing in progress), `TAPSIM_ERR_WRONG_LENGTH`,
/// `TAPSIM_ERR_NOT_FINITE`, `TAPSIM_ERR_OUT_OF_RANGE` (a row, or the state before the first
/// step, outside `tapsim_dmd_get_limits`), `TAPSIM_ERR_CAPACITY` (a step would overflow a particle's contact
/// slots: as in `tapsim_dmd_advance`, the steps before it stay taken, the path still open);
/// `TAPSIM_ERR_NULL` (`table`, even with 0 rows), `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED`;
/// handle errors as `tapsim_dmd_begin_pour`.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `table` is NULL or readable for 2 · `rows` doubles, not
/// written during the call; `progress` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_advance_path_table(
    sim: *mut tapsim_dmd,
    budget: u64,
    table: *const f64,
    rows: usize,
    progress: *mut tapsim_dmd_progress,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |handle| {
        if budget == 0 {
            return Err(TAPSIM_ERR_INVALID_ARGUMENT);
        }
        // SAFETY: the function's contract.
        let out = unsafe { ptr::optional_output(progress, &handle.region) }?;
        let doubles = rows.checked_mul(2).ok_or(TAPSIM_ERR_INVALID_ARGUMENT)?;
        // SAFETY: the function's contract.
        let table = unsafe { ptr::input_slice(table, doubles, &handle.region) }?;
        let table = table.as_chunks::<2>().0;
        let (done, steps) = match handle.sim.path_steps() {
            Some(path) => path,
            None if handle.sim.busy() => return Err(TAPSIM_ERR_INVALID_ARGUMENT),
            None => return Err(TAPSIM_ERR_IDLE),
        };
        let last = done.saturating_add(budget).min(steps);
        let (from, to) = (usize::try_from(done), usize::try_from(last));
        let read = match (from, to) {
            (Ok(from), Ok(to)) => table.get(from..to),
            _ => None,
        }
        .ok_or(TAPSIM_ERR_WRONG_LENGTH)?;
        if read.as_flattened().iter().any(|x| !x.is_finite()) {
            return Err(TAPSIM_ERR_NOT_FINITE);
        }
        let limits = handle.sim.limits();
        if !read.iter().all(|&[y, v]| limits.floor(y, v)) {
            return Err(TAPSIM_ERR_OUT_OF_RANGE);
        }
        let mut host = Host(handle.tasks);
        let p = kernel(
            handle
                .sim
                .advance_path_on(budget, &mut FloorTable(table), &mut host),
        )?;
        ptr::write_optional(out, p.into());
        Ok(())
    })
}

/// The floor of step `step` of a host path, for `tapsim_dmd_advance_path_callback`: write the
/// floor position at the end of the step to `*y` (m) and its velocity to `*ydot` (m/s), then
/// return 0; return any other value to refuse the step. `user` is the pointer the host passed,
/// untouched.
pub type tapsim_dmd_floor_callback =
    Option<unsafe extern "C" fn(user: *mut c_void, step: u64, y: *mut f64, ydot: *mut f64) -> i32>;

/// Runs the host path in progress for at most `budget` steps, asking `callback(user, k, &y,
/// &ydot)` for the floor at the end of each step k (k = 1 ..= the path's steps, in order) before
/// taking it: y_f in m, ẏ_f in m/s (as in `tapsim_dmd_advance_path_table`). Both outputs start as
/// NaN, so one the callback leaves unwritten is refused. Any slicing gives the same bits.
/// `progress` (may be NULL) receives the progress.
///
/// A callback that returns non-zero refuses step k: the call returns `TAPSIM_ERR_CALLBACK` at once
/// and the simulation is exactly as after step k − 1. A NaN or infinite output is refused the same
/// way with `TAPSIM_ERR_NOT_FINITE`, and a floor outside `tapsim_dmd_get_limits` with
/// `TAPSIM_ERR_OUT_OF_RANGE`. The steps this call took before stay taken (as a
/// `TAPSIM_ERR_CAPACITY` from `tapsim_dmd_advance` leaves them) and, as for every error,
/// `progress` is not written: the path stands at step k − 1 (`tapsim_dmd_measure` says so too),
/// and the next call asks for step k again.
///
/// # Errors
/// `TAPSIM_ERR_INVALID_ARGUMENT` (budget 0, or the operation in progress is not a path),
/// `TAPSIM_ERR_IDLE`, `TAPSIM_ERR_CALLBACK`, `TAPSIM_ERR_NOT_FINITE`, `TAPSIM_ERR_OUT_OF_RANGE`,
/// `TAPSIM_ERR_CAPACITY` (as
/// in `tapsim_dmd_advance_path_table`); `TAPSIM_ERR_NULL` (`callback`), `TAPSIM_ERR_MISALIGNED`,
/// `TAPSIM_ERR_ALIASED`; handle errors as `tapsim_dmd_begin_pour`.
///
/// # Safety
/// `sim` and `progress` as in `tapsim_dmd_advance_path_table`. `callback` is NULL or a function
/// that writes at most the two doubles it is given and returns normally (no `longjmp`, no C++
/// exception through tapsim). A call on `sim` from inside the callback (any `tapsim_dmd_*` call
/// on it, `tapsim_dmd_destroy` included) is refused with `TAPSIM_ERR_REENTRANT` and changes
/// nothing; other simulations may be used freely. (`tapsim_dmd_init` over `sim`'s own buffer is
/// not a call on `sim` and cannot be detected: the callback must not re-initialise that memory.)
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_advance_path_callback(
    sim: *mut tapsim_dmd,
    budget: u64,
    callback: tapsim_dmd_floor_callback,
    user: *mut c_void,
    progress: *mut tapsim_dmd_progress,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |handle| {
        if budget == 0 {
            return Err(TAPSIM_ERR_INVALID_ARGUMENT);
        }
        // SAFETY: the function's contract.
        let out = unsafe { ptr::optional_output(progress, &handle.region) }?;
        let callback = callback.ok_or(TAPSIM_ERR_NULL)?;
        let mut drive = Callback {
            callback,
            user,
            refused: false,
        };
        let mut host = Host(handle.tasks);
        let p = handle
            .sim
            .advance_path_on(budget, &mut drive, &mut host)
            .map_err(|e| {
                if drive.refused {
                    TAPSIM_ERR_CALLBACK
                } else {
                    from_error(e)
                }
            })?;
        ptr::write_optional(out, p.into());
        Ok(())
    })
}

/// A host callback as the kernel's floor drive.
struct Callback {
    callback: unsafe extern "C" fn(*mut c_void, u64, *mut f64, *mut f64) -> i32,
    user: *mut c_void,
    /// Set when the callback refused a step (the kernel only sees an error).
    refused: bool,
}

impl FloorDrive for Callback {
    fn floor(&mut self, step: u64) -> Result<(f64, f64), tapsim_kernel::Error> {
        let (mut y, mut ydot) = (f64::NAN, f64::NAN);
        // SAFETY: `tapsim_dmd_advance_path_callback`'s contract: the callback writes at most the
        // two doubles, which live on this stack frame, and returns normally.
        let status = unsafe { (self.callback)(self.user, step, &mut y, &mut ydot) };
        if status != 0 {
            self.refused = true;
            return Err(tapsim_kernel::Error::InvalidArgument);
        }
        Ok((y, ydot))
    }
}

/// Runs the pour, tap or run in progress for at most `budget` time steps and writes the progress
/// to `*progress` (may be NULL). Call it from a host's main loop until `progress.done` is 1: any
/// slicing gives bit-identical results to the blocking `tapsim_dmd_pour` / `tapsim_dmd_tap`.
///
/// # Errors
/// `TAPSIM_ERR_INVALID_ARGUMENT` (budget 0, or a host path in progress: advance it with
/// `tapsim_dmd_advance_path_table` or `tapsim_dmd_advance_path_callback`), `TAPSIM_ERR_IDLE`
/// (nothing in progress), `TAPSIM_ERR_CAPACITY` (a step would overflow a particle's contact slots:
/// the simulation stays just before that step, the steps before it taken, the operation still
/// open), `TAPSIM_ERR_OUT_OF_RANGE` (the state is outside `tapsim_dmd_get_limits`, which only the
/// dynamics can have done: nothing changes; cancel, then set new velocities or restore a
/// snapshot); handle errors as `tapsim_dmd_begin_pour`.
///
/// # Safety
/// As `tapsim_dmd_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_advance(
    sim: *mut tapsim_dmd,
    budget: u64,
    progress: *mut tapsim_dmd_progress,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::advance(h, budget, progress) }
    })
}

/// Items of each task a DMD step hands to the host's task system, at most: each time step is
/// three tasks (the first half kick and drift, the contacts, the gather and second half kick) of
/// this many items, particle ranges fixed by the kernel whatever the number of workers (a bed of
/// fewer than 64 × 32 spheres has fewer items, of 32 spheres each: the empty ones are left out).
pub const TAPSIM_DMD_PARTS: u32 = 64;
const _: () = assert!(TAPSIM_DMD_PARTS as usize == tapsim_kernel::dmd::PARTS);

/// Runs the time steps of `sim` on the host's task system (as Box2D v3's `enqueueTask` /
/// `finishTask`): each step hands three tasks of at most `TAPSIM_DMD_PARTS` items to
/// `enqueue(task, items, min_range, task_context, user)`, which starts `task(begin, end,
/// task_context)` on disjoint ranges covering `0 .. items` (on any threads, ranges of at least
/// `min_range` = ⌈items / workers⌉ items where it can) and returns a handle, or NULL if it ran
/// them all before returning; `finish(handle, user)` then returns once they have all run. The
/// results are bit-identical to the serial steps for any task system and any `workers` (the
/// number of threads the host runs tasks on, 1 ..= 1024, which only sets `min_range`). The tasks
/// of one step run one after the other: `enqueue` is called again only after `finish` returned.
/// Every call that steps the simulation uses them (`tapsim_dmd_advance`, `_pour`, `_tap`, both
/// `_advance_path_*`; `tapsim_dmd_set_state` and the pour's placement run on the calling thread).
/// `enqueue` NULL (with `finish` NULL, `workers` ignored) goes back to the calling thread only.
///
/// A task system that returns from `finish` with an item not run gets the step refused with
/// `TAPSIM_ERR_INVALID_ARGUMENT`, the simulation exactly as before that step.
///
/// # Errors
/// `TAPSIM_ERR_NULL` (`finish` NULL with `enqueue` set), `TAPSIM_ERR_INVALID_ARGUMENT`
/// (`workers` outside 1 ..= 1024 with `enqueue` set); handle errors as `tapsim_dmd_begin_pour`.
/// Nothing changes on error.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`. `enqueue` and `finish` are NULL or functions that do what
/// is said above and return normally; ranges run at the same time never overlap, and nothing
/// calls `task` for a task after its `finish` returned. A call on `sim` from a callback or a task
/// thread while a step runs is refused with `TAPSIM_ERR_REENTRANT`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_set_tasks(
    sim: *mut tapsim_dmd,
    enqueue: tapsim_enqueue_fn,
    finish: tapsim_finish_fn,
    user: *mut c_void,
    workers: u32,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        h.tasks = match (enqueue, finish) {
            (None, _) => Tasks::NONE,
            (Some(_), None) => return Err(TAPSIM_ERR_NULL),
            (Some(_), Some(_)) if !(1..=1024).contains(&workers) => {
                return Err(TAPSIM_ERR_INVALID_ARGUMENT)
            }
            (Some(_), Some(_)) => Tasks {
                enqueue,
                finish,
                user,
                workers,
            },
        };
        Ok(())
    })
}

/// Stops the operation in progress (outcome `TAPSIM_OUTCOME_CAPPED`); the bed stays as it is, the
/// floor where it is, at rest. Does nothing when idle.
///
/// # Errors
/// Handle errors as `tapsim_dmd_begin_pour`.
///
/// # Safety
/// `sim` is NULL or a live handle used by no other thread.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_cancel(sim: *mut tapsim_dmd) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| { engine::cancel(h) })
}

/// Pours and settles, blocking until done; `progress` (may be NULL) receives the final progress:
/// check its `outcome` (`TAPSIM_OUTCOME_SETTLED` or `TAPSIM_OUTCOME_CAPPED`).
///
/// # Errors
/// As `tapsim_dmd_begin_pour` and `tapsim_dmd_advance`.
///
/// # Safety
/// As `tapsim_dmd_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_pour(
    sim: *mut tapsim_dmd,
    progress: *mut tapsim_dmd_progress,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        let tasks = h.tasks;
        // SAFETY: the function's contract.
        unsafe {
            engine::reporting(h, progress, |sim| {
                sim.begin_pour()?;
                engine::dmd_finish(sim, &tasks)
            })
        }
    })
}

/// Runs one configured tap (lift and rest), blocking until done; `progress` (may be NULL)
/// receives the final progress.
///
/// # Errors
/// As `tapsim_dmd_begin_tap` and `tapsim_dmd_advance`.
///
/// # Safety
/// As `tapsim_dmd_begin_pour`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_tap(
    sim: *mut tapsim_dmd,
    progress: *mut tapsim_dmd_progress,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        let tasks = h.tasks;
        // SAFETY: the function's contract.
        unsafe {
            engine::reporting(h, progress, |sim| {
                sim.begin_tap()?;
                engine::dmd_finish(sim, &tasks)
            })
        }
    })
}

/// Measures the bed (O(N)) into `*measures` (required): the shared bed measures (v, global v,
/// H_s, ⟨Nc⟩) plus kinetic, rotational and elastic energy, contacts, floor contacts, maximum
/// overlap, the floor and its phase, and the time.
///
/// # Errors
/// `TAPSIM_ERR_EMPTY` before a pour or import; `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`,
/// `TAPSIM_ERR_ALIASED`; handle errors as `tapsim_dmd_begin_pour`.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `measures` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_measure(
    sim: *mut tapsim_dmd,
    measures: *mut tapsim_dmd_measures,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::measure(h, measures) }
    })
}

/// Writes to `*len` the number of bins the density profile at bin width `bin` (in d) needs.
///
/// # Errors
/// `TAPSIM_ERR_INVALID_ARGUMENT` (`bin`), `TAPSIM_ERR_EMPTY`; `TAPSIM_ERR_NULL`,
/// `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `len` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_profile_len(
    sim: *mut tapsim_dmd,
    bin: f64,
    len: *mut usize,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::profile_len(h, bin, len) }
    })
}

/// Density profile n̄(y/d): the fraction of all centers in each bin `[k bin, (k + 1) bin)` of y/d
/// (bin width in d), written to `out[0 .. *written]`. `out` holds `len` doubles;
/// `tapsim_dmd_profile_len` says how many are needed. Nothing is written on error.
///
/// # Errors
/// `TAPSIM_ERR_BUFFER_TOO_SMALL`, `TAPSIM_ERR_INVALID_ARGUMENT`, `TAPSIM_ERR_EMPTY`;
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `out` is NULL or writable for `len` doubles; `written` is
/// NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_profile(
    sim: *mut tapsim_dmd,
    bin: f64,
    out: *mut f64,
    len: usize,
    written: *mut usize,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::profile(h, bin, out, len, written) }
    })
}

/// Which per-sphere vectors `tapsim_dmd_get_vectors` copies: centers, in m.
pub const TAPSIM_DMD_POSITIONS: u32 = 0;
/// Velocities, in m/s.
pub const TAPSIM_DMD_VELOCITIES: u32 = 1;
/// Angular velocities, in rad/s.
pub const TAPSIM_DMD_ANGULAR_VELOCITIES: u32 = 2;
/// Contact forces on each sphere at the current positions (gravity excluded), in N.
pub const TAPSIM_DMD_FORCES: u32 = 3;

/// Copies the per-sphere vectors `which` (`TAPSIM_DMD_POSITIONS`, `_VELOCITIES`,
/// `_ANGULAR_VELOCITIES`, `_FORCES`) to `out` as x0, y0, z0, x1, … and writes the number of
/// doubles written (3 N) to `*written`. `out` holds `len` doubles.
///
/// # Errors
/// `TAPSIM_ERR_UNKNOWN_ENUM` (`which`), `TAPSIM_ERR_BUFFER_TOO_SMALL`; `TAPSIM_ERR_NULL`,
/// `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `out` is NULL or writable for `len` doubles; `written` is
/// NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_get_vectors(
    sim: *mut tapsim_dmd,
    which: u32,
    out: *mut f64,
    len: usize,
    written: *mut usize,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |handle| {
        let d = &handle.sim;
        let source = match which {
            TAPSIM_DMD_POSITIONS => d.positions(),
            TAPSIM_DMD_VELOCITIES => d.velocities(),
            TAPSIM_DMD_ANGULAR_VELOCITIES => d.angular_velocities(),
            TAPSIM_DMD_FORCES => d.forces(),
            _ => return Err(TAPSIM_ERR_UNKNOWN_ENUM),
        }
        .as_flattened();
        // SAFETY: the function's contract.
        let written = unsafe { ptr::output(written, &handle.region) }?;
        // SAFETY: the function's contract.
        let out = unsafe { ptr::output_slice(out, len, &handle.region) }?;
        let out = out
            .get_mut(..source.len())
            .ok_or(TAPSIM_ERR_BUFFER_TOO_SMALL)?;
        out.copy_from_slice(source);
        written.write(source.len());
        Ok(())
    })
}

/// Replaces the bed: `len / 3` centers (m), velocities (m/s) and angular velocities (rad/s), each
/// array x0, y0, z0, x1, … of exactly `len` = 3 N doubles. All contact history is dropped;
/// touching spheres start fresh contacts at their current overlap. Each center needs
/// 0 ≤ x < box_x d, 0 ≤ z < box_z d and y at or above the floor, and every value must be inside
/// `tapsim_dmd_get_limits` (y ≤ `height`, |v| ≤ `speed`, |ω| ≤ `spin`). Nothing changes on error.
///
/// # Errors
/// `TAPSIM_ERR_WRONG_LENGTH`, `TAPSIM_ERR_NOT_FINITE`, `TAPSIM_ERR_OUTSIDE_BOX`,
/// `TAPSIM_ERR_OUT_OF_RANGE`,
/// `TAPSIM_ERR_CAPACITY`, `TAPSIM_ERR_BUSY`; `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`,
/// `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `positions`, `velocities` and `angular` are NULL or
/// readable for `len` doubles each.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_set_state(
    sim: *mut tapsim_dmd,
    positions: *const f64,
    velocities: *const f64,
    angular: *const f64,
    len: usize,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |handle| {
        let r = handle.region;
        // SAFETY: the function's contract (three times).
        let p = unsafe { ptr::input_slice(positions, len, &r) }?;
        // SAFETY: as above.
        let v = unsafe { ptr::input_slice(velocities, len, &r) }?;
        // SAFETY: as above.
        let w = unsafe { ptr::input_slice(angular, len, &r) }?;
        let (p, rest) = p.as_chunks::<3>();
        if !rest.is_empty() {
            return Err(TAPSIM_ERR_WRONG_LENGTH);
        }
        kernel(
            handle
                .sim
                .set_state(p, v.as_chunks::<3>().0, w.as_chunks::<3>().0),
        )
    })
}

/// Replaces velocities (m/s) and angular velocities (rad/s), `len` = 3 N doubles each, keeping
/// positions, contact history and forces. Every value must be inside `tapsim_dmd_get_limits`
/// (|v| ≤ `speed`, |ω| ≤ `spin`).
///
/// # Errors
/// `TAPSIM_ERR_WRONG_LENGTH`, `TAPSIM_ERR_NOT_FINITE`, `TAPSIM_ERR_OUT_OF_RANGE`,
/// `TAPSIM_ERR_BUSY`, `TAPSIM_ERR_EMPTY`;
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// As `tapsim_dmd_set_state` for `velocities` and `angular`.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_set_velocities(
    sim: *mut tapsim_dmd,
    velocities: *const f64,
    angular: *const f64,
    len: usize,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |handle| {
        let r = handle.region;
        // SAFETY: the function's contract.
        let v = unsafe { ptr::input_slice(velocities, len, &r) }?;
        // SAFETY: as above.
        let w = unsafe { ptr::input_slice(angular, len, &r) }?;
        let (v, rest) = v.as_chunks::<3>();
        if !rest.is_empty() {
            return Err(TAPSIM_ERR_WRONG_LENGTH);
        }
        kernel(handle.sim.set_velocities(v, w.as_chunks::<3>().0))
    })
}

/// Writes the simulation's configuration (as given at creation, `struct_size` and `magic` set) to
/// `*config` (required).
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `config` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_get_config(
    sim: *mut tapsim_dmd,
    config: *mut tapsim_dmd_config,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::get_config(h, config) }
    })
}

/// Writes to `*dt` the time step Δt in s (the configured one, or t_c/50).
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `dt` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_time_step(sim: *mut tapsim_dmd, dt: *mut f64) -> tapsim_status {
    ffi_boundary!(dmd = sim, |handle| {
        // SAFETY: the function's contract.
        let out = unsafe { ptr::output(dt, &handle.region) }?;
        out.write(handle.sim.time_step());
        Ok(())
    })
}

/// The range of every DMD state value, fixed by the configuration (`tapsim_dmd_get_limits`); SI
/// units.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct tapsim_dmd_limits {
    /// Largest speed |v| of a sphere and |ẏ_f| of the floor, in m/s: R/Δt (a sphere moves at most
    /// its radius per step; the paper's taps move at about 10⁻³ of it).
    pub speed: f64,
    /// Largest angular speed |ω| of a sphere, in rad/s: 1/Δt.
    pub spin: f64,
    /// Largest |y| of a center and of the floor, in m: 2²⁰ d.
    pub height: f64,
    /// Largest contact force on a sphere and force in a contact's history, in N: 2²⁰ m R/Δt²
    /// (a force that would change a sphere's speed by 2²⁰ times `speed` in one step; real contacts
    /// stay far below it). Only a snapshot carries forces in.
    pub force: f64,
    /// Largest contact torque on a sphere, in N m: 2²⁰ I/Δt².
    pub torque: f64,
}

/// Writes to `*limits` the range of every state value of `sim`: what `tapsim_dmd_set_state`,
/// `_set_velocities`, floor path rows and callbacks, and `tapsim_dmd_snapshot_read` accept
/// (`TAPSIM_ERR_OUT_OF_RANGE` outside it).
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `limits` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_get_limits(
    sim: *mut tapsim_dmd,
    limits: *mut tapsim_dmd_limits,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |handle| {
        // SAFETY: the function's contract.
        let out = unsafe { ptr::output(limits, &handle.region) }?;
        let l = handle.sim.limits();
        out.write(tapsim_dmd_limits {
            speed: l.speed,
            spin: l.spin,
            height: l.height,
            force: l.force,
            torque: l.torque,
        });
        Ok(())
    })
}

/// Writes to `*hash` the state hash: FNV-1a 64 over the bits of everything that decides the
/// simulation's future (configuration digest, the random stream, the floor, counters, the
/// operation in progress, every sphere's position, velocity, angular velocity, force and torque,
/// and the contact history), in the order the kernel documents (`Dmd::state_hash`). Equal hashes
/// mean equal futures; a restored snapshot has the hash of the state it was written from.
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED` (`hash`); handle errors.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `hash` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_state_hash(
    sim: *mut tapsim_dmd,
    hash: *mut u64,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::state_hash(h, hash) }
    })
}

/// Writes to `*size` the bytes a snapshot of the current state takes
/// (`192 + 128 N + 60 P + 56 F`, P pair contacts, F floor contacts): the `len`
/// `tapsim_dmd_snapshot_write` needs now. At most `tapsim_dmd_snapshot_max_size`.
///
/// # Errors
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED` (`size`); handle errors.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `size` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_snapshot_size(
    sim: *mut tapsim_dmd,
    size: *mut usize,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::snapshot_size(h, size) }
    })
}

/// Writes to `*size` the largest snapshot a simulation of `config` can write (every contact slot
/// in use: `192 + (184 + 60 contact_capacity) N` bytes). A pure function of the configuration.
///
/// # Errors
/// As `tapsim_dmd_storage_size`.
///
/// # Safety
/// `config` as in `tapsim_dmd_storage_size`; `size` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_snapshot_max_size(
    config: *const tapsim_dmd_config,
    size: *mut usize,
) -> tapsim_status {
    ffi_boundary!({
        // SAFETY: the function's contract.
        unsafe { engine::snapshot_max_size::<Dmd<'static>>(config, size) }
    })
}

/// Writes a snapshot of the whole state (contact history included) into `out[0 .. *written]`
/// (`out` holds `len` bytes). Works at any time, also mid-pour or mid-tap: reading it back (here,
/// in another simulation or in another process) continues exactly as this one would, bit for bit.
/// Versioned, little-endian, checksummed (FNV-1a 64), engine tag 2. Nothing is written on error.
///
/// # Errors
/// `TAPSIM_ERR_BUFFER_TOO_SMALL` (`len`), `TAPSIM_ERR_INVALID_ARGUMENT` (`len` too large),
/// `TAPSIM_ERR_OUT_OF_RANGE` (the state is outside `tapsim_dmd_get_limits`, so no simulation would
/// read the snapshot back); `TAPSIM_ERR_NULL`, `TAPSIM_ERR_MISALIGNED`, `TAPSIM_ERR_ALIASED`;
/// handle errors.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `out` is NULL or writable for `len` bytes; `written` is
/// NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_snapshot_write(
    sim: *mut tapsim_dmd,
    out: *mut u8,
    len: usize,
    written: *mut usize,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::snapshot_write(h, out, len, written) }
    })
}

/// Replaces the whole state of `sim` with the snapshot in `bytes` (exactly the `len` bytes
/// `tapsim_dmd_snapshot_write` wrote) of a compatible configuration (every field equal except
/// `seed` and `stream`, which come from the snapshot). An operation in progress in the snapshot
/// continues on the next `tapsim_dmd_advance` (a host path on the next
/// `tapsim_dmd_advance_path_table` or `_callback`, which asks for the floor from the path's next
/// step on); one in progress in `sim` is replaced. Everything is
/// checked before anything changes: a refused snapshot leaves `sim` exactly as it was.
///
/// # Errors
/// `TAPSIM_ERR_SNAPSHOT_TRUNCATED`, `TAPSIM_ERR_SNAPSHOT_CORRUPT`, `TAPSIM_ERR_SNAPSHOT_VERSION`,
/// `TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE` (another engine, e.g. an MC snapshot, or configuration),
/// `TAPSIM_ERR_OUT_OF_RANGE` (a state value outside `tapsim_dmd_get_limits`);
/// `TAPSIM_ERR_NULL`, `TAPSIM_ERR_INVALID_ARGUMENT`, `TAPSIM_ERR_ALIASED`; handle errors.
///
/// # Safety
/// `sim` as in `tapsim_dmd_begin_pour`; `bytes` is NULL or readable for `len` bytes.
#[no_mangle]
pub unsafe extern "C" fn tapsim_dmd_snapshot_read(
    sim: *mut tapsim_dmd,
    bytes: *const u8,
    len: usize,
) -> tapsim_status {
    ffi_boundary!(dmd = sim, |h| {
        // SAFETY: the function's contract.
        unsafe { engine::snapshot_read(h, bytes, len) }
    })
}
