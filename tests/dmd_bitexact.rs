//! The DMD engine's results are pinned bit for bit: speed work on the contact loop may change the
//! memory layout or skip unused work, never the floating-point operations or their order, unless
//! it says so and records new digests here (a new golden; the commit that does says why). The
//! digests were first recorded at e13440c (the engine as it landed), renewed by the issue-7 speed
//! work (own cube root, reciprocal multiplies, fused contact search; see benches/README.md) and by
//! the issue-13 friction fix (a capped tangential force takes the direction of the elastic trial,
//! docs/model.md §2). A fixed small scenario (a pour, then two paper taps on 200 spheres) ends in
//! an FNV-1a 64 digest of every position, velocity and angular velocity, the contact forces, the
//! floor, the step count and the whole contact history (pairs in index order, then the floor
//! contacts). Any change of the engine's arithmetic changes the digest.

use tapsim_kernel::dmd::{Dmd, DmdConfig, Outcome};
use tapsim_kernel::Storage;

fn new_dmd(config: &DmdConfig) -> Dmd<'static> {
    let size = Dmd::storage_size(config).expect("valid config");
    let floats = Box::leak(vec![0.0f64; size.floats].into_boxed_slice());
    let words = Box::leak(vec![0u32; size.words].into_boxed_slice());
    Dmd::new(config, Storage { floats, words }).expect("storage")
}

/// FNV-1a 64 over the little-endian bytes of each word.
fn fnv(words: impl IntoIterator<Item = u64>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for w in words {
        for b in w.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// Every bit of the dynamic state visible through the API, history included.
fn digest(sim: &Dmd<'_>) -> u64 {
    let mut out: Vec<u64> = Vec::new();
    for v in [
        sim.positions(),
        sim.velocities(),
        sim.angular_velocities(),
        sim.forces(),
    ] {
        out.extend(v.iter().flatten().map(|x| x.to_bits()));
    }
    let f = sim.floor();
    out.extend([f.height.to_bits(), f.velocity.to_bits(), sim.steps()]);
    let n = sim.positions().len();
    for i in 0..n {
        for j in i + 1..n {
            if let Some(h) = sim.pair_history(i, j) {
                out.extend([i as u64, j as u64]);
                out.extend(h.store().map(f64::to_bits));
            }
        }
    }
    for i in 0..n {
        if let Some(h) = sim.floor_history(i) {
            out.push(i as u64);
            out.extend(h.store().map(f64::to_bits));
        }
    }
    fnv(out)
}

/// 200 spheres in a 5 d × 5 d box (about 8 d deep), seed 20261212; the pour capped at 30 000
/// steps (≈ 0.25 s: the bed has landed and still rings), then two paper taps. About 1.3×10⁷
/// particle-steps.
fn config() -> DmdConfig {
    DmdConfig {
        particles: 200,
        box_x: 5.0,
        box_z: 5.0,
        max_pour_steps: 30_000,
        seed: 20_261_212,
        ..DmdConfig::default()
    }
}

/// Digests after the pour, after tap 1, after tap 2.
const GOLDEN: [u64; 3] = [
    0xefbc_2715_9ac4_6dc8,
    0xf743_5ca8_9087_13e1,
    0xfe02_9d44_d2dc_bc55,
];

#[test]
fn pour_and_two_taps_keep_their_bits() {
    let mut sim = new_dmd(&config());
    let mut got = Vec::new();
    let p = sim.pour().expect("pour");
    assert_eq!(p.outcome, Outcome::Capped, "the pour is capped by design");
    got.push(digest(&sim));
    for _ in 0..2 {
        let p = sim.tap().expect("tap");
        assert_eq!(p.outcome, Outcome::Done);
        got.push(digest(&sim));
    }
    let hex: Vec<String> = got.iter().map(|h| format!("{h:#018x}")).collect();
    assert_eq!(got, GOLDEN, "digests now: {hex:?}");
}
