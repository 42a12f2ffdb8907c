//! Deterministic replay: the golden state hash, snapshot round trips that continue bit for bit,
//! and snapshots that are truncated, corrupted, of another version or of another configuration
//! being refused with the target left untouched.

use tapsim_kernel::mc::{Mc, McConfig, Outcome, Tap};
use tapsim_kernel::snapshot::{self, fnv1a64, CHECKSUM_LEN, HEADER_LEN};
use tapsim_kernel::Error;
use tapsim_suite::{golden, new_mc};

const GAMMA: Tap = Tap::Lift { gamma: 0.25 };

/// The golden scenario's bed (`tapsim_suite::golden`, shared with the C golden test): 500
/// spheres in a 6 d × 6 d box.
fn small() -> McConfig {
    golden::config()
}

fn snapshot_of(mc: &Mc<'_>) -> Vec<u8> {
    let mut out = vec![0u8; mc.snapshot_size()];
    let n = mc.write_snapshot(&mut out).expect("write snapshot");
    assert_eq!(n, out.len());
    out
}

/// Runs the operation in progress to its end in slices of `slice` work units.
fn finish(mc: &mut Mc<'_>, slice: u64) {
    while mc.busy() {
        mc.advance(slice).expect("advance");
    }
}

/// Recomputes the checksum of a snapshot whose body a test edited on purpose.
fn reseal(bytes: &mut [u8]) {
    let body = bytes.len() - CHECKSUM_LEN;
    let sum = fnv1a64(&bytes[..body]);
    bytes[body..].copy_from_slice(&sum.to_le_bytes());
}

/// Payload offsets (the layout on `Mc::write_snapshot`), as offsets into the whole snapshot.
mod at {
    use super::HEADER_LEN;
    pub const PLACED: usize = HEADER_LEN + 4;
    pub const RNG_STREAM: usize = HEADER_LEN + 40;
    pub const DELTA: usize = HEADER_LEN + 56;
    pub const PHASE: usize = HEADER_LEN + 64;
    pub const OPERATION: usize = HEADER_LEN + 76;
    pub const OUTCOME: usize = HEADER_LEN + 80;
    pub const SETTLE_ACCEPTED: usize = HEADER_LEN + 92;
    pub const TRIALS: usize = HEADER_LEN + 132;
    pub const TAPS: usize = HEADER_LEN + 148;
    pub const CENTERS: usize = HEADER_LEN + 164;
}

/// A labelled edit of a snapshot's bytes.
type Edit = Box<dyn Fn(&mut Vec<u8>)>;

fn put_u32(bytes: &mut [u8], at: usize, v: u32) {
    bytes[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

fn put_u64(bytes: &mut [u8], at: usize, v: u64) {
    bytes[at..at + 8].copy_from_slice(&v.to_le_bytes());
}

fn get_f64(bytes: &[u8], at: usize) -> f64 {
    f64::from_le_bytes(bytes[at..at + 8].try_into().unwrap())
}

fn put_f64(bytes: &mut [u8], at: usize, v: f64) {
    put_u64(bytes, at, v.to_bits());
}

/// Everything observable about a simulation, to show a refused call changed nothing.
#[derive(Debug, PartialEq)]
struct Fingerprint {
    hash: u64,
    snapshot: Vec<u8>,
    config: McConfig,
    busy: bool,
}

fn fingerprint(mc: &Mc<'_>) -> Fingerprint {
    Fingerprint {
        hash: mc.state_hash(),
        snapshot: snapshot_of(mc),
        config: *mc.config(),
        busy: mc.busy(),
    }
}

// ---- golden ---------------------------------------------------------------------------------

// The golden values live in `tapsim_suite::golden`: `tests/capi_examples.rs` checks that the same
// scenario through the C ABI reaches them too. Runs in debug and in release.
const GOLDEN_HASH: u64 = golden::HASH;
const GOLDEN_FRACTION_BITS: u64 = golden::FRACTION_BITS;
const GOLDEN_TRIALS: u64 = golden::TRIALS;
const GOLDEN_SNAPSHOT: (usize, u64) = golden::SNAPSHOT;

#[test]
fn golden_hash_of_pour_and_five_taps() {
    let mut mc = new_mc(&small()).unwrap();
    let pour = mc.pour().unwrap();
    assert_eq!(pour.outcome, Outcome::Converged, "{pour:?}");
    for k in 0..golden::TAPS {
        let tap = mc
            .tap(Tap::Lift {
                gamma: golden::GAMMA,
            })
            .unwrap();
        assert_eq!(tap.outcome, Outcome::Converged, "tap {k}: {tap:?}");
    }
    let m = mc.measure().unwrap();
    let (hash, v) = (mc.state_hash(), m.bed.bulk_fraction);
    println!(
        "hash {hash:#018x} v {v} ({:#018x}) trials {}",
        v.to_bits(),
        m.trials
    );
    assert!(
        hash == GOLDEN_HASH && v.to_bits() == GOLDEN_FRACTION_BITS && m.trials == GOLDEN_TRIALS,
        "golden scenario changed:\n  hash   actual {hash:#018x} expected {GOLDEN_HASH:#018x}\n  \
         v      actual {v} ({:#018x}) expected {} ({GOLDEN_FRACTION_BITS:#018x})\n  \
         trials actual {} expected {GOLDEN_TRIALS}",
        v.to_bits(),
        f64::from_bits(GOLDEN_FRACTION_BITS),
        m.trials,
    );
    let snap = snapshot_of(&mc);
    let actual = (snap.len(), fnv1a64(&snap));
    assert!(
        actual == GOLDEN_SNAPSHOT,
        "golden snapshot changed: actual ({}, {:#018x}) expected ({}, {:#018x})",
        actual.0,
        actual.1,
        GOLDEN_SNAPSHOT.0,
        GOLDEN_SNAPSHOT.1
    );
}

#[test]
fn snapshot_sizes_follow_the_layout() {
    for n in [500u32, 3456] {
        let config = McConfig {
            particles: n,
            ..McConfig::default()
        };
        let expected = HEADER_LEN + 164 + 24 * n as usize + CHECKSUM_LEN;
        assert_eq!(Mc::max_snapshot_size(&config), Ok(expected), "N = {n}");
        let mc = new_mc(&config).unwrap();
        // Nothing placed yet: only the fixed part.
        assert_eq!(mc.snapshot_size(), HEADER_LEN + 164 + CHECKSUM_LEN);
    }
}

#[test]
fn hash_is_independent_of_slicing_and_sensitive_to_the_seed() {
    let run = |seed: u64, slice: u64| {
        let mut mc = new_mc(&McConfig { seed, ..small() }).unwrap();
        mc.begin_pour().unwrap();
        finish(&mut mc, slice);
        mc.begin_tap(GAMMA).unwrap();
        finish(&mut mc, slice);
        mc.state_hash()
    };
    let whole = run(3, u64::MAX);
    assert_eq!(run(3, 99_991), whole);
    assert_ne!(run(4, u64::MAX), whole);
}

// ---- restore then continue -------------------------------------------------------------------

/// Continues `a` (the uninterrupted run) and `b` (restored from a snapshot of `a`) the same way and
/// checks they agree bit for bit: the finished operation, one more tap, and a λ-tap.
fn continue_both(a: &mut Mc<'_>, b: &mut Mc<'_>) {
    assert_eq!(b.state_hash(), a.state_hash(), "hash right after restore");
    finish(a, u64::MAX);
    finish(b, 77_777);
    assert_eq!(b.positions(), a.positions());
    a.tap(GAMMA).unwrap();
    b.tap(GAMMA).unwrap();
    a.tap(Tap::Dilate { lambda: 1.05 }).unwrap();
    b.tap(Tap::Dilate { lambda: 1.05 }).unwrap();
    assert_eq!(b.positions(), a.positions());
    assert_eq!(b.measure().unwrap(), a.measure().unwrap());
    assert_eq!(b.state_hash(), a.state_hash());
    assert_eq!(snapshot_of(b), snapshot_of(a));
}

/// A target in some unrelated state (other seed, mid-tap) to restore into.
fn busy_target(config: &McConfig) -> Mc<'static> {
    let mut t = new_mc(&McConfig {
        seed: config.seed ^ 0x5555,
        stream: 9,
        ..*config
    })
    .unwrap();
    t.pour().unwrap();
    t.begin_tap(GAMMA).unwrap();
    t.advance(5_000).unwrap();
    t
}

#[test]
fn restore_between_taps_continues_bit_for_bit() {
    let mut a = new_mc(&small()).unwrap();
    a.pour().unwrap();
    a.tap(GAMMA).unwrap();
    let snap = snapshot_of(&a);
    let mut b = busy_target(&small());
    b.read_snapshot(&snap).unwrap();
    assert_eq!(
        b.config(),
        a.config(),
        "seed and stream come from the snapshot"
    );
    assert!(!b.busy());
    continue_both(&mut a, &mut b);
}

#[test]
fn restore_mid_settle_continues_bit_for_bit() {
    for (label, begin) in [("pour", None), ("tap", Some(GAMMA))] {
        let mut a = new_mc(&small()).unwrap();
        match begin {
            None => {
                a.begin_pour().unwrap();
                // Through the placement, into the settle.
                while a.advance(1_000).unwrap().trials == 0 {}
            }
            Some(tap) => {
                a.pour().unwrap();
                a.begin_tap(tap).unwrap();
            }
        }
        // Off every event boundary, two samples in (a settle needs three to converge).
        let k = a.sample_every() + a.adapt_every() / 3 + 17;
        let p = a.advance(k).unwrap();
        assert_eq!(p.outcome, Outcome::Running, "{label}: settle ended early");
        let snap = snapshot_of(&a);
        // Into a fresh simulation, and into one mid-tap whose neighbour lists are live (they
        // must not survive the restore).
        let mut fresh = new_mc(&small()).unwrap();
        let mut busy = busy_target(&small());
        for b in [&mut fresh, &mut busy] {
            let mut a = new_mc(&small()).unwrap();
            a.read_snapshot(&snap).unwrap();
            b.read_snapshot(&snap).unwrap();
            assert!(b.busy(), "{label}");
            continue_both(&mut a, b);
        }
    }
}

#[test]
fn restore_mid_placement_continues_bit_for_bit() {
    let mut a = new_mc(&small()).unwrap();
    a.begin_pour().unwrap();
    let p = a.advance(321).unwrap();
    assert!(p.placed > 0 && p.placed < 500 && p.trials == 0, "{p:?}");
    let snap = snapshot_of(&a);
    assert_eq!(snap.len(), 204 + 24 * p.placed as usize);
    let mut b = busy_target(&small());
    b.read_snapshot(&snap).unwrap();
    assert_eq!(b.positions(), a.positions());
    continue_both(&mut a, &mut b);
}

#[test]
fn restore_of_a_fresh_simulation() {
    let a = new_mc(&small()).unwrap();
    let mut b = busy_target(&small());
    b.read_snapshot(&snapshot_of(&a)).unwrap();
    assert_eq!(b.state_hash(), a.state_hash());
    assert!(b.positions().is_empty());
    assert_eq!(b.measure().err(), Some(Error::Empty));
}

#[test]
fn restore_at_random_points_of_a_run_continues_bit_for_bit() {
    // A smaller bed so that many restore points are cheap; the points are drawn from a seeded
    // stream and land in placements, settles and between operations alike.
    let config = McConfig {
        particles: 120,
        box_x: 4.0,
        box_z: 4.0,
        seed: 77,
        ..McConfig::default()
    };
    let script = |mc: &mut Mc<'_>, step: usize| match step {
        0 => mc.begin_pour().map(drop),
        1 => mc.begin_tap(GAMMA).map(drop),
        _ => mc.begin_tap(Tap::Dilate { lambda: 1.1 }).map(drop),
    };
    let run_from = |mc: &mut Mc<'_>, mut step: usize| loop {
        finish(mc, u64::MAX);
        if step == 3 {
            return mc.state_hash();
        }
        script(mc, step).unwrap();
        step += 1;
    };
    let uninterrupted = run_from(&mut new_mc(&config).unwrap(), 0);
    let mut x = 0x2545_f491_4f6c_dd1d_u64;
    for point in 0..12 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let mut a = new_mc(&config).unwrap();
        let mut step = 0;
        // Walk to a random work count, then snapshot wherever the run is.
        let mut budget = x % 3_000_000;
        loop {
            if !a.busy() {
                if step == 3 {
                    break;
                }
                script(&mut a, step).unwrap();
                step += 1;
            }
            let used = a.advance(budget.min(250_000)).unwrap().used;
            budget -= used.min(budget);
            if budget == 0 {
                break;
            }
        }
        let snap = snapshot_of(&a);
        let mut b = new_mc(&config).unwrap();
        b.read_snapshot(&snap).unwrap();
        assert_eq!(b.state_hash(), a.state_hash(), "point {point}");
        assert_eq!(run_from(&mut b, step), uninterrupted, "point {point}");
    }
}

// ---- refusals -------------------------------------------------------------------------------

/// A mid-settle snapshot (every field in use) and a target in another state.
fn snapshot_and_target() -> (Vec<u8>, Mc<'static>) {
    let mut a = new_mc(&small()).unwrap();
    a.pour().unwrap();
    a.tap(GAMMA).unwrap();
    a.begin_tap(GAMMA).unwrap();
    a.advance(a.sample_every() + 4_321).unwrap();
    (snapshot_of(&a), busy_target(&small()))
}

/// Reads `bytes` into `target` and checks it was refused with `expected` (any error if `None`)
/// and that `target` did not change.
fn refused(target: &mut Mc<'_>, before: &Fingerprint, bytes: &[u8], expected: Option<Error>) {
    let r = target.read_snapshot(bytes);
    match expected {
        Some(e) => assert_eq!(r, Err(e)),
        None => assert!(r.is_err(), "accepted a damaged snapshot"),
    }
    assert_eq!(&fingerprint(target), before, "target changed");
}

#[test]
fn every_flipped_byte_is_refused_and_the_target_untouched() {
    let (snap, mut target) = snapshot_and_target();
    let before = fingerprint(&target);
    let mut bad = snap.clone();
    for i in 0..snap.len() {
        for mask in [0xff_u8, 0x01, 0x80] {
            bad[i] ^= mask;
            let r = target.read_snapshot(&bad);
            assert!(r.is_err(), "byte {i} ^ {mask:#04x} accepted");
            bad[i] ^= mask;
            assert_eq!(fingerprint(&target), before, "byte {i} changed the target");
        }
    }
    assert_eq!(fingerprint(&target), before);
    // The intact snapshot still reads: the loop restored every byte.
    target.read_snapshot(&snap).unwrap();
}

#[test]
fn random_multi_byte_damage_is_refused() {
    let (snap, mut target) = snapshot_and_target();
    let before = fingerprint(&target);
    // A small xorshift: the test's own, seeded, reproducible stream.
    let mut x = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    for attempt in 0..3_000 {
        let mut bad = snap.clone();
        let hits = 1 + next() % 8;
        for _ in 0..hits {
            let i = (next() % snap.len() as u64) as usize;
            bad[i] ^= 1 + (next() % 255) as u8;
        }
        if bad == snap {
            continue;
        }
        refused(&mut target, &before, &bad, None);
        if attempt % 500 == 0 {
            assert_eq!(fingerprint(&target), before, "attempt {attempt}");
        }
    }
    assert_eq!(fingerprint(&target), before);
}

#[test]
fn every_truncation_is_refused_and_an_extension_too() {
    let (snap, mut target) = snapshot_and_target();
    let before = fingerprint(&target);
    for len in 0..snap.len() {
        refused(
            &mut target,
            &before,
            &snap[..len],
            Some(Error::SnapshotTruncated),
        );
    }
    let mut longer = snap.clone();
    longer.push(0);
    refused(&mut target, &before, &longer, Some(Error::SnapshotCorrupt));
    assert_eq!(fingerprint(&target), before);
}

#[test]
fn wrong_version_and_engine_are_refused_with_their_own_status() {
    let (snap, mut target) = snapshot_and_target();
    let before = fingerprint(&target);
    let mut bad = snap.clone();
    put_u32(&mut bad, 8, snapshot::FORMAT_VERSION + 1);
    // Refused even with a valid checksum, and even without one (a later format may differ).
    refused(&mut target, &before, &bad, Some(Error::SnapshotVersion));
    reseal(&mut bad);
    refused(&mut target, &before, &bad, Some(Error::SnapshotVersion));
    let mut bad = snap.clone();
    put_u32(&mut bad, 12, snapshot::ENGINE_DMD);
    reseal(&mut bad);
    refused(
        &mut target,
        &before,
        &bad,
        Some(Error::SnapshotIncompatible),
    );
    let mut bad = snap.clone();
    bad[0] = b'X';
    reseal(&mut bad);
    refused(&mut target, &before, &bad, Some(Error::SnapshotCorrupt));
    assert_eq!(fingerprint(&target), before);
}

#[test]
fn incompatible_configurations_are_refused() {
    let (snap, _) = snapshot_and_target();
    let base = small();
    let others = [
        McConfig {
            particles: 499,
            ..base
        },
        McConfig { box_x: 6.5, ..base },
        McConfig { beta: 50.0, ..base },
        McConfig {
            delta_tap: 0.2,
            ..base
        },
        McConfig {
            sample_interval: 999_999,
            ..base
        },
        McConfig { passes: 3, ..base },
    ];
    for config in others {
        let mut target = new_mc(&config).unwrap();
        let before = fingerprint(&target);
        refused(
            &mut target,
            &before,
            &snap,
            Some(Error::SnapshotIncompatible),
        );
        assert_eq!(fingerprint(&target), before);
    }
    // Seed and stream do not change the dynamics: another seed's simulation reads it.
    let mut other_seed = new_mc(&McConfig {
        seed: 1,
        stream: 4,
        ..base
    })
    .unwrap();
    other_seed.read_snapshot(&snap).unwrap();
    assert_eq!(other_seed.config(), &base);
}

#[test]
fn values_out_of_range_are_refused_even_with_a_valid_checksum() {
    let (snap, mut target) = snapshot_and_target();
    let before = fingerprint(&target);
    let lx = small().box_x;
    let c0 = at::CENTERS;
    let c1 = at::CENTERS + 24;
    let edits: Vec<(&str, Edit)> = vec![
        ("placed > N", Box::new(|b| put_u32(b, at::PLACED, 501))),
        (
            "placed != centers",
            Box::new(|b| put_u32(b, at::PLACED, 499)),
        ),
        ("phase 3", Box::new(|b| put_u32(b, at::PHASE, 3))),
        ("operation 4", Box::new(|b| put_u32(b, at::OPERATION, 4))),
        ("outcome 6", Box::new(|b| put_u32(b, at::OUTCOME, 6))),
        (
            "settling but done",
            Box::new(|b| put_u32(b, at::OUTCOME, 1)),
        ),
        ("delta NaN", Box::new(|b| put_f64(b, at::DELTA, f64::NAN))),
        ("delta < 0", Box::new(|b| put_f64(b, at::DELTA, -0.1))),
        ("delta huge", Box::new(|b| put_f64(b, at::DELTA, 3.0))),
        (
            "stream top bit",
            Box::new(|b| b[at::RNG_STREAM + 15] |= 0x80),
        ),
        (
            "accepted > trials",
            Box::new(|b| put_u64(b, at::SETTLE_ACCEPTED, u64::MAX)),
        ),
        (
            "trials near overflow",
            Box::new(|b| put_u64(b, at::TRIALS, u64::MAX)),
        ),
        ("x NaN", Box::new(move |b| put_f64(b, c0, f64::NAN))),
        ("x = Lx", Box::new(move |b| put_f64(b, c0, lx))),
        ("x < 0", Box::new(move |b| put_f64(b, c0, -1e-9))),
        ("y below R", Box::new(move |b| put_f64(b, c0 + 8, 0.49))),
        (
            "y infinite",
            Box::new(move |b| put_f64(b, c0 + 8, f64::INFINITY)),
        ),
        (
            "overlap",
            Box::new(move |b| {
                let y = get_f64(b, c1 + 8);
                b.copy_within(c1..c1 + 24, c0);
                put_f64(b, c0 + 8, y + 0.5);
            }),
        ),
    ];
    for (label, edit) in &edits {
        let mut bad = snap.clone();
        edit(&mut bad);
        reseal(&mut bad);
        assert_ne!(bad, snap, "{label}");
        let r = target.read_snapshot(&bad);
        assert_eq!(r, Err(Error::SnapshotCorrupt), "{label}");
        assert_eq!(fingerprint(&target), before, "{label}: target changed");
    }
    // The refusals (some after the slot cells were refilled and rebuilt) left no trace on the
    // target's future: it continues exactly like a twin that never saw them.
    let mut twin = busy_target(&small());
    finish(&mut target, u64::MAX);
    finish(&mut twin, u64::MAX);
    target.tap(GAMMA).unwrap();
    twin.tap(GAMMA).unwrap();
    assert_eq!(target.state_hash(), twin.state_hash());
}

#[test]
fn hash_sees_each_part_of_a_restored_state() {
    let (snap, mut target) = snapshot_and_target();
    target.read_snapshot(&snap).unwrap();
    let base = target.state_hash();
    let top = (0..500)
        .max_by(|&i, &j| {
            let y = |k: usize| get_f64(&snap, at::CENTERS + 24 * k + 8);
            y(i).total_cmp(&y(j))
        })
        .unwrap();
    let yt = at::CENTERS + 24 * top + 8;
    let edits: Vec<(&str, Edit)> = vec![
        // Raising the highest sphere can overlap nothing.
        (
            "a center",
            Box::new(move |b| {
                let y = get_f64(b, yt);
                put_f64(b, yt, y + 0.25)
            }),
        ),
        (
            "delta",
            Box::new(|b| {
                let d = get_f64(b, at::DELTA);
                put_f64(b, at::DELTA, d * 0.5)
            }),
        ),
        (
            "taps",
            Box::new(|b| {
                let taps = u64::from(b[at::TAPS]);
                put_u64(b, at::TAPS, taps + 1)
            }),
        ),
        ("rng state", Box::new(|b| b[HEADER_LEN + 24] ^= 1)),
        ("rng stream", Box::new(|b| b[at::RNG_STREAM] ^= 2)),
    ];
    for (label, edit) in &edits {
        let mut changed = snap.clone();
        edit(&mut changed);
        reseal(&mut changed);
        target.read_snapshot(&changed).unwrap();
        assert_ne!(target.state_hash(), base, "{label}");
        target.read_snapshot(&snap).unwrap();
        assert_eq!(target.state_hash(), base);
    }
}

#[test]
fn short_output_buffer_is_refused_and_not_written() {
    let (snap, target) = snapshot_and_target();
    let mut out = vec![0xa5u8; snap.len() - 1];
    assert_eq!(target.write_snapshot(&mut out), Err(Error::BufferTooSmall));
    assert!(out.iter().all(|&b| b == 0xa5));
}
