//! Study parameters: the same keys as command-line flags and in a `--config` TOML file.
//!
//! Every field is optional so that the layers can be merged: flags override the file, the file
//! overrides the preset, the preset overrides the defaults ([`Params::merge`]).

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use clap::{Args, ValueEnum};
use serde::{Deserialize, Serialize};
use tapsim_kernel::mc::{LateralAmplitude, SettleRule, Tap};

/// A tap given as `gamma=0.25` (lift by γ d) or `lambda=1.025` (dilate by λ from the floor).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TapSpec {
    /// Lift by γ d.
    Gamma(f64),
    /// Dilate by λ; `None` (written `lambda=auto`) means the λ that injects the same energy as
    /// the run's γ-tap: `λ − 1 = γ d / ȳ` with ȳ the poured bed's mean center height.
    Lambda(Option<f64>),
}

impl TapSpec {
    /// A label usable as a directory name and a column prefix: `gamma_0.25`, `lambda_1.025`.
    pub fn label(&self) -> String {
        match self {
            TapSpec::Gamma(g) => format!("gamma_{g}"),
            TapSpec::Lambda(Some(l)) => format!("lambda_{l}"),
            TapSpec::Lambda(None) => "lambda_auto".to_string(),
        }
    }

    /// The kernel's tap, once an automatic λ is resolved.
    pub fn kernel_tap(&self, auto_lambda: f64) -> Tap {
        match *self {
            TapSpec::Gamma(gamma) => Tap::Lift { gamma },
            TapSpec::Lambda(l) => Tap::Dilate {
                lambda: l.unwrap_or(auto_lambda),
            },
        }
    }

    /// Checks the intensity: γ > 0 and λ > 1, finite.
    ///
    /// # Errors
    /// A message naming the bad value.
    pub fn check(&self) -> Result<(), String> {
        match *self {
            TapSpec::Gamma(g) if !(g.is_finite() && g > 0.0) => {
                Err(format!("--tap gamma={g}: γ must be a finite number > 0"))
            }
            TapSpec::Lambda(Some(l)) if !(l.is_finite() && l > 1.0) => {
                Err(format!("--tap lambda={l}: λ must be a finite number > 1"))
            }
            _ => Ok(()),
        }
    }
}

impl fmt::Display for TapSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TapSpec::Gamma(g) => write!(f, "gamma={g}"),
            TapSpec::Lambda(Some(l)) => write!(f, "lambda={l}"),
            TapSpec::Lambda(None) => f.write_str("lambda=auto"),
        }
    }
}

impl FromStr for TapSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (kind, value) = s
            .split_once('=')
            .ok_or_else(|| format!("expected gamma=VALUE or lambda=VALUE, got '{s}'"))?;
        let number = |v: &str| {
            v.trim()
                .parse::<f64>()
                .map_err(|_| format!("'{v}' is not a number"))
        };
        let spec = match kind.trim() {
            "gamma" => TapSpec::Gamma(number(value)?),
            "lambda" if value.trim() == "auto" => TapSpec::Lambda(None),
            "lambda" => TapSpec::Lambda(Some(number(value)?)),
            other => return Err(format!("unknown tap kind '{other}' (use gamma or lambda)")),
        };
        spec.check().map_err(|e| {
            // Drop the flag prefix: clap adds its own context.
            e.split_once(": ").map_or(e.clone(), |(_, m)| m.to_string())
        })?;
        Ok(spec)
    }
}

impl TryFrom<String> for TapSpec {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        s.parse()
    }
}

impl Serialize for TapSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for TapSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// Settle rule (`--settle-rule`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RuleArg {
    /// v and ȳ must both stop changing (default).
    FractionAndHeight,
    /// The paper's rule to the letter: v only.
    FractionOnly,
}

impl From<RuleArg> for SettleRule {
    fn from(r: RuleArg) -> Self {
        match r {
            RuleArg::FractionAndHeight => SettleRule::FractionAndHeight,
            RuleArg::FractionOnly => SettleRule::FractionOnly,
        }
    }
}

/// Lateral amplitude of λ-taps (`--lateral-amplitude`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AmplitudeArg {
    /// `A = (λ − 1) d` (default).
    Uniform,
    /// `A_i = (λ − 1) y_i`.
    HeightProportional,
}

impl From<AmplitudeArg> for LateralAmplitude {
    fn from(a: AmplitudeArg) -> Self {
        match a {
            AmplitudeArg::Uniform => LateralAmplitude::Uniform,
            AmplitudeArg::HeightProportional => LateralAmplitude::HeightProportional,
        }
    }
}

/// Simulation engine (`--engine`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EngineArg {
    /// Hard-sphere Monte Carlo (docs/model.md §1; default).
    Mc,
    /// Soft-sphere DMD with half-sine floor taps (docs/model.md §2).
    Dmd,
}

/// A preset for one of the paper's figures (`--preset`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Preset {
    /// Fig. 3: γ = 0.25 against λ = 1.025 at equal injected energy.
    Fig3,
    /// Fig. 4: ⟨v⟩(n) for γ = 0.1, 0.2, 0.25, and the final ⟨v⟩ for 0.1 ≤ γ ≤ 0.5 (the inset).
    Fig4,
    /// Fig. 5: density profiles of γ = 0.25 after 0, 50 and 250 taps.
    Fig5,
}

/// Parses a count that must be a whole number ≥ 0 (so `-3` gets a clear message).
fn count<T: FromStr>(s: &str) -> Result<T, String> {
    s.trim()
        .parse::<T>()
        .map_err(|_| format!("expected a whole number ≥ 0, got '{s}'"))
}

fn number(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| format!("expected a number, got '{s}'"))
}

/// Every key of a study. `None` means "not given at this layer".
#[derive(Clone, Debug, Default, PartialEq, Args, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct Params {
    /// Engine: `mc` (hard-sphere Monte Carlo) or `dmd` (soft-sphere DMD). [default: mc]
    #[arg(long, value_enum)]
    pub engine: Option<EngineArg>,
    /// Tap, `gamma=G` (lift by G d) or `lambda=L` (dilate by L); repeat for several arms. [default: gamma=0.25; compare: gamma=0.25 and lambda=1.025; DMD: the paper's half sine, Γ = 2.03]
    #[arg(long, value_name = "KIND=VALUE", allow_negative_numbers = true)]
    pub tap: Option<Vec<TapSpec>>,
    /// Taps per realization (row 0 of taps.csv is the poured bed). [default: 40; compare: 20; DMD: 5]
    #[arg(long, value_parser = count::<u32>, allow_negative_numbers = true)]
    pub taps: Option<u32>,
    /// Realizations M of the ensemble; realization k uses stream k of the seed. [default: 2]
    #[arg(long, value_parser = count::<u32>, allow_negative_numbers = true)]
    pub realizations: Option<u32>,
    /// Worker threads. Results do not depend on it. [default: all cores]
    #[arg(long, value_parser = count::<usize>, allow_negative_numbers = true)]
    pub threads: Option<usize>,
    /// Seed of the random streams. [default: 1]
    #[arg(long, value_parser = count::<u64>, allow_negative_numbers = true)]
    pub seed: Option<u64>,
    /// Taps at which to write the realization-averaged density profile. [default: the first and the last tap]
    #[arg(long, value_delimiter = ',', value_parser = count::<u32>, allow_negative_numbers = true)]
    pub profile_at: Option<Vec<u32>>,
    /// Bin width of the density profile, in d. [default: 0.05]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub profile_bin: Option<f64>,
    /// Output directory. [default: tapsim-out]
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Save every realization's state every N taps (and at the end or a stop), for `--resume`. [default: 1]
    #[arg(long, value_name = "N", value_parser = count::<u32>, allow_negative_numbers = true)]
    pub checkpoint_every: Option<u32>,
    /// Append a frame to `trajectory_<k>.xyz` every N taps (0: no trajectory). [default: 0]
    #[arg(long, value_name = "N", value_parser = count::<u32>, allow_negative_numbers = true)]
    pub frames_every: Option<u32>,

    /// Number of spheres N. [default: 3456; DMD: 600]
    #[arg(long, value_parser = count::<u32>, allow_negative_numbers = true)]
    pub particles: Option<u32>,
    /// Periodic box side along x, in d. [default: 12; DMD: 6]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub box_x: Option<f64>,
    /// Periodic box side along z, in d. [default: 12; DMD: 6]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub box_z: Option<f64>,
    /// Reduced inverse temperature β* = β m g d (`inf`: no uphill move is accepted). [default: inf]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub beta: Option<f64>,
    /// Gravity in units of m g (1 on, 0 off). [default: 1]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub gravity: Option<f64>,
    /// Maximum displacement δ at the start of the pour, in d. [default: 0.5]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub delta_pour: Option<f64>,
    /// δ reset at the start of every tap, in d. [default: 0.1]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub delta_tap: Option<f64>,
    /// A settle whose δ falls below this (in d) ends as frozen. [default: 1e-6]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub delta_min: Option<f64>,
    /// Whether δ adapts (true/false). [default: true]
    #[arg(long, value_name = "BOOL")]
    pub adapt: Option<bool>,
    /// Adaptation window in trials, stated for --reference-particles. [default: 10000]
    #[arg(long, value_parser = count::<u64>, allow_negative_numbers = true)]
    pub adapt_interval: Option<u64>,
    /// Adaptation factor, in (0, 1]. [default: 0.995]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub adapt_factor: Option<f64>,
    /// Trials between samples of v in a settle, stated for --reference-particles. [default: 1000000]
    #[arg(long, value_parser = count::<u64>, allow_negative_numbers = true)]
    pub sample_interval: Option<u64>,
    /// Scale both intervals by N / reference-particles (true/false). [default: true]
    #[arg(long, value_name = "BOOL")]
    pub scale_intervals: Option<bool>,
    /// The N the intervals are stated for. [default: 3456]
    #[arg(long, value_parser = count::<u32>, allow_negative_numbers = true)]
    pub reference_particles: Option<u32>,
    /// Convergence rule of a settle. [default: fraction-and-height]
    #[arg(long, value_enum)]
    pub settle_rule: Option<RuleArg>,
    /// A sample passes when |Δv| is below this. [default: 0.001]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub fraction_tolerance: Option<f64>,
    /// ... and |Δȳ| below this, in d (rule fraction-and-height). [default: 0.001]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub height_tolerance: Option<f64>,
    /// Consecutive passing samples that end a settle. [default: 2]
    #[arg(long, value_parser = count::<u32>, allow_negative_numbers = true)]
    pub passes: Option<u32>,
    /// Trial cap of one settle. [default: 1000000000]
    #[arg(long, value_parser = count::<u64>, allow_negative_numbers = true)]
    pub max_trials: Option<u64>,
    /// Packing fraction of the random placement that starts the pour, in (0, 0.3]. [default: 0.25]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub pour_fraction: Option<f64>,
    /// Placement attempts allowed per particle in the pour. [default: 1000]
    #[arg(long, value_parser = count::<u32>, allow_negative_numbers = true)]
    pub pour_attempts: Option<u32>,
    /// Lateral perturbation amplitude of λ-taps. [default: uniform]
    #[arg(long, value_enum)]
    pub lateral_amplitude: Option<AmplitudeArg>,
    /// Height covered by the cell grid, in d (0: automatic). [default: 0]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub grid_height: Option<f64>,
    /// Hard ceiling, in d. [default: none, an open top]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub ceiling: Option<f64>,
    /// Slots per cell (0: automatic). [default: 0]
    #[arg(long, value_parser = count::<u32>, allow_negative_numbers = true)]
    pub cell_capacity: Option<u32>,
    /// Bulk slab margin, in d: the slab is [margin, H_s − margin]. [default: 2]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub slab_margin: Option<f64>,
    /// Contact tolerance ε of the coordination number. [default: 0.02; DMD: 0]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub contact_tolerance: Option<f64>,

    // ---- DMD only (`--engine dmd`) ----
    /// DMD: sliding friction μ between spheres. [default: 0.1]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub friction: Option<f64>,
    /// DMD: sliding friction between spheres and floor. [default: 0.1]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub floor_friction: Option<f64>,
    /// DMD: friction during the pour (pairs and floor). [default: 0.1]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub pour_friction: Option<f64>,
    /// DMD: restitution e = sqrt(K1/K2), in (0, 1]. [default: 0.9]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub restitution: Option<f64>,
    /// DMD: loading stiffness K1, in N/m. [default: 280000]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub stiffness: Option<f64>,
    /// DMD: initial tangential stiffness over K1. [default: 0.8]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub tangential_ratio: Option<f64>,
    /// DMD: time step, in s (0: automatic t_c/50). [default: 0]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub time_step: Option<f64>,
    /// DMD: tap amplitude a, in d (instead of `--tap gamma=Γ`). [default: the paper's 8.97 mm, 0.350390625 d]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub tap_amplitude: Option<f64>,
    /// DMD: duration τ of the half sine, in s. [default: 1/15]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub tap_duration: Option<f64>,
    /// DMD: rest after the half sine, in s. [default: 0.3]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub tap_rest: Option<f64>,
    /// DMD: a pour has settled below this kinetic energy per particle, in m g d. [default: 1e-5]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub settle_energy: Option<f64>,
    /// DMD: steps between the pour's kinetic-energy checks. [default: 100]
    #[arg(long, value_parser = count::<u32>, allow_negative_numbers = true)]
    pub settle_interval: Option<u32>,
    /// DMD: step cap of the pour. [default: 1000000]
    #[arg(long, value_parser = count::<u64>, allow_negative_numbers = true)]
    pub max_pour_steps: Option<u64>,
    /// DMD: normal dashpot ζ (0: off). [default: 0]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub damping: Option<f64>,
    /// DMD: sphere diameter d, in m. [default: 0.0256]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub diameter: Option<f64>,
    /// DMD: material density, in kg/m³. [default: 1200]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub density: Option<f64>,
    /// DMD: Verlet skin, in d. [default: 0.1]
    #[arg(long, value_parser = number, allow_negative_numbers = true)]
    pub skin: Option<f64>,
    /// DMD: contact slots per particle. [default: 16]
    #[arg(long, value_parser = count::<u32>, allow_negative_numbers = true)]
    pub contact_capacity: Option<u32>,
    /// DMD: neighbour-list entries per particle. [default: 32]
    #[arg(long, value_parser = count::<u32>, allow_negative_numbers = true)]
    pub neighbour_capacity: Option<u32>,
}

/// The keys only the Monte Carlo engine reads, as flags.
pub const MC_ONLY: &[&str] = &[
    "--beta",
    "--delta-pour",
    "--delta-tap",
    "--delta-min",
    "--adapt",
    "--adapt-interval",
    "--adapt-factor",
    "--sample-interval",
    "--scale-intervals",
    "--reference-particles",
    "--settle-rule",
    "--fraction-tolerance",
    "--height-tolerance",
    "--passes",
    "--max-trials",
    "--lateral-amplitude",
    "--ceiling",
    "--cell-capacity",
];

/// The keys only the DMD engine reads, as flags.
pub const DMD_ONLY: &[&str] = &[
    "--friction",
    "--floor-friction",
    "--pour-friction",
    "--restitution",
    "--stiffness",
    "--tangential-ratio",
    "--time-step",
    "--tap-amplitude",
    "--tap-duration",
    "--tap-rest",
    "--settle-energy",
    "--settle-interval",
    "--max-pour-steps",
    "--damping",
    "--diameter",
    "--density",
    "--skin",
    "--contact-capacity",
    "--neighbour-capacity",
];

macro_rules! overlay {
    ($top:ident, $low:ident; $($f:ident),* $(,)?) => {
        Params { $($f: $top.$f.or($low.$f),)* }
    };
}

impl Params {
    /// `self` over `lower`: each key set here wins, the others come from `lower`.
    pub fn merge(self, lower: Params) -> Params {
        let (top, low) = (self, lower);
        overlay!(top, low;
            tap, taps, realizations, threads, seed, profile_at, profile_bin, out,
            checkpoint_every, frames_every,
            particles, box_x, box_z, beta, gravity, delta_pour, delta_tap, delta_min, adapt,
            adapt_interval, adapt_factor, sample_interval, scale_intervals, reference_particles,
            settle_rule, fraction_tolerance, height_tolerance, passes, max_trials, pour_fraction,
            pour_attempts, lateral_amplitude, grid_height, ceiling, cell_capacity, slab_margin,
            contact_tolerance, engine, friction, floor_friction, pour_friction, restitution,
            stiffness, tangential_ratio, time_step, tap_amplitude, tap_duration, tap_rest,
            settle_energy, settle_interval, max_pour_steps, damping, diameter, density, skin,
            contact_capacity, neighbour_capacity,
        )
    }

    /// The flags of `names` that are set at this layer.
    pub fn set_among(&self, names: &[&'static str]) -> Vec<&'static str> {
        let is_set = |name: &str| match name {
            "--beta" => self.beta.is_some(),
            "--delta-pour" => self.delta_pour.is_some(),
            "--delta-tap" => self.delta_tap.is_some(),
            "--delta-min" => self.delta_min.is_some(),
            "--adapt" => self.adapt.is_some(),
            "--adapt-interval" => self.adapt_interval.is_some(),
            "--adapt-factor" => self.adapt_factor.is_some(),
            "--sample-interval" => self.sample_interval.is_some(),
            "--scale-intervals" => self.scale_intervals.is_some(),
            "--reference-particles" => self.reference_particles.is_some(),
            "--settle-rule" => self.settle_rule.is_some(),
            "--fraction-tolerance" => self.fraction_tolerance.is_some(),
            "--height-tolerance" => self.height_tolerance.is_some(),
            "--passes" => self.passes.is_some(),
            "--max-trials" => self.max_trials.is_some(),
            "--lateral-amplitude" => self.lateral_amplitude.is_some(),
            "--ceiling" => self.ceiling.is_some(),
            "--cell-capacity" => self.cell_capacity.is_some(),
            "--friction" => self.friction.is_some(),
            "--floor-friction" => self.floor_friction.is_some(),
            "--pour-friction" => self.pour_friction.is_some(),
            "--restitution" => self.restitution.is_some(),
            "--stiffness" => self.stiffness.is_some(),
            "--tangential-ratio" => self.tangential_ratio.is_some(),
            "--time-step" => self.time_step.is_some(),
            "--tap-amplitude" => self.tap_amplitude.is_some(),
            "--tap-duration" => self.tap_duration.is_some(),
            "--tap-rest" => self.tap_rest.is_some(),
            "--settle-energy" => self.settle_energy.is_some(),
            "--settle-interval" => self.settle_interval.is_some(),
            "--max-pour-steps" => self.max_pour_steps.is_some(),
            "--damping" => self.damping.is_some(),
            "--diameter" => self.diameter.is_some(),
            "--density" => self.density.is_some(),
            "--skin" => self.skin.is_some(),
            "--contact-capacity" => self.contact_capacity.is_some(),
            "--neighbour-capacity" => self.neighbour_capacity.is_some(),
            _ => false,
        };
        names.iter().copied().filter(|n| is_set(n)).collect()
    }

    /// The defaults of `tapsim study --engine dmd`: a small bed (600 spheres in a 6 d × 6 d box,
    /// ≈ 15 d deep), the paper's tap (Γ = 2.03), 2 realizations, 5 taps, so that it finishes in
    /// about a minute on two cores (a paper-size DMD tap costs ≈ 40 s of CPU).
    pub fn dmd_study_defaults() -> Params {
        Params {
            taps: Some(5),
            realizations: Some(2),
            seed: Some(1),
            profile_bin: Some(0.05),
            out: Some(PathBuf::from("tapsim-out")),
            particles: Some(600),
            box_x: Some(6.0),
            box_z: Some(6.0),
            ..Params::default()
        }
    }

    /// The defaults of a plain `tapsim study` (no preset): sized to finish in about a minute on
    /// two cores (the paper bed of docs/model.md §0, 2 realizations, 40 taps).
    pub fn study_defaults() -> Params {
        Params {
            tap: Some(vec![TapSpec::Gamma(0.25)]),
            taps: Some(40),
            realizations: Some(2),
            seed: Some(1),
            profile_bin: Some(0.05),
            out: Some(PathBuf::from("tapsim-out")),
            ..Params::default()
        }
    }

    /// The defaults of `tapsim compare`: γ = 0.25 against the paper's λ = 1.025.
    pub fn compare_defaults() -> Params {
        Params {
            tap: Some(vec![TapSpec::Gamma(0.25), TapSpec::Lambda(Some(1.025))]),
            taps: Some(20),
            ..Params::study_defaults()
        }
    }

    /// The keys a preset sets (README: "Presets").
    pub fn preset(p: Preset) -> Params {
        match p {
            Preset::Fig3 => Params {
                tap: Some(vec![TapSpec::Gamma(0.25), TapSpec::Lambda(Some(1.025))]),
                taps: Some(100),
                realizations: Some(4),
                ..Params::default()
            },
            Preset::Fig4 => Params {
                tap: Some(
                    [0.1, 0.2, 0.25, 0.3, 0.4, 0.5]
                        .into_iter()
                        .map(TapSpec::Gamma)
                        .collect(),
                ),
                taps: Some(100),
                realizations: Some(2),
                ..Params::default()
            },
            Preset::Fig5 => Params {
                tap: Some(vec![TapSpec::Gamma(0.25)]),
                taps: Some(250),
                realizations: Some(4),
                profile_at: Some(vec![0, 50, 250]),
                ..Params::default()
            },
        }
    }
}
