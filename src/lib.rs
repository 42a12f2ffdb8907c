//! Helpers shared by tapsim's integration tests and benches (not part of the library).
#![deny(missing_docs)]

use tapsim_kernel::mc::{Mc, McConfig};
use tapsim_kernel::{Error, Storage};

/// Storage for one simulation, owned by the test: leak it so the simulation can be `'static`.
pub fn new_mc(config: &McConfig) -> Result<Mc<'static>, Error> {
    let size = Mc::storage_size(config)?;
    let floats = Box::leak(vec![0.0f64; size.floats].into_boxed_slice());
    let words = Box::leak(vec![0u32; size.words].into_boxed_slice());
    Mc::new(config, Storage { floats, words })
}

/// The exact bits of a set of positions, for bit-for-bit comparisons.
pub fn bits(positions: &[[f64; 3]]) -> Vec<u64> {
    positions.iter().flatten().map(|c| c.to_bits()).collect()
}

/// A small bed for fast tests: `n` spheres in an `l × l` box, everything else default.
pub fn small_config(n: u32, l: f64, seed: u64) -> McConfig {
    McConfig {
        particles: n,
        box_x: l,
        box_z: l,
        seed,
        ..McConfig::default()
    }
}
