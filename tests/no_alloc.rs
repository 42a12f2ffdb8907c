//! Zero allocation: a counting global allocator shows that pour, tap, advance, measure, profile,
//! the state hash and snapshots allocate nothing once the simulation and its buffers exist —
//! through the Rust API and through the C ABI (the `extern "C"` functions of `tapsim-capi`, called
//! here as a C host would, over a caller buffer).
//!
//! Only allocations made by the test's own thread while it is armed are counted, so the test
//! harness and tests on other threads cannot disturb the count. Run in debug and release:
//! `cargo test --test no_alloc` and `cargo test --release --test no_alloc`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use tapsim_kernel::dmd::{Dmd, DmdConfig};
use tapsim_kernel::mc::{McConfig, Tap};
use tapsim_kernel::{Error, Storage};
use tapsim_suite::new_mc;

struct Counting;

thread_local! {
    // Const-initialised and without destructors: touching them never allocates. Per thread, so
    // other tests running at the same time cannot disturb a count.
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    if ARMED.try_with(Cell::get).unwrap_or(false) {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
    }
}

// SAFETY: every call is forwarded unchanged to the system allocator; counting touches no memory
// that the allocation could alias.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        count();
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations (and frees) made by this thread while running `f`.
fn allocations_in<T>(f: impl FnOnce() -> T) -> (T, u64) {
    let start = ALLOCATIONS.with(Cell::get);
    ARMED.with(|a| a.set(true));
    let out = f();
    ARMED.with(|a| a.set(false));
    (out, ALLOCATIONS.with(Cell::get) - start)
}

#[test]
fn the_counter_sees_an_allocation() {
    // Without this the test below could pass with a counter that never counts.
    let (v, n) = allocations_in(|| std::hint::black_box(vec![1u8; 64]));
    drop(v);
    assert!(n >= 1, "counted {n} allocations of a Vec");
}

#[test]
fn simulation_calls_allocate_nothing() {
    // Set-up: the simulation's storage and every output buffer, allocated before arming.
    let config = McConfig {
        particles: 300,
        box_x: 5.0,
        box_z: 5.0,
        seed: 8,
        ..McConfig::default()
    };
    let mut mc = new_mc(&config).unwrap();
    let mut other = new_mc(&config).unwrap();
    let mut snapshot = vec![0u8; tapsim_kernel::mc::Mc::max_snapshot_size(&config).unwrap()];
    let mut damaged = snapshot.clone();
    let mut profile = vec![0.0f64; 4096];
    let mut positions = vec![[0.0f64; 3]; 300];

    let (result, n) = allocations_in(|| -> Result<u64, Error> {
        let mut sum = 0u64;
        mc.pour()?;
        mc.tap(Tap::Lift { gamma: 0.25 })?;
        mc.tap(Tap::Dilate { lambda: 1.05 })?;
        mc.begin_tap(Tap::Lift { gamma: 0.25 })?;
        let p = mc.advance(mc.sample_every() + 7)?;
        sum += p.trials;
        // Mid-settle: hash and snapshot, restore into another simulation.
        sum ^= mc.state_hash();
        let len = mc.write_snapshot(&mut snapshot)?;
        sum += mc.snapshot_size() as u64;
        other.read_snapshot(&snapshot[..len])?;
        damaged[..len].copy_from_slice(&snapshot[..len]);
        damaged[len / 2] ^= 1;
        sum += u64::from(other.read_snapshot(&damaged[..len]).is_err());
        sum += u64::from(other.read_snapshot(&snapshot[..len - 1]).is_err());
        while mc.busy() {
            mc.advance(100_000)?;
        }
        mc.cancel();
        let m = mc.measure()?;
        sum += m.trials;
        let bins = mc.profile_len(0.05)?;
        sum += mc.profile(0.05, &mut profile[..bins])? as u64;
        positions.copy_from_slice(mc.positions());
        other.cancel();
        other.set_positions(&positions)?;
        sum ^= other.state_hash();
        // A refused call allocates nothing either (an error value, no message).
        sum += u64::from(mc.begin_tap(Tap::Lift { gamma: -1.0 }).is_err());
        sum += u64::from(mc.advance(10).is_err());
        Ok(sum)
    });
    let sum = result.expect("the calls succeed");
    std::hint::black_box(sum);
    assert_eq!(n, 0, "simulation calls made {n} allocations or frees");
}

#[test]
fn dmd_calls_allocate_nothing() {
    // Set-up: two simulations over leaked storage and every output buffer, before arming.
    let config = DmdConfig {
        particles: 60,
        box_x: 4.0,
        box_z: 4.0,
        ..DmdConfig::default()
    };
    let new = || {
        let size = Dmd::storage_size(&config).unwrap();
        let floats = Box::leak(vec![0.0f64; size.floats].into_boxed_slice());
        let words = Box::leak(vec![0u32; size.words].into_boxed_slice());
        Dmd::new(&config, Storage { floats, words }).unwrap()
    };
    let (mut dmd, mut other) = (new(), new());
    let mut snapshot = vec![0u8; Dmd::max_snapshot_size(&config).unwrap()];
    let mut damaged = snapshot.clone();
    let mut profile = vec![0.0f64; 4096];
    let mut state = vec![[0.0f64; 3]; 3 * 60];

    let (result, n) = allocations_in(|| -> Result<u64, Error> {
        let mut sum = 0u64;
        dmd.pour()?;
        dmd.tap()?;
        dmd.begin_tap()?;
        sum += dmd.advance(150)?.used;
        // Mid-tap: hash and snapshot, restore into another simulation (busy or not).
        sum ^= dmd.state_hash();
        let len = dmd.write_snapshot(&mut snapshot)?;
        sum += dmd.snapshot_size() as u64;
        other.read_snapshot(&snapshot[..len])?;
        damaged[..len].copy_from_slice(&snapshot[..len]);
        damaged[len / 2] ^= 1;
        sum += u64::from(other.read_snapshot(&damaged[..len]).is_err());
        sum += u64::from(other.read_snapshot(&snapshot[..len - 1]).is_err());
        while !dmd.advance(10_000)?.done() {}
        other.advance(1_000)?;
        other.cancel();
        let m = dmd.measure()?;
        sum += m.steps;
        let bins = dmd.profile_len(0.05)?;
        sum += dmd.profile(0.05, &mut profile[..bins])? as u64;
        let (p, rest) = state.split_at_mut(60);
        let (v, w) = rest.split_at_mut(60);
        p.copy_from_slice(dmd.positions());
        v.copy_from_slice(dmd.velocities());
        w.copy_from_slice(dmd.angular_velocities());
        other.set_state(p, v, w)?;
        sum ^= other.state_hash();
        // Refused calls allocate nothing either.
        sum += u64::from(dmd.advance(10).is_err());
        sum += u64::from(dmd.read_snapshot(&snapshot[..10]).is_err());
        Ok(sum)
    });
    let sum = result.expect("the calls succeed");
    std::hint::black_box(sum);
    assert_eq!(n, 0, "DMD calls made {n} allocations or frees");
}

/// Counts a C call that did not return `TAPSIM_OK`. Inside the counted region nothing may panic or
/// format (that would allocate), so failures are counted there and asserted after disarming.
fn ok(status: tapsim::tapsim_status, failed: &mut u32) {
    if status != tapsim::TAPSIM_OK {
        *failed += 1;
    }
}

#[test]
fn c_abi_calls_allocate_nothing() {
    use core::ffi::c_void;
    use core::ptr::null_mut;
    use tapsim::mc::*;
    use tapsim::*;

    // Set-up: the configuration, the simulations' buffers and every output buffer.
    let mut config = tapsim_mc_config_default();
    config.particles = 300;
    config.box_x = 5.0;
    config.box_z = 5.0;
    config.seed = 8;
    let (mut need, mut max) = (0usize, 0usize);
    unsafe {
        assert_eq!(tapsim_mc_storage_size(&config, &mut need), TAPSIM_OK);
        assert_eq!(tapsim_mc_snapshot_max_size(&config, &mut max), TAPSIM_OK);
    }
    let mut buffer = vec![0u64; need.div_ceil(8)];
    let mut other_buffer = vec![0u64; need.div_ceil(8)];
    let mut snapshot = vec![0u8; max];
    let mut damaged = vec![0u8; max];
    let mut profile = vec![0.0f64; 4096];
    let mut positions = vec![0.0f64; 3 * 300];
    let (mut sim, mut other) = (null_mut(), null_mut());
    let mut progress = core::mem::MaybeUninit::<tapsim_mc_progress>::uninit();
    let mut measures = core::mem::MaybeUninit::<tapsim_mc_measures>::uninit();
    let mut info = core::mem::MaybeUninit::<tapsim_mc_info>::uninit();

    let ((failed, refused, sum), n) = allocations_in(|| unsafe {
        let (mut failed, mut refused, mut sum) = (0u32, 0u32, 0u64);
        let (mut hash, mut len, mut size, mut bins, mut written) = (0u64, 0, 0, 0, 0);
        let p = progress.as_mut_ptr();
        let f = &mut failed;
        ok(
            tapsim_mc_init(
                buffer.as_mut_ptr().cast::<c_void>(),
                need,
                &config,
                &mut sim,
            ),
            f,
        );
        ok(
            tapsim_mc_init(
                other_buffer.as_mut_ptr().cast::<c_void>(),
                need,
                &config,
                &mut other,
            ),
            f,
        );
        ok(tapsim_mc_pour(sim, p), f);
        ok(tapsim_mc_tap(sim, TAPSIM_TAP_LIFT, 0.25, p), f);
        ok(tapsim_mc_tap(sim, TAPSIM_TAP_DILATE, 1.05, p), f);
        ok(tapsim_mc_begin_tap(sim, TAPSIM_TAP_LIFT, 0.25, p), f);
        ok(tapsim_mc_get_info(sim, info.as_mut_ptr()), f);
        ok(
            tapsim_mc_advance(sim, (*info.as_ptr()).sample_every + 7, p),
            f,
        );
        // Mid-settle: hash and snapshot, restore into the other simulation.
        ok(tapsim_mc_state_hash(sim, &mut hash), f);
        sum ^= hash;
        ok(tapsim_mc_snapshot_size(sim, &mut size), f);
        ok(
            tapsim_mc_snapshot_write(sim, snapshot.as_mut_ptr(), snapshot.len(), &mut len),
            f,
        );
        sum += (size + len) as u64;
        ok(tapsim_mc_snapshot_read(other, snapshot.as_ptr(), len), f);
        ok(tapsim_mc_state_hash(other, &mut hash), f);
        sum ^= hash;
        damaged[..len].copy_from_slice(&snapshot[..len]);
        damaged[len / 2] ^= 1;
        refused += u32::from(
            tapsim_mc_snapshot_read(other, damaged.as_ptr(), len) == TAPSIM_ERR_SNAPSHOT_CORRUPT,
        );
        refused += u32::from(
            tapsim_mc_snapshot_read(other, snapshot.as_ptr(), len - 1)
                == TAPSIM_ERR_SNAPSHOT_TRUNCATED,
        );
        refused += u32::from(
            tapsim_mc_snapshot_write(sim, snapshot.as_mut_ptr(), len - 1, &mut written)
                == TAPSIM_ERR_BUFFER_TOO_SMALL,
        );
        loop {
            ok(tapsim_mc_advance(sim, 100_000, p), f);
            if (*p).done == 1 {
                break;
            }
        }
        ok(tapsim_mc_begin_settle(sim, p), f);
        ok(tapsim_mc_cancel(sim), f);
        ok(tapsim_mc_measure(sim, measures.as_mut_ptr()), f);
        sum += (*measures.as_ptr()).trials;
        ok(tapsim_mc_profile_len(sim, 0.05, &mut bins), f);
        ok(
            tapsim_mc_profile(sim, 0.05, profile.as_mut_ptr(), bins, &mut written),
            f,
        );
        sum += written as u64;
        ok(
            tapsim_mc_positions(sim, positions.as_mut_ptr(), positions.len(), &mut written),
            f,
        );
        ok(tapsim_mc_cancel(other), f);
        ok(
            tapsim_mc_set_positions(other, positions.as_ptr(), written),
            f,
        );
        ok(tapsim_mc_state_hash(other, &mut hash), f);
        sum ^= hash;
        // Refused calls allocate nothing either (a status, no message).
        refused += u32::from(
            tapsim_mc_begin_tap(sim, TAPSIM_TAP_LIFT, -1.0, p) == TAPSIM_ERR_INVALID_ARGUMENT,
        );
        refused += u32::from(tapsim_mc_advance(sim, 10, p) == TAPSIM_ERR_IDLE);
        refused += u32::from(tapsim_mc_state_hash(sim, null_mut()) == TAPSIM_ERR_NULL);
        (failed, refused, sum)
    });
    std::hint::black_box(sum);
    // The counter sees the C ABI's allocations: tapsim_mc_create allocates its buffer.
    let (_, created) = allocations_in(|| unsafe {
        let mut owned = null_mut();
        let s = tapsim_mc_create(&config, &mut owned);
        (s, tapsim_mc_destroy(owned))
    });
    assert!(created >= 2, "create and destroy counted {created}");
    assert_eq!(failed, 0, "{failed} C calls failed");
    assert_eq!(refused, 6, "a refusal gave the wrong status");
    assert_eq!(n, 0, "C ABI calls made {n} allocations or frees");
}

#[test]
fn dmd_c_abi_calls_allocate_nothing() {
    use core::ffi::c_void;
    use core::ptr::null_mut;
    use tapsim::dmd::*;
    use tapsim::*;

    // Set-up: the configuration, both simulations' buffers and every output buffer.
    let mut config = tapsim_dmd_config_default();
    config.particles = 60;
    config.box_x = 4.0;
    config.box_z = 4.0;
    let (mut need, mut max) = (0usize, 0usize);
    unsafe {
        assert_eq!(tapsim_dmd_storage_size(&config, &mut need), TAPSIM_OK);
        assert_eq!(tapsim_dmd_snapshot_max_size(&config, &mut max), TAPSIM_OK);
    }
    let mut buffer = vec![0u64; need.div_ceil(8)];
    let mut other_buffer = vec![0u64; need.div_ceil(8)];
    let mut snapshot = vec![0u8; max];
    let mut profile = vec![0.0f64; 4096];
    let (mut pos, mut vel, mut ang) = (vec![0.0f64; 180], vec![0.0f64; 180], vec![0.0f64; 180]);
    let (mut sim, mut other) = (null_mut(), null_mut());
    let mut progress = core::mem::MaybeUninit::<tapsim_dmd_progress>::uninit();
    let mut measures = core::mem::MaybeUninit::<tapsim_dmd_measures>::uninit();

    let ((failed, refused, sum), n) = allocations_in(|| unsafe {
        let (mut failed, mut refused, mut sum) = (0u32, 0u32, 0u64);
        let (mut hash, mut len, mut size, mut bins, mut written) = (0u64, 0, 0, 0, 0);
        let p = progress.as_mut_ptr();
        let f = &mut failed;
        let b = buffer.as_mut_ptr().cast::<c_void>();
        ok(tapsim_dmd_init(b, need, &config, &mut sim), f);
        let b = other_buffer.as_mut_ptr().cast::<c_void>();
        ok(tapsim_dmd_init(b, need, &config, &mut other), f);
        ok(tapsim_dmd_pour(sim, p), f);
        ok(tapsim_dmd_tap(sim, p), f);
        ok(tapsim_dmd_begin_tap(sim, p), f);
        ok(tapsim_dmd_advance(sim, 150, p), f);
        // Mid-tap: hash and snapshot, restore into the other simulation.
        ok(tapsim_dmd_state_hash(sim, &mut hash), f);
        sum ^= hash;
        ok(tapsim_dmd_snapshot_size(sim, &mut size), f);
        let out = snapshot.as_mut_ptr();
        ok(
            tapsim_dmd_snapshot_write(sim, out, snapshot.len(), &mut len),
            f,
        );
        sum += (size + len) as u64;
        ok(tapsim_dmd_snapshot_read(other, snapshot.as_ptr(), len), f);
        refused += u32::from(
            tapsim_dmd_snapshot_read(other, snapshot.as_ptr(), len - 1)
                == TAPSIM_ERR_SNAPSHOT_TRUNCATED,
        );
        loop {
            ok(tapsim_dmd_advance(sim, 10_000, p), f);
            if (*p).done == 1 {
                break;
            }
        }
        ok(tapsim_dmd_cancel(other), f);
        ok(tapsim_dmd_measure(sim, measures.as_mut_ptr()), f);
        sum += (*measures.as_ptr()).steps;
        ok(tapsim_dmd_profile_len(sim, 0.05, &mut bins), f);
        let out = profile.as_mut_ptr();
        ok(tapsim_dmd_profile(sim, 0.05, out, bins, &mut written), f);
        let which = [TAPSIM_DMD_POSITIONS, TAPSIM_DMD_VELOCITIES];
        ok(
            tapsim_dmd_get_vectors(sim, which[0], pos.as_mut_ptr(), 180, &mut written),
            f,
        );
        ok(
            tapsim_dmd_get_vectors(sim, which[1], vel.as_mut_ptr(), 180, &mut written),
            f,
        );
        let w = TAPSIM_DMD_ANGULAR_VELOCITIES;
        ok(
            tapsim_dmd_get_vectors(sim, w, ang.as_mut_ptr(), 180, &mut written),
            f,
        );
        ok(
            tapsim_dmd_set_state(other, pos.as_ptr(), vel.as_ptr(), ang.as_ptr(), 180),
            f,
        );
        ok(tapsim_dmd_state_hash(other, &mut hash), f);
        sum ^= hash;
        refused += u32::from(tapsim_dmd_advance(sim, 10, p) == TAPSIM_ERR_IDLE);
        (failed, refused, sum)
    });
    std::hint::black_box(sum);
    assert_eq!(failed, 0, "a DMD C call failed");
    assert_eq!(refused, 2, "a refusal gave the wrong status");
    assert_eq!(n, 0, "DMD C calls made {n} allocations or frees");
}
