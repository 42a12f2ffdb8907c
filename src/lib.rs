//! Helpers shared by tapsim's integration tests and benches (not part of the library).
#![deny(missing_docs)]

use tapsim_kernel::dmd::Dmd;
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

/// The golden replay scenario, pinned in one place for both of its checks: `tests/replay.rs` runs
/// it through the Rust API and `tests/capi_examples.rs` through the C ABI (`replay golden`), and
/// both must reach these exact values, in debug and in release.
///
/// The scenario: [`golden::config`], a pour, then [`golden::TAPS`] lift taps of γ =
/// [`golden::GAMMA`], each run to its end; then the state hash, the bulk fraction and the trials.
pub mod golden {
    use tapsim_kernel::mc::McConfig;

    /// Number of taps after the pour.
    pub const TAPS: u32 = 5;
    /// Lift of each tap, in d.
    pub const GAMMA: f64 = 0.25;
    /// Pinned when the trial draws were batched (two words per trial, see `kernel/src/mc/draws.rs`;
    /// the first engine's golden was 0xa58ed494bbe5916b); any change of the engine's results, or
    /// of the hash's order, changes them.
    pub const HASH: u64 = 0x086c_9390_9c72_af2e;
    /// Bits of the final bulk fraction v, 0.575448682590097.
    pub const FRACTION_BITS: u64 = 0x3fe2_6a13_5b08_0627;
    /// Trial moves since creation at the end.
    pub const TRIALS: u64 = 12_731_488;
    /// Length and FNV-1a 64 of the scenario's final snapshot: pins the byte format as well.
    pub const SNAPSHOT: (usize, u64) = (12_204, 0x41e9_a48f_dd39_3b06);

    /// The bed: 500 spheres in a 6 d × 6 d box (about 12 d deep, so the bulk slab
    /// `[2 d, H_s − 2 d]` is well inside it), seed 20240611, everything else default.
    pub fn config() -> McConfig {
        McConfig {
            particles: 500,
            box_x: 6.0,
            box_z: 6.0,
            seed: 20_240_611,
            ..McConfig::default()
        }
    }
}

/// Every bit of a DMD simulation's dynamic state visible through the API: positions, velocities,
/// spins, forces, floor, step count and every contact's history, for bit-for-bit comparisons.
pub fn dmd_bits(sim: &Dmd<'_>) -> Vec<u64> {
    let vectors = [
        sim.positions(),
        sim.velocities(),
        sim.angular_velocities(),
        sim.forces(),
    ];
    let mut out: Vec<u64> = vectors
        .iter()
        .flat_map(|v| v.iter().flatten().map(|x| x.to_bits()))
        .collect();
    let f = sim.floor();
    out.extend([f.height.to_bits(), f.velocity.to_bits(), sim.steps()]);
    for i in 0..sim.positions().len() {
        if let Some(h) = sim.floor_history(i) {
            out.extend(h.store().map(f64::to_bits));
        }
        for j in i + 1..sim.positions().len() {
            if let Some(h) = sim.pair_history(i, j) {
                out.push(j as u64);
                out.extend(h.store().map(f64::to_bits));
            }
        }
    }
    out
}
