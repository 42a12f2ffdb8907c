//! The panic handler of a no_std build (without the default `std` feature): the firmware build
//! of `libtapsim.a`, for hosts without an operating system or heap.
//!
//! With `std`, the boundary catches every panic (`TAPSIM_ERR_PANIC`). Without it nothing can catch
//! one, so a panic — a bug in tapsim: every bad input is refused with a status — stops the program
//! here: the handler executes the target's trap instruction, as C's `abort()` would but without
//! needing a C library (SIGILL on a hosted system; a fault the firmware's handler sees on bare
//! metal). Build with `panic = "abort"` (`.ci/firmware.sh`), so no unwinder is needed either.
//!
//! A staticlib must contain a panic handler, and Cargo builds every crate type of this crate, so
//! the handler lives here rather than in the host. A no_std Rust program with its own handler
//! should depend on `tapsim-kernel` rather than on this crate.

use core::panic::PanicInfo;

#[panic_handler]
fn panic(_: &PanicInfo<'_>) -> ! {
    trap()
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
fn trap() -> ! {
    // SAFETY: `ud2` raises an invalid-opcode exception; it touches no memory and never returns.
    unsafe { core::arch::asm!("ud2", options(noreturn, nomem, nostack)) }
}

#[cfg(any(target_arch = "arm", target_arch = "aarch64"))]
fn trap() -> ! {
    // SAFETY: as above: `udf` is the permanently undefined instruction.
    unsafe { core::arch::asm!("udf #0", options(noreturn, nomem, nostack)) }
}

#[cfg(any(target_arch = "riscv32", target_arch = "riscv64"))]
fn trap() -> ! {
    // SAFETY: as above: `unimp` is the architecture's defined illegal instruction.
    unsafe { core::arch::asm!("unimp", options(noreturn, nomem, nostack)) }
}

#[cfg(not(any(
    target_arch = "x86",
    target_arch = "x86_64",
    target_arch = "arm",
    target_arch = "aarch64",
    target_arch = "riscv32",
    target_arch = "riscv64"
)))]
fn trap() -> ! {
    loop {
        core::hint::spin_loop();
    }
}
