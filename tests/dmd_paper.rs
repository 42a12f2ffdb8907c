//! The paper-size DMD bed (docs/model.md §2 preset, N = 3456, 12 d × 12 d): a pour and seven taps,
//! printing our values beside the paper's and the prototype's. Long (minutes in release), so
//! ignored; run it with
//!
//! ```text
//! cargo test --release --test dmd_paper -- --ignored --nocapture
//! ```
//!
//! Set `TAPSIM_POUR_FRICTION` to pour with another μ_pour (the taps keep μ = 0.1) and
//! `TAPSIM_TAPS` for another number of taps. The wall-clock times it prints are for orientation
//! only (speed is measured in benches); nothing here asserts a speed.

use std::time::Instant;
use tapsim_kernel::dmd::{Dmd, DmdConfig, Outcome};
use tapsim_kernel::Storage;

fn new_dmd(config: &DmdConfig) -> Dmd<'static> {
    let size = Dmd::storage_size(config).expect("valid config");
    let floats = Box::leak(vec![0.0f64; size.floats].into_boxed_slice());
    let words = Box::leak(vec![0u32; size.words].into_boxed_slice());
    Dmd::new(config, Storage { floats, words }).expect("storage")
}

/// CPU time of this thread in s (Linux `/proc/thread-self/schedstat`), NaN elsewhere: on a shared
/// machine it says more about the engine than wall time.
fn cpu() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

fn env<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

#[test]
#[ignore = "paper-size run, minutes in release: cargo test --release --test dmd_paper -- --ignored --nocapture"]
fn paper_pour_and_taps() {
    let config = DmdConfig {
        pour_friction: env("TAPSIM_POUR_FRICTION", 0.1),
        ..DmdConfig::default()
    };
    let taps: u32 = env("TAPSIM_TAPS", 7);
    let n = f64::from(config.particles);
    let mut sim = new_dmd(&config);
    let d = config.diameter;
    println!(
        "paper preset: N = {}, d = {} m, m = {:.4e} kg, t_c = {:.4e} s, dt = {:.4e} s, tap = {} steps",
        config.particles,
        d,
        sim.mass(),
        sim.collision_time(),
        sim.time_step(),
        sim.tap_steps(&config.tap)
    );
    let (clock, cpu0) = (Instant::now(), cpu());
    let pour = sim.pour().unwrap();
    let (wall, busy) = (clock.elapsed().as_secs_f64(), cpu() - cpu0);
    let m = sim.measure().unwrap();
    println!(
        "pour (mu_pour = {}): {:?} after {} steps ({:.3} s simulated), {:.1} s wall, {:.1} s CPU, \
         {:.1} ns CPU/particle-step",
        config.pour_friction,
        pour.outcome,
        pour.steps,
        pour.time,
        wall,
        busy,
        busy * 1e9 / (pour.steps as f64 * n)
    );
    println!(
        "  v0 = {:.4} (paper 0.5677; prototype at mu = 0.1: 0.624), global {:.4} (prototype 0.620), \
         H_s = {:.2} d (paper ~21 d; prototype 20.3 d), <Nc> = {:.2}, KE {:.2e} m g d, max overlap {:.2e} d",
        m.bed.bulk_fraction,
        m.bed.global_fraction,
        m.bed.surface_height / d,
        m.bed.coordination,
        m.kinetic_per_particle,
        m.max_overlap / d
    );
    assert_eq!(pour.outcome, Outcome::Settled);
    let prototype = [0.627, 0.629, 0.631, 0.632, 0.633, 0.633, 0.634];
    for k in 0..taps {
        let (clock, cpu0) = (Instant::now(), cpu());
        let p = sim.tap().unwrap();
        let (wall, busy) = (clock.elapsed().as_secs_f64(), cpu() - cpu0);
        let m = sim.measure().unwrap();
        let proto = prototype
            .get(k as usize)
            .map_or(String::from("-"), |v| format!("{v}"));
        println!(
            "tap {}: v = {:.4} (prototype {proto}), global {:.4}, H_s = {:.2} d, <Nc> = {:.2}, \
             KE at end of rest {:.2e} m g d, max overlap {:.2e} d, {:.1} s wall, {:.1} s CPU, \
             {:.1} ns CPU/particle-step",
            m.taps,
            m.bed.bulk_fraction,
            m.bed.global_fraction,
            m.bed.surface_height / d,
            m.bed.coordination,
            p.kinetic,
            m.max_overlap / d,
            wall,
            busy,
            busy * 1e9 / (p.steps as f64 * n)
        );
    }
    println!("paper after 1000 taps: <v> = 0.657");
}
