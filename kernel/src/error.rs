//! Errors: small `Copy` values, one per distinct reason a call is refused.

use core::fmt;

/// Why a kernel call was refused. A refused call changes nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Error {
    /// A configuration field is out of its range (NaN, infinite, zero, negative, too large).
    InvalidConfig(ConfigField),
    /// The box is too small for the cell list (each periodic side needs at least 3 cells).
    BoxTooSmall,
    /// The storage lent by the host is smaller than [`crate::StorageSize`] requires.
    StorageTooSmall,
    /// A fixed capacity (a cell's slots, a bin count) would be exceeded.
    Capacity,
    /// Two spheres would overlap.
    Overlap,
    /// A center lies outside the box or below the floor.
    OutsideBox,
    /// A value is NaN or infinite.
    NotFinite,
    /// A slice has the wrong length (for example positions of another particle count).
    WrongLength,
    /// An output buffer is too small.
    BufferTooSmall,
    /// An argument is out of range (a tap intensity, a bin width).
    InvalidArgument,
    /// An operation (pour or tap) is in progress; finish or cancel it first.
    Busy,
    /// There is no operation in progress to advance.
    Idle,
    /// The bed has no particles yet: pour or import positions first.
    Empty,
    /// After a tap the bed would reach the top of the cell grid: raise `grid_height`.
    GridTooLow,
    /// A snapshot is shorter than its header says (or than a header).
    SnapshotTruncated,
    /// A snapshot is not one, or is damaged: wrong magic, length or checksum, or a value out of
    /// its range (a position outside the box, an overlap, an unknown phase).
    SnapshotCorrupt,
    /// A snapshot was written in a format version this kernel does not read.
    SnapshotVersion,
    /// A snapshot belongs to another engine or to an incompatible configuration (particle count,
    /// box, or any field that changes the dynamics).
    SnapshotIncompatible,
    /// A state value lies outside the range the engine integrates (a DMD velocity, spin, floor
    /// position or speed, or center height beyond [`crate::dmd::Limits`]): refused at every
    /// entry, snapshots included, so every state a simulation holds can be saved and restored.
    OutOfRange,
}

/// The configuration field an [`Error::InvalidConfig`] names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(missing_docs)] // each variant is the config field of the same name
pub enum ConfigField {
    Particles,
    BoxX,
    BoxZ,
    Beta,
    Gravity,
    DeltaPour,
    DeltaTap,
    DeltaMin,
    AdaptInterval,
    AdaptFactor,
    SampleInterval,
    FractionTolerance,
    HeightTolerance,
    Passes,
    MaxTrials,
    PourFraction,
    PourAttempts,
    Ceiling,
    GridHeight,
    CellCapacity,
    SlabMargin,
    ContactTolerance,
    ReferenceParticles,
    // DMD (soft spheres, SI units)
    Diameter,
    Density,
    Stiffness,
    Restitution,
    TangentialStiffness,
    Friction,
    FloorFriction,
    PourFriction,
    Damping,
    TimeStep,
    TapAmplitude,
    TapDuration,
    TapRest,
    SettleEnergy,
    SettleInterval,
    MaxPourSteps,
    ContactCapacity,
    Skin,
    NeighbourCapacity,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidConfig(field) => write!(f, "invalid configuration field {field:?}"),
            Error::BoxTooSmall => f.write_str("box too small for the cell list"),
            Error::StorageTooSmall => f.write_str("storage smaller than required"),
            Error::Capacity => f.write_str("fixed capacity exceeded"),
            Error::Overlap => f.write_str("spheres overlap"),
            Error::OutsideBox => f.write_str("center outside the box or below the floor"),
            Error::NotFinite => f.write_str("value is NaN or infinite"),
            Error::WrongLength => f.write_str("slice has the wrong length"),
            Error::BufferTooSmall => f.write_str("output buffer too small"),
            Error::InvalidArgument => f.write_str("argument out of range"),
            Error::Busy => f.write_str("an operation is in progress"),
            Error::Idle => f.write_str("no operation in progress"),
            Error::Empty => f.write_str("no particles placed yet"),
            Error::GridTooLow => f.write_str("bed would reach the top of the cell grid"),
            Error::SnapshotTruncated => f.write_str("snapshot truncated"),
            Error::SnapshotCorrupt => f.write_str("snapshot corrupt"),
            Error::SnapshotVersion => f.write_str("snapshot format version not supported"),
            Error::SnapshotIncompatible => {
                f.write_str("snapshot of another engine or an incompatible configuration")
            }
            Error::OutOfRange => f.write_str("state value outside the range the engine integrates"),
        }
    }
}

/// The kernel's errors are standard errors, so `?` converts them into `Box<dyn core::error::Error>`
/// (or `anyhow::Error`) in a host with a heap; the kernel itself stays `no_std` (the trait is in
/// `core` since Rust 1.81).
///
/// ```
/// use tapsim_kernel::mc::{Mc, McConfig};
///
/// fn storage_for(particles: u32) -> Result<usize, Box<dyn core::error::Error>> {
///     let config = McConfig { particles, ..McConfig::default() };
///     let size = Mc::storage_size(&config)?; // a refused configuration becomes the boxed error
///     Ok(size.bytes())
/// }
///
/// assert!(storage_for(3456).is_ok());
/// let refused = storage_for(0).unwrap_err();
/// assert_eq!(refused.to_string(), "invalid configuration field Particles");
/// ```
impl core::error::Error for Error {}

impl fmt::Display for ConfigField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // The variant's name is the configuration field's (`McConfig`/`DmdConfig`, CamelCase).
        fmt::Debug::fmt(self, f)
    }
}

/// `Ok` if `ok`, else the configuration error naming `field`: the validators of every engine.
pub(crate) fn check(ok: bool, field: ConfigField) -> Result<(), Error> {
    if ok {
        Ok(())
    } else {
        Err(Error::InvalidConfig(field))
    }
}

/// `x` must be finite and > 0.
pub(crate) fn positive(x: f64, field: ConfigField) -> Result<(), Error> {
    check(x.is_finite() && x > 0.0, field)
}
