//! Zero allocation: a counting global allocator shows that pour, tap, advance, measure, profile,
//! the state hash and snapshots allocate nothing once the simulation and its buffers exist.
//!
//! Only allocations made by the test's own thread while it is armed are counted, so the test
//! harness and tests on other threads cannot disturb the count. Run in debug and release:
//! `cargo test --test no_alloc` and `cargo test --release --test no_alloc`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use tapsim_kernel::mc::{McConfig, Tap};
use tapsim_kernel::Error;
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
