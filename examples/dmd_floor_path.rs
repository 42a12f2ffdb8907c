//! Soft-sphere DMD with a floor driven by the host: a small bed is poured in one simulation, its
//! state imported into a second, which is tapped from that state three times: by the built-in
//! half-sine tap, by a host path (a closure giving the floor at the end of each step) that follows
//! the same half sine, and by a table of the same values. All three give the same bits.
//!
//! `cargo run --release --example dmd_floor_path` (40 spheres in a 4 d × 4 d box, the paper's
//! tap; a few seconds). The model is docs/model.md §2 ("Taps and host paths").

use std::error::Error;

use tapsim_kernel::dmd::{Dmd, DmdConfig, FloorTable, HalfSine};
use tapsim_kernel::Storage;

fn main() -> Result<(), Box<dyn Error>> {
    let tap = HalfSine::PAPER; // a = 8.97 mm, τ = 1/15 s, t_r = 0.3 s
    let config = DmdConfig {
        particles: 40,
        box_x: 4.0,
        box_z: 4.0,
        tap,
        ..DmdConfig::default()
    };
    let size = Dmd::storage_size(&config)?;
    let (mut f1, mut w1) = (vec![0.0f64; size.floats], vec![0u32; size.words]);
    let mut sim = Dmd::new(
        &config,
        Storage {
            floats: &mut f1,
            words: &mut w1,
        },
    )?;
    let pour = sim.pour()?;
    let poured = sim.measure()?;
    println!(
        "poured in {} steps of {:.2} µs: global v = {:.4}, H_s = {:.2} d, kinetic {:.1e} m g d per sphere",
        pour.steps,
        sim.time_step() * 1e6,
        poured.bed.global_fraction,
        poured.bed.surface_height / config.diameter,
        pour.kinetic
    );
    // The poured state, to start every tap below from it.
    let (pos, vel, spin) = (
        sim.positions().to_vec(),
        sim.velocities().to_vec(),
        sim.angular_velocities().to_vec(),
    );

    // 2. A host path from a closure: the floor at the end of step k, in m and m/s.
    let (mut f2, mut w2) = (vec![0.0f64; size.floats], vec![0u32; size.words]);
    let mut host = Dmd::new(
        &config,
        Storage {
            floats: &mut f2,
            words: &mut w2,
        },
    )?;
    // 1. The built-in tap, from the poured state as imported (contacts start fresh).
    host.set_state(&pos, &vel, &spin)?;
    host.tap()?;
    let builtin = host.positions().to_vec();
    let after = host.measure()?;

    host.set_state(&pos, &vel, &spin)?;
    let dt = host.time_step();
    let steps = host.tap_steps(&tap);
    let mut shaker = |k: u64| tap.floor_at_step(k, dt);
    host.begin_path(steps)?;
    while !host.advance_path(1000, &mut shaker)?.done() {}
    let closure = host.positions().to_vec();

    // 3. The same path as a table (row k − 1 = the floor after step k).
    let rows: Vec<[f64; 2]> = (1..=steps)
        .map(|k| {
            let (y, v) = tap.floor_at_step(k, dt);
            [y, v]
        })
        .collect();
    host.set_state(&pos, &vel, &spin)?;
    host.begin_path(steps)?;
    host.advance_path(u64::MAX, &mut FloorTable(&rows))?;
    let table = host.positions().to_vec();

    println!(
        "after one tap ({steps} steps, Γ = {:.2}): global v = {:.4}, kinetic {:.1e} m g d per sphere",
        tap.gamma(config.gravity),
        after.bed.global_fraction,
        after.kinetic_per_particle
    );
    if closure != builtin || table != builtin {
        return Err("a host path of the tap's own floor values gave another bed".into());
    }
    println!("the host paths reproduce the built-in tap bit for bit");
    Ok(())
}
