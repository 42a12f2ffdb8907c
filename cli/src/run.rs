//! Runs an ensemble: every realization of every arm, pour then taps, in parallel.
//!
//! The ensemble advances in lock step, one tap at a time across all simulations, so a stop
//! request (Ctrl-C) ends the run after the current tap with every realization at the same tap
//! and every output complete. Realization k of an arm runs with `stream = k` of the seed and is
//! touched by one thread at a time, and the averages are taken afterwards in realization order, so
//! the results do not depend on the number of threads.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use tapsim_kernel::dmd::{self, Dmd, HalfSine};
use tapsim_kernel::mc::{Mc, McConfig, Outcome, Tap};
use tapsim_kernel::Storage;

use crate::params::TapSpec;
use crate::settings::Settings;

/// Set by the Ctrl-C handler: finish the current tap, then stop.
pub static STOP: AtomicBool = AtomicBool::new(false);

/// What one pour or tap of one realization left behind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    /// Bulk solids fraction v.
    pub v: f64,
    /// Global solids fraction.
    pub v_global: f64,
    /// Mean coordination number ⟨Nc⟩ in the bulk slab.
    pub nc: f64,
    /// Bed surface height H_s, in d.
    pub surface_height: f64,
    /// Mean center height ȳ, in d.
    pub mean_height: f64,
    /// Trial moves of the settle (Monte Carlo), or time steps of the pour or tap (DMD).
    pub trials: u64,
    /// How the settle ended (DMD: a settled pour or a completed tap is `Converged`, a pour that
    /// hit its step cap `Capped`).
    pub outcome: Outcome,
    /// DMD: kinetic energy per particle (translational + rotational) at the end of the pour or
    /// of the tap's rest, in m g d (0 for Monte Carlo).
    pub kinetic: f64,
    /// DMD: largest overlap of any contact at the end, in d (0 for Monte Carlo).
    pub max_overlap: f64,
    /// DMD: force-bearing contacts per particle at the end (0 for Monte Carlo).
    pub force_bearing: f64,
}

/// One realization's history.
#[derive(Clone, Debug, PartialEq)]
pub struct Realization {
    /// Records of taps 0 (the pour), 1, 2, …
    pub records: Vec<Record>,
    /// Profiles (tap, n̄ per bin) at the requested taps.
    pub profiles: Vec<(u32, Vec<f64>)>,
    /// Final positions, in d.
    pub positions: Vec<[f64; 3]>,
    /// The kernel's state hash at the end (`Mc::state_hash` or `Dmd::state_hash`).
    pub state_hash: u64,
}

/// A tap as an engine runs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shake {
    /// A Monte Carlo lift or dilation.
    Mc(Tap),
    /// A DMD half-sine floor tap (SI units) under gravity `g` (m/s²), which sets its Γ.
    Dmd(HalfSine, f64),
}

/// One arm: a tap and its M realizations.
#[derive(Clone, Debug, PartialEq)]
pub struct Arm {
    /// The tap as given.
    pub spec: TapSpec,
    /// The tap as run (an automatic λ resolved).
    pub tap: Shake,
    /// Realizations in order k = 0, 1, …
    pub realizations: Vec<Realization>,
}

/// The whole run.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// Arms, in the order given.
    pub arms: Vec<Arm>,
    /// Taps completed by every realization.
    pub taps_done: u32,
    /// Whether a stop request ended the run early.
    pub interrupted: bool,
    /// A kernel error that ended the run early, if any.
    pub failure: Option<String>,
    /// Mean center height of the poured beds (realization average), in d.
    pub poured_mean_height: f64,
    /// Height the kernel's cell grid covers, in d (the box height of the XYZ files).
    pub grid_height: f64,
    /// Wall time of the run.
    pub elapsed: Duration,
}

enum Engine<'a> {
    Mc(Box<Mc<'a>>),
    Dmd(Box<Dmd<'a>>),
}

struct Sim<'a> {
    arm: usize,
    engine: Engine<'a>,
    records: Vec<Record>,
    profiles: Vec<(u32, Vec<f64>)>,
}

impl Sim<'_> {
    fn record(&mut self, trials: u64, outcome: Outcome) -> Result<(), String> {
        let record = match &mut self.engine {
            Engine::Mc(mc) => {
                let m = mc.measure().map_err(|e| e.to_string())?;
                Record {
                    v: m.bed.bulk_fraction,
                    v_global: m.bed.global_fraction,
                    nc: m.bed.coordination,
                    surface_height: m.bed.surface_height,
                    mean_height: m.bed.mean_height,
                    trials,
                    outcome,
                    kinetic: 0.0,
                    max_overlap: 0.0,
                    force_bearing: 0.0,
                }
            }
            Engine::Dmd(dmd) => {
                // The DMD kernel works in SI: heights and overlaps to units of d here.
                let d = dmd.config().diameter;
                let m = dmd.measure().map_err(|e| e.to_string())?;
                Record {
                    v: m.bed.bulk_fraction,
                    v_global: m.bed.global_fraction,
                    nc: m.bed.coordination,
                    surface_height: m.bed.surface_height / d,
                    mean_height: m.bed.mean_height / d,
                    trials,
                    outcome,
                    kinetic: m.kinetic_per_particle,
                    max_overlap: m.max_overlap / d,
                    force_bearing: m.force_bearing_per_particle,
                }
            }
        };
        self.records.push(record);
        Ok(())
    }

    fn profile(&mut self, tap: u32, bin: f64) -> Result<(), String> {
        let len = match &self.engine {
            Engine::Mc(mc) => mc.profile_len(bin),
            Engine::Dmd(dmd) => dmd.profile_len(bin),
        }
        .map_err(|e| e.to_string())?;
        let mut out = vec![0.0; len];
        let n = match &self.engine {
            Engine::Mc(mc) => mc.profile(bin, &mut out),
            Engine::Dmd(dmd) => dmd.profile(bin, &mut out),
        }
        .map_err(|e| e.to_string())?;
        out.truncate(n);
        self.profiles.push((tap, out));
        Ok(())
    }

    /// Pours; returns the trials or steps and the outcome.
    fn pour(&mut self) -> Result<(u64, Outcome), String> {
        match &mut self.engine {
            Engine::Mc(mc) => {
                let p = mc.pour().map_err(|e| format!("pour: {e}"))?;
                if p.outcome == Outcome::PlacementFailed {
                    return Err(format!(
                        "pour: placed only {} of {} particles without overlap (raise --pour-attempts or lower --pour-fraction)",
                        p.placed,
                        mc.config().particles
                    ));
                }
                Ok((p.trials, p.outcome))
            }
            Engine::Dmd(dmd) => {
                let p = dmd.pour().map_err(|e| match e {
                    tapsim_kernel::Error::Capacity if !dmd.busy() && dmd.steps() == 0 => format!(
                        "pour: could not place {} spheres without overlap (raise --pour-attempts or lower --pour-fraction)",
                        dmd.config().particles
                    ),
                    e => format!("pour: {e} (at step {})", dmd.steps()),
                })?;
                Ok((p.steps, dmd_outcome(p.outcome)))
            }
        }
    }

    /// Runs one tap of `shake`; returns the trials or steps and the outcome.
    fn tap(&mut self, shake: Shake, t: u32) -> Result<(u64, Outcome), String> {
        match (&mut self.engine, shake) {
            (Engine::Mc(mc), Shake::Mc(tap)) => {
                let p = mc.tap(tap).map_err(|e| format!("tap {t}: {e}"))?;
                Ok((p.trials, p.outcome))
            }
            (Engine::Dmd(dmd), Shake::Dmd(tap, _)) => {
                dmd.begin_tap_with(tap)
                    .map_err(|e| format!("tap {t}: {e}"))?;
                let mut steps = 0;
                loop {
                    let p = dmd.advance(u64::MAX).map_err(|e| format!("tap {t}: {e}"))?;
                    steps += p.used;
                    if p.done() {
                        return Ok((steps, dmd_outcome(p.outcome)));
                    }
                }
            }
            _ => Err(format!("tap {t}: engine and tap do not match")),
        }
    }

    fn positions_in_d(&self) -> Vec<[f64; 3]> {
        match &self.engine {
            Engine::Mc(mc) => mc.positions().to_vec(),
            Engine::Dmd(dmd) => {
                let d = dmd.config().diameter;
                dmd.positions()
                    .iter()
                    .map(|p| [p[0] / d, p[1] / d, p[2] / d])
                    .collect()
            }
        }
    }

    fn state_hash(&self) -> u64 {
        match &self.engine {
            Engine::Mc(mc) => mc.state_hash(),
            Engine::Dmd(dmd) => dmd.state_hash(),
        }
    }

    fn grid_height(&self) -> f64 {
        match &self.engine {
            Engine::Mc(mc) => mc.grid_height(),
            Engine::Dmd(dmd) => {
                let d = dmd.config().diameter;
                let top = dmd.positions().iter().fold(0.0f64, |h, p| h.max(p[1]));
                // The box height of the XYZ files: the highest center plus a diameter, in d.
                (top / d + 1.0).ceil()
            }
        }
    }
}

/// A DMD outcome as a settle outcome: a settled pour or a completed tap converged.
fn dmd_outcome(o: dmd::Outcome) -> Outcome {
    match o {
        dmd::Outcome::Settled | dmd::Outcome::Done => Outcome::Converged,
        dmd::Outcome::Capped => Outcome::Capped,
        dmd::Outcome::Running => Outcome::Running,
    }
}

/// The λ whose dilation injects as much potential energy as a lift by γ: `λ − 1 = γ d / ȳ`.
pub fn equal_energy_lambda(gamma: f64, mean_height: f64) -> f64 {
    1.0 + gamma / mean_height
}

/// Runs the study. `progress` shows a bar on stderr (only if stderr is a terminal).
///
/// # Errors
/// Only failures to set up (thread pool, storage); kernel errors during the run end it early and
/// are reported in [`Run::failure`], with everything done so far kept.
pub fn run(settings: &Settings, progress: bool) -> Result<Run, String> {
    let start = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.threads)
        .build()
        .map_err(|e| format!("--threads {}: {e}", settings.threads))?;
    let m = settings.realizations as usize;
    let size = match &settings.dmd {
        Some(c) => Dmd::storage_size(c),
        None => Mc::storage_size(&settings.mc),
    }
    .map_err(|e| e.to_string())?;
    let mut stores: Vec<(Vec<f64>, Vec<u32>)> = (0..settings.arms.len() * m)
        .map(|_| (vec![0.0; size.floats], vec![0u32; size.words]))
        .collect();
    let mut sims = Vec::with_capacity(stores.len());
    for (i, (floats, words)) in stores.iter_mut().enumerate() {
        let storage = Storage { floats, words };
        let stream = (i % m) as u64;
        let engine = match &settings.dmd {
            Some(c) => {
                let config = dmd::DmdConfig { stream, ..*c };
                Engine::Dmd(Box::new(
                    Dmd::new(&config, storage).map_err(|e| e.to_string())?,
                ))
            }
            None => {
                let config = McConfig {
                    stream,
                    ..settings.mc
                };
                Engine::Mc(Box::new(
                    Mc::new(&config, storage).map_err(|e| e.to_string())?,
                ))
            }
        };
        sims.push(Sim {
            arm: i / m,
            engine,
            records: Vec::new(),
            profiles: Vec::new(),
        });
    }

    let bar = if progress && std::io::stderr().is_terminal() {
        let bar = ProgressBar::new(u64::from(settings.taps + 1) * sims.len() as u64);
        bar.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:32.cyan/blue}] {msg}  ETA {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_message(format!("pouring {} beds", sims.len()));
        bar.enable_steady_tick(Duration::from_millis(250));
        bar
    } else {
        ProgressBar::hidden()
    };

    let bin = settings.profile_bin;
    let wants_profile = |t: u32| settings.profile_at.binary_search(&t).is_ok();
    let mut failure = None;
    let mut taps_done = 0;
    let mut interrupted = false;

    let poured = pool.install(|| {
        sims.par_iter_mut().try_for_each(|s| {
            let (trials, outcome) = s.pour()?;
            s.record(trials, outcome)?;
            if wants_profile(0) {
                s.profile(0, bin)?;
            }
            bar.inc(1);
            Ok::<(), String>(())
        })
    });
    if let Err(e) = poured {
        failure = Some(e);
    }
    // Every arm pours the same M beds (stream k), so arm 0 gives the poured ȳ.
    let poured_mean_height = sims[..m]
        .iter()
        .filter_map(|s| s.records.first())
        .map(|r| r.mean_height)
        .sum::<f64>()
        / m as f64;
    let gamma = settings.arms.iter().find_map(|a| match a {
        TapSpec::Gamma(g) => Some(*g),
        TapSpec::Lambda(_) => None,
    });
    let auto_lambda = equal_energy_lambda(gamma.unwrap_or(0.0), poured_mean_height);
    let taps: Vec<Shake> = if let Some(c) = &settings.dmd {
        settings
            .dmd_taps
            .iter()
            .map(|t| Shake::Dmd(*t, c.gravity))
            .collect()
    } else {
        settings
            .arms
            .iter()
            .map(|a| Shake::Mc(a.kernel_tap(auto_lambda)))
            .collect()
    };

    if failure.is_none() {
        for t in 1..=settings.taps {
            if STOP.load(Ordering::SeqCst) {
                interrupted = true;
                break;
            }
            let result = pool.install(|| {
                sims.par_iter_mut().try_for_each(|s| {
                    let (trials, outcome) = s.tap(taps[s.arm], t)?;
                    s.record(trials, outcome)?;
                    if wants_profile(t) {
                        s.profile(t, bin)?;
                    }
                    bar.inc(1);
                    Ok::<(), String>(())
                })
            });
            if let Err(e) = result {
                failure = Some(e);
                break;
            }
            taps_done = t;
            bar.set_message(status(&sims, &settings.arms, t, settings.taps));
        }
    }
    bar.finish_and_clear();

    let grid_height = sims.iter().map(Sim::grid_height).fold(0.0, f64::max);
    let mut arms: Vec<Arm> = settings
        .arms
        .iter()
        .zip(&taps)
        .map(|(spec, tap)| Arm {
            spec: *spec,
            tap: *tap,
            realizations: Vec::with_capacity(m),
        })
        .collect();
    for s in sims {
        let positions = s.positions_in_d();
        let state_hash = s.state_hash();
        let mut records = s.records;
        records.truncate(taps_done as usize + 1);
        let profiles = s
            .profiles
            .into_iter()
            .filter(|(t, _)| *t <= taps_done)
            .collect();
        arms[s.arm].realizations.push(Realization {
            records,
            profiles,
            positions,
            state_hash,
        });
    }
    Ok(Run {
        arms,
        taps_done,
        interrupted,
        failure,
        poured_mean_height,
        grid_height,
        elapsed: start.elapsed(),
    })
}

/// The progress message: taps done and the current ⟨v⟩ of each arm.
fn status(sims: &[Sim], arms: &[TapSpec], t: u32, total: u32) -> String {
    let mut msg = format!("tap {t}/{total}");
    for (a, spec) in arms.iter().enumerate() {
        let v: Vec<f64> = sims
            .iter()
            .filter(|s| s.arm == a)
            .filter_map(|s| s.records.last().map(|r| r.v))
            .collect();
        let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
        msg.push_str(&format!("  {spec} ⟨v⟩ {mean:.4}"));
    }
    if STOP.load(Ordering::SeqCst) {
        msg.push_str("  (stopping after this tap)");
    }
    msg
}
