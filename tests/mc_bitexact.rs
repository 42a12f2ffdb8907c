//! Bit-exactness guard for the Monte Carlo hot path: fixed scenarios whose FNV-1a digest (every
//! position bit, the trial and acceptance counters, δ, the outcomes and the bed measures) is
//! pinned. Any optimization of the trial move, the cell list or the neighbour search must leave
//! these digests unchanged; a deliberate change of the random-draw sequence is a new golden, said
//! so in its commit. Pinned at e480e39 (the first engine), re-pinned once when the trial draws
//! were batched (two words per trial, `kernel/src/mc/draws.rs`).

use tapsim_kernel::mc::{Mc, McConfig, Progress, Tap};

/// FNV-1a over 64-bit words (little-endian bytes).
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn float(&mut self, x: f64) {
        self.word(x.to_bits());
    }
}

/// Folds the whole observable state after an operation into `h`.
fn fold(h: &mut Fnv, mc: &mut Mc<'_>, p: &Progress) {
    for q in mc.positions() {
        for &c in q {
            h.float(c);
        }
    }
    h.word(p.used);
    h.word(p.trials);
    h.word(u64::from(p.samples));
    h.float(p.fraction);
    h.float(p.delta);
    h.word(p.outcome as u64);
    let m = mc.measure().expect("bed placed");
    h.word(m.trials);
    h.word(m.accepted);
    h.float(m.acceptance);
    h.float(m.bed.bulk_fraction);
    h.float(m.bed.surface_height);
    h.float(m.bed.coordination);
    h.word(u64::from(m.bed.floor_contacts));
}

/// N = 500 in a 6 d × 6 d box (≈ 12 d deep): a pour, three γ = 0.25 taps at the default settle
/// rule, and one λ = 1.05 dilation tap (which uses the overlap test outside the trial move).
fn hard_sphere_scenario() -> (u64, Vec<[f64; 3]>) {
    let cfg = McConfig {
        particles: 500,
        box_x: 6.0,
        box_z: 6.0,
        seed: 11,
        ..McConfig::default()
    };
    let mut mc = tapsim_suite::new_mc(&cfg).expect("valid config");
    let mut h = Fnv::new();
    let p = mc.pour().expect("pour");
    fold(&mut h, &mut mc, &p);
    let poured = mc.positions().to_vec();
    for _ in 0..3 {
        let p = mc.tap(Tap::Lift { gamma: 0.25 }).expect("tap");
        fold(&mut h, &mut mc, &p);
    }
    let p = mc.tap(Tap::Dilate { lambda: 1.05 }).expect("dilate");
    fold(&mut h, &mut mc, &p);
    (h.0, poured)
}

/// The poured bed at β* = 10 with a fixed δ (adaptation off), through a γ = 0.25 tap capped at
/// 2×10⁶ trials: exercises the Metropolis draw for uphill moves. δ = 0.05 and δ = 0.017 (the
/// anchor workload's δ, small enough for the neighbour lists).
fn finite_beta_scenario(poured: &[[f64; 3]]) -> u64 {
    let mut h = Fnv::new();
    for (delta, seed) in [(0.05, 12), (0.017, 13)] {
        let cfg = McConfig {
            particles: 500,
            box_x: 6.0,
            box_z: 6.0,
            beta: 10.0,
            adapt: false,
            delta_tap: delta,
            max_trials: 2_000_000,
            seed,
            ..McConfig::default()
        };
        let mut mc = tapsim_suite::new_mc(&cfg).expect("valid config");
        mc.set_positions(poured).expect("poured bed is valid");
        let p = mc.tap(Tap::Lift { gamma: 0.25 }).expect("tap");
        fold(&mut h, &mut mc, &p);
    }
    h.0
}

/// N = 250 in a 5 d × 5 d box, the narrowest grid the neighbour lists serve (5 cells a side, so
/// most trials are near a periodic face): a pour, two γ = 0.25 taps, then β* = 10 at δ = 0.03.
fn narrow_box_scenario() -> u64 {
    let mut h = Fnv::new();
    let cfg = McConfig {
        particles: 250,
        box_x: 5.0,
        box_z: 5.0,
        seed: 21,
        ..McConfig::default()
    };
    let mut mc = tapsim_suite::new_mc(&cfg).expect("valid config");
    let p = mc.pour().expect("pour");
    fold(&mut h, &mut mc, &p);
    for _ in 0..2 {
        let p = mc.tap(Tap::Lift { gamma: 0.25 }).expect("tap");
        fold(&mut h, &mut mc, &p);
    }
    let hot = McConfig {
        beta: 10.0,
        adapt: false,
        delta_tap: 0.03,
        max_trials: 1_000_000,
        seed: 22,
        ..cfg
    };
    let bed = mc.positions().to_vec();
    let mut mc = tapsim_suite::new_mc(&hot).expect("valid config");
    mc.set_positions(&bed).expect("bed is valid");
    let p = mc.tap(Tap::Lift { gamma: 0.25 }).expect("tap");
    fold(&mut h, &mut mc, &p);
    h.0
}

#[test]
fn narrow_box_is_bit_identical_to_the_pin() {
    let narrow = narrow_box_scenario();
    const NARROW: u64 = 0xb62d_2257_d0b3_8f65;
    assert_eq!(
        narrow, NARROW,
        "digest (actual vs expected): {narrow:#018x} vs {NARROW:#018x}"
    );
}

#[test]
fn trial_path_is_bit_identical_to_the_pin() {
    let (hard, poured) = hard_sphere_scenario();
    let finite = finite_beta_scenario(&poured);
    println!("hard-sphere digest {hard:#018x}, finite-beta digest {finite:#018x}");
    const HARD: u64 = 0xe11c_c332_dfe9_7ca9;
    const FINITE: u64 = 0x382d_9681_52f4_0702;
    assert_eq!(
        (hard, finite),
        (HARD, FINITE),
        "digests (actual, expected): hard {hard:#018x} vs {HARD:#018x}, finite {finite:#018x} vs {FINITE:#018x}"
    );
}
