//! A `#![no_std]` staticlib that links the tapsim kernel: it exists to fail to build if the
//! kernel ever needs `std` or `alloc`. [`tapsim_nostd_check_run`] drives a simulation over static
//! storage through pour, taps, advance, measure, profile, the state hash and a snapshot round
//! trip, so that every one of them is linked.
#![no_std]
#![deny(missing_docs)]

use core::panic::PanicInfo;
use core::sync::atomic::{AtomicBool, Ordering};

use tapsim_kernel::mc::{Mc, McConfig, Tap};
use tapsim_kernel::{Error, Storage};

/// Floats of static storage: enough for [`config`] (checked at run time).
const FLOATS: usize = 16 * 1024;
/// Words of static storage.
const WORDS: usize = 32 * 1024;
/// Bytes of the snapshot buffer.
const SNAPSHOT: usize = 4 * 1024;

static mut FLOAT_STORE: [f64; FLOATS] = [0.0; FLOATS];
static mut WORD_STORE: [u32; WORDS] = [0; WORDS];
static mut SNAPSHOT_STORE: [u8; SNAPSHOT] = [0; SNAPSHOT];
/// Set by the one call that may borrow the static storage.
static TAKEN: AtomicBool = AtomicBool::new(false);

fn config() -> McConfig {
    McConfig {
        particles: 64,
        box_x: 4.0,
        box_z: 4.0,
        seed: 3,
        ..McConfig::default()
    }
}

/// Runs a small simulation over static storage and returns its final state hash; 0 if the
/// storage is too small or a call failed, 1 if called a second time (the storage is lent once).
#[no_mangle]
pub extern "C" fn tapsim_nostd_check_run() -> u64 {
    if TAKEN.swap(true, Ordering::AcqRel) {
        return 1;
    }
    // SAFETY: `TAKEN` lets exactly one call through, so these are the only references to the
    // statics for the rest of the program.
    let (floats, words, snapshot) = unsafe {
        (
            &mut *core::ptr::addr_of_mut!(FLOAT_STORE),
            &mut *core::ptr::addr_of_mut!(WORD_STORE),
            &mut *core::ptr::addr_of_mut!(SNAPSHOT_STORE),
        )
    };
    run(floats, words, snapshot).unwrap_or(0)
}

fn run(floats: &mut [f64], words: &mut [u32], snapshot: &mut [u8]) -> Result<u64, Error> {
    let config = config();
    let mut mc = Mc::new(&config, Storage { floats, words })?;
    mc.pour()?;
    mc.tap(Tap::Lift { gamma: 0.25 })?;
    mc.tap(Tap::Dilate { lambda: 1.05 })?;
    mc.begin_tap(Tap::Lift { gamma: 0.25 })?;
    mc.advance(1000)?;
    let len = mc.write_snapshot(snapshot)?;
    mc.read_snapshot(&snapshot[..len])?;
    while mc.busy() {
        mc.advance(10_000)?;
    }
    let m = mc.measure()?;
    let mut profile = [0.0f64; 512];
    let bins = mc.profile(0.05, &mut profile)?;
    Ok(mc.state_hash() ^ m.trials ^ bins as u64)
}

#[panic_handler]
fn panic(_: &PanicInfo<'_>) -> ! {
    // No unwinding in a firmware build: stop here.
    loop {
        core::hint::spin_loop();
    }
}
