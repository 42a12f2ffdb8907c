//! The one boundary every exported function body goes through (`ffi_boundary!`).
//!
//! It catches panics, so none crosses into C (`TAPSIM_ERR_PANIC`); a panic inside a call on a
//! simulation poisons that simulation, which then refuses every further call
//! (`TAPSIM_ERR_POISONED`) because its state may be half-updated. It also turns the bodies'
//! `Result<(), tapsim_status>` into a plain status. A test greps that every exported function
//! starts with this macro.

use crate::ptr::{self, Body, Kind};
use crate::status::{tapsim_status, TAPSIM_ERR_PANIC, TAPSIM_OK};

/// Wraps the body of an exported function. Three forms:
///
/// - `ffi_boundary!({ ...; Ok(()) })`: a body returning `Result<(), tapsim_status>`.
/// - `ffi_boundary!(sim = ptr, |handle| { ... })`: the same, on a live MC simulation: the handle
///   is checked (NULL, alignment, liveness, its own address, not in a call, poisoning) and marked
///   in a call before the body runs, and poisoned if the body panics.
/// - `ffi_boundary!(dmd = ptr, |handle| { ... })`: the same on a DMD simulation.
/// - `ffi_boundary!(fallback = value, { ... })`: a body returning a plain value; `value` on panic.
macro_rules! ffi_boundary {
    (fallback = $fallback:expr, $body:block) => {
        $crate::boundary::guard(|| $body, $fallback)
    };
    (dmd = $sim:expr, |$handle:ident| $body:block) => {
        ffi_boundary!(@sim tapsim_kernel::dmd::Dmd<'static>, $sim, |$handle| $body)
    };
    (sim = $sim:expr, |$handle:ident| $body:block) => {
        ffi_boundary!(@sim tapsim_kernel::mc::Mc<'static>, $sim, |$handle| $body)
    };
    (@sim $engine:ty, $sim:expr, |$handle:ident| $body:block) => {{
        let body = |$handle: &mut $crate::ptr::Body<$engine>| -> Result<
            (),
            $crate::status::tapsim_status,
        > { $body };
        // SAFETY: the exported function's contract: `sim` is NULL or points at a simulation of
        // this engine made by its init or create that is still live.
        unsafe { $crate::boundary::guard_sim::<$engine>($sim, body) }
    }};
    ($body:block) => {
        $crate::boundary::guard(
            || {
                let body = || -> Result<(), $crate::status::tapsim_status> { $body };
                $crate::boundary::status(body())
            },
            $crate::status::TAPSIM_ERR_PANIC,
        )
    };
}

/// Runs `body`; a panic becomes `fallback` (with `std`; without it nothing can catch a panic, and
/// the no_std build's own panic handler aborts: `abort.rs`).
pub(crate) fn guard<T>(body: impl FnOnce() -> T, fallback: T) -> T {
    #[cfg(feature = "std")]
    {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(body)).unwrap_or(fallback)
    }
    #[cfg(not(feature = "std"))]
    {
        let _ = fallback;
        body()
    }
}

/// `TAPSIM_OK` or the error.
pub(crate) fn status(result: Result<(), tapsim_status>) -> tapsim_status {
    match result {
        Ok(()) => TAPSIM_OK,
        Err(status) => status,
    }
}

/// Checks `sim` and marks it in a call (so that a call on it from inside this one, e.g. from a
/// floor callback, is refused with `TAPSIM_ERR_REENTRANT`), runs `body` on it, poisons it if
/// `body` panics, and unmarks it.
///
/// # Safety
/// `sim` is NULL or points at a simulation of `S` made by its init or create that is still live
/// and not used by another thread during the call.
pub(crate) unsafe fn guard_sim<S: Kind>(
    sim: *mut S::Opaque,
    body: impl FnOnce(&mut Body<S>) -> Result<(), tapsim_status>,
) -> tapsim_status {
    guard(
        || {
            // SAFETY: the caller's contract.
            let mut call = match unsafe { ptr::enter::<S>(sim) } {
                Ok(call) => call,
                Err(status) => return status,
            };
            match guard(|| Some(body(call.body())), None) {
                Some(result) => status(result),
                None => {
                    call.poison();
                    TAPSIM_ERR_PANIC
                }
            }
        },
        TAPSIM_ERR_PANIC,
    )
}
