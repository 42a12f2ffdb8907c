//! The flat C structs and the integer constants that stand for the kernel's enums, with checked
//! conversions both ways.

use tapsim_kernel::dmd::{
    DmdConfig, FloorPhase, HalfSine, Measures as DmdMeasures, Operation as DmdOperation,
    Outcome as DmdOutcome, Progress as DmdProgress,
};
use tapsim_kernel::mc::{
    LateralAmplitude, McConfig, Measures, Operation, Outcome, Progress, SettleRule, Tap,
};
use tapsim_kernel::measure::MeasureConfig;

use core::ffi::CStr;
use tapsim_kernel::ConfigField;

use crate::status::{tapsim_status, TAPSIM_ERR_UNKNOWN_ENUM};

/// Alignment, in bytes, that the storage buffer given to `tapsim_mc_init` must have. Memory from
/// `malloc`, or a `static`/stack array of `double` or `uint64_t`, has it.
pub const TAPSIM_STORAGE_ALIGN: usize = 8;

/// The value of `tapsim_mc_config.magic` set by `tapsim_mc_config_default()`. Changes whenever the
/// struct's meaning changes, so a struct from another version is refused.
pub const TAPSIM_MC_CONFIG_MAGIC: u32 = 0x5443_0001;

/// Settle rule: converged when both the bulk solids fraction v and the mean center height stop
/// changing (default).
pub const TAPSIM_SETTLE_FRACTION_AND_HEIGHT: u32 = 0;
/// Settle rule: the paper's rule to the letter, converged when v alone stops changing.
pub const TAPSIM_SETTLE_FRACTION_ONLY: u32 = 1;

/// λ-tap lateral perturbation amplitude `(λ − 1) d` for every particle (default).
pub const TAPSIM_LATERAL_UNIFORM: u32 = 0;
/// λ-tap lateral perturbation amplitude `(λ − 1) y_i`, growing with height.
pub const TAPSIM_LATERAL_HEIGHT_PROPORTIONAL: u32 = 1;

/// Tap kind: the paper's tap, lift the whole bed by γ d (`y ← y + γ`); amount = γ > 0, in d.
pub const TAPSIM_TAP_LIFT: u32 = 0;
/// Tap kind: dilation from the floor (`y ← λ y`) with random lateral perturbations; amount = λ > 1.
pub const TAPSIM_TAP_DILATE: u32 = 1;

/// Operation: none has run yet.
pub const TAPSIM_OPERATION_NONE: u32 = 0;
/// Operation: a pour.
pub const TAPSIM_OPERATION_POUR: u32 = 1;
/// Operation: a tap.
pub const TAPSIM_OPERATION_TAP: u32 = 2;
/// A settle of the bed as it is (`tapsim_mc_begin_settle`).
pub const TAPSIM_OPERATION_SETTLE: u32 = 3;

/// Outcome: the operation is still running.
pub const TAPSIM_OUTCOME_RUNNING: u32 = 0;
/// Outcome: v (and the mean height) stopped changing: the settle converged.
pub const TAPSIM_OUTCOME_CONVERGED: u32 = 1;
/// Outcome: the settle reached `max_trials` before converging (or was cancelled).
pub const TAPSIM_OUTCOME_CAPPED: u32 = 2;
/// Outcome: the step δ fell below `delta_min` before the settle converged.
pub const TAPSIM_OUTCOME_FROZEN: u32 = 3;
/// Outcome: the pour could not place every particle without overlap within its attempts.
pub const TAPSIM_OUTCOME_PLACEMENT_FAILED: u32 = 4;
/// The host stopped the operation with `tapsim_mc_cancel`.
pub const TAPSIM_OUTCOME_CANCELLED: u32 = 5;

/// One past the last field number.
#[cfg(test)]
pub(crate) const FIELD_COUNT: u32 = 43;

/// No configuration field is out of range. The `TAPSIM_FIELD_*` values name the fields of
/// `tapsim_mc_config` for `tapsim_mc_config_field` (stable, never reused);
/// `TAPSIM_FIELD_GRID_HEIGHT` also stands for a cell grid too large to index.
pub const TAPSIM_FIELD_NONE: u32 = 0;
/// The configuration field `particles`.
pub const TAPSIM_FIELD_PARTICLES: u32 = 1;
/// The configuration field `box_x`.
pub const TAPSIM_FIELD_BOX_X: u32 = 2;
/// The configuration field `box_z`.
pub const TAPSIM_FIELD_BOX_Z: u32 = 3;
/// The configuration field `beta`.
pub const TAPSIM_FIELD_BETA: u32 = 4;
/// The configuration field `gravity`.
pub const TAPSIM_FIELD_GRAVITY: u32 = 5;
/// The configuration field `delta_pour`.
pub const TAPSIM_FIELD_DELTA_POUR: u32 = 6;
/// The configuration field `delta_tap`.
pub const TAPSIM_FIELD_DELTA_TAP: u32 = 7;
/// The configuration field `delta_min`.
pub const TAPSIM_FIELD_DELTA_MIN: u32 = 8;
/// The configuration field `adapt_interval`.
pub const TAPSIM_FIELD_ADAPT_INTERVAL: u32 = 9;
/// The configuration field `adapt_factor`.
pub const TAPSIM_FIELD_ADAPT_FACTOR: u32 = 10;
/// The configuration field `sample_interval`.
pub const TAPSIM_FIELD_SAMPLE_INTERVAL: u32 = 11;
/// The configuration field `fraction_tolerance`.
pub const TAPSIM_FIELD_FRACTION_TOLERANCE: u32 = 12;
/// The configuration field `height_tolerance`.
pub const TAPSIM_FIELD_HEIGHT_TOLERANCE: u32 = 13;
/// The configuration field `passes`.
pub const TAPSIM_FIELD_PASSES: u32 = 14;
/// The configuration field `max_trials`.
pub const TAPSIM_FIELD_MAX_TRIALS: u32 = 15;
/// The configuration field `pour_fraction`.
pub const TAPSIM_FIELD_POUR_FRACTION: u32 = 16;
/// The configuration field `pour_attempts`.
pub const TAPSIM_FIELD_POUR_ATTEMPTS: u32 = 17;
/// The configuration field `grid_height`.
pub const TAPSIM_FIELD_GRID_HEIGHT: u32 = 18;
/// The configuration field `cell_capacity`.
pub const TAPSIM_FIELD_CELL_CAPACITY: u32 = 19;
/// The configuration field `slab_margin`.
pub const TAPSIM_FIELD_SLAB_MARGIN: u32 = 20;
/// The configuration field `contact_tolerance`.
pub const TAPSIM_FIELD_CONTACT_TOLERANCE: u32 = 21;
/// The configuration field `reference_particles`.
pub const TAPSIM_FIELD_REFERENCE_PARTICLES: u32 = 22;
/// The configuration field `ceiling`.
pub const TAPSIM_FIELD_CEILING: u32 = 23;
/// The DMD configuration field `diameter`.
pub const TAPSIM_FIELD_DIAMETER: u32 = 24;
/// The DMD configuration field `density`.
pub const TAPSIM_FIELD_DENSITY: u32 = 25;
/// The DMD configuration field `stiffness`.
pub const TAPSIM_FIELD_STIFFNESS: u32 = 26;
/// The DMD configuration field `restitution`.
pub const TAPSIM_FIELD_RESTITUTION: u32 = 27;
/// The DMD configuration field `tangential_ratio`.
pub const TAPSIM_FIELD_TANGENTIAL_RATIO: u32 = 28;
/// The DMD configuration field `friction`.
pub const TAPSIM_FIELD_FRICTION: u32 = 29;
/// The DMD configuration field `floor_friction`.
pub const TAPSIM_FIELD_FLOOR_FRICTION: u32 = 30;
/// The DMD configuration field `pour_friction`.
pub const TAPSIM_FIELD_POUR_FRICTION: u32 = 31;
/// The DMD configuration field `damping`.
pub const TAPSIM_FIELD_DAMPING: u32 = 32;
/// The DMD configuration field `time_step`.
pub const TAPSIM_FIELD_TIME_STEP: u32 = 33;
/// The DMD configuration field `tap_amplitude`.
pub const TAPSIM_FIELD_TAP_AMPLITUDE: u32 = 34;
/// The DMD configuration field `tap_duration`.
pub const TAPSIM_FIELD_TAP_DURATION: u32 = 35;
/// The DMD configuration field `tap_rest`.
pub const TAPSIM_FIELD_TAP_REST: u32 = 36;
/// The DMD configuration field `settle_energy`.
pub const TAPSIM_FIELD_SETTLE_ENERGY: u32 = 37;
/// The DMD configuration field `settle_interval`.
pub const TAPSIM_FIELD_SETTLE_INTERVAL: u32 = 38;
/// The DMD configuration field `max_pour_steps`.
pub const TAPSIM_FIELD_MAX_POUR_STEPS: u32 = 39;
/// The DMD configuration field `contact_capacity`.
pub const TAPSIM_FIELD_CONTACT_CAPACITY: u32 = 40;
/// The DMD configuration field `skin`.
pub const TAPSIM_FIELD_SKIN: u32 = 41;
/// The DMD configuration field `neighbour_capacity`.
pub const TAPSIM_FIELD_NEIGHBOUR_CAPACITY: u32 = 42;

/// The C number of a configuration field. Exhaustive: a new kernel field needs a new number.
pub(crate) fn field(f: ConfigField) -> u32 {
    match f {
        ConfigField::Particles => TAPSIM_FIELD_PARTICLES,
        ConfigField::BoxX => TAPSIM_FIELD_BOX_X,
        ConfigField::BoxZ => TAPSIM_FIELD_BOX_Z,
        ConfigField::Beta => TAPSIM_FIELD_BETA,
        ConfigField::Gravity => TAPSIM_FIELD_GRAVITY,
        ConfigField::DeltaPour => TAPSIM_FIELD_DELTA_POUR,
        ConfigField::DeltaTap => TAPSIM_FIELD_DELTA_TAP,
        ConfigField::DeltaMin => TAPSIM_FIELD_DELTA_MIN,
        ConfigField::AdaptInterval => TAPSIM_FIELD_ADAPT_INTERVAL,
        ConfigField::AdaptFactor => TAPSIM_FIELD_ADAPT_FACTOR,
        ConfigField::SampleInterval => TAPSIM_FIELD_SAMPLE_INTERVAL,
        ConfigField::FractionTolerance => TAPSIM_FIELD_FRACTION_TOLERANCE,
        ConfigField::HeightTolerance => TAPSIM_FIELD_HEIGHT_TOLERANCE,
        ConfigField::Passes => TAPSIM_FIELD_PASSES,
        ConfigField::MaxTrials => TAPSIM_FIELD_MAX_TRIALS,
        ConfigField::PourFraction => TAPSIM_FIELD_POUR_FRACTION,
        ConfigField::PourAttempts => TAPSIM_FIELD_POUR_ATTEMPTS,
        ConfigField::GridHeight => TAPSIM_FIELD_GRID_HEIGHT,
        ConfigField::CellCapacity => TAPSIM_FIELD_CELL_CAPACITY,
        ConfigField::SlabMargin => TAPSIM_FIELD_SLAB_MARGIN,
        ConfigField::ContactTolerance => TAPSIM_FIELD_CONTACT_TOLERANCE,
        ConfigField::ReferenceParticles => TAPSIM_FIELD_REFERENCE_PARTICLES,
        ConfigField::Ceiling => TAPSIM_FIELD_CEILING,
        ConfigField::Diameter => TAPSIM_FIELD_DIAMETER,
        ConfigField::Density => TAPSIM_FIELD_DENSITY,
        ConfigField::Stiffness => TAPSIM_FIELD_STIFFNESS,
        ConfigField::Restitution => TAPSIM_FIELD_RESTITUTION,
        ConfigField::TangentialStiffness => TAPSIM_FIELD_TANGENTIAL_RATIO,
        ConfigField::Friction => TAPSIM_FIELD_FRICTION,
        ConfigField::FloorFriction => TAPSIM_FIELD_FLOOR_FRICTION,
        ConfigField::PourFriction => TAPSIM_FIELD_POUR_FRICTION,
        ConfigField::Damping => TAPSIM_FIELD_DAMPING,
        ConfigField::TimeStep => TAPSIM_FIELD_TIME_STEP,
        ConfigField::TapAmplitude => TAPSIM_FIELD_TAP_AMPLITUDE,
        ConfigField::TapDuration => TAPSIM_FIELD_TAP_DURATION,
        ConfigField::TapRest => TAPSIM_FIELD_TAP_REST,
        ConfigField::SettleEnergy => TAPSIM_FIELD_SETTLE_ENERGY,
        ConfigField::SettleInterval => TAPSIM_FIELD_SETTLE_INTERVAL,
        ConfigField::MaxPourSteps => TAPSIM_FIELD_MAX_POUR_STEPS,
        ConfigField::ContactCapacity => TAPSIM_FIELD_CONTACT_CAPACITY,
        ConfigField::Skin => TAPSIM_FIELD_SKIN,
        ConfigField::NeighbourCapacity => TAPSIM_FIELD_NEIGHBOUR_CAPACITY,
    }
}

/// The field's name in `tapsim_mc_config`, or "unknown field".
pub(crate) fn field_name(f: u32) -> &'static CStr {
    match f {
        TAPSIM_FIELD_NONE => c"none",
        TAPSIM_FIELD_PARTICLES => c"particles",
        TAPSIM_FIELD_BOX_X => c"box_x",
        TAPSIM_FIELD_BOX_Z => c"box_z",
        TAPSIM_FIELD_BETA => c"beta",
        TAPSIM_FIELD_GRAVITY => c"gravity",
        TAPSIM_FIELD_DELTA_POUR => c"delta_pour",
        TAPSIM_FIELD_DELTA_TAP => c"delta_tap",
        TAPSIM_FIELD_DELTA_MIN => c"delta_min",
        TAPSIM_FIELD_ADAPT_INTERVAL => c"adapt_interval",
        TAPSIM_FIELD_ADAPT_FACTOR => c"adapt_factor",
        TAPSIM_FIELD_SAMPLE_INTERVAL => c"sample_interval",
        TAPSIM_FIELD_FRACTION_TOLERANCE => c"fraction_tolerance",
        TAPSIM_FIELD_HEIGHT_TOLERANCE => c"height_tolerance",
        TAPSIM_FIELD_PASSES => c"passes",
        TAPSIM_FIELD_MAX_TRIALS => c"max_trials",
        TAPSIM_FIELD_POUR_FRACTION => c"pour_fraction",
        TAPSIM_FIELD_POUR_ATTEMPTS => c"pour_attempts",
        TAPSIM_FIELD_GRID_HEIGHT => c"grid_height",
        TAPSIM_FIELD_CELL_CAPACITY => c"cell_capacity",
        TAPSIM_FIELD_SLAB_MARGIN => c"slab_margin",
        TAPSIM_FIELD_CONTACT_TOLERANCE => c"contact_tolerance",
        TAPSIM_FIELD_REFERENCE_PARTICLES => c"reference_particles",
        TAPSIM_FIELD_CEILING => c"ceiling",
        TAPSIM_FIELD_DIAMETER => c"diameter",
        TAPSIM_FIELD_DENSITY => c"density",
        TAPSIM_FIELD_STIFFNESS => c"stiffness",
        TAPSIM_FIELD_RESTITUTION => c"restitution",
        TAPSIM_FIELD_TANGENTIAL_RATIO => c"tangential_ratio",
        TAPSIM_FIELD_FRICTION => c"friction",
        TAPSIM_FIELD_FLOOR_FRICTION => c"floor_friction",
        TAPSIM_FIELD_POUR_FRICTION => c"pour_friction",
        TAPSIM_FIELD_DAMPING => c"damping",
        TAPSIM_FIELD_TIME_STEP => c"time_step",
        TAPSIM_FIELD_TAP_AMPLITUDE => c"tap_amplitude",
        TAPSIM_FIELD_TAP_DURATION => c"tap_duration",
        TAPSIM_FIELD_TAP_REST => c"tap_rest",
        TAPSIM_FIELD_SETTLE_ENERGY => c"settle_energy",
        TAPSIM_FIELD_SETTLE_INTERVAL => c"settle_interval",
        TAPSIM_FIELD_MAX_POUR_STEPS => c"max_pour_steps",
        TAPSIM_FIELD_CONTACT_CAPACITY => c"contact_capacity",
        TAPSIM_FIELD_SKIN => c"skin",
        TAPSIM_FIELD_NEIGHBOUR_CAPACITY => c"neighbour_capacity",
        _ => c"unknown field",
    }
}

/// Configuration of a Monte Carlo simulation. Lengths are in sphere diameters d, energies in m g d.
///
/// Always start from `tapsim_mc_config_default()` (the paper's bed: 3456 spheres in a 12 d × 12 d
/// box) and change the fields you need: it sets `struct_size` and `magic`, without which the
/// struct is refused (`TAPSIM_ERR_CONFIG_VERSION`). Fields marked 0/1 are flags: any other value
/// is refused (`TAPSIM_ERR_UNKNOWN_ENUM`). Out-of-range values are refused with
/// `TAPSIM_ERR_INVALID_CONFIG` (or `TAPSIM_ERR_BOX_TOO_SMALL`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct tapsim_mc_config {
    /// `sizeof(tapsim_mc_config)`, set by `tapsim_mc_config_default()`. Do not change.
    pub struct_size: usize,
    /// `TAPSIM_MC_CONFIG_MAGIC`, set by `tapsim_mc_config_default()`. Do not change.
    pub magic: u32,
    /// Number of spheres N. Default 3456. At least 1. The field alone may be up to 2^31, but the
    /// cell grid (fewer than 2^31 slots) and the height limit of the pour hold at most about
    /// 1.28e8 spheres (7.2e7 in the default 12 d × 12 d box): a larger N is refused with
    /// `TAPSIM_ERR_INVALID_CONFIG` (field `grid_height` or `pour_fraction`).
    pub particles: u32,
    /// Periodic box side along x, in d. Default 12. At least 3 (1 + contact_tolerance) (3.06 by
    /// default: three cells of the measures' reach d (1 + contact_tolerance), tested in floating
    /// point, so give 1e-9 more than exactly that), else `TAPSIM_ERR_BOX_TOO_SMALL`. The field alone
    /// may be up to 1e6, but a box much wider than 3000 d has too many cells (fewer than 2^31
    /// slots) and is refused with `TAPSIM_ERR_INVALID_CONFIG` (field `grid_height`).
    pub box_x: f64,
    /// Periodic box side along z, in d. Default 12. As `box_x`.
    pub box_z: f64,
    /// Reduced inverse temperature β* = β m g d. Default INFINITY (no uphill move is ever
    /// accepted). Any positive value, or INFINITY.
    pub beta: f64,
    /// Gravity in units of m g: 1 = on (default), 0 = off. Finite, ≥ 0.
    pub gravity: f64,
    /// Maximum trial displacement δ at the start of a pour, in d. Default 0.5. In (0, L/2].
    pub delta_pour: f64,
    /// δ at the start of every tap, in d. Default 0.1. In (0, L/2].
    pub delta_tap: f64,
    /// A settle whose δ falls below this (in d) before converging ends as frozen. Default 1e-6.
    pub delta_min: f64,
    /// Adaptation window in trial moves, stated for `reference_particles`. Default 10000. ≥ 1.
    pub adapt_interval: u64,
    /// Adaptation factor: δ ← factor·δ when fewer than half of a window's trials were accepted.
    /// Default 0.995. In (0, 1].
    pub adapt_factor: f64,
    /// Trial moves between samples of v in a settle, stated for `reference_particles`.
    /// Default 1000000. ≥ 1.
    pub sample_interval: u64,
    /// Trial cap of one settle: a settle reaching it ends as capped. Default 1e9. ≥ 1.
    pub max_trials: u64,
    /// A sample passes when |Δv| is below this. Default 0.001. > 0.
    pub fraction_tolerance: f64,
    /// ... and |Δȳ| (mean center height) is below this, in d (settle rule
    /// `TAPSIM_SETTLE_FRACTION_AND_HEIGHT` only). Default 0.001. > 0.
    pub height_tolerance: f64,
    /// Packing fraction of the random placement that starts a pour. Default 0.25. In (0, 0.3],
    /// and large enough that the placement height stays at or below 2²⁰ d.
    pub pour_fraction: f64,
    /// Height covered by the cell grid, in d; 0 = automatic (the pour's placement height + 2 d).
    /// A tap that would lift the bed above it is refused (`TAPSIM_ERR_GRID_TOO_LOW`).
    pub grid_height: f64,
    /// Optional hard ceiling, in d: centers stay at or below `ceiling − 0.5`. Default INFINITY
    /// (open top, where centers still stay at or below 2²⁰ d = 1048576 d: a trial above it is
    /// rejected as at a ceiling). A closed box is what an equilibrium with gravity off needs.
    pub ceiling: f64,
    /// Bulk slab of the measures: `[margin, H_s − margin]`, in d. Default 2. ≥ 0.
    pub slab_margin: f64,
    /// Two spheres touch when their distance is ≤ d (1 + ε): this is ε. Default 0.02. In [0, 1].
    pub contact_tolerance: f64,
    /// Seed of the random stream. Default 1.
    pub seed: u64,
    /// Stream of the seed: realization k of an ensemble uses stream k. Default 0.
    pub stream: u64,
    /// 0/1: whether δ adapts during a settle. Default 1. Switch off for equilibrium runs.
    pub adapt: u32,
    /// 0/1: scale both intervals by N / `reference_particles` (rounded, at least 1) so the protocol
    /// means the same per particle at any N. Default 1.
    pub scale_intervals: u32,
    /// The N the intervals are stated for. Default 3456. ≥ 1.
    pub reference_particles: u32,
    /// Consecutive passing samples that end a settle. Default 2. ≥ 1.
    pub passes: u32,
    /// Placement attempts allowed per particle before a pour gives up. Default 1000. ≥ 1.
    pub pour_attempts: u32,
    /// Slots per cell; 0 = automatic (the most hard spheres a cell can hold). Else at least that,
    /// at most 4096.
    pub cell_capacity: u32,
    /// Convergence rule: `TAPSIM_SETTLE_FRACTION_AND_HEIGHT` (default) or
    /// `TAPSIM_SETTLE_FRACTION_ONLY`.
    pub settle_rule: u32,
    /// λ-tap lateral amplitude: `TAPSIM_LATERAL_UNIFORM` (default) or
    /// `TAPSIM_LATERAL_HEIGHT_PROPORTIONAL`.
    pub lateral_amplitude: u32,
}

/// An all-zero configuration: refused everywhere (struct_size 0). What a panic would return.
pub(crate) const ZEROED_CONFIG: tapsim_mc_config = tapsim_mc_config {
    struct_size: 0,
    magic: 0,
    particles: 0,
    box_x: 0.0,
    box_z: 0.0,
    beta: 0.0,
    gravity: 0.0,
    delta_pour: 0.0,
    delta_tap: 0.0,
    delta_min: 0.0,
    adapt_interval: 0,
    adapt_factor: 0.0,
    sample_interval: 0,
    max_trials: 0,
    fraction_tolerance: 0.0,
    height_tolerance: 0.0,
    pour_fraction: 0.0,
    grid_height: 0.0,
    ceiling: 0.0,
    slab_margin: 0.0,
    contact_tolerance: 0.0,
    seed: 0,
    stream: 0,
    adapt: 0,
    scale_intervals: 0,
    reference_particles: 0,
    passes: 0,
    pour_attempts: 0,
    cell_capacity: 0,
    settle_rule: 0,
    lateral_amplitude: 0,
};

/// Progress of the current (or just finished) pour or tap.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct tapsim_mc_progress {
    /// Work units (trial moves and placement attempts) this call used.
    pub used: u64,
    /// Trial moves of the settle so far.
    pub trials: u64,
    /// The latest sampled bulk solids fraction v (0 before the first sample).
    pub fraction: f64,
    /// Current maximum trial displacement δ, in d.
    pub delta: f64,
    /// `TAPSIM_OPERATION_*`: the operation.
    pub operation: u32,
    /// `TAPSIM_OUTCOME_*`: `TAPSIM_OUTCOME_RUNNING` until the operation ends.
    pub outcome: u32,
    /// Particles placed so far (a pour's placement stage; N once settling).
    pub placed: u32,
    /// Samples of v taken so far in the settle (the first at trial 0).
    pub samples: u32,
    /// 1 once the operation has ended (outcome is not `TAPSIM_OUTCOME_RUNNING`), else 0.
    pub done: u32,
}

/// Measures of the bed plus the engine's own counters. Heights and lengths in d.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct tapsim_mc_measures {
    /// Bed surface height H_s: mean over d × d floor columns of the highest sphere top.
    pub surface_height: f64,
    /// Bulk solids fraction v: sphere volume inside the bulk slab over the slab's volume (0 if the
    /// bed is too shallow to have a slab).
    pub bulk_fraction: f64,
    /// Global solids fraction N (π d³/6) / (Lx Lz H_s).
    pub global_fraction: f64,
    /// Bottom of the bulk slab.
    pub slab_bottom: f64,
    /// Top of the bulk slab.
    pub slab_top: f64,
    /// Mean coordination number over the particles with centers in the slab.
    pub coordination: f64,
    /// Mean center height ȳ.
    pub mean_height: f64,
    /// Potential energy Σ m g y, in m g d.
    pub potential_energy: f64,
    /// Accepted over attempted trial moves in the current or last settle (0 before any).
    pub acceptance: f64,
    /// Current maximum trial displacement δ, in d.
    pub delta: f64,
    /// Trial moves since creation.
    pub trials: u64,
    /// Accepted trial moves since creation.
    pub accepted: u64,
    /// Taps begun since the last pour.
    pub taps: u64,
    /// Samples of v taken since creation.
    pub samples: u64,
    /// Trial moves of the current or last settle.
    pub settle_trials: u64,
    /// Number of particles measured (N).
    pub particles: u32,
    /// Number of particles with centers in the bulk slab.
    pub slab_particles: u32,
    /// Number of spheres touching the floor (gap ≤ ε d).
    pub floor_contacts: u32,
    /// `TAPSIM_OPERATION_*`: the last operation.
    pub operation: u32,
    /// `TAPSIM_OUTCOME_*`: how it ended (`TAPSIM_OUTCOME_RUNNING` while it runs).
    pub outcome: u32,
}

/// Figures of a simulation that follow from its configuration, and its current state.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct tapsim_mc_info {
    /// Box side along x, in d.
    pub box_x: f64,
    /// Box side along z, in d.
    pub box_z: f64,
    /// Height the cell grid covers, in d.
    pub grid_height: f64,
    /// Current maximum trial displacement δ, in d.
    pub delta: f64,
    /// Trial moves between adaptations of δ, after scaling with N.
    pub adapt_every: u64,
    /// Trial moves between samples of v, after scaling with N.
    pub sample_every: u64,
    /// Particle count N: `tapsim_mc_positions` needs room for 3 N doubles.
    pub particles: u32,
    /// Particles placed so far (N once poured or imported; 0 before).
    pub placed: u32,
    /// 1 while a pour or tap is in progress, else 0.
    pub busy: u32,
}

fn flag(value: u32) -> Result<bool, tapsim_status> {
    match value {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(TAPSIM_ERR_UNKNOWN_ENUM),
    }
}

impl crate::ptr::ConfigKind for tapsim_mc_config {
    const MAGIC: u32 = TAPSIM_MC_CONFIG_MAGIC;
    fn magic(&self) -> u32 {
        self.magic
    }
}

impl tapsim_mc_config {
    /// The C form of a kernel configuration, with `struct_size` and `magic` set.
    pub(crate) fn from_kernel(c: &McConfig) -> Self {
        tapsim_mc_config {
            struct_size: core::mem::size_of::<tapsim_mc_config>(),
            magic: TAPSIM_MC_CONFIG_MAGIC,
            particles: c.particles,
            box_x: c.box_x,
            box_z: c.box_z,
            beta: c.beta,
            gravity: c.gravity,
            delta_pour: c.delta_pour,
            delta_tap: c.delta_tap,
            delta_min: c.delta_min,
            adapt_interval: c.adapt_interval,
            adapt_factor: c.adapt_factor,
            sample_interval: c.sample_interval,
            max_trials: c.max_trials,
            fraction_tolerance: c.fraction_tolerance,
            height_tolerance: c.height_tolerance,
            pour_fraction: c.pour_fraction,
            grid_height: c.grid_height,
            ceiling: c.ceiling,
            slab_margin: c.measure.slab_margin,
            contact_tolerance: c.measure.contact_tolerance,
            seed: c.seed,
            stream: c.stream,
            adapt: u32::from(c.adapt),
            scale_intervals: u32::from(c.scale_intervals),
            reference_particles: c.reference_particles,
            passes: c.passes,
            pour_attempts: c.pour_attempts,
            cell_capacity: c.cell_capacity,
            settle_rule: match c.rule {
                SettleRule::FractionAndHeight => TAPSIM_SETTLE_FRACTION_AND_HEIGHT,
                SettleRule::FractionOnly => TAPSIM_SETTLE_FRACTION_ONLY,
            },
            lateral_amplitude: match c.lateral_amplitude {
                LateralAmplitude::Uniform => TAPSIM_LATERAL_UNIFORM,
                LateralAmplitude::HeightProportional => TAPSIM_LATERAL_HEIGHT_PROPORTIONAL,
            },
        }
    }

    /// The kernel configuration; refused if a flag or enum value is unknown. (Ranges are the
    /// kernel's to check.)
    pub(crate) fn to_kernel(self) -> Result<McConfig, tapsim_status> {
        Ok(McConfig {
            particles: self.particles,
            box_x: self.box_x,
            box_z: self.box_z,
            beta: self.beta,
            gravity: self.gravity,
            delta_pour: self.delta_pour,
            delta_tap: self.delta_tap,
            delta_min: self.delta_min,
            adapt: flag(self.adapt)?,
            adapt_interval: self.adapt_interval,
            adapt_factor: self.adapt_factor,
            sample_interval: self.sample_interval,
            scale_intervals: flag(self.scale_intervals)?,
            reference_particles: self.reference_particles,
            rule: match self.settle_rule {
                TAPSIM_SETTLE_FRACTION_AND_HEIGHT => SettleRule::FractionAndHeight,
                TAPSIM_SETTLE_FRACTION_ONLY => SettleRule::FractionOnly,
                _ => return Err(TAPSIM_ERR_UNKNOWN_ENUM),
            },
            fraction_tolerance: self.fraction_tolerance,
            height_tolerance: self.height_tolerance,
            passes: self.passes,
            max_trials: self.max_trials,
            pour_fraction: self.pour_fraction,
            pour_attempts: self.pour_attempts,
            lateral_amplitude: match self.lateral_amplitude {
                TAPSIM_LATERAL_UNIFORM => LateralAmplitude::Uniform,
                TAPSIM_LATERAL_HEIGHT_PROPORTIONAL => LateralAmplitude::HeightProportional,
                _ => return Err(TAPSIM_ERR_UNKNOWN_ENUM),
            },
            grid_height: self.grid_height,
            ceiling: self.ceiling,
            cell_capacity: self.cell_capacity,
            measure: MeasureConfig {
                slab_margin: self.slab_margin,
                contact_tolerance: self.contact_tolerance,
            },
            seed: self.seed,
            stream: self.stream,
        })
    }
}

/// The kernel tap for a C tap kind and amount.
pub(crate) fn tap(kind: u32, amount: f64) -> Result<Tap, tapsim_status> {
    match kind {
        TAPSIM_TAP_LIFT => Ok(Tap::Lift { gamma: amount }),
        TAPSIM_TAP_DILATE => Ok(Tap::Dilate { lambda: amount }),
        _ => Err(TAPSIM_ERR_UNKNOWN_ENUM),
    }
}

fn operation(o: Operation) -> u32 {
    match o {
        Operation::None => TAPSIM_OPERATION_NONE,
        Operation::Pour => TAPSIM_OPERATION_POUR,
        Operation::Tap => TAPSIM_OPERATION_TAP,
        Operation::Settle => TAPSIM_OPERATION_SETTLE,
    }
}

fn outcome(o: Outcome) -> u32 {
    match o {
        Outcome::Running => TAPSIM_OUTCOME_RUNNING,
        Outcome::Converged => TAPSIM_OUTCOME_CONVERGED,
        Outcome::Capped => TAPSIM_OUTCOME_CAPPED,
        Outcome::Frozen => TAPSIM_OUTCOME_FROZEN,
        Outcome::PlacementFailed => TAPSIM_OUTCOME_PLACEMENT_FAILED,
        Outcome::Cancelled => TAPSIM_OUTCOME_CANCELLED,
    }
}

impl From<Progress> for tapsim_mc_progress {
    fn from(p: Progress) -> Self {
        tapsim_mc_progress {
            used: p.used,
            trials: p.trials,
            fraction: p.fraction,
            delta: p.delta,
            operation: operation(p.operation),
            outcome: outcome(p.outcome),
            placed: p.placed,
            samples: p.samples,
            done: u32::from(p.done()),
        }
    }
}

impl From<Measures> for tapsim_mc_measures {
    fn from(m: Measures) -> Self {
        tapsim_mc_measures {
            surface_height: m.bed.surface_height,
            bulk_fraction: m.bed.bulk_fraction,
            global_fraction: m.bed.global_fraction,
            slab_bottom: m.bed.slab_bottom,
            slab_top: m.bed.slab_top,
            coordination: m.bed.coordination,
            mean_height: m.bed.mean_height,
            potential_energy: m.potential_energy,
            acceptance: m.acceptance,
            delta: m.delta,
            trials: m.trials,
            accepted: m.accepted,
            taps: m.taps,
            samples: m.samples,
            settle_trials: m.settle_trials,
            particles: m.bed.particles,
            slab_particles: m.bed.slab_particles,
            floor_contacts: m.bed.floor_contacts,
            operation: operation(m.operation),
            outcome: outcome(m.outcome),
        }
    }
}

// ---- DMD ------------------------------------------------------------------------------------

/// The value of `tapsim_dmd_config.magic` set by `tapsim_dmd_config_default()`. Changes whenever
/// the struct's meaning changes, so a struct from another version is refused.
pub const TAPSIM_DMD_CONFIG_MAGIC: u32 = 0x5444_0001;

/// Operation (DMD): a host-given floor path (`tapsim_dmd_begin_path`).
pub const TAPSIM_OPERATION_PATH: u32 = 4;
/// Operation (DMD): a free run with the floor at rest.
pub const TAPSIM_OPERATION_RUN: u32 = 5;
/// Outcome (DMD): a pour whose kinetic energy per particle fell below `settle_energy`.
pub const TAPSIM_OUTCOME_SETTLED: u32 = 6;
/// Outcome (DMD): a tap, host path or run that completed its steps.
pub const TAPSIM_OUTCOME_DONE: u32 = 7;

/// Floor phase (DMD): at rest (outside a tap, or in a tap's rest).
pub const TAPSIM_FLOOR_REST: u32 = 0;
/// Floor phase (DMD): in the half sine of a tap.
pub const TAPSIM_FLOOR_LIFT: u32 = 1;
/// Floor phase (DMD): following a host-given path.
pub const TAPSIM_FLOOR_HOST: u32 = 2;

/// Configuration of a soft-sphere DMD simulation, in SI units (m, kg, s) except the box sides and
/// the lengths of the measures, which are in sphere diameters d.
///
/// Always start from `tapsim_dmd_config_default()` (the paper's preset: 3456 acrylic spheres of
/// 25.6 mm in a 12 d × 12 d box, the paper's half-sine tap) and change the fields you need: it
/// sets `struct_size` and `magic`, without which the struct is refused
/// (`TAPSIM_ERR_CONFIG_VERSION`). Out-of-range values are refused with `TAPSIM_ERR_INVALID_CONFIG`
/// (`tapsim_dmd_config_field` says which) or `TAPSIM_ERR_BOX_TOO_SMALL`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct tapsim_dmd_config {
    /// `sizeof(tapsim_dmd_config)`, set by `tapsim_dmd_config_default()`. Do not change.
    pub struct_size: usize,
    /// `TAPSIM_DMD_CONFIG_MAGIC`, set by `tapsim_dmd_config_default()`. Do not change.
    pub magic: u32,
    /// Number of spheres N. Default 3456. Range 1 to 2^24.
    pub particles: u32,
    /// Periodic box side along x, in sphere diameters d (not metres). Default 12. At most 1e5.
    /// At least 3 (1 + skin) (three cells of the neighbour search's reach d (1 + skin), else
    /// `TAPSIM_ERR_BOX_TOO_SMALL`), tested in metres in floating point: box_x d / (d (1 + skin))
    /// may round just below 3 at exactly 3 (1 + skin) (it does for skin = 0.1: box_x = 3.3 is
    /// refused), so give a little more (3 (1 + skin) + 1e-9).
    pub box_x: f64,
    /// Periodic box side along z, in d. Default 12. As `box_x`.
    pub box_z: f64,
    /// Sphere diameter d, in m. Default 0.0256 (25.6 mm). In [1e-9, 1e3].
    pub diameter: f64,
    /// Material density ρ, in kg/m³. Default 1200 (acrylic). > 0.
    pub density: f64,
    /// Gravity g, in m/s². Default 9.81. Finite, ≥ 0 (0 switches it off).
    pub gravity: f64,
    /// Loading stiffness K1 of the Walton–Braun normal spring, in N/m. Default 2.8e5. > 0.
    pub stiffness: f64,
    /// Restitution e = sqrt(K1/K2), in (0, 1]: the unloading stiffness is K2 = K1/e². Default 0.9.
    pub restitution: f64,
    /// Initial tangential stiffness over K1, K_T0/K1. Default 0.8. ≥ 0.
    pub tangential_ratio: f64,
    /// Sliding friction μ between spheres. Default 0.1. ≥ 0.
    pub friction: f64,
    /// Sliding friction μ between spheres and the floor. Default 0.1. ≥ 0.
    pub floor_friction: f64,
    /// Friction used during a pour, for pairs and the floor alike. Default 0.1. ≥ 0. A larger value pours looser beds (μ = 0.1 pours to v ≈ 0.62, denser than the paper's 0.568).
    pub pour_friction: f64,
    /// Normal dashpot ζ (fraction of critical). Default 0 (off, as in the paper). ≥ 0.
    pub damping: f64,
    /// Time step Δt, in s; 0 = automatic: t_c/50 (t_c: pair collision time), or a fifth of the stiffest mode's bound where that is smaller. Default 0. A Δt above the limit is refused: the smaller of t_c/10 and π/(6ω), ω the stiffest contact mode (unloading on K2 = K1/e², or the tangential spring with rotation); t_c/10 at the paper preset.
    pub time_step: f64,
    /// Amplitude a of the half-sine floor tap, in m. Default 8.97e-3 (a/d = 0.35, Γ = 2.03). In [0, 1e3].
    pub tap_amplitude: f64,
    /// Duration τ of the half sine, in s. Default 1/15. In (0, 1e6].
    pub tap_duration: f64,
    /// Rest t_r after the half sine, floor at rest at 0, in s. Default 0.3. In [0, 1e6].
    pub tap_rest: f64,
    /// A pour has settled when the kinetic energy per particle is below this, in m g d. Default 1e-5 (a settled bed rings at ≈ 2e-6). > 0.
    pub settle_energy: f64,
    /// Packing fraction of the random placement that starts a pour. Default 0.25. In (0, 0.3].
    pub pour_fraction: f64,
    /// Verlet skin, in d. Default 0.1. In [0, 1]; 0 = search the cells every step. Results do not depend on it.
    pub skin: f64,
    /// Height covered by the cell grid, in d; 0 = automatic (placement height + 2 d). Default 0.
    pub grid_height: f64,
    /// Bulk slab of the measures: `[margin, H_s − margin]`, in d. Default 2. ≥ 0.
    pub slab_margin: f64,
    /// The measures' ⟨Nc⟩ counts distances ≤ d (1 + ε): this is ε. Default 0. In [0, 1].
    pub contact_tolerance: f64,
    /// Step cap of a pour: one reaching it ends as capped. Default 1e6 (≈ 8 s). ≥ 1.
    pub max_pour_steps: u64,
    /// Seed of the random stream (pour placement). Default 1.
    pub seed: u64,
    /// Stream of the seed: realization k of an ensemble uses stream k. Default 0.
    pub stream: u64,
    /// Steps between the kinetic-energy checks of a pour. Default 100. ≥ 1.
    pub settle_interval: u32,
    /// Placement attempts allowed per particle before a pour is refused. Default 1000. ≥ 1.
    pub pour_attempts: u32,
    /// Contact slots per particle, 1 to 64. Default 16. A step that would need more is refused (`TAPSIM_ERR_CAPACITY`).
    pub contact_capacity: u32,
    /// Neighbour-list entries per particle, 1 to 1024. Default 32.
    pub neighbour_capacity: u32,
}

/// All zero: the fallback of `tapsim_dmd_config_default` should it ever panic (refused by every
/// function, since `struct_size` is 0).
pub(crate) const ZEROED_DMD_CONFIG: tapsim_dmd_config = tapsim_dmd_config {
    struct_size: 0,
    magic: 0,
    particles: 0,
    box_x: 0.0,
    box_z: 0.0,
    diameter: 0.0,
    density: 0.0,
    gravity: 0.0,
    stiffness: 0.0,
    restitution: 0.0,
    tangential_ratio: 0.0,
    friction: 0.0,
    floor_friction: 0.0,
    pour_friction: 0.0,
    damping: 0.0,
    time_step: 0.0,
    tap_amplitude: 0.0,
    tap_duration: 0.0,
    tap_rest: 0.0,
    settle_energy: 0.0,
    pour_fraction: 0.0,
    skin: 0.0,
    grid_height: 0.0,
    slab_margin: 0.0,
    contact_tolerance: 0.0,
    max_pour_steps: 0,
    seed: 0,
    stream: 0,
    settle_interval: 0,
    pour_attempts: 0,
    contact_capacity: 0,
    neighbour_capacity: 0,
};

impl crate::ptr::ConfigKind for tapsim_dmd_config {
    const MAGIC: u32 = TAPSIM_DMD_CONFIG_MAGIC;
    fn magic(&self) -> u32 {
        self.magic
    }
}

impl tapsim_dmd_config {
    /// The C form of a kernel configuration, with `struct_size` and `magic` set.
    pub(crate) fn from_kernel(c: &DmdConfig) -> Self {
        tapsim_dmd_config {
            struct_size: core::mem::size_of::<tapsim_dmd_config>(),
            magic: TAPSIM_DMD_CONFIG_MAGIC,
            particles: c.particles,
            box_x: c.box_x,
            box_z: c.box_z,
            diameter: c.diameter,
            density: c.density,
            gravity: c.gravity,
            stiffness: c.stiffness,
            restitution: c.restitution,
            tangential_ratio: c.tangential_ratio,
            friction: c.friction,
            floor_friction: c.floor_friction,
            pour_friction: c.pour_friction,
            damping: c.damping,
            time_step: c.time_step,
            tap_amplitude: c.tap.amplitude,
            tap_duration: c.tap.duration,
            tap_rest: c.tap.rest,
            settle_energy: c.settle_energy,
            pour_fraction: c.pour_fraction,
            skin: c.skin,
            grid_height: c.grid_height,
            slab_margin: c.measure.slab_margin,
            contact_tolerance: c.measure.contact_tolerance,
            max_pour_steps: c.max_pour_steps,
            seed: c.seed,
            stream: c.stream,
            settle_interval: c.settle_interval,
            pour_attempts: c.pour_attempts,
            contact_capacity: c.contact_capacity,
            neighbour_capacity: c.neighbour_capacity,
        }
    }

    /// The kernel configuration (ranges are the kernel's to check).
    pub(crate) fn to_kernel(self) -> DmdConfig {
        DmdConfig {
            particles: self.particles,
            box_x: self.box_x,
            box_z: self.box_z,
            diameter: self.diameter,
            density: self.density,
            gravity: self.gravity,
            stiffness: self.stiffness,
            restitution: self.restitution,
            tangential_ratio: self.tangential_ratio,
            friction: self.friction,
            floor_friction: self.floor_friction,
            pour_friction: self.pour_friction,
            damping: self.damping,
            time_step: self.time_step,
            settle_energy: self.settle_energy,
            pour_fraction: self.pour_fraction,
            skin: self.skin,
            grid_height: self.grid_height,
            max_pour_steps: self.max_pour_steps,
            seed: self.seed,
            stream: self.stream,
            settle_interval: self.settle_interval,
            pour_attempts: self.pour_attempts,
            contact_capacity: self.contact_capacity,
            neighbour_capacity: self.neighbour_capacity,
            tap: HalfSine {
                amplitude: self.tap_amplitude,
                duration: self.tap_duration,
                rest: self.tap_rest,
            },
            measure: MeasureConfig {
                slab_margin: self.slab_margin,
                contact_tolerance: self.contact_tolerance,
            },
        }
    }
}

/// Progress of a DMD pour, tap, host path or run.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct tapsim_dmd_progress {
    /// Time steps this call ran.
    pub used: u64,
    /// Steps of the operation so far.
    pub steps: u64,
    /// Time into the operation, in s (steps · Δt).
    pub time: f64,
    /// Kinetic energy per particle (translational + rotational) at the last check of a pour or at
    /// the end of a tap, path or run, in m g d (in J when g = 0); 0 before any.
    pub kinetic: f64,
    /// `TAPSIM_OPERATION_*`.
    pub operation: u32,
    /// `TAPSIM_OUTCOME_*`: `RUNNING`, `SETTLED`, `CAPPED` (step cap, or cancelled) or `DONE`.
    pub outcome: u32,
    /// 1 once the operation has ended, else 0.
    pub done: u32,
}

/// Measures of a DMD bed, in SI units: heights and slab bounds in m, energies in J.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct tapsim_dmd_measures {
    /// Surface height H_s (mean of the column tops), in m.
    pub surface_height: f64,
    /// Bulk solids fraction v in the slab `[margin, H_s − margin]`.
    pub bulk_fraction: f64,
    /// Global solids fraction N V_sphere / (L_x L_z H_s).
    pub global_fraction: f64,
    /// Bottom of the bulk slab, in m.
    pub slab_bottom: f64,
    /// Top of the bulk slab, in m.
    pub slab_top: f64,
    /// ⟨Nc⟩: mean geometric contacts per sphere in the slab (distance ≤ d (1 + ε)).
    pub coordination: f64,
    /// Mean center height, in m.
    pub mean_height: f64,
    /// Translational kinetic energy ½ m Σ v², in J.
    pub kinetic_translational: f64,
    /// Rotational kinetic energy ½ I Σ ω², in J.
    pub kinetic_rotational: f64,
    /// Kinetic energy per particle, in m g d (in J when g = 0).
    pub kinetic_per_particle: f64,
    /// Elastic energy stored in the contacts (normal and tangential springs), in J.
    pub elastic: f64,
    /// Potential energy m g Σ y, in J.
    pub potential: f64,
    /// Overlapping sphere pairs per particle, 2 · pair_contacts / N.
    pub contacts_per_particle: f64,
    /// Force-bearing pairs per particle, 2 · force_bearing / N.
    pub force_bearing_per_particle: f64,
    /// Largest overlap of any contact (pairs and floor), in m.
    pub max_overlap: f64,
    /// Time since creation, in s.
    pub time: f64,
    /// Floor height now, in m.
    pub floor_height: f64,
    /// Floor velocity now, in m/s.
    pub floor_velocity: f64,
    /// Time into the current or last operation (the tap phase time during a tap), in s.
    pub phase_time: f64,
    /// Steps since creation.
    pub steps: u64,
    /// Taps begun since the last pour.
    pub taps: u64,
    /// Number of particles measured (N).
    pub particles: u32,
    /// Particles with centers in the bulk slab.
    pub slab_particles: u32,
    /// Sphere pairs overlapping (α > 0).
    pub pair_contacts: u32,
    /// Sphere pairs carrying a normal force.
    pub force_bearing: u32,
    /// Spheres overlapping the floor (α > 0).
    pub floor_contacts: u32,
    /// Spheres pressed on the floor (normal force > 0).
    pub floor_force_bearing: u32,
    /// `TAPSIM_FLOOR_*`: what the floor is doing.
    pub floor_phase: u32,
    /// `TAPSIM_OPERATION_*`: the current or last operation.
    pub operation: u32,
    /// `TAPSIM_OUTCOME_*`: its outcome.
    pub outcome: u32,
}

fn dmd_operation(o: DmdOperation) -> u32 {
    match o {
        DmdOperation::None => TAPSIM_OPERATION_NONE,
        DmdOperation::Pour => TAPSIM_OPERATION_POUR,
        DmdOperation::Tap => TAPSIM_OPERATION_TAP,
        DmdOperation::Path => TAPSIM_OPERATION_PATH,
        DmdOperation::Run => TAPSIM_OPERATION_RUN,
    }
}

fn dmd_outcome(o: DmdOutcome) -> u32 {
    match o {
        DmdOutcome::Running => TAPSIM_OUTCOME_RUNNING,
        DmdOutcome::Settled => TAPSIM_OUTCOME_SETTLED,
        DmdOutcome::Capped => TAPSIM_OUTCOME_CAPPED,
        DmdOutcome::Done => TAPSIM_OUTCOME_DONE,
    }
}

impl From<DmdProgress> for tapsim_dmd_progress {
    fn from(p: DmdProgress) -> Self {
        tapsim_dmd_progress {
            used: p.used,
            steps: p.steps,
            time: p.time,
            kinetic: p.kinetic,
            operation: dmd_operation(p.operation),
            outcome: dmd_outcome(p.outcome),
            done: u32::from(p.done()),
        }
    }
}

impl tapsim_dmd_measures {
    /// The C form of the kernel's measures.
    pub(crate) fn new(m: &DmdMeasures) -> Self {
        tapsim_dmd_measures {
            surface_height: m.bed.surface_height,
            bulk_fraction: m.bed.bulk_fraction,
            global_fraction: m.bed.global_fraction,
            slab_bottom: m.bed.slab_bottom,
            slab_top: m.bed.slab_top,
            coordination: m.bed.coordination,
            mean_height: m.bed.mean_height,
            kinetic_translational: m.kinetic_translational,
            kinetic_rotational: m.kinetic_rotational,
            kinetic_per_particle: m.kinetic_per_particle,
            elastic: m.elastic,
            potential: m.potential,
            contacts_per_particle: m.contacts_per_particle,
            force_bearing_per_particle: m.force_bearing_per_particle,
            max_overlap: m.max_overlap,
            time: m.time,
            floor_height: m.floor.height,
            floor_velocity: m.floor.velocity,
            phase_time: m.phase_time,
            steps: m.steps,
            taps: m.taps,
            particles: m.bed.particles,
            slab_particles: m.bed.slab_particles,
            pair_contacts: m.pair_contacts,
            force_bearing: m.force_bearing,
            floor_contacts: m.floor_contacts,
            floor_force_bearing: m.floor_force_bearing,
            floor_phase: match m.floor_phase {
                FloorPhase::Rest => TAPSIM_FLOOR_REST,
                FloorPhase::Lift => TAPSIM_FLOOR_LIFT,
                FloorPhase::Host => TAPSIM_FLOOR_HOST,
            },
            operation: dmd_operation(m.operation),
            outcome: dmd_outcome(m.outcome),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dmd_config_round_trips() {
        let k = DmdConfig {
            seed: 9,
            friction: 0.3,
            ..DmdConfig::default()
        };
        assert_eq!(tapsim_dmd_config::from_kernel(&k).to_kernel(), k);
    }

    #[test]
    fn config_round_trips() {
        let k = McConfig {
            rule: SettleRule::FractionOnly,
            lateral_amplitude: LateralAmplitude::HeightProportional,
            adapt: false,
            seed: 99,
            ..McConfig::default()
        };
        assert_eq!(tapsim_mc_config::from_kernel(&k).to_kernel(), Ok(k));
    }

    #[test]
    fn unknown_values_are_refused() {
        let good = tapsim_mc_config::from_kernel(&McConfig::default());
        for bad in [
            tapsim_mc_config { adapt: 2, ..good },
            tapsim_mc_config {
                scale_intervals: u32::MAX,
                ..good
            },
            tapsim_mc_config {
                settle_rule: 2,
                ..good
            },
            tapsim_mc_config {
                lateral_amplitude: 7,
                ..good
            },
        ] {
            assert_eq!(bad.to_kernel(), Err(TAPSIM_ERR_UNKNOWN_ENUM));
        }
        assert_eq!(tap(2, 0.25), Err(TAPSIM_ERR_UNKNOWN_ENUM));
    }

    #[test]
    fn field_numbers_are_unique_and_named() {
        let mut seen = vec![TAPSIM_FIELD_NONE];
        for f in 1..FIELD_COUNT {
            assert_ne!(field_name(f), c"unknown field", "{f}");
            seen.push(f);
        }
        assert_eq!(field_name(FIELD_COUNT), c"unknown field");
        assert_eq!(field(ConfigField::BoxZ), TAPSIM_FIELD_BOX_Z);
        assert_eq!(field_name(TAPSIM_FIELD_BOX_Z), c"box_z");
        assert_eq!(
            field_name(field(ConfigField::ContactTolerance)),
            c"contact_tolerance"
        );
    }
}
