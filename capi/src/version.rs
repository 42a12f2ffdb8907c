//! The library version. Cargo's version is the one source: the numbers below mirror it for the
//! header (cbindgen needs literals) and the build fails if they ever differ from it.

use core::ffi::{c_char, CStr};

/// Major version of this header. Compare with `tapsim_version_number()` at start-up.
pub const TAPSIM_VERSION_MAJOR: u32 = 0;
/// Minor version of this header.
pub const TAPSIM_VERSION_MINOR: u32 = 1;
/// Patch version of this header.
pub const TAPSIM_VERSION_PATCH: u32 = 0;
/// This header's version as one number: `(MAJOR << 16) | (MINOR << 8) | PATCH`.
pub const TAPSIM_VERSION_NUMBER: u32 =
    (TAPSIM_VERSION_MAJOR << 16) | (TAPSIM_VERSION_MINOR << 8) | TAPSIM_VERSION_PATCH;

/// Component `index` (0 = major) of a `MAJOR.MINOR.PATCH[-pre][+build]` version string.
const fn component(version: &str, index: usize) -> u32 {
    let bytes = version.as_bytes();
    let (mut i, mut part, mut value) = (0, 0, 0u32);
    while i < bytes.len() {
        let b = bytes[i];
        if b == b'.' {
            part += 1;
        } else if b.is_ascii_digit() {
            if part == index {
                value = value * 10 + (b - b'0') as u32;
            }
        } else {
            break;
        }
        i += 1;
    }
    value
}

const CARGO_VERSION: &str = env!("CARGO_PKG_VERSION");
const VERSION_STRING: &CStr =
    match CStr::from_bytes_with_nul(concat!(env!("CARGO_PKG_VERSION"), "\0").as_bytes()) {
        Ok(s) => s,
        Err(_) => panic!("the version has a NUL byte"),
    };
const _: () = assert!(
    TAPSIM_VERSION_MAJOR == component(CARGO_VERSION, 0)
        && TAPSIM_VERSION_MINOR == component(CARGO_VERSION, 1)
        && TAPSIM_VERSION_PATCH == component(CARGO_VERSION, 2),
    "TAPSIM_VERSION_* differ from the version in Cargo.toml: update capi/src/version.rs and \
     regenerate include/tapsim.h"
);
const _: () = assert!(
    TAPSIM_VERSION_MINOR < 256 && TAPSIM_VERSION_PATCH < 256,
    "TAPSIM_VERSION_NUMBER packs minor and patch into 8 bits each"
);

/// The library's version as a static NUL-terminated string ("MAJOR.MINOR.PATCH", Cargo's version).
/// Never NULL; do not free it.
#[no_mangle]
pub extern "C" fn tapsim_version() -> *const c_char {
    ffi_boundary!(fallback = c"unknown".as_ptr(), { VERSION_STRING.as_ptr() })
}

/// The library's version as `(MAJOR << 16) | (MINOR << 8) | PATCH`. A host checks it equals
/// `TAPSIM_VERSION_NUMBER` (the header it was compiled with) before anything else.
#[no_mangle]
pub extern "C" fn tapsim_version_number() -> u32 {
    ffi_boundary!(fallback = 0, { TAPSIM_VERSION_NUMBER })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_parse() {
        assert_eq!(component("12.34.56-rc.1+x", 0), 12);
        assert_eq!(component("12.34.56-rc.1+x", 1), 34);
        assert_eq!(component("12.34.56-rc.1+x", 2), 56);
    }

    #[test]
    fn string_matches_cargo() {
        let s = unsafe { core::ffi::CStr::from_ptr(tapsim_version()) };
        assert_eq!(s.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
        let parts: Vec<u32> = env!("CARGO_PKG_VERSION")
            .split(['.', '-', '+'])
            .take(3)
            .map(|p| p.parse().unwrap())
            .collect();
        assert_eq!(
            tapsim_version_number(),
            (parts[0] << 16) | (parts[1] << 8) | parts[2]
        );
    }
}
