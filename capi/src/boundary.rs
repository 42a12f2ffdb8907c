//! The one boundary every exported function body goes through (`ffi_boundary!`).
//!
//! It catches panics, so none crosses into C (`TAPSIM_ERR_PANIC`); a panic inside a call on a
//! simulation poisons that simulation, which then refuses every further call
//! (`TAPSIM_ERR_POISONED`) because its state may be half-updated. It also turns the bodies'
//! `Result<(), tapsim_status>` into a plain status. A test greps that every exported function
//! starts with this macro.

use crate::ptr::{self, Kind};
use crate::status::{tapsim_status, TAPSIM_ERR_PANIC, TAPSIM_OK};

/// Wraps the body of an exported function. Three forms:
///
/// - `ffi_boundary!({ ...; Ok(()) })`: a body returning `Result<(), tapsim_status>`.
/// - `ffi_boundary!(sim = ptr, |handle| { ... })`: the same, on a live simulation: the handle is
///   checked (NULL, alignment, liveness, poisoning) before the body runs, and poisoned if the body
///   panics.
/// - `ffi_boundary!(dmd = ptr, |handle| { ... })`: the same on a DMD simulation.
/// - `ffi_boundary!(fallback = value, { ... })`: a body returning a plain value; `value` on panic.
macro_rules! ffi_boundary {
    (fallback = $fallback:expr, $body:block) => {
        $crate::boundary::guard(|| $body, $fallback)
    };
    (dmd = $sim:expr, |$handle:ident| $body:block) => {{
        let body =
            |$handle: &mut $crate::dmd::Handle| -> Result<(), $crate::status::tapsim_status> {
                $body
            };
        // SAFETY: the exported function's contract: `sim` is NULL or points at a simulation made
        // by tapsim_dmd_init or tapsim_dmd_create that is still live.
        unsafe { $crate::boundary::guard_sim::<$crate::dmd::Handle>($sim, body) }
    }};
    (sim = $sim:expr, |$handle:ident| $body:block) => {{
        let body = |$handle: &mut $crate::mc::Handle| -> Result<(), $crate::status::tapsim_status> {
            $body
        };
        // SAFETY: the exported function's contract: `sim` is NULL or points at a simulation made
        // by tapsim_mc_init or tapsim_mc_create that is still live.
        unsafe { $crate::boundary::guard_sim::<$crate::mc::Handle>($sim, body) }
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

/// Checks `sim`, runs `body` on it, and poisons it if `body` panics.
///
/// # Safety
/// `sim` is NULL or points at a simulation made by `tapsim_mc_init` / `tapsim_mc_create` that is
/// still live and not used by another thread during the call.
pub(crate) unsafe fn guard_sim<H: Kind>(
    sim: *mut H::Opaque,
    body: impl FnOnce(&mut H) -> Result<(), tapsim_status>,
) -> tapsim_status {
    guard(
        || {
            // SAFETY: the caller's contract.
            let handle: *mut H = match unsafe { ptr::handle::<H>(sim) } {
                Ok(handle) => handle,
                Err(status) => return status,
            };
            // SAFETY: `handle` was checked above and nothing else refers to it during the call.
            match guard(|| Some(body(unsafe { &mut *handle })), None) {
                Some(result) => status(result),
                None => {
                    // SAFETY: the borrow given to `body` ended with the panic.
                    unsafe { (*handle).poison() };
                    TAPSIM_ERR_PANIC
                }
            }
        },
        TAPSIM_ERR_PANIC,
    )
}
