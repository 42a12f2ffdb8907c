//! A study's resolved settings, validated before any work starts.

use std::path::PathBuf;

use tapsim_kernel::mc::{Mc, McConfig};
use tapsim_kernel::{ConfigField, Error};

use crate::params::{Params, TapSpec};

/// Everything a study needs, every value known and checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// The arms of the study: one tap each, every arm over the same M poured beds.
    pub arms: Vec<TapSpec>,
    /// Taps per realization.
    pub taps: u32,
    /// Realizations M.
    pub realizations: u32,
    /// Worker threads.
    pub threads: usize,
    /// Taps at which profiles are written, sorted and deduplicated.
    pub profile_at: Vec<u32>,
    /// Profile bin width, in d.
    pub profile_bin: f64,
    /// Output directory.
    pub out: PathBuf,
    /// Kernel configuration shared by every realization (`seed` set, `stream` = 0; realization k
    /// runs with `stream = k`).
    pub mc: McConfig,
}

/// The flag that sets a kernel configuration field.
pub fn flag_of(field: ConfigField) -> &'static str {
    use ConfigField as F;
    match field {
        F::Particles => "--particles",
        F::BoxX => "--box-x",
        F::BoxZ => "--box-z",
        F::Beta => "--beta",
        F::Gravity => "--gravity",
        F::DeltaPour => "--delta-pour",
        F::DeltaTap => "--delta-tap",
        F::DeltaMin => "--delta-min",
        F::AdaptInterval => "--adapt-interval",
        F::AdaptFactor => "--adapt-factor",
        F::SampleInterval => "--sample-interval",
        F::FractionTolerance => "--fraction-tolerance",
        F::HeightTolerance => "--height-tolerance",
        F::Passes => "--passes",
        F::MaxTrials => "--max-trials",
        F::PourFraction => "--pour-fraction",
        F::PourAttempts => "--pour-attempts",
        F::GridHeight => "--grid-height",
        F::Ceiling => "--ceiling",
        F::CellCapacity => "--cell-capacity",
        F::SlabMargin => "--slab-margin",
        F::ContactTolerance => "--contact-tolerance",
        F::ReferenceParticles => "--reference-particles",
        // DMD fields: the Monte Carlo configuration never names them.
        F::Diameter
        | F::Density
        | F::Stiffness
        | F::Restitution
        | F::TangentialStiffness
        | F::Friction
        | F::FloorFriction
        | F::PourFriction
        | F::Damping
        | F::TimeStep
        | F::TapAmplitude
        | F::TapDuration
        | F::TapRest
        | F::SettleEnergy
        | F::SettleInterval
        | F::MaxPourSteps
        | F::ContactCapacity
        | F::Skin
        | F::NeighbourCapacity => "--config",
    }
}

/// The value of a configuration field, as the user wrote it.
fn value_of(field: ConfigField, c: &McConfig) -> String {
    use ConfigField as F;
    match field {
        F::Particles => c.particles.to_string(),
        F::BoxX => c.box_x.to_string(),
        F::BoxZ => c.box_z.to_string(),
        F::Beta => c.beta.to_string(),
        F::Gravity => c.gravity.to_string(),
        F::DeltaPour => c.delta_pour.to_string(),
        F::DeltaTap => c.delta_tap.to_string(),
        F::DeltaMin => c.delta_min.to_string(),
        F::AdaptInterval => c.adapt_interval.to_string(),
        F::AdaptFactor => c.adapt_factor.to_string(),
        F::SampleInterval => c.sample_interval.to_string(),
        F::FractionTolerance => c.fraction_tolerance.to_string(),
        F::HeightTolerance => c.height_tolerance.to_string(),
        F::Passes => c.passes.to_string(),
        F::MaxTrials => c.max_trials.to_string(),
        F::PourFraction => c.pour_fraction.to_string(),
        F::PourAttempts => c.pour_attempts.to_string(),
        F::GridHeight => c.grid_height.to_string(),
        F::Ceiling => c.ceiling.to_string(),
        F::CellCapacity => c.cell_capacity.to_string(),
        F::SlabMargin => c.measure.slab_margin.to_string(),
        F::ContactTolerance => c.measure.contact_tolerance.to_string(),
        F::ReferenceParticles => c.reference_particles.to_string(),
        F::Diameter
        | F::Density
        | F::Stiffness
        | F::Restitution
        | F::TangentialStiffness
        | F::Friction
        | F::FloorFriction
        | F::PourFriction
        | F::Damping
        | F::TimeStep
        | F::TapAmplitude
        | F::TapDuration
        | F::TapRest
        | F::SettleEnergy
        | F::SettleInterval
        | F::MaxPourSteps
        | F::ContactCapacity
        | F::Skin
        | F::NeighbourCapacity => String::new(),
    }
}

/// Memory the machine has available, in bytes, if known (Linux `MemAvailable`).
fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

impl Settings {
    /// Resolves merged parameters (defaults included) and checks every value.
    ///
    /// # Errors
    /// One line naming the flag at fault.
    pub fn resolve(p: Params) -> Result<Settings, String> {
        let d = McConfig::default();
        let md = d.measure;
        let arms = p.tap.unwrap_or_default();
        if arms.is_empty() {
            return Err("--tap: give at least one tap (gamma=G or lambda=L)".into());
        }
        for a in &arms {
            a.check()?;
        }
        let mut labels: Vec<String> = arms.iter().map(TapSpec::label).collect();
        labels.sort();
        labels.dedup();
        if labels.len() != arms.len() {
            return Err("--tap: the same tap is given twice".into());
        }
        if arms.contains(&TapSpec::Lambda(None))
            && arms
                .iter()
                .filter(|a| matches!(a, TapSpec::Gamma(_)))
                .count()
                != 1
        {
            return Err("--tap lambda=auto needs exactly one gamma tap to match".into());
        }
        let taps = p.taps.unwrap_or(0);
        let realizations = p.realizations.unwrap_or(1);
        if realizations == 0 {
            return Err("--realizations: must be at least 1".into());
        }
        let threads = match p.threads {
            Some(0) => return Err("--threads: must be at least 1".into()),
            Some(t) => t,
            None => std::thread::available_parallelism().map_or(1, |n| n.get()),
        };
        let mut profile_at = p.profile_at.unwrap_or_else(|| vec![0, taps]);
        profile_at.sort_unstable();
        profile_at.dedup();
        if let Some(&t) = profile_at.iter().find(|&&t| t > taps) {
            return Err(format!(
                "--profile-at: tap {t} is beyond --taps {taps} (row 0 is the poured bed)"
            ));
        }
        let profile_bin = p.profile_bin.unwrap_or(0.05);
        if !(profile_bin.is_finite() && profile_bin > 0.0) {
            return Err(format!(
                "--profile-bin: must be a finite width > 0 d, got {profile_bin}"
            ));
        }
        let out = p.out.unwrap_or_else(|| PathBuf::from("tapsim-out"));
        let mc = McConfig {
            particles: p.particles.unwrap_or(d.particles),
            box_x: p.box_x.unwrap_or(d.box_x),
            box_z: p.box_z.unwrap_or(d.box_z),
            beta: p.beta.unwrap_or(d.beta),
            gravity: p.gravity.unwrap_or(d.gravity),
            delta_pour: p.delta_pour.unwrap_or(d.delta_pour),
            delta_tap: p.delta_tap.unwrap_or(d.delta_tap),
            delta_min: p.delta_min.unwrap_or(d.delta_min),
            adapt: p.adapt.unwrap_or(d.adapt),
            adapt_interval: p.adapt_interval.unwrap_or(d.adapt_interval),
            adapt_factor: p.adapt_factor.unwrap_or(d.adapt_factor),
            sample_interval: p.sample_interval.unwrap_or(d.sample_interval),
            scale_intervals: p.scale_intervals.unwrap_or(d.scale_intervals),
            reference_particles: p.reference_particles.unwrap_or(d.reference_particles),
            rule: p.settle_rule.map_or(d.rule, Into::into),
            fraction_tolerance: p.fraction_tolerance.unwrap_or(d.fraction_tolerance),
            height_tolerance: p.height_tolerance.unwrap_or(d.height_tolerance),
            passes: p.passes.unwrap_or(d.passes),
            max_trials: p.max_trials.unwrap_or(d.max_trials),
            pour_fraction: p.pour_fraction.unwrap_or(d.pour_fraction),
            pour_attempts: p.pour_attempts.unwrap_or(d.pour_attempts),
            lateral_amplitude: p.lateral_amplitude.map_or(d.lateral_amplitude, Into::into),
            grid_height: p.grid_height.unwrap_or(d.grid_height),
            ceiling: p.ceiling.unwrap_or(d.ceiling),
            cell_capacity: p.cell_capacity.unwrap_or(d.cell_capacity),
            measure: tapsim_kernel::measure::MeasureConfig {
                slab_margin: p.slab_margin.unwrap_or(md.slab_margin),
                contact_tolerance: p.contact_tolerance.unwrap_or(md.contact_tolerance),
            },
            seed: p.seed.unwrap_or(d.seed),
            stream: 0,
        };
        let size = Mc::storage_size(&mc).map_err(|e| kernel_message(e, &mc))?;
        // Every realization of every arm lives at once (the ensemble advances tap by tap).
        let sims = arms.len() as u64 * u64::from(realizations);
        let need = size.bytes() as u64 * sims;
        if let Some(avail) = available_memory() {
            if need > avail {
                return Err(format!(
                    "--particles {}: {} realizations need {:.1} GiB, more than the {:.1} GiB available",
                    mc.particles,
                    sims,
                    need as f64 / (1u64 << 30) as f64,
                    avail as f64 / (1u64 << 30) as f64
                ));
            }
        }
        Ok(Settings {
            arms,
            taps,
            realizations,
            threads,
            profile_at,
            profile_bin,
            out,
            mc,
        })
    }
}

/// One line for a kernel validation error, naming the flag.
fn kernel_message(e: Error, mc: &McConfig) -> String {
    match e {
        Error::InvalidConfig(ConfigField::GridHeight) if mc.grid_height > 0.0 => {
            let world_area = mc.box_x * mc.box_z;
            let pour = 0.5 + f64::from(mc.particles) * std::f64::consts::PI / 6.0
                / (world_area * mc.pour_fraction);
            format!(
                "--grid-height {}: too low for --particles {} (their pour starts up to {:.2} d high), or the grid is too large",
                mc.grid_height, mc.particles, pour
            )
        }
        Error::InvalidConfig(ConfigField::GridHeight) => format!(
            "--particles {}: too many for a {} d × {} d box (the cell grid would be too large)",
            mc.particles, mc.box_x, mc.box_z
        ),
        Error::InvalidConfig(ConfigField::Particles) => format!(
            "--particles {}: must be between 1 and 2^31",
            mc.particles
        ),
        Error::InvalidConfig(field) => {
            format!("{} {}: value out of range", flag_of(field), value_of(field, mc))
        }
        Error::BoxTooSmall => format!(
            "--box-x {} / --box-z {}: box too small for the cell list (each side needs at least 3 (1 + ε) d)",
            mc.box_x, mc.box_z
        ),
        other => format!("invalid configuration: {other}"),
    }
}
