//! DMD replay: the state hash and snapshots. A golden scenario pins the hash and v; a snapshot
//! restored mid-pour, mid-tap and into a busy target continues bit for bit like the uninterrupted
//! run; every damaged, truncated, foreign or incompatible snapshot is refused with the target
//! unchanged. Runs in debug and release (`cargo test --test dmd_replay [--release]`).

use tapsim_kernel::dmd::{Dmd, DmdConfig, Outcome};
use tapsim_kernel::mc::McConfig;
use tapsim_kernel::snapshot::{fnv1a64, CHECKSUM_LEN, HEADER_LEN};
use tapsim_kernel::{Error, Storage};

fn new_dmd(config: &DmdConfig) -> Dmd<'static> {
    let size = Dmd::storage_size(config).expect("valid config");
    let floats = Box::leak(vec![0.0f64; size.floats].into_boxed_slice());
    let words = Box::leak(vec![0u32; size.words].into_boxed_slice());
    Dmd::new(config, Storage { floats, words }).expect("storage")
}

fn small() -> DmdConfig {
    DmdConfig {
        particles: 60,
        box_x: 4.0,
        box_z: 4.0,
        ..DmdConfig::default()
    }
}

fn snapshot(sim: &Dmd<'_>) -> Vec<u8> {
    let mut out = vec![0u8; sim.snapshot_size()];
    assert_eq!(sim.write_snapshot(&mut out), Ok(out.len()));
    out
}

/// Every bit of the dynamic state visible through the API, and the snapshot bytes.
fn bits(sim: &Dmd<'_>) -> (Vec<u64>, Vec<u8>) {
    (tapsim_suite::dmd_bits(sim), snapshot(sim))
}

/// Runs the current operation to its end.
fn finish(sim: &mut Dmd<'_>) {
    while !sim.advance(u64::MAX).unwrap().done() {}
}

/// The golden scenario: 200 spheres in a 5 d × 5 d box (paper material and tap), poured, then
/// two paper taps. A change of the hash means a change of the dynamics (or of the hash order).
#[test]
fn golden_state_hash() {
    const HASH: u64 = 0x2d92_5065_0dee_7246;
    const V: [f64; 3] = [0.625_651_5, 0.634_884_5, 0.641_001_2];
    let config = DmdConfig {
        particles: 200,
        box_x: 5.0,
        box_z: 5.0,
        seed: 7,
        ..DmdConfig::default()
    };
    let mut sim = new_dmd(&config);
    let p = sim.pour().unwrap();
    assert_eq!(p.outcome, Outcome::Settled, "{p:?}");
    let mut v = vec![sim.measure().unwrap().bed.bulk_fraction];
    for _ in 0..2 {
        sim.tap().unwrap();
        v.push(sim.measure().unwrap().bed.bulk_fraction);
    }
    let hash = sim.state_hash();
    assert_eq!(
        hash,
        HASH,
        "golden hash: actual {hash:#018x} v {v:?} steps {}, expected {HASH:#018x} v {V:?}",
        sim.steps()
    );
    for (a, e) in v.iter().zip(V) {
        assert!((a - e).abs() < 5e-5, "v {a} against {e}");
    }
}

/// Restores a snapshot taken `steps` steps into the operation `begin` starts, into a fresh target
/// and into a busy one, and checks both continue exactly as the uninterrupted run.
fn restore_continues(prepare: fn(&mut Dmd<'static>), begin: fn(&mut Dmd<'static>), steps: u64) {
    let config = small();
    let mut whole = new_dmd(&config);
    prepare(&mut whole);
    begin(&mut whole);
    whole.advance(steps).unwrap();
    assert!(whole.busy());
    if whole.positions().iter().any(|p| p[1] != 0.0) {
        // Contact history is in use wherever the bed touches (not mid-flight).
        let m = whole.measure().unwrap();
        println!(
            "{steps} steps in: {} pair, {} floor contacts",
            m.pair_contacts, m.floor_contacts
        );
    }
    let saved = snapshot(&whole);
    let hash = whole.state_hash();
    assert!(saved.len() <= Dmd::max_snapshot_size(&config).unwrap());

    let mut fresh = new_dmd(&DmdConfig {
        seed: 99,
        stream: 5,
        ..config
    });
    fresh.read_snapshot(&saved).unwrap();
    assert_eq!(fresh.state_hash(), hash);
    assert_eq!(fresh.config().seed, config.seed);

    // A busy target: another pour, some steps in.
    let mut busy = new_dmd(&config);
    busy.begin_pour().unwrap();
    busy.advance(777).unwrap();
    busy.read_snapshot(&saved).unwrap();
    assert_eq!(busy.state_hash(), hash);
    assert_eq!(bits(&busy), bits(&fresh));

    finish(&mut whole);
    finish(&mut fresh);
    // Sliced differently too.
    while !busy.advance(1234).unwrap().done() {}
    let expected = bits(&whole);
    assert_eq!(bits(&fresh), expected, "fresh target");
    assert_eq!(bits(&busy), expected, "busy target");
    assert_eq!(fresh.state_hash(), whole.state_hash());
    assert_eq!(fresh.measure().unwrap(), whole.measure().unwrap());
    // And the next tap as well.
    for sim in [&mut whole, &mut fresh, &mut busy] {
        sim.tap().unwrap();
    }
    assert_eq!(bits(&fresh), bits(&whole));
    assert_eq!(bits(&busy), bits(&whole));
}

#[test]
fn restore_mid_tap_continues_bit_for_bit() {
    // In the lift (contacts with the moving floor) and in the rest.
    for steps in [100, 3_000, 20_000] {
        restore_continues(
            |s| {
                s.pour().unwrap();
            },
            |s| {
                s.begin_tap().unwrap();
            },
            steps,
        );
    }
}

#[test]
fn restore_mid_pour_continues_bit_for_bit() {
    restore_continues(
        |_| {},
        |s| {
            s.begin_pour().unwrap();
        },
        15_000,
    );
}

#[test]
fn restore_mid_run_and_idle_states() {
    restore_continues(
        |s| {
            s.pour().unwrap();
        },
        |s| {
            s.begin_run(5_000).unwrap();
        },
        1_001,
    );
    // An idle, never-poured simulation round-trips too, and a fresh target of it stays empty.
    let config = small();
    let empty = new_dmd(&config);
    let saved = snapshot(&empty);
    let mut target = new_dmd(&config);
    target.pour().unwrap();
    target.read_snapshot(&saved).unwrap();
    assert_eq!(target.state_hash(), empty.state_hash());
    assert_eq!(target.measure(), Err(Error::Empty));
}

#[test]
fn sizes_and_short_buffers() {
    let config = small();
    let mut sim = new_dmd(&config);
    assert_eq!(sim.snapshot_size(), 192 + 128 * 60);
    sim.pour().unwrap();
    let m = sim.measure().unwrap();
    let (p, f) = (m.pair_contacts as usize, m.floor_contacts as usize);
    assert!(p > 0 && f > 0);
    assert_eq!(sim.snapshot_size(), 192 + 128 * 60 + 60 * p + 56 * f);
    assert_eq!(
        Dmd::max_snapshot_size(&config),
        Ok(192 + (184 + 60 * 16) * 60)
    );
    assert!(Dmd::max_snapshot_size(&DmdConfig {
        particles: 0,
        ..config
    })
    .is_err());
    let mut short = vec![0xa5u8; sim.snapshot_size() - 1];
    assert_eq!(sim.write_snapshot(&mut short), Err(Error::BufferTooSmall));
    assert!(short.iter().all(|&b| b == 0xa5), "a refused write wrote");
}

/// A poured bed tapped part-way, the snapshot of it, and a busy target with its hash.
fn damaged_setup() -> (Vec<u8>, Dmd<'static>, u64) {
    let config = small();
    let mut sim = new_dmd(&config);
    sim.pour().unwrap();
    sim.begin_tap().unwrap();
    // Early in the lift, while the floor still pushes the bed: pair and floor contacts in use.
    sim.advance(60).unwrap();
    let m = sim.measure().unwrap();
    assert!(m.pair_contacts > 0 && m.floor_contacts > 0, "{m:?}");
    let saved = snapshot(&sim);
    let mut target = new_dmd(&config);
    target.pour().unwrap();
    target.begin_tap().unwrap();
    target.advance(100).unwrap();
    let hash = target.state_hash();
    (saved, target, hash)
}

#[test]
fn every_flipped_byte_and_truncation_is_refused() {
    let (saved, mut target, hash) = damaged_setup();
    let mut bad = saved.clone();
    for k in 0..bad.len() {
        for mask in [0x01u8, 0x80] {
            bad[k] ^= mask;
            let e = target.read_snapshot(&bad);
            assert!(e.is_err(), "byte {k} mask {mask:#x} accepted");
            bad[k] ^= mask;
        }
    }
    for len in 0..saved.len() {
        let e = target.read_snapshot(&saved[..len]).unwrap_err();
        assert!(matches!(e, Error::SnapshotTruncated), "length {len}: {e:?}");
    }
    let mut long = saved.clone();
    long.push(0);
    assert_eq!(target.read_snapshot(&long), Err(Error::SnapshotCorrupt));
    assert_eq!(
        target.state_hash(),
        hash,
        "a refused snapshot changed the target"
    );
    // The target still runs on as it would have.
    target.advance(10).unwrap();
}

#[test]
fn wrong_version_engine_or_config_is_refused() {
    let (saved, mut target, hash) = damaged_setup();
    let mut version = saved.clone();
    version[8] = 2;
    assert_eq!(target.read_snapshot(&version), Err(Error::SnapshotVersion));

    // An MC snapshot.
    let mut mc = tapsim_suite::new_mc(&McConfig {
        particles: 20,
        box_x: 4.0,
        box_z: 4.0,
        ..McConfig::default()
    })
    .unwrap();
    mc.pour().unwrap();
    let mut foreign = vec![0u8; mc.snapshot_size()];
    mc.write_snapshot(&mut foreign).unwrap();
    assert_eq!(
        target.read_snapshot(&foreign),
        Err(Error::SnapshotIncompatible)
    );
    // An MC target refuses a DMD snapshot.
    let mc_hash = mc.state_hash();
    assert_eq!(mc.read_snapshot(&saved), Err(Error::SnapshotIncompatible));
    assert_eq!(mc.state_hash(), mc_hash);

    // Another configuration (friction), or another N.
    for other in [
        DmdConfig {
            friction: 0.2,
            ..small()
        },
        DmdConfig {
            particles: 61,
            ..small()
        },
    ] {
        let mut sim = new_dmd(&other);
        sim.pour().unwrap();
        let theirs = snapshot(&sim);
        assert_eq!(
            target.read_snapshot(&theirs),
            Err(Error::SnapshotIncompatible)
        );
    }
    assert_eq!(target.state_hash(), hash);
}

/// Rewrites a value inside the payload and re-seals the checksum: the value checks, not the
/// checksum, must refuse it.
fn resealed(saved: &[u8], offset: usize, bytes: &[u8]) -> Vec<u8> {
    let mut bad = saved.to_vec();
    let at = HEADER_LEN + offset;
    bad[at..at + bytes.len()].copy_from_slice(bytes);
    let end = bad.len() - CHECKSUM_LEN;
    let sum = fnv1a64(&bad[..end]).to_le_bytes();
    bad[end..].copy_from_slice(&sum);
    bad
}

#[test]
fn values_out_of_range_are_refused_under_a_valid_checksum() {
    let (saved, mut target, hash) = damaged_setup();
    let n = 60;
    let vectors = 152;
    let counts = vectors + 120 * n;
    let flags = counts + 4 * n;
    let pairs = flags + 4 * n;
    // The first particle with a pair contact, and where its first contact starts.
    let count = |i: usize| {
        u32::from_le_bytes(
            saved[HEADER_LEN + counts + 4 * i..][..4]
                .try_into()
                .unwrap(),
        ) as usize
    };
    let first = (0..n).find(|&i| count(i) > 0).unwrap();
    let contact = pairs + 60 * (0..first).map(count).sum::<usize>();
    let cases: Vec<(&str, usize, Vec<u8>)> = vec![
        ("particles", 0, 61u32.to_le_bytes().to_vec()),
        ("placed", 4, 2u32.to_le_bytes().to_vec()),
        ("floor NaN", 56, f64::NAN.to_le_bytes().to_vec()),
        ("phase", 88, 9u32.to_le_bytes().to_vec()),
        ("phase idle while running", 88, 0u32.to_le_bytes().to_vec()),
        ("operation", 124, 1u32.to_le_bytes().to_vec()),
        ("outcome", 128, 7u32.to_le_bytes().to_vec()),
        ("tap past its end", 132, 1_000_000u64.to_le_bytes().to_vec()),
        ("op steps above steps", 72, 1u64.to_le_bytes().to_vec()),
        ("kinetic", 140, (-1.0f64).to_le_bytes().to_vec()),
        ("armed", 148, 3u32.to_le_bytes().to_vec()),
        ("tap duration", 108, 0.0f64.to_le_bytes().to_vec()),
        ("x outside", vectors, (-1e-3f64).to_le_bytes().to_vec()),
        (
            "velocity inf",
            vectors + 24,
            f64::INFINITY.to_le_bytes().to_vec(),
        ),
        ("torque NaN", vectors + 112, f64::NAN.to_le_bytes().to_vec()),
        ("count", counts, 17u32.to_le_bytes().to_vec()),
        ("floor flag", flags, 2u32.to_le_bytes().to_vec()),
        (
            "partner low",
            contact,
            (first as u32).to_le_bytes().to_vec(),
        ),
        ("partner high", contact, 60u32.to_le_bytes().to_vec()),
        ("alpha_max", contact + 4, (-1.0f64).to_le_bytes().to_vec()),
        ("sign", contact + 4 + 48, 0.5f64.to_le_bytes().to_vec()),
    ];
    for (label, offset, bytes) in cases {
        let bad = resealed(&saved, offset, &bytes);
        assert_eq!(
            target.read_snapshot(&bad),
            Err(Error::SnapshotCorrupt),
            "{label}"
        );
    }
    if count(first) > 1 {
        // A repeated partner.
        let j = &saved[HEADER_LEN + contact..][..4];
        let bad = resealed(&saved, contact + 60, j);
        assert_eq!(target.read_snapshot(&bad), Err(Error::SnapshotCorrupt));
    }
    assert_eq!(target.state_hash(), hash);
    // The unchanged snapshot resealed is still accepted: the cases above failed for their values.
    target
        .read_snapshot(&resealed(&saved, 0, &60u32.to_le_bytes()))
        .unwrap();
}

#[test]
fn hash_sees_state_but_not_the_seed() {
    let config = small();
    let mut a = new_dmd(&config);
    let mut b = new_dmd(&DmdConfig {
        seed: config.seed,
        ..config
    });
    assert_eq!(a.state_hash(), b.state_hash());
    a.pour().unwrap();
    assert_ne!(a.state_hash(), b.state_hash());
    b.pour().unwrap();
    assert_eq!(a.state_hash(), b.state_hash());
    // One step changes it; velocities alone change it.
    let h = a.state_hash();
    a.run(1).unwrap();
    assert_ne!(a.state_hash(), h);
    let h = a.state_hash();
    let mut v = a.velocities().to_vec();
    v[5][0] += 1e-12;
    let w = a.angular_velocities().to_vec();
    a.set_velocities(&v, &w).unwrap();
    assert_ne!(a.state_hash(), h);
    // Another seed gives another pour; a seed change alone after restoring does not.
    let mut c = new_dmd(&DmdConfig { seed: 4, ..config });
    c.pour().unwrap();
    assert_ne!(c.state_hash(), b.state_hash());
    assert_eq!(
        Dmd::config_digest(&DmdConfig {
            seed: 4,
            stream: 9,
            ..config
        }),
        Dmd::config_digest(&config)
    );
    assert_ne!(
        Dmd::config_digest(&DmdConfig {
            pour_friction: 0.5,
            ..config
        }),
        Dmd::config_digest(&config)
    );
}
