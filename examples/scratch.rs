use std::time::Instant;
use tapsim_kernel::mc::{McConfig, Tap};
fn main() {
    let seed: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(1);
    let taps: u32 = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(3);
    let cfg = McConfig {
        seed,
        ..McConfig::default()
    };
    let mut mc = tapsim_suite::new_mc(&cfg).unwrap();
    let t = Instant::now();
    let p = mc.pour().unwrap();
    let m = mc.measure().unwrap();
    println!(
        "pour {:?} trials {} v {:.4} vg {:.4} hs {:.2} nc {:.2} delta {:.2e} {:.2}s ns/trial {:.1}",
        p.outcome,
        p.trials,
        m.bed.bulk_fraction,
        m.bed.global_fraction,
        m.bed.surface_height,
        m.bed.coordination,
        m.delta,
        t.elapsed().as_secs_f64(),
        t.elapsed().as_secs_f64() * 1e9 / p.used as f64
    );
    for k in 1..=taps {
        let t = Instant::now();
        let p = mc.tap(Tap::Lift { gamma: 0.25 }).unwrap();
        let m = mc.measure().unwrap();
        println!(
            "tap {k} {:?} trials {} v {:.4} hs {:.2} nc {:.2} acc {:.3} {:.2}s ns/trial {:.1}",
            p.outcome,
            p.trials,
            m.bed.bulk_fraction,
            m.bed.surface_height,
            m.bed.coordination,
            m.acceptance,
            t.elapsed().as_secs_f64(),
            t.elapsed().as_secs_f64() * 1e9 / p.used as f64
        );
    }
}
