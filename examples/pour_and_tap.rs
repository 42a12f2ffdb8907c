//! A pour and a few γ-taps of a small hard-sphere bed, with storage in two `Vec`s.
//!
//! `cargo run --release --example pour_and_tap [N [TAPS [GAMMA]]]` (default 400 spheres in a
//! 5 d × 5 d box, 5 taps of γ = 0.25; a second or two). The model is docs/model.md §1, the
//! measures §3.

use std::error::Error;

use tapsim_kernel::mc::{Mc, McConfig, Tap};
use tapsim_kernel::Storage;

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let particles: u32 = args.next().map_or(Ok(400), |s| s.parse())?;
    let taps: u32 = args.next().map_or(Ok(5), |s| s.parse())?;
    let gamma: f64 = args.next().map_or(Ok(0.25), |s| s.parse())?;

    // The paper's bed is McConfig::default() (3456 spheres, 12 d × 12 d); a small one here.
    let config = McConfig {
        particles,
        box_x: 5.0,
        box_z: 5.0,
        ..McConfig::default()
    };
    // The kernel never allocates: the host lends it storage of the size the configuration needs.
    let size = Mc::storage_size(&config)?;
    let mut floats = vec![0.0f64; size.floats];
    let mut words = vec![0u32; size.words];
    let mut mc = Mc::new(
        &config,
        Storage {
            floats: &mut floats,
            words: &mut words,
        },
    )?;
    println!("storage: {} bytes for {particles} spheres", size.bytes());

    let pour = mc.pour()?;
    let bed = mc.measure()?.bed;
    println!(
        "poured: v = {:.4} (global {:.4}), H_s = {:.2} d, {} trials, {:?}",
        bed.bulk_fraction, bed.global_fraction, bed.surface_height, pour.trials, pour.outcome
    );
    for n in 1..=taps {
        let settle = mc.tap(Tap::Lift { gamma })?;
        let m = mc.measure()?;
        println!(
            "tap {n}: v = {:.4}, <Nc> = {:.3}, H_s = {:.2} d, {} trials, final δ = {:.1e} d, {:?}",
            m.bed.bulk_fraction,
            m.bed.coordination,
            m.bed.surface_height,
            settle.trials,
            settle.delta,
            settle.outcome
        );
    }
    Ok(())
}
