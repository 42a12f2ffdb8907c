//! # tapsim-kernel
//!
//! An embeddable, allocation-free kernel for simulating *density relaxation of granular packings by
//! tapping*, after Dybenko, Rosato, Horntrop, Ratnaswamy & Kondic.
//!
//! The layers, bottom up:
//!
//! - [`world`]: the box (periodic in x and z, hard floor at y = 0, open top) and minimum image.
//! - [`grid`]: a cell grid over the box, and a CSR neighbour grid rebuilt in O(N) from positions.
//! - [`rng`]: the seeded PCG stream every random draw comes from; it is part of the state.
//! - [`measure`]: bed height, bulk and global solids fraction, coordination, density profile —
//!   one code for every engine.
//! - [`mc`]: the hard-sphere Metropolis engine: pour, γ-lift and λ-dilation taps, settling.
//! - [`dmd`]: the soft-sphere DMD engine: Walton–Braun and Mindlin-like contacts, a moving floor,
//!   pour, half-sine taps and host-given floor paths.
//! - [`snapshot`]: the versioned snapshot format and the state-hash function every engine uses.
//!
//! The kernel never allocates. A simulation lives over storage the host lends ([`Storage`]), whose
//! size is a pure function of the configuration. Long operations are state machines advanced by a
//! budget of work; slicing a run differently never changes its bits. Every call validates its input
//! before it changes anything: a refused call leaves the simulation exactly as it was.
//!
//! The model (units, moves, contact laws, protocols, measures) is described in the repository's
//! `docs/model.md`, and how it compares with the paper in `docs/validation.md`.
//!
//! # Quick start
//!
//! ```
//! use tapsim_kernel::mc::{Mc, McConfig, Tap};
//! use tapsim_kernel::Storage;
//!
//! fn main() -> Result<(), Box<dyn core::error::Error>> {
//!     // The paper's bed is `McConfig::default()` (3456 spheres in 12 d × 12 d); a small one here.
//!     let config = McConfig { particles: 150, box_x: 4.0, box_z: 4.0, ..McConfig::default() };
//!     let size = Mc::storage_size(&config)?; // a pure function of the configuration
//!     let mut floats = vec![0.0f64; size.floats]; // or an array, or a static buffer
//!     let mut words = vec![0u32; size.words];
//!     let mut mc = Mc::new(&config, Storage { floats: &mut floats, words: &mut words })?;
//!     mc.pour()?;
//!     for _ in 0..2 {
//!         mc.tap(Tap::Lift { gamma: 0.25 })?;
//!     }
//!     let bed = mc.measure()?.bed;
//!     println!("v = {:.4}, <Nc> = {:.2}", bed.bulk_fraction, bed.coordination);
//!     Ok(())
//! }
//! ```
//!
//! The root package's `examples/` hold runnable hosts: `pour_and_tap` (storage in `Vec`s),
//! `no_heap` (fixed arrays, a tap advanced in slices) and `dmd_floor_path` (DMD with a floor path
//! given by the host, as a closure and as a table).
//!
//! # Features and Rust version
//!
//! The kernel has no Cargo features: it is always `#![no_std]`, uses no `alloc` and no `unsafe`,
//! and depends only on `libm`, `rand_core` and `rand_pcg` (without their default features). Its
//! [`Error`] implements `core::error::Error` and `Display`, so `?` converts it into
//! `Box<dyn Error>` in a host with a heap. The C library (`tapsim-capi`) has one feature, `std`
//! (default): with it, panics are caught at the boundary and the allocating create/destroy calls
//! exist; without it, it is a `no_std` static library for firmware. Minimum supported Rust
//! version: **1.88** (`rust-version` in the workspace manifest).
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod dmd;
pub mod error;
pub mod grid;
mod hint;
pub mod mc;
pub mod measure;
pub mod rng;
pub mod snapshot;
pub mod storage;
pub mod world;

pub use error::{ConfigField, Error};
pub use storage::{Storage, StorageSize};
pub use world::World;

/// The kernel's version, from Cargo.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
