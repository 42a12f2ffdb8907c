//! `tapsim_status`: what every call returns. Values are explicit, stable and never reused.

use core::ffi::{c_char, CStr};
use tapsim_kernel::Error;

/// What a tapsim call returns: `TAPSIM_OK` (0) on success, otherwise why it was refused. A refused
/// call changes nothing and writes no output. Values are stable across versions and never reused;
/// a newer library may add values, so treat any unknown non-zero value as an error
/// (`tapsim_status_str` names every value, including unknown ones).
///
/// Values 1–99 are raised by the C boundary itself; values 100–199 by the simulation kernel.
pub type tapsim_status = u32;

/// Success.
pub const TAPSIM_OK: tapsim_status = 0;
/// A pointer argument that may not be NULL was NULL.
pub const TAPSIM_ERR_NULL: tapsim_status = 1;
/// A pointer is not aligned for its type, or a storage buffer is not aligned to
/// `TAPSIM_STORAGE_ALIGN` bytes.
pub const TAPSIM_ERR_MISALIGNED: tapsim_status = 2;
/// A `tapsim_mc_config` was not made by `tapsim_mc_config_default()` of this header version
/// (wrong `struct_size` or `magic`): a stale or uninitialised struct.
pub const TAPSIM_ERR_CONFIG_VERSION: tapsim_status = 3;
/// An integer that stands for an enum or a flag (settle rule, lateral amplitude, tap kind, a 0/1
/// flag) has no meaning.
pub const TAPSIM_ERR_UNKNOWN_ENUM: tapsim_status = 4;
/// A panic inside tapsim was caught at the boundary (a bug in tapsim: please report it). The
/// simulation involved refuses every further call with `TAPSIM_ERR_POISONED`; destroy it.
pub const TAPSIM_ERR_PANIC: tapsim_status = 5;
/// The simulation saw a panic earlier (`TAPSIM_ERR_PANIC`) and refuses every call but destroy.
pub const TAPSIM_ERR_POISONED: tapsim_status = 6;
/// The `tapsim_mc *` (or `tapsim_dmd *`) does not point at a live simulation of its engine: never
/// initialised, destroyed, or a copy of a simulation's memory (a handle records its own address,
/// so a `memcpy` of a buffer is not a second simulation).
pub const TAPSIM_ERR_BAD_HANDLE: tapsim_status = 7;
/// `tapsim_mc_destroy` on a simulation made by `tapsim_mc_init` over caller memory: the caller owns
/// that memory; just stop using it.
pub const TAPSIM_ERR_NOT_OWNED: tapsim_status = 8;
/// `tapsim_mc_create` could not allocate its memory.
pub const TAPSIM_ERR_OUT_OF_MEMORY: tapsim_status = 9;
/// A caller buffer overlaps the simulation's own storage.
pub const TAPSIM_ERR_ALIASED: tapsim_status = 10;
/// A host callback returned non-zero (`tapsim_dmd_advance_path_callback`): the step it was asked
/// for was not taken.
pub const TAPSIM_ERR_CALLBACK: tapsim_status = 11;
/// A call on a simulation was made while another call on the same simulation had not returned
/// yet — from inside a floor callback of `tapsim_dmd_advance_path_callback` — and was refused
/// (every call on that simulation, `tapsim_dmd_destroy` included; other simulations are fine).
/// Nothing changed.
pub const TAPSIM_ERR_REENTRANT: tapsim_status = 12;

/// A configuration field is out of range (NaN, infinite, zero, negative or too large).
pub const TAPSIM_ERR_INVALID_CONFIG: tapsim_status = 100;
/// The box is too small for the cell list: each periodic side must hold 3 cells of the neighbour
/// search's reach (MC: 3 (1 + contact_tolerance) d; DMD: 3 (1 + skin) d, see `box_x`).
pub const TAPSIM_ERR_BOX_TOO_SMALL: tapsim_status = 101;
/// The storage buffer is smaller than `tapsim_mc_storage_size` says.
pub const TAPSIM_ERR_STORAGE_TOO_SMALL: tapsim_status = 102;
/// A fixed capacity (a cell's slots, a bin count) would be exceeded.
pub const TAPSIM_ERR_CAPACITY: tapsim_status = 103;
/// Two spheres would overlap.
pub const TAPSIM_ERR_OVERLAP: tapsim_status = 104;
/// A center lies outside the box (x or z outside [0, L)) or below the floor (y < d/2).
pub const TAPSIM_ERR_OUTSIDE_BOX: tapsim_status = 105;
/// A value is NaN or infinite.
pub const TAPSIM_ERR_NOT_FINITE: tapsim_status = 106;
/// An array has the wrong length (for example positions of another particle count).
pub const TAPSIM_ERR_WRONG_LENGTH: tapsim_status = 107;
/// An output buffer is too small.
pub const TAPSIM_ERR_BUFFER_TOO_SMALL: tapsim_status = 108;
/// An argument is out of range (a tap intensity, a bin width, a length too large to address).
pub const TAPSIM_ERR_INVALID_ARGUMENT: tapsim_status = 109;
/// A pour or tap is in progress: finish it (`tapsim_mc_advance`) or cancel it first.
pub const TAPSIM_ERR_BUSY: tapsim_status = 110;
/// There is no pour or tap in progress to advance.
pub const TAPSIM_ERR_IDLE: tapsim_status = 111;
/// The bed has no particles yet: pour or import positions first.
pub const TAPSIM_ERR_EMPTY: tapsim_status = 112;
/// After the tap the bed would reach the top of the cell grid: raise `grid_height`.
pub const TAPSIM_ERR_GRID_TOO_LOW: tapsim_status = 113;
/// A snapshot is shorter than its header says (or than a header).
pub const TAPSIM_ERR_SNAPSHOT_TRUNCATED: tapsim_status = 114;
/// A snapshot is damaged: wrong magic, length or checksum, or a value out of its range.
pub const TAPSIM_ERR_SNAPSHOT_CORRUPT: tapsim_status = 115;
/// A snapshot was written in a format version this library does not read.
pub const TAPSIM_ERR_SNAPSHOT_VERSION: tapsim_status = 116;
/// A snapshot belongs to another engine or to an incompatible configuration.
pub const TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE: tapsim_status = 117;
/// A DMD state value lies outside the range the engine integrates (`tapsim_dmd_get_limits`): a
/// sphere's speed or spin, a center height, or the floor's position or speed. Refused the same
/// way at every entry — `tapsim_dmd_set_state`, `_set_velocities`, the rows of a floor path
/// table, a floor callback's values, `tapsim_dmd_snapshot_read` — so that every state a
/// simulation holds can be saved and restored; `tapsim_dmd_advance*` and
/// `tapsim_dmd_snapshot_write` refuse a state outside it (which only the dynamics could reach).
pub const TAPSIM_ERR_OUT_OF_RANGE: tapsim_status = 118;

/// The status for a kernel error. Exhaustive: a new kernel variant needs a new status value.
pub(crate) fn from_error(error: Error) -> tapsim_status {
    match error {
        Error::InvalidConfig(_) => TAPSIM_ERR_INVALID_CONFIG,
        Error::BoxTooSmall => TAPSIM_ERR_BOX_TOO_SMALL,
        Error::StorageTooSmall => TAPSIM_ERR_STORAGE_TOO_SMALL,
        Error::Capacity => TAPSIM_ERR_CAPACITY,
        Error::Overlap => TAPSIM_ERR_OVERLAP,
        Error::OutsideBox => TAPSIM_ERR_OUTSIDE_BOX,
        Error::NotFinite => TAPSIM_ERR_NOT_FINITE,
        Error::WrongLength => TAPSIM_ERR_WRONG_LENGTH,
        Error::BufferTooSmall => TAPSIM_ERR_BUFFER_TOO_SMALL,
        Error::InvalidArgument => TAPSIM_ERR_INVALID_ARGUMENT,
        Error::Busy => TAPSIM_ERR_BUSY,
        Error::Idle => TAPSIM_ERR_IDLE,
        Error::Empty => TAPSIM_ERR_EMPTY,
        Error::GridTooLow => TAPSIM_ERR_GRID_TOO_LOW,
        Error::SnapshotTruncated => TAPSIM_ERR_SNAPSHOT_TRUNCATED,
        Error::SnapshotCorrupt => TAPSIM_ERR_SNAPSHOT_CORRUPT,
        Error::SnapshotVersion => TAPSIM_ERR_SNAPSHOT_VERSION,
        Error::SnapshotIncompatible => TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE,
        Error::OutOfRange => TAPSIM_ERR_OUT_OF_RANGE,
    }
}

/// Every status value with its name and description, in value order.
pub(crate) const STATUSES: &[(tapsim_status, &str, &CStr)] = &[
    (TAPSIM_OK, "TAPSIM_OK", c"ok"),
    (
        TAPSIM_ERR_NULL,
        "TAPSIM_ERR_NULL",
        c"a required pointer was NULL",
    ),
    (
        TAPSIM_ERR_MISALIGNED,
        "TAPSIM_ERR_MISALIGNED",
        c"pointer or storage buffer misaligned",
    ),
    (
        TAPSIM_ERR_CONFIG_VERSION,
        "TAPSIM_ERR_CONFIG_VERSION",
        c"config struct not made by tapsim_mc_config_default (stale or uninitialised)",
    ),
    (
        TAPSIM_ERR_UNKNOWN_ENUM,
        "TAPSIM_ERR_UNKNOWN_ENUM",
        c"unknown enum or flag value",
    ),
    (
        TAPSIM_ERR_PANIC,
        "TAPSIM_ERR_PANIC",
        c"internal panic caught (bug in tapsim); the simulation is poisoned",
    ),
    (
        TAPSIM_ERR_POISONED,
        "TAPSIM_ERR_POISONED",
        c"simulation poisoned by an earlier panic; destroy it",
    ),
    (
        TAPSIM_ERR_BAD_HANDLE,
        "TAPSIM_ERR_BAD_HANDLE",
        c"not a live simulation handle",
    ),
    (
        TAPSIM_ERR_NOT_OWNED,
        "TAPSIM_ERR_NOT_OWNED",
        c"simulation lives in caller memory (tapsim_mc_init): nothing to destroy",
    ),
    (
        TAPSIM_ERR_OUT_OF_MEMORY,
        "TAPSIM_ERR_OUT_OF_MEMORY",
        c"allocation failed",
    ),
    (
        TAPSIM_ERR_ALIASED,
        "TAPSIM_ERR_ALIASED",
        c"buffer overlaps the simulation's storage",
    ),
    (
        TAPSIM_ERR_CALLBACK,
        "TAPSIM_ERR_CALLBACK",
        c"the host's callback returned an error",
    ),
    (
        TAPSIM_ERR_REENTRANT,
        "TAPSIM_ERR_REENTRANT",
        c"called from inside another call on the same simulation (a callback)",
    ),
    (
        TAPSIM_ERR_INVALID_CONFIG,
        "TAPSIM_ERR_INVALID_CONFIG",
        c"configuration field out of range",
    ),
    (
        TAPSIM_ERR_BOX_TOO_SMALL,
        "TAPSIM_ERR_BOX_TOO_SMALL",
        c"box too small for the cell list",
    ),
    (
        TAPSIM_ERR_STORAGE_TOO_SMALL,
        "TAPSIM_ERR_STORAGE_TOO_SMALL",
        c"storage smaller than required",
    ),
    (
        TAPSIM_ERR_CAPACITY,
        "TAPSIM_ERR_CAPACITY",
        c"fixed capacity exceeded",
    ),
    (TAPSIM_ERR_OVERLAP, "TAPSIM_ERR_OVERLAP", c"spheres overlap"),
    (
        TAPSIM_ERR_OUTSIDE_BOX,
        "TAPSIM_ERR_OUTSIDE_BOX",
        c"center outside the box or below the floor",
    ),
    (
        TAPSIM_ERR_NOT_FINITE,
        "TAPSIM_ERR_NOT_FINITE",
        c"value is NaN or infinite",
    ),
    (
        TAPSIM_ERR_WRONG_LENGTH,
        "TAPSIM_ERR_WRONG_LENGTH",
        c"array has the wrong length",
    ),
    (
        TAPSIM_ERR_BUFFER_TOO_SMALL,
        "TAPSIM_ERR_BUFFER_TOO_SMALL",
        c"output buffer too small",
    ),
    (
        TAPSIM_ERR_INVALID_ARGUMENT,
        "TAPSIM_ERR_INVALID_ARGUMENT",
        c"argument out of range",
    ),
    (
        TAPSIM_ERR_BUSY,
        "TAPSIM_ERR_BUSY",
        c"an operation is in progress",
    ),
    (
        TAPSIM_ERR_IDLE,
        "TAPSIM_ERR_IDLE",
        c"no operation in progress",
    ),
    (
        TAPSIM_ERR_EMPTY,
        "TAPSIM_ERR_EMPTY",
        c"no particles placed yet",
    ),
    (
        TAPSIM_ERR_GRID_TOO_LOW,
        "TAPSIM_ERR_GRID_TOO_LOW",
        c"bed would reach the top of the cell grid",
    ),
    (
        TAPSIM_ERR_SNAPSHOT_TRUNCATED,
        "TAPSIM_ERR_SNAPSHOT_TRUNCATED",
        c"snapshot truncated",
    ),
    (
        TAPSIM_ERR_SNAPSHOT_CORRUPT,
        "TAPSIM_ERR_SNAPSHOT_CORRUPT",
        c"snapshot corrupt (magic, length, checksum or a value out of range)",
    ),
    (
        TAPSIM_ERR_SNAPSHOT_VERSION,
        "TAPSIM_ERR_SNAPSHOT_VERSION",
        c"snapshot format version not supported",
    ),
    (
        TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE,
        "TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE",
        c"snapshot of another engine or an incompatible configuration",
    ),
    (
        TAPSIM_ERR_OUT_OF_RANGE,
        "TAPSIM_ERR_OUT_OF_RANGE",
        c"state value outside the range the engine integrates (tapsim_dmd_get_limits)",
    ),
];

/// The description of `status`, or of an unknown status.
pub(crate) fn describe(status: tapsim_status) -> &'static CStr {
    STATUSES
        .iter()
        .find(|(value, _, _)| *value == status)
        .map_or(c"unknown tapsim status", |(_, _, text)| text)
}

/// A short English description of `status`: a static NUL-terminated string, never NULL, for every
/// value including unknown ones ("unknown tapsim status"). Do not free it.
#[no_mangle]
pub extern "C" fn tapsim_status_str(status: tapsim_status) -> *const c_char {
    ffi_boundary!(fallback = c"panic".as_ptr(), { describe(status).as_ptr() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_unique_and_sorted() {
        for pair in STATUSES.windows(2) {
            assert!(pair[0].0 < pair[1].0, "{} then {}", pair[0].1, pair[1].1);
        }
    }

    #[test]
    fn every_kernel_error_has_its_own_status() {
        use tapsim_kernel::ConfigField;
        let errors = [
            Error::InvalidConfig(ConfigField::Particles),
            Error::BoxTooSmall,
            Error::StorageTooSmall,
            Error::Capacity,
            Error::Overlap,
            Error::OutsideBox,
            Error::NotFinite,
            Error::WrongLength,
            Error::BufferTooSmall,
            Error::InvalidArgument,
            Error::Busy,
            Error::Idle,
            Error::Empty,
            Error::GridTooLow,
            Error::SnapshotTruncated,
            Error::SnapshotCorrupt,
            Error::SnapshotVersion,
            Error::SnapshotIncompatible,
            Error::OutOfRange,
        ];
        let mut seen: Vec<tapsim_status> = errors.iter().map(|&e| from_error(e)).collect();
        assert!(seen.iter().all(|s| (100..200).contains(s)));
        for s in &seen {
            assert!(STATUSES.iter().any(|(v, _, _)| v == s), "{s} not listed");
        }
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), errors.len());
    }

    #[test]
    fn unknown_status_has_a_string() {
        let text = unsafe { CStr::from_ptr(tapsim_status_str(12345)) };
        assert_eq!(text, c"unknown tapsim status");
        let ok = unsafe { CStr::from_ptr(tapsim_status_str(TAPSIM_OK)) };
        assert_eq!(ok, c"ok");
    }
}
