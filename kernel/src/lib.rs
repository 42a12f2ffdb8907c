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
