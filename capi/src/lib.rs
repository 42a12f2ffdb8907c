//! # tapsim-capi
//!
//! The C ABI of tapsim: `libtapsim.a` and `libtapsim.so`, described by the generated header
//! `include/tapsim.h` (cbindgen, from this crate; never edited by hand).
//!
//! The layers, top down:
//!
//! - [`mc`]: the exported `tapsim_mc_*` functions, one thin body each over the kernel's
//!   [`tapsim_kernel::mc::Mc`].
//! - [`dmd`]: the exported `tapsim_dmd_*` functions over [`tapsim_kernel::dmd::Dmd`], with the
//!   same conventions.
//! - `engine` (private): the one generic core both serve — an `Engine` trait per engine for what
//!   differs (configuration, progress, measures) and one body for every shared call (creation,
//!   destruction, storage size, pour, advance, cancel, measures, profiles, hash, snapshots).
//! - [`types`]: the flat C structs (`tapsim_mc_config`, `tapsim_mc_progress`, `tapsim_mc_measures`,
//!   `tapsim_mc_info`) and the integer constants that stand for Rust enums; checked conversions.
//! - [`status`]: `tapsim_status`, one stable value per reason a call is refused.
//! - [`version`]: the version, from Cargo's, checked at compile time.
//! - `boundary` (private): the one macro every exported body goes through: it catches panics
//!   (`TAPSIM_ERR_PANIC`, after which that simulation refuses every further call) and turns a
//!   `Result` into a status.
//! - `ptr` (private): every cast of a pointer from C, behind typed helpers that check NULL,
//!   alignment, length and overlap with the simulation's own storage; the handle, whose header
//!   (magic, poisoned, in a call, owned, its own address) is read and written only there.
//! - `abort` (private, only without `std`): the panic handler of the firmware build.
//!
//! Features: `std` (default) catches panics at the boundary and provides `tapsim_mc_create` /
//! `tapsim_mc_destroy`. Without it the crate is `#![no_std]` and allocation-free: the firmware
//! build of `libtapsim.a` for hosts without an operating system or heap, built with
//! `panic = "abort"` (`CARGO_PROFILE_RELEASE_PANIC=abort cargo build --release -p tapsim-capi
//! --no-default-features`; `.ci/firmware.sh` builds, checks and links it).
//!
//! Rules kept at the boundary: a refused call changes nothing; outputs are written only on success;
//! every buffer comes with its length; values that select behaviour arrive as integers and are
//! checked; there is no global state.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]
#![allow(non_camel_case_types)]

#[cfg(all(not(feature = "std"), not(test)))]
mod abort;
#[macro_use]
mod boundary;
mod engine;
mod ptr;
pub mod tasks;

pub mod dmd;
pub mod mc;
pub mod status;
pub mod types;
pub mod version;

pub use dmd::tapsim_dmd;
pub use mc::tapsim_mc;
pub use status::*;
pub use tasks::{tapsim_enqueue_fn, tapsim_finish_fn, tapsim_task_fn};
pub use types::*;
pub use version::*;
