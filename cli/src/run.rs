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
    /// Trial moves of the settle.
    pub trials: u64,
    /// How the settle ended.
    pub outcome: Outcome,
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
    /// The kernel's state hash at the end (`Mc::state_hash`).
    pub state_hash: u64,
}

/// One arm: a tap and its M realizations.
#[derive(Clone, Debug, PartialEq)]
pub struct Arm {
    /// The tap as given.
    pub spec: TapSpec,
    /// The tap as run (an automatic λ resolved).
    pub tap: Tap,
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

struct Sim<'a> {
    arm: usize,
    mc: Mc<'a>,
    records: Vec<Record>,
    profiles: Vec<(u32, Vec<f64>)>,
}

impl Sim<'_> {
    fn record(&mut self, trials: u64, outcome: Outcome) -> Result<(), String> {
        let m = self.mc.measure().map_err(|e| e.to_string())?;
        self.records.push(Record {
            v: m.bed.bulk_fraction,
            v_global: m.bed.global_fraction,
            nc: m.bed.coordination,
            surface_height: m.bed.surface_height,
            mean_height: m.bed.mean_height,
            trials,
            outcome,
        });
        Ok(())
    }

    fn profile(&mut self, tap: u32, bin: f64) -> Result<(), String> {
        let mut out = vec![0.0; self.mc.profile_len(bin).map_err(|e| e.to_string())?];
        let n = self.mc.profile(bin, &mut out).map_err(|e| e.to_string())?;
        out.truncate(n);
        self.profiles.push((tap, out));
        Ok(())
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
    let size = Mc::storage_size(&settings.mc).map_err(|e| e.to_string())?;
    let mut stores: Vec<(Vec<f64>, Vec<u32>)> = (0..settings.arms.len() * m)
        .map(|_| (vec![0.0; size.floats], vec![0u32; size.words]))
        .collect();
    let mut sims = Vec::with_capacity(stores.len());
    for (i, (floats, words)) in stores.iter_mut().enumerate() {
        let config = McConfig {
            stream: (i % m) as u64,
            ..settings.mc
        };
        let mc = Mc::new(&config, Storage { floats, words }).map_err(|e| e.to_string())?;
        sims.push(Sim {
            arm: i / m,
            mc,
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
            let p = s.mc.pour().map_err(|e| format!("pour: {e}"))?;
            if p.outcome == Outcome::PlacementFailed {
                return Err(format!(
                    "pour: placed only {} of {} particles without overlap (raise --pour-attempts or lower --pour-fraction)",
                    p.placed,
                    s.mc.config().particles
                ));
            }
            s.record(p.trials, p.outcome)?;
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
    let taps: Vec<Tap> = settings
        .arms
        .iter()
        .map(|a| a.kernel_tap(auto_lambda))
        .collect();

    if failure.is_none() {
        for t in 1..=settings.taps {
            if STOP.load(Ordering::SeqCst) {
                interrupted = true;
                break;
            }
            let result = pool.install(|| {
                sims.par_iter_mut().try_for_each(|s| {
                    let p = s.mc.tap(taps[s.arm]).map_err(|e| format!("tap {t}: {e}"))?;
                    s.record(p.trials, p.outcome)?;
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

    let grid_height = sims.first().map_or(0.0, |s| s.mc.grid_height());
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
            positions: s.mc.positions().to_vec(),
            state_hash: s.mc.state_hash(),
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
