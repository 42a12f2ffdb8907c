//! A host without a heap: the simulation lives in fixed arrays whose size is checked against
//! `Mc::storage_size` (a pure function of the configuration, so a firmware build can fix it once).
//! Nothing here allocates; on a real `#![no_std]` target the same code runs with the arrays in a
//! `static` cell or on the stack, and the kernel needs no allocator at all.
//!
//! `cargo run --release --example no_heap` (128 spheres in a 4 d × 4 d box, 3 taps; well under a
//! second). It also advances a tap in slices, as a main loop with a time budget would, and shows
//! that the slicing does not change the result (docs/model.md §1, "Settling").

use tapsim_kernel::mc::{Mc, McConfig, Tap};
use tapsim_kernel::{Error, Storage};

/// Capacity of the fixed arrays (elements). `main` checks the configuration fits.
const FLOATS: usize = 16 * 1024;
const WORDS: usize = 64 * 1024;

fn config() -> McConfig {
    McConfig {
        particles: 128,
        box_x: 4.0,
        box_z: 4.0,
        seed: 7,
        ..McConfig::default()
    }
}

/// Pours and taps a bed living in `floats` and `words`; returns v after each tap.
fn run(floats: &mut [f64], words: &mut [u32], sliced: bool) -> Result<[f64; 3], Error> {
    let config = config();
    let mut mc = Mc::new(&config, Storage { floats, words })?;
    mc.pour()?;
    let mut v = [0.0; 3];
    for slot in v.iter_mut() {
        if sliced {
            // A main loop: at most 10 000 trial moves per call, other work in between.
            mc.begin_tap(Tap::Lift { gamma: 0.25 })?;
            while !mc.advance(10_000)?.done() {}
        } else {
            mc.tap(Tap::Lift { gamma: 0.25 })?;
        }
        *slot = mc.measure()?.bed.bulk_fraction;
    }
    Ok(v)
}

fn main() {
    let size = match Mc::storage_size(&config()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("no_heap: {e}");
            std::process::exit(1);
        }
    };
    if size.floats > FLOATS || size.words > WORDS {
        eprintln!(
            "no_heap: the configuration needs {} floats and {} words; raise FLOATS/WORDS",
            size.floats, size.words
        );
        std::process::exit(1);
    }
    let mut floats = [0.0f64; FLOATS];
    let mut words = [0u32; WORDS];
    let blocking = run(&mut floats, &mut words, false);
    let sliced = run(&mut floats, &mut words, true);
    match (blocking, sliced) {
        (Ok(a), Ok(b)) => {
            println!(
                "fixed arrays: {} of {} bytes used; v after 3 taps {:.4} {:.4} {:.4}",
                size.bytes(),
                FLOATS * 8 + WORDS * 4,
                a[0],
                a[1],
                a[2]
            );
            if a != b {
                eprintln!("no_heap: slicing changed the result: {a:?} vs {b:?}");
                std::process::exit(1);
            }
            println!("advanced in slices of 10 000 trials: the same bits");
        }
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("no_heap: {e}");
            std::process::exit(1);
        }
    }
}
