//! Every state the C boundary accepts can be stepped, saved and restored: the range of every DMD
//! state value (`tapsim_dmd_get_limits`) is refused with `TAPSIM_ERR_OUT_OF_RANGE` at every entry —
//! `set_state`, `set_velocities`, path table rows, callback values, `snapshot_read` — and the
//! snapshot a simulation writes is one it reads; MC centers are bounded by the height limit
//! (2²⁰ d); periodic wrapping keeps 0 ≤ x < L for moves of many box sides.

use core::ffi::c_void;
use core::ptr::null_mut;

use tapsim::dmd::*;
use tapsim::mc::*;
use tapsim::*;
use tapsim_kernel::snapshot::{fnv1a64, CHECKSUM_LEN, HEADER_LEN};

const N: usize = 8;

fn small_dmd() -> tapsim_dmd_config {
    let mut c = tapsim_dmd_config_default();
    c.particles = N as u32;
    c.box_x = 4.0;
    c.box_z = 4.0;
    c
}

/// 8 spheres resting apart on the floor, at rest; returns the simulation and its centers.
fn placed_dmd() -> (*mut tapsim_dmd, Vec<f64>) {
    let config = small_dmd();
    let d = config.diameter;
    let mut p = Vec::new();
    for k in 0..N {
        p.extend([
            (0.5 + (k % 4) as f64) * d,
            0.5 * d,
            (0.5 + 2.0 * (k / 4) as f64) * d,
        ]);
    }
    let zero = [0.0; 3 * N];
    let mut sim = null_mut();
    unsafe {
        assert_eq!(tapsim_dmd_create(&config, &mut sim), TAPSIM_OK);
        assert_eq!(
            tapsim_dmd_set_state(sim, p.as_ptr(), zero.as_ptr(), zero.as_ptr(), 3 * N),
            TAPSIM_OK
        );
    }
    (sim, p)
}

fn limits(sim: *mut tapsim_dmd) -> tapsim_dmd_limits {
    let mut l = core::mem::MaybeUninit::uninit();
    unsafe {
        assert_eq!(tapsim_dmd_get_limits(sim, l.as_mut_ptr()), TAPSIM_OK);
        l.assume_init()
    }
}

fn hash(sim: *mut tapsim_dmd) -> u64 {
    let mut h = 0;
    assert_eq!(unsafe { tapsim_dmd_state_hash(sim, &mut h) }, TAPSIM_OK);
    h
}

fn snapshot(sim: *mut tapsim_dmd) -> Vec<u8> {
    let mut size = 0;
    let mut written = 0;
    unsafe {
        assert_eq!(tapsim_dmd_snapshot_size(sim, &mut size), TAPSIM_OK);
        let mut out = vec![0u8; size];
        assert_eq!(
            tapsim_dmd_snapshot_write(sim, out.as_mut_ptr(), size, &mut written),
            TAPSIM_OK
        );
        out
    }
}

fn measures(sim: *mut tapsim_dmd) -> tapsim_dmd_measures {
    let mut m = core::mem::MaybeUninit::uninit();
    unsafe {
        assert_eq!(tapsim_dmd_measure(sim, m.as_mut_ptr()), TAPSIM_OK);
        m.assume_init()
    }
}

#[test]
fn the_limits_follow_from_the_radius_and_the_time_step() {
    let (sim, _) = placed_dmd();
    let config = small_dmd();
    let mut dt = 0.0;
    unsafe { assert_eq!(tapsim_dmd_time_step(sim, &mut dt), TAPSIM_OK) };
    let l = limits(sim);
    assert_eq!(l.speed, 0.5 * config.diameter / dt);
    assert_eq!(l.spin, 1.0 / dt);
    assert_eq!(l.height, 1_048_576.0 * config.diameter);
    // The paper's taps move the floor at a π/τ ≈ 0.42 m/s, far inside the range.
    assert!(config.tap_amplitude * std::f64::consts::PI / config.tap_duration < 1e-2 * l.speed);
    unsafe { tapsim_dmd_destroy(sim) };
}

#[test]
fn velocities_and_spins_beyond_the_limits_are_refused_everywhere() {
    let (sim, p) = placed_dmd();
    let l = limits(sim);
    let before = hash(sim);
    let zero = [0.0; 3 * N];
    let mut v = zero;
    for (value, status) in [
        (1e300, TAPSIM_ERR_OUT_OF_RANGE),
        (l.speed * (1.0 + 1e-15), TAPSIM_ERR_OUT_OF_RANGE),
        (-l.speed * 2.0, TAPSIM_ERR_OUT_OF_RANGE),
    ] {
        v[4] = value;
        unsafe {
            assert_eq!(
                tapsim_dmd_set_velocities(sim, v.as_ptr(), zero.as_ptr(), 3 * N),
                status
            );
            assert_eq!(
                tapsim_dmd_set_state(sim, p.as_ptr(), v.as_ptr(), zero.as_ptr(), 3 * N),
                status
            );
        }
        assert_eq!(hash(sim), before, "a refusal changed the state ({value})");
    }
    for value in [2.0 * l.spin, 1e300] {
        v[4] = value;
        unsafe {
            assert_eq!(
                tapsim_dmd_set_velocities(sim, zero.as_ptr(), v.as_ptr(), 3 * N),
                TAPSIM_ERR_OUT_OF_RANGE
            );
        }
        assert_eq!(
            hash(sim),
            before,
            "a refusal changed the state (spin {value})"
        );
    }
    // A center above the height limit.
    let mut high = p.clone();
    high[1] = 2.0 * l.height;
    unsafe {
        assert_eq!(
            tapsim_dmd_set_state(sim, high.as_ptr(), zero.as_ptr(), zero.as_ptr(), 3 * N),
            TAPSIM_ERR_OUT_OF_RANGE
        );
    }
    assert_eq!(hash(sim), before);
    unsafe { tapsim_dmd_destroy(sim) };
}

/// The case: the largest accepted velocities and spins round-trip through the
/// simulation's own snapshot; stepped, every state either round-trips too or — if the dynamics
/// carried it out of the range — is refused by both the writer and the next step, unchanged.
#[test]
fn every_accepted_state_round_trips_through_its_own_snapshot() {
    let (sim, _) = placed_dmd();
    let (other, _) = placed_dmd();
    let l = limits(sim);
    let velocities = |fraction: f64| {
        let (mut v, mut w) = ([0.0; 3 * N], [0.0; 3 * N]);
        for i in 0..N {
            // Sideways, neighbours towards each other, and spinning.
            v[3 * i] = if i % 2 == 0 {
                fraction * l.speed
            } else {
                -fraction * l.speed
            };
            w[3 * i + 2] = fraction * l.spin;
        }
        (v, w)
    };
    let round_trip = |sim: *mut tapsim_dmd| {
        let saved = snapshot(sim);
        let h = hash(sim);
        unsafe {
            assert_eq!(
                tapsim_dmd_snapshot_read(other, saved.as_ptr(), saved.len()),
                TAPSIM_OK
            );
            assert_eq!(hash(other), h);
            assert_eq!(
                tapsim_dmd_snapshot_read(sim, saved.as_ptr(), saved.len()),
                TAPSIM_OK
            );
        }
        assert_eq!(hash(sim), h);
        let m = measures(sim);
        assert!(m.kinetic_translational.is_finite() && m.kinetic_rotational.is_finite());
    };
    let (v, w) = velocities(1.0);
    unsafe {
        assert_eq!(
            tapsim_dmd_set_velocities(sim, v.as_ptr(), w.as_ptr(), 3 * N),
            TAPSIM_OK
        );
    }
    round_trip(sim);
    let (v, w) = velocities(0.5);
    let config = small_dmd();
    let side = config.box_x * config.diameter;
    unsafe {
        assert_eq!(
            tapsim_dmd_set_velocities(sim, v.as_ptr(), w.as_ptr(), 3 * N),
            TAPSIM_OK
        );
        assert_eq!(tapsim_dmd_begin_run(sim, 40, null_mut()), TAPSIM_OK);
        for _ in 0..40 {
            assert_eq!(tapsim_dmd_advance(sim, 1, null_mut()), TAPSIM_OK);
            let mut out = [0.0; 3 * N];
            let mut written = 0;
            assert_eq!(
                tapsim_dmd_get_vectors(
                    sim,
                    TAPSIM_DMD_POSITIONS,
                    out.as_mut_ptr(),
                    3 * N,
                    &mut written
                ),
                TAPSIM_OK
            );
            for c in out.chunks(3) {
                assert!(
                    (0.0..side).contains(&c[0]) && (0.0..side).contains(&c[2]),
                    "{c:?}"
                );
                assert!(c.iter().all(|x| x.is_finite()));
            }
            let mut size = 0;
            assert_eq!(tapsim_dmd_snapshot_size(sim, &mut size), TAPSIM_OK);
            let mut out = vec![0u8; size];
            match tapsim_dmd_snapshot_write(sim, out.as_mut_ptr(), size, &mut written) {
                TAPSIM_OK => round_trip(sim),
                status => {
                    assert_eq!(status, TAPSIM_ERR_OUT_OF_RANGE);
                    let h = hash(sim);
                    assert_eq!(
                        tapsim_dmd_advance(sim, 1, null_mut()),
                        TAPSIM_ERR_OUT_OF_RANGE
                    );
                    assert_eq!(hash(sim), h);
                    break;
                }
            }
        }
        tapsim_dmd_destroy(sim);
        tapsim_dmd_destroy(other);
    }
}

#[test]
fn floor_rows_and_callback_values_beyond_the_limits_are_refused() {
    let (sim, _) = placed_dmd();
    let l = limits(sim);
    unsafe { assert_eq!(tapsim_dmd_begin_path(sim, 4, null_mut()), TAPSIM_OK) };
    let before = hash(sim);
    for row in [
        [1e200, 0.0],
        [0.0, 1e200],
        [0.0, -2.0 * l.speed],
        [1.5 * l.height, 0.0],
    ] {
        let table = [0.0, 0.0, row[0], row[1], 0.0, 0.0, 0.0, 0.0];
        let status =
            unsafe { tapsim_dmd_advance_path_table(sim, 4, table.as_ptr(), 4, null_mut()) };
        assert_eq!(status, TAPSIM_ERR_OUT_OF_RANGE, "{row:?}");
        assert_eq!(hash(sim), before, "{row:?}");
    }
    unsafe extern "C" fn far(user: *mut c_void, _: u64, y: *mut f64, ydot: *mut f64) -> i32 {
        unsafe {
            *y = *user.cast::<f64>();
            *ydot = 0.0;
        }
        0
    }
    let mut y = 1e200;
    let status = unsafe {
        tapsim_dmd_advance_path_callback(sim, 4, Some(far), (&mut y as *mut f64).cast(), null_mut())
    };
    assert_eq!(status, TAPSIM_ERR_OUT_OF_RANGE);
    assert_eq!(hash(sim), before);
    // In range, the same path runs.
    y = 1e-4;
    let status = unsafe {
        tapsim_dmd_advance_path_callback(sim, 4, Some(far), (&mut y as *mut f64).cast(), null_mut())
    };
    assert_eq!(status, TAPSIM_OK);
    unsafe { tapsim_dmd_destroy(sim) };
}

#[test]
fn a_tap_faster_than_the_speed_limit_is_refused() {
    let (sim, _) = placed_dmd();
    let l = limits(sim);
    let before = hash(sim);
    // a π/τ above the speed limit: a = 1 m in τ = 1 ms.
    let status = unsafe { tapsim_dmd_begin_tap_with(sim, 1.0, 1e-3, 0.0, null_mut()) };
    assert!(std::f64::consts::PI / 1e-3 > l.speed);
    assert_eq!(status, TAPSIM_ERR_OUT_OF_RANGE);
    assert_eq!(hash(sim), before);
    unsafe { tapsim_dmd_destroy(sim) };
}

/// Rewrites 8 bytes of a snapshot's payload and re-seals the checksum.
fn resealed(saved: &[u8], offset: usize, value: f64) -> Vec<u8> {
    let mut bad = saved.to_vec();
    let at = HEADER_LEN + offset;
    bad[at..at + 8].copy_from_slice(&value.to_le_bytes());
    let end = bad.len() - CHECKSUM_LEN;
    let sum = fnv1a64(&bad[..end]).to_le_bytes();
    bad[end..].copy_from_slice(&sum);
    bad
}

#[test]
fn a_snapshot_beyond_the_limits_is_refused_with_the_same_status() {
    let (sim, _) = placed_dmd();
    let l = limits(sim);
    let saved = snapshot(sim);
    let before = hash(sim);
    // Payload offsets (see Dmd::write_snapshot): floor 56 and 64, particle 0 at 152.
    for (what, offset, value) in [
        ("floor height", 56, 2.0 * l.height),
        ("floor speed", 64, 2.0 * l.speed),
        ("center height", 152 + 8, 2.0 * l.height),
        ("velocity", 152 + 24, 1e300),
        ("spin", 152 + 48 + 16, 2.0 * l.spin),
        // A force or torque that would overflow the next half kick (found by tests/capi_fuzz.rs:
        // the step turned ω into −inf).
        ("force", 152 + 72, 1e300),
        ("torque", 152 + 96 + 8, -f64::MAX),
        ("force at its limit ×2", 152 + 80, 2.0 * l.force),
    ] {
        let bad = resealed(&saved, offset, value);
        let status = unsafe { tapsim_dmd_snapshot_read(sim, bad.as_ptr(), bad.len()) };
        assert_eq!(status, TAPSIM_ERR_OUT_OF_RANGE, "{what}");
        assert_eq!(hash(sim), before, "{what}");
    }
    unsafe { tapsim_dmd_destroy(sim) };
}

fn small_mc() -> tapsim_mc_config {
    let mut c = tapsim_mc_config_default();
    c.particles = 20;
    c.box_x = 4.0;
    c.box_z = 4.0;
    c
}

#[test]
fn mc_centers_above_the_height_limit_are_refused() {
    let config = small_mc();
    let mut sim = null_mut();
    unsafe {
        assert_eq!(tapsim_mc_create(&config, &mut sim), TAPSIM_OK);
        assert_eq!(tapsim_mc_pour(sim, null_mut()), TAPSIM_OK);
    }
    let mut p = vec![0.0; 60];
    let mut written = 0;
    let (mut before, mut after) = (0, 0);
    unsafe {
        assert_eq!(
            tapsim_mc_positions(sim, p.as_mut_ptr(), 60, &mut written),
            TAPSIM_OK
        );
        assert_eq!(tapsim_mc_state_hash(sim, &mut before), TAPSIM_OK);
        for (y, status) in [
            (1e300, TAPSIM_ERR_OUTSIDE_BOX),
            (1_048_576.5, TAPSIM_ERR_OUTSIDE_BOX),
            (1_048_576.0, TAPSIM_OK),
        ] {
            let mut q = p.clone();
            q[1] = y;
            assert_eq!(tapsim_mc_set_positions(sim, q.as_ptr(), 60), status, "{y}");
            if status != TAPSIM_OK {
                assert_eq!(tapsim_mc_state_hash(sim, &mut after), TAPSIM_OK);
                assert_eq!(after, before);
            }
        }
        // The accepted bed (a sphere at the limit) snapshots and restores.
        let mut size = 0;
        assert_eq!(tapsim_mc_snapshot_size(sim, &mut size), TAPSIM_OK);
        let mut out = vec![0u8; size];
        assert_eq!(
            tapsim_mc_snapshot_write(sim, out.as_mut_ptr(), size, &mut written),
            TAPSIM_OK
        );
        assert_eq!(tapsim_mc_state_hash(sim, &mut before), TAPSIM_OK);
        assert_eq!(
            tapsim_mc_snapshot_read(sim, out.as_ptr(), written),
            TAPSIM_OK
        );
        assert_eq!(tapsim_mc_state_hash(sim, &mut after), TAPSIM_OK);
        assert_eq!(after, before);
        tapsim_mc_destroy(sim);
    }
}

/// A λ-tap with a height-proportional amplitude moves spheres sideways by many box sides: every
/// center stays in [0, L) and none is teleported to exactly 0 (the old wrap's failure).
#[test]
fn mc_lateral_moves_of_many_box_sides_wrap() {
    let mut config = small_mc();
    config.lateral_amplitude = TAPSIM_LATERAL_HEIGHT_PROPORTIONAL;
    config.grid_height = 2000.0;
    config.max_trials = 1;
    let mut sim = null_mut();
    let mut p = vec![0.0; 60];
    let mut written = 0;
    unsafe {
        assert_eq!(tapsim_mc_create(&config, &mut sim), TAPSIM_OK);
        assert_eq!(tapsim_mc_pour(sim, null_mut()), TAPSIM_OK);
        // λ = 200: amplitudes (λ − 1) y of hundreds of d against a 4 d box.
        assert_eq!(
            tapsim_mc_tap(sim, TAPSIM_TAP_DILATE, 200.0, null_mut()),
            TAPSIM_OK
        );
        assert_eq!(
            tapsim_mc_positions(sim, p.as_mut_ptr(), 60, &mut written),
            TAPSIM_OK
        );
        tapsim_mc_destroy(sim);
    }
    for c in p.chunks(3) {
        assert!(
            (0.0..4.0).contains(&c[0]) && (0.0..4.0).contains(&c[2]),
            "{c:?}"
        );
        assert!(c[0] != 0.0 && c[2] != 0.0, "teleported to 0: {c:?}");
    }
}
