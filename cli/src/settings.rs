//! A study's resolved settings, validated before any work starts.

use std::path::PathBuf;

use tapsim_kernel::dmd::{Dmd, DmdConfig, HalfSine, STANDARD_GRAVITY};
use tapsim_kernel::mc::{Mc, McConfig};
use tapsim_kernel::{ConfigField, Error};

use crate::params::{AmplitudeArg, EngineArg, Params, RuleArg, TapSpec, DMD_ONLY, MC_ONLY};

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
    /// Taps between checkpoints (≥ 1).
    pub checkpoint_every: u32,
    /// Taps between trajectory frames (0: none).
    pub frames_every: u32,
    /// Whether the profile taps were given (else they are the first and the last tap).
    pub profile_at_given: bool,
    /// Kernel configuration shared by every realization (`seed` set, `stream` = 0; realization k
    /// runs with `stream = k`). With `--engine dmd` only its `seed` is used.
    pub mc: McConfig,
    /// The engine.
    pub engine: EngineArg,
    /// DMD configuration (SI units; `seed` set, `stream` = 0), with `--engine dmd`.
    pub dmd: Option<DmdConfig>,
    /// DMD: the half-sine tap of each arm (parallel to `arms`).
    pub dmd_taps: Vec<HalfSine>,
    /// The resolved settings as `study.toml`: every key that changes a result, defaults
    /// written out, so that `--config study.toml` runs the same study.
    pub study_toml: String,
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
        F::Diameter => "--diameter",
        F::Density => "--density",
        F::Stiffness => "--stiffness",
        F::Restitution => "--restitution",
        F::TangentialStiffness => "--tangential-ratio",
        F::Friction => "--friction",
        F::FloorFriction => "--floor-friction",
        F::PourFriction => "--pour-friction",
        F::Damping => "--damping",
        F::TimeStep => "--time-step",
        F::TapAmplitude => "--tap-amplitude",
        F::TapDuration => "--tap-duration",
        F::TapRest => "--tap-rest",
        F::SettleEnergy => "--settle-energy",
        F::SettleInterval => "--settle-interval",
        F::MaxPourSteps => "--max-pour-steps",
        F::ContactCapacity => "--contact-capacity",
        F::Skin => "--skin",
        F::NeighbourCapacity => "--neighbour-capacity",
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
        let given = p.clone();
        let engine = p.engine.unwrap_or(EngineArg::Mc);
        let foreign = match engine {
            EngineArg::Mc => (p.set_among(DMD_ONLY), "--engine dmd"),
            EngineArg::Dmd => (p.set_among(MC_ONLY), "--engine mc"),
        };
        if let Some(flag) = foreign.0.first() {
            return Err(format!("{flag}: only read by {}", foreign.1));
        }
        let d = McConfig::default();
        let md = d.measure;
        let dmd_arms = if engine == EngineArg::Dmd {
            Some(dmd_arms(&p)?)
        } else {
            None
        };
        let arms = match &dmd_arms {
            Some((arms, _)) => arms.clone(),
            None => p.tap.clone().unwrap_or_default(),
        };
        if arms.is_empty() {
            return Err("--tap: give at least one tap (gamma=G or lambda=L)".into());
        }
        for a in p.tap.iter().flatten() {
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
        let mut profile_at = p.profile_at.clone().unwrap_or_else(|| vec![0, taps]);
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
        let out = p.out.clone().unwrap_or_else(|| PathBuf::from("tapsim-out"));
        let checkpoint_every = p.checkpoint_every.unwrap_or(1);
        if checkpoint_every == 0 {
            return Err("--checkpoint-every: must be at least 1 tap".into());
        }
        let frames_every = p.frames_every.unwrap_or(0);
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
        let (dmd, dmd_taps) = match dmd_arms {
            Some((_, taps)) => {
                let c = dmd_config(&p, taps[0]);
                Dmd::storage_size(&c).map_err(|e| dmd_message(e, &c))?;
                (Some(c), taps)
            }
            None => (None, Vec::new()),
        };
        let size = match &dmd {
            Some(c) => Dmd::storage_size(c).map_err(|e| dmd_message(e, c))?,
            None => Mc::storage_size(&mc).map_err(|e| kernel_message(e, &mc))?,
        };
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
        let mut settings = Settings {
            arms,
            taps,
            realizations,
            threads,
            profile_at,
            profile_bin,
            out,
            checkpoint_every,
            frames_every,
            profile_at_given: p.profile_at.is_some(),
            mc,
            engine,
            dmd,
            dmd_taps,
            study_toml: String::new(),
        };
        settings.study_toml = study_toml(given, &settings)?;
        Ok(settings)
    }
}

/// The settings as a TOML file for `--config`: the merged parameters with the taps, M, seed,
/// profile bin and every kernel field of the engine written out (the profile taps only if they
/// were given: by default they follow `taps`). The worker threads, `--out` and the checkpoint
/// interval change no result and are left out.
fn study_toml(p: Params, s: &Settings) -> Result<String, String> {
    let mut q = Params {
        out: None,
        threads: None,
        checkpoint_every: None,
        taps: Some(s.taps),
        realizations: Some(s.realizations),
        profile_bin: Some(s.profile_bin),
        profile_at: s.profile_at_given.then(|| s.profile_at.clone()),
        frames_every: Some(s.frames_every),
        engine: Some(s.engine),
        ..p
    };
    match &s.dmd {
        None => {
            let c = &s.mc;
            q.seed = Some(c.seed);
            q.particles = Some(c.particles);
            q.box_x = Some(c.box_x);
            q.box_z = Some(c.box_z);
            q.beta = Some(c.beta);
            q.gravity = Some(c.gravity);
            q.delta_pour = Some(c.delta_pour);
            q.delta_tap = Some(c.delta_tap);
            q.delta_min = Some(c.delta_min);
            q.adapt = Some(c.adapt);
            q.adapt_interval = Some(c.adapt_interval);
            q.adapt_factor = Some(c.adapt_factor);
            q.sample_interval = Some(c.sample_interval);
            q.scale_intervals = Some(c.scale_intervals);
            q.reference_particles = Some(c.reference_particles);
            q.settle_rule = Some(match c.rule {
                tapsim_kernel::mc::SettleRule::FractionAndHeight => RuleArg::FractionAndHeight,
                tapsim_kernel::mc::SettleRule::FractionOnly => RuleArg::FractionOnly,
            });
            q.fraction_tolerance = Some(c.fraction_tolerance);
            q.height_tolerance = Some(c.height_tolerance);
            q.passes = Some(c.passes);
            q.max_trials = Some(c.max_trials);
            q.pour_fraction = Some(c.pour_fraction);
            q.pour_attempts = Some(c.pour_attempts);
            q.lateral_amplitude = Some(match c.lateral_amplitude {
                tapsim_kernel::mc::LateralAmplitude::Uniform => AmplitudeArg::Uniform,
                tapsim_kernel::mc::LateralAmplitude::HeightProportional => {
                    AmplitudeArg::HeightProportional
                }
            });
            q.grid_height = Some(c.grid_height);
            q.ceiling = Some(c.ceiling);
            q.cell_capacity = Some(c.cell_capacity);
            q.slab_margin = Some(c.measure.slab_margin);
            q.contact_tolerance = Some(c.measure.contact_tolerance);
        }
        Some(c) => {
            let paper = HalfSine::PAPER;
            q.seed = Some(c.seed);
            q.particles = Some(c.particles);
            q.box_x = Some(c.box_x);
            q.box_z = Some(c.box_z);
            q.diameter = Some(c.diameter);
            q.density = Some(c.density);
            // Gravity is given in g: write it only where g → m/s² gives back the same bits.
            let g = c.gravity / STANDARD_GRAVITY;
            if q.gravity.is_none() && g * STANDARD_GRAVITY == c.gravity {
                q.gravity = Some(g);
            }
            q.stiffness = Some(c.stiffness);
            q.restitution = Some(c.restitution);
            q.tangential_ratio = Some(c.tangential_ratio);
            q.friction = Some(c.friction);
            q.floor_friction = Some(c.floor_friction);
            q.pour_friction = Some(c.pour_friction);
            q.damping = Some(c.damping);
            q.time_step = Some(c.time_step);
            q.tap_duration = Some(p_or(q.tap_duration, paper.duration));
            q.tap_rest = Some(p_or(q.tap_rest, paper.rest));
            q.settle_energy = Some(c.settle_energy);
            q.settle_interval = Some(c.settle_interval);
            q.max_pour_steps = Some(c.max_pour_steps);
            q.pour_fraction = Some(c.pour_fraction);
            q.pour_attempts = Some(c.pour_attempts);
            q.contact_capacity = Some(c.contact_capacity);
            q.skin = Some(c.skin);
            q.neighbour_capacity = Some(c.neighbour_capacity);
            q.grid_height = Some(c.grid_height);
            q.slab_margin = Some(c.measure.slab_margin);
            q.contact_tolerance = Some(c.measure.contact_tolerance);
        }
    }
    let paper_tap = s.dmd.is_some() && q.tap.is_none() && q.tap_amplitude.is_none();
    let body = toml::to_string(&q).map_err(|e| format!("study.toml: {e}"))?;
    Ok(format!(
        "# The resolved settings of this study (tapsim {}). `tapsim study --config study.toml\n\
         # --out DIR` runs it again with the same results; `tapsim study --resume DIR` continues it.\n\
         # Not here because they change no result: threads, out, checkpoint-every.{}\n{body}",
        env!("CARGO_PKG_VERSION"),
        match (s.profile_at_given, paper_tap) {
            (true, false) => "",
            (false, false) => "\n# profile-at is not given: the first and the last tap.",
            (true, true) => "\n# tap and tap-amplitude are not given: the paper's half sine (8.97 mm).",
            (false, true) => "\n# profile-at is not given: the first and the last tap.\n# tap and tap-amplitude are not given: the paper's half sine (8.97 mm).",
        }
    ))
}

fn p_or(x: Option<f64>, default: f64) -> f64 {
    x.unwrap_or(default)
}

/// DMD arms: `--tap gamma=Γ` (peak floor acceleration in g, repeatable) or one arm of
/// `--tap-amplitude` (in d), else the paper's tap; durations from `--tap-duration`/`--tap-rest`.
fn dmd_arms(p: &Params) -> Result<(Vec<TapSpec>, Vec<HalfSine>), String> {
    let paper = HalfSine::PAPER;
    let d = p.diameter.unwrap_or(DmdConfig::default().diameter);
    let g = p.gravity.unwrap_or(1.0) * STANDARD_GRAVITY;
    let duration = p.tap_duration.unwrap_or(paper.duration);
    let rest = p.tap_rest.unwrap_or(paper.rest);
    if let Some(TapSpec::Lambda(_)) = p
        .tap
        .iter()
        .flatten()
        .find(|t| matches!(t, TapSpec::Lambda(_)))
    {
        return Err("--tap lambda: the DMD engine taps by a half sine; give --tap gamma=Γ or --tap-amplitude".into());
    }
    match (&p.tap, p.tap_amplitude) {
        (Some(_), Some(_)) => {
            Err("--tap-amplitude: give either --tap gamma=Γ or --tap-amplitude, not both".into())
        }
        (Some(arms), None) => {
            if !(duration.is_finite() && duration > 0.0) {
                return Err(format!(
                    "--tap-duration {duration}: must be a finite time > 0 s"
                ));
            }
            if g <= 0.0 {
                return Err(
                    "--tap gamma: Γ needs gravity (--gravity > 0); give --tap-amplitude".into(),
                );
            }
            let taps = arms
                .iter()
                .map(|a| match a {
                    TapSpec::Gamma(gamma) => HalfSine::from_gamma(*gamma, duration, rest, g),
                    TapSpec::Lambda(_) => paper,
                })
                .collect();
            Ok((arms.clone(), taps))
        }
        (None, amplitude) => {
            if let Some(a) = amplitude.filter(|a| !(a.is_finite() && *a > 0.0)) {
                return Err(format!(
                    "--tap-amplitude {a}: must be a finite length > 0 d"
                ));
            }
            let tap = HalfSine {
                amplitude: amplitude.map_or(paper.amplitude, |a| a * d),
                duration,
                rest,
            };
            let gamma = if g > 0.0 { tap.gamma(g) } else { 0.0 };
            Ok((vec![TapSpec::Gamma(gamma)], vec![tap]))
        }
    }
}

/// The DMD configuration of the parameters (kernel defaults for what is not given).
fn dmd_config(p: &Params, tap: HalfSine) -> DmdConfig {
    let d = DmdConfig::default();
    DmdConfig {
        particles: p.particles.unwrap_or(d.particles),
        box_x: p.box_x.unwrap_or(d.box_x),
        box_z: p.box_z.unwrap_or(d.box_z),
        diameter: p.diameter.unwrap_or(d.diameter),
        density: p.density.unwrap_or(d.density),
        gravity: p.gravity.map_or(d.gravity, |g| g * STANDARD_GRAVITY),
        stiffness: p.stiffness.unwrap_or(d.stiffness),
        restitution: p.restitution.unwrap_or(d.restitution),
        tangential_ratio: p.tangential_ratio.unwrap_or(d.tangential_ratio),
        friction: p.friction.unwrap_or(d.friction),
        floor_friction: p.floor_friction.unwrap_or(d.floor_friction),
        pour_friction: p.pour_friction.unwrap_or(d.pour_friction),
        damping: p.damping.unwrap_or(d.damping),
        time_step: p.time_step.unwrap_or(d.time_step),
        tap,
        settle_energy: p.settle_energy.unwrap_or(d.settle_energy),
        settle_interval: p.settle_interval.unwrap_or(d.settle_interval),
        max_pour_steps: p.max_pour_steps.unwrap_or(d.max_pour_steps),
        pour_fraction: p.pour_fraction.unwrap_or(d.pour_fraction),
        pour_attempts: p.pour_attempts.unwrap_or(d.pour_attempts),
        contact_capacity: p.contact_capacity.unwrap_or(d.contact_capacity),
        skin: p.skin.unwrap_or(d.skin),
        neighbour_capacity: p.neighbour_capacity.unwrap_or(d.neighbour_capacity),
        grid_height: p.grid_height.unwrap_or(d.grid_height),
        measure: tapsim_kernel::measure::MeasureConfig {
            slab_margin: p.slab_margin.unwrap_or(d.measure.slab_margin),
            contact_tolerance: p.contact_tolerance.unwrap_or(d.measure.contact_tolerance),
        },
        seed: p.seed.unwrap_or(d.seed),
        stream: 0,
    }
}

/// The value of a DMD configuration field, as the user wrote it (lengths in d, gravity in g).
fn dmd_value_of(field: ConfigField, c: &DmdConfig) -> String {
    use ConfigField as F;
    match field {
        F::Particles => c.particles.to_string(),
        F::BoxX => c.box_x.to_string(),
        F::BoxZ => c.box_z.to_string(),
        F::Gravity => (c.gravity / STANDARD_GRAVITY).to_string(),
        F::PourFraction => c.pour_fraction.to_string(),
        F::PourAttempts => c.pour_attempts.to_string(),
        F::GridHeight => c.grid_height.to_string(),
        F::SlabMargin => c.measure.slab_margin.to_string(),
        F::ContactTolerance => c.measure.contact_tolerance.to_string(),
        F::Diameter => c.diameter.to_string(),
        F::Density => c.density.to_string(),
        F::Stiffness => c.stiffness.to_string(),
        F::Restitution => c.restitution.to_string(),
        F::TangentialStiffness => c.tangential_ratio.to_string(),
        F::Friction => c.friction.to_string(),
        F::FloorFriction => c.floor_friction.to_string(),
        F::PourFriction => c.pour_friction.to_string(),
        F::Damping => c.damping.to_string(),
        F::TimeStep => c.time_step.to_string(),
        F::TapAmplitude => (c.tap.amplitude / c.diameter).to_string(),
        F::TapDuration => c.tap.duration.to_string(),
        F::TapRest => c.tap.rest.to_string(),
        F::SettleEnergy => c.settle_energy.to_string(),
        F::SettleInterval => c.settle_interval.to_string(),
        F::MaxPourSteps => c.max_pour_steps.to_string(),
        F::ContactCapacity => c.contact_capacity.to_string(),
        F::Skin => c.skin.to_string(),
        F::NeighbourCapacity => c.neighbour_capacity.to_string(),
        _ => String::new(),
    }
}

/// One line for a DMD validation error, naming the flag.
fn dmd_message(e: Error, c: &DmdConfig) -> String {
    match e {
        Error::InvalidConfig(ConfigField::TimeStep) => format!(
            "--time-step {}: must be 0 (automatic) or at most {:.4e} s (t_c/10, and 12 steps per period of the stiffest contact mode: unloading on K1/e², tangential K_T0 with the rotation)",
            c.time_step,
            c.time_step_limit()
        ),
        Error::InvalidConfig(ConfigField::TapAmplitude) => format!(
            "--tap-amplitude / --tap gamma: amplitude {} d out of range",
            c.tap.amplitude / c.diameter
        ),
        Error::InvalidConfig(field) => {
            format!("{} {}: value out of range", flag_of(field), dmd_value_of(field, c))
        }
        Error::BoxTooSmall => format!(
            "--box-x {} / --box-z {}: box too small for the DMD cell list (each side needs at least 3 (1 + skin) d)",
            c.box_x, c.box_z
        ),
        other => format!("invalid DMD configuration: {other}"),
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
