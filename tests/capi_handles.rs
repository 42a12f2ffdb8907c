//! Handle hardening at the C boundary: a call on a simulation from inside another call on it (a
//! floor callback) is refused with `TAPSIM_ERR_REENTRANT` — `destroy` included, which would
//! otherwise free the memory the running call works on — and a `memcpy` of a simulation's
//! buffer is not a second simulation (`TAPSIM_ERR_BAD_HANDLE`).

use core::ffi::c_void;
use core::ptr::null_mut;

use tapsim::dmd::*;
use tapsim::mc::*;
use tapsim::*;

/// A DMD configuration of 8 spheres in a 4 d × 4 d box.
fn small_dmd() -> tapsim_dmd_config {
    let mut c = tapsim_dmd_config_default();
    c.particles = 8;
    c.box_x = 4.0;
    c.box_z = 4.0;
    c
}

/// A DMD simulation with 8 spheres resting apart just above the floor.
fn placed_dmd() -> *mut tapsim_dmd {
    let config = small_dmd();
    let mut sim = null_mut();
    let d = config.diameter;
    let mut p = Vec::new();
    for k in 0..8 {
        p.extend([
            (0.5 + (k % 4) as f64) * d,
            0.5 * d,
            (0.5 + 2.0 * (k / 4) as f64) * d,
        ]);
    }
    let zero = [0.0; 24];
    unsafe {
        assert_eq!(tapsim_dmd_create(&config, &mut sim), TAPSIM_OK);
        assert_eq!(
            tapsim_dmd_set_state(sim, p.as_ptr(), zero.as_ptr(), zero.as_ptr(), 24),
            TAPSIM_OK
        );
    }
    sim
}

fn dmd_hash(sim: *mut tapsim_dmd) -> u64 {
    let mut h = 0;
    assert_eq!(unsafe { tapsim_dmd_state_hash(sim, &mut h) }, TAPSIM_OK);
    h
}

/// What the callback tries on the simulation that is calling it, and on another one.
struct Probe {
    sim: *mut tapsim_dmd,
    other: *mut tapsim_dmd,
    snapshot: Vec<u8>,
    statuses: Vec<(&'static str, tapsim_status)>,
    other_status: tapsim_status,
}

unsafe extern "C" fn floor_probe(
    user: *mut c_void,
    _step: u64,
    y: *mut f64,
    ydot: *mut f64,
) -> i32 {
    let probe = unsafe { &mut *user.cast::<Probe>() };
    let sim = probe.sim;
    let mut h = 0u64;
    let mut m = core::mem::MaybeUninit::<tapsim_dmd_measures>::uninit();
    let zero = [0.0f64; 24];
    unsafe {
        let s = &mut probe.statuses;
        s.push((
            "snapshot_read",
            tapsim_dmd_snapshot_read(sim, probe.snapshot.as_ptr(), probe.snapshot.len()),
        ));
        s.push((
            "advance_path_callback",
            tapsim_dmd_advance_path_callback(sim, 1, Some(floor_probe), user, null_mut()),
        ));
        s.push(("state_hash", tapsim_dmd_state_hash(sim, &mut h)));
        s.push(("measure", tapsim_dmd_measure(sim, m.as_mut_ptr())));
        s.push(("cancel", tapsim_dmd_cancel(sim)));
        s.push((
            "set_velocities",
            tapsim_dmd_set_velocities(sim, zero.as_ptr(), zero.as_ptr(), 24),
        ));
        s.push(("destroy", tapsim_dmd_destroy(sim)));
        // Another simulation may be used from the callback.
        probe.other_status = tapsim_dmd_state_hash(probe.other, &mut h);
        *y = 0.0;
        *ydot = 0.0;
    }
    0
}

#[test]
fn a_callback_calling_back_into_its_own_simulation_is_refused() {
    let sim = placed_dmd();
    let other = placed_dmd();
    let mut size = 0;
    unsafe {
        assert_eq!(tapsim_dmd_snapshot_size(sim, &mut size), TAPSIM_OK);
    }
    let mut snapshot = vec![0u8; size];
    let mut written = 0;
    unsafe {
        assert_eq!(
            tapsim_dmd_snapshot_write(sim, snapshot.as_mut_ptr(), size, &mut written),
            TAPSIM_OK
        );
        assert_eq!(tapsim_dmd_begin_path(sim, 3, null_mut()), TAPSIM_OK);
    }
    let mut probe = Probe {
        sim,
        other,
        snapshot,
        statuses: Vec::new(),
        other_status: u32::MAX,
    };
    let user = (&mut probe as *mut Probe).cast::<c_void>();
    let status =
        unsafe { tapsim_dmd_advance_path_callback(sim, 3, Some(floor_probe), user, null_mut()) };
    assert_eq!(status, TAPSIM_OK);
    assert_eq!(
        probe.statuses.len(),
        3 * 7,
        "the callback ran once per step"
    );
    for (call, status) in &probe.statuses {
        assert_eq!(
            *status, TAPSIM_ERR_REENTRANT,
            "{call} from inside the callback"
        );
    }
    assert_eq!(probe.other_status, TAPSIM_OK);
    // The outer call took its 3 steps and the simulation is usable (and destroyable) afterwards.
    let mut m = core::mem::MaybeUninit::<tapsim_dmd_measures>::uninit();
    unsafe {
        assert_eq!(tapsim_dmd_measure(sim, m.as_mut_ptr()), TAPSIM_OK);
        assert_eq!(m.assume_init().steps, 3);
        assert_eq!(tapsim_dmd_destroy(sim), TAPSIM_OK);
        assert_eq!(tapsim_dmd_destroy(other), TAPSIM_OK);
    }
}

/// A refused re-entrant call changes nothing: the same callback that only returns the floor
/// gives the same state as the probing one.
#[test]
fn refused_reentrant_calls_change_nothing() {
    unsafe extern "C" fn plain(_: *mut c_void, _: u64, y: *mut f64, ydot: *mut f64) -> i32 {
        unsafe {
            *y = 0.0;
            *ydot = 0.0;
        }
        0
    }
    let (a, b, other) = (placed_dmd(), placed_dmd(), placed_dmd());
    unsafe {
        assert_eq!(tapsim_dmd_begin_path(a, 5, null_mut()), TAPSIM_OK);
        assert_eq!(tapsim_dmd_begin_path(b, 5, null_mut()), TAPSIM_OK);
        let mut probe = Probe {
            sim: a,
            other,
            snapshot: vec![0u8; 64],
            statuses: Vec::new(),
            other_status: 0,
        };
        let user = (&mut probe as *mut Probe).cast::<c_void>();
        let s = tapsim_dmd_advance_path_callback(a, 5, Some(floor_probe), user, null_mut());
        assert_eq!(s, TAPSIM_OK);
        let s = tapsim_dmd_advance_path_callback(b, 5, Some(plain), null_mut(), null_mut());
        assert_eq!(s, TAPSIM_OK);
        assert_eq!(dmd_hash(a), dmd_hash(b));
        for sim in [a, b, other] {
            assert_eq!(tapsim_dmd_destroy(sim), TAPSIM_OK);
        }
    }
}

#[test]
fn a_copied_mc_buffer_is_not_a_simulation() {
    let mut config = tapsim_mc_config_default();
    config.particles = 20;
    config.box_x = 4.0;
    config.box_z = 4.0;
    let mut need = 0;
    unsafe { assert_eq!(tapsim_mc_storage_size(&config, &mut need), TAPSIM_OK) };
    let mut a = vec![0u64; need.div_ceil(8)];
    let mut b = vec![0u64; need.div_ceil(8)];
    let mut sim = null_mut();
    unsafe {
        assert_eq!(
            tapsim_mc_init(a.as_mut_ptr().cast(), need, &config, &mut sim),
            TAPSIM_OK
        );
        assert_eq!(tapsim_mc_pour(sim, null_mut()), TAPSIM_OK);
    }
    let offset = sim as usize - a.as_ptr() as usize;
    b.copy_from_slice(&a);
    let copy = unsafe { b.as_mut_ptr().cast::<u8>().add(offset) }.cast::<tapsim_mc>();
    let mut h = 0u64;
    let mut before = 0u64;
    unsafe {
        assert_eq!(tapsim_mc_state_hash(sim, &mut before), TAPSIM_OK);
        assert_eq!(tapsim_mc_state_hash(copy, &mut h), TAPSIM_ERR_BAD_HANDLE);
        assert_eq!(
            tapsim_mc_tap(copy, TAPSIM_TAP_LIFT, 0.25, null_mut()),
            TAPSIM_ERR_BAD_HANDLE
        );
        assert_eq!(tapsim_mc_destroy(copy), TAPSIM_ERR_BAD_HANDLE);
        // The original was not driven through the copy.
        assert_eq!(tapsim_mc_state_hash(sim, &mut h), TAPSIM_OK);
    }
    assert_eq!(h, before);
}

#[test]
fn a_copied_dmd_handle_is_not_a_simulation() {
    let sim = placed_dmd();
    let mut need = 0;
    let config = small_dmd();
    unsafe { assert_eq!(tapsim_dmd_storage_size(&config, &mut need), TAPSIM_OK) };
    // The handle's bytes, copied to a buffer aligned like the original.
    let mut copy = vec![0u64; need.div_ceil(8) + 2];
    let start = copy.as_mut_ptr().cast::<u8>();
    let aligned = unsafe { start.add(start.align_offset(16)) };
    unsafe { core::ptr::copy_nonoverlapping(sim.cast::<u8>(), aligned, 256) };
    let copied = aligned.cast::<tapsim_dmd>();
    let mut h = 0;
    unsafe {
        assert_eq!(tapsim_dmd_state_hash(copied, &mut h), TAPSIM_ERR_BAD_HANDLE);
        assert_eq!(tapsim_dmd_destroy(copied), TAPSIM_ERR_BAD_HANDLE);
        assert_eq!(tapsim_dmd_destroy(sim), TAPSIM_OK);
    }
}
