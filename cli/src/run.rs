//! Runs an ensemble: every realization of every arm, pour then taps, in parallel.
//!
//! Realizations run their taps independently: `--threads` runners take the realization furthest
//! behind (lowest tap, then lowest index) and run its next tap, so a slow core never idles the
//! others, and no realization runs more than [`LEAD`] taps ahead of the tables. When there are
//! fewer realizations than threads, each DMD bed also runs the parts of its steps on its share of
//! the threads (`tapsim_kernel::dmd::tasks`, through a rayon pool). The main thread assembles
//! the tables in tap order: once a tap is complete in every realization a [`Sink`] is told (to
//! append its rows) and, when due, to save the snapshots of that tap (a checkpoint). A stop
//! request ([`crate::signals`]) abandons the taps in progress: the snapshots still hold a
//! completed tap, so nothing done is lost and `--resume` redoes the rest. Realization k of an arm
//! runs with `stream = k` of the seed and is touched by one thread at a time (its bed's parts
//! aside, which give the same bits on any number of workers), and the averages are taken in
//! realization order, so the results do not depend on the number of threads, on slicing, on
//! which runner ran which tap, or on where a study was stopped and resumed.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::sync::{mpsc, Condvar, Mutex};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};
use tapsim_kernel::dmd::tasks::{self, Executor, Part};
use tapsim_kernel::dmd::{self, Dmd, HalfSine};
use tapsim_kernel::mc::{Mc, McConfig, Outcome, Tap};
use tapsim_kernel::Storage;

use crate::params::TapSpec;
use crate::settings::Settings;
use crate::signals::stopping;
/// The stop request, where it used to live (see [`crate::signals`]).
pub use crate::signals::STOP;

/// Trial moves (Monte Carlo) per slice of a pour or tap between checks for a stop request.
const MC_SLICE: u64 = 1 << 20;
/// Time steps (DMD) per slice between checks for a stop request.
const DMD_SLICE: u64 = 200;
/// Taps a realization may run ahead of the first tap not yet in the tables (what it completes
/// ahead is held in memory until then). One, as the lock step allowed at a stop: a stop request
/// then still finds the last taps in progress, and every tap's frames and checkpoints are those
/// of the lock step; the runners no longer wait for the slowest realization at every tap.
pub const LEAD: u32 = 1;

/// A DMD step's parts on `workers` threads of the rayon pool the caller runs in: cut into that
/// many contiguous groups, one `rayon::join` per cut (the calling thread runs the first group).
/// Public so that the `dmd_step_parallel` bench times this very executor.
pub struct Rayon {
    /// Threads the parts are cut for (at most the pool's size is useful).
    pub workers: usize,
}

fn split(parts: &mut [Part<'_>], workers: usize) {
    if workers <= 1 || parts.len() <= 1 {
        tasks::run(parts);
        return;
    }
    let left = workers / 2;
    let (a, b) = parts.split_at_mut(parts.len() * left / workers);
    rayon::join(|| split(a, left), || split(b, workers - left));
}

impl Executor for Rayon {
    fn run(&mut self, parts: &mut [Part<'_>]) {
        split(parts, self.workers);
    }
}

/// How a realization's bed runs its steps: on the calling thread, or on `workers` threads of a
/// pool.
#[derive(Clone, Copy)]
enum Exec<'p> {
    Serial,
    Pool(&'p rayon::ThreadPool, usize),
}

impl Exec<'_> {
    fn advance(
        self,
        dmd: &mut Dmd<'_>,
        budget: u64,
    ) -> Result<dmd::Progress, tapsim_kernel::Error> {
        match self {
            Exec::Serial => dmd.advance(budget),
            // Inside the pool, so that the joins are a push and a steal among its workers.
            Exec::Pool(pool, workers) => {
                pool.install(|| dmd.advance_on(budget, &mut Rayon { workers }))
            }
        }
    }
}

/// What one pour or tap of one realization left behind.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
    #[serde(with = "outcome_code")]
    pub outcome: Outcome,
    /// DMD: kinetic energy per particle (translational + rotational) at the end of the pour or
    /// of the tap's rest, in m g d (0 for Monte Carlo).
    pub kinetic: f64,
    /// DMD: largest overlap of any contact at the end, in d (0 for Monte Carlo).
    pub max_overlap: f64,
    /// DMD: force-bearing contacts per particle at the end (0 for Monte Carlo).
    pub force_bearing: f64,
}

/// One realization's history (empty by default, before the pour).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Realization {
    /// Records of taps 0 (the pour), 1, 2, …
    pub records: Vec<Record>,
    /// Profiles (tap, n̄ per bin) at the requested taps.
    pub profiles: Vec<(u32, Vec<f64>)>,
    /// Positions after the last completed tap, in d.
    pub positions: Vec<[f64; 3]>,
    /// DMD: velocities after the last completed tap, in d/s (empty for Monte Carlo).
    pub velocities: Vec<[f64; 3]>,
    /// DMD: angular velocities after the last completed tap, in rad/s (empty for Monte Carlo).
    pub spins: Vec<[f64; 3]>,
    /// The kernel's state hash after the last completed tap (`Mc::state_hash` or
    /// `Dmd::state_hash`).
    pub state_hash: u64,
    /// Height of the box in the XYZ files, in d (the cell grid's; DMD: highest center + 1 d,
    /// rounded up).
    pub grid_height: f64,
}

impl Realization {
    /// The last tap this realization completed (0: the pour), if it has poured.
    pub fn tap(&self) -> Option<u32> {
        self.records.len().checked_sub(1).map(|t| t as u32)
    }
}

/// The state of one realization saved at a checkpoint: its history and the kernel snapshot.
#[derive(Clone, Debug, PartialEq)]
pub struct Saved {
    /// Records of taps 0 ..= the tap saved.
    pub records: Vec<Record>,
    /// Profiles taken so far.
    pub profiles: Vec<(u32, Vec<f64>)>,
    /// The kernel's snapshot (`Mc::write_snapshot` or `Dmd::write_snapshot`) after the last record.
    pub snapshot: Vec<u8>,
}

/// Where the results go while the study runs.
pub trait Sink {
    /// Tap `t` (0: the pour) is complete in every realization; `run` holds it.
    ///
    /// # Errors
    /// A file that cannot be written (the study then stops).
    fn tap_done(&mut self, run: &Run, t: u32) -> Result<(), String>;

    /// Save every realization's snapshot (in the order arm by arm, realization by realization);
    /// each is at the realization's last completed tap, `run.arms[a].realizations[k].tap()`.
    ///
    /// # Errors
    /// A file that cannot be written (the study then stops).
    fn checkpoint(&mut self, run: &Run, snapshots: &[Vec<u8>]) -> Result<(), String>;
}

/// How progress is shown on stderr.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// Nothing (`--quiet`).
    Off,
    /// A bar (stderr is a terminal).
    Bar,
    /// A plain line per completed tap, at most one per percent of the taps (logs).
    Lines,
}

impl Progress {
    /// The bar on a terminal, lines elsewhere, nothing when `quiet`.
    pub fn for_stderr(quiet: bool) -> Progress {
        if quiet {
            Progress::Off
        } else if std::io::stderr().is_terminal() {
            Progress::Bar
        } else {
            Progress::Lines
        }
    }
}

/// Serializes an [`Outcome`] as its code in the kernel's snapshot format.
mod outcome_code {
    use serde::{Deserialize, Deserializer, Serializer};
    use tapsim_kernel::mc::Outcome;

    const ALL: [Outcome; 6] = [
        Outcome::Running,
        Outcome::Converged,
        Outcome::Capped,
        Outcome::Frozen,
        Outcome::PlacementFailed,
        Outcome::Cancelled,
    ];

    pub fn serialize<S: Serializer>(o: &Outcome, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(ALL.iter().position(|x| x == o).unwrap_or(0) as u8)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Outcome, D::Error> {
        let code = u8::deserialize(d)?;
        ALL.get(usize::from(code))
            .copied()
            .ok_or_else(|| serde::de::Error::custom(format!("unknown outcome {code}")))
    }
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
    /// Whether every realization has poured (else there is nothing to write but the settings).
    pub poured: bool,
    /// Whether a stop request ended the run early.
    pub interrupted: bool,
    /// A kernel error that ended the run early, if any.
    pub failure: Option<String>,
    /// Mean center height of the poured beds (realization average), in d.
    pub poured_mean_height: f64,
    /// Height the kernel's cell grid covers, in d (the box height of the XYZ files).
    pub grid_height: f64,
    /// Wall time of this run (not of earlier runs of a resumed study).
    pub elapsed: Duration,
    /// Tap the study was resumed from (`None`: it started from the pour).
    pub resumed_from: Option<u32>,
}

enum Engine<'a> {
    Mc(Box<Mc<'a>>),
    Dmd(Box<Dmd<'a>>),
}

struct Sim<'a> {
    arm: usize,
    engine: Engine<'a>,
    /// Taps completed (records held), 0 before the pour.
    records: u32,
    /// The snapshot after the last completed tap.
    snapshot: Vec<u8>,
}

/// What one realization completed in one step of the ensemble.
struct Step {
    record: Record,
    profile: Option<(u32, Vec<f64>)>,
}

impl Sim<'_> {
    fn record(&mut self, trials: u64, outcome: Outcome) -> Result<Record, String> {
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
        Ok(record)
    }

    fn profile(&mut self, tap: u32, bin: f64) -> Result<(u32, Vec<f64>), String> {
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
        Ok((tap, out))
    }

    /// Pours; returns the trials or steps and the outcome, or `None` if a stop request
    /// abandoned it.
    fn pour(&mut self, exec: Exec<'_>) -> Result<Option<(u64, Outcome)>, String> {
        match &mut self.engine {
            Engine::Mc(mc) => {
                mc.begin_pour().map_err(|e| format!("pour: {e}"))?;
                let p = loop {
                    if stopping() {
                        return Ok(None);
                    }
                    let p = mc.advance(MC_SLICE).map_err(|e| format!("pour: {e}"))?;
                    if p.done() {
                        break p;
                    }
                };
                if p.outcome == Outcome::PlacementFailed {
                    return Err(format!(
                        "pour: placed only {} of {} particles without overlap (raise --pour-attempts or lower --pour-fraction)",
                        p.placed,
                        mc.config().particles
                    ));
                }
                Ok(Some((p.trials, p.outcome)))
            }
            Engine::Dmd(dmd) => {
                let placed = dmd.begin_pour().map_err(|e| match e {
                    tapsim_kernel::Error::Capacity => format!(
                        "pour: could not place {} spheres without overlap (raise --pour-attempts or lower --pour-fraction)",
                        dmd.config().particles
                    ),
                    e => format!("pour: {e}"),
                });
                placed?;
                loop {
                    if stopping() {
                        return Ok(None);
                    }
                    let p = exec
                        .advance(dmd, DMD_SLICE)
                        .map_err(|e| format!("pour: {e} (at step {})", dmd.steps()))?;
                    if p.done() {
                        return Ok(Some((p.steps, dmd_outcome(p.outcome))));
                    }
                }
            }
        }
    }

    /// Runs one tap of `shake`; returns the trials or steps and the outcome, or `None` if a stop
    /// request abandoned it.
    fn tap(
        &mut self,
        shake: Shake,
        t: u32,
        exec: Exec<'_>,
    ) -> Result<Option<(u64, Outcome)>, String> {
        match (&mut self.engine, shake) {
            (Engine::Mc(mc), Shake::Mc(tap)) => {
                mc.begin_tap(tap).map_err(|e| format!("tap {t}: {e}"))?;
                loop {
                    if stopping() {
                        return Ok(None);
                    }
                    let p = mc.advance(MC_SLICE).map_err(|e| format!("tap {t}: {e}"))?;
                    if p.done() {
                        return Ok(Some((p.trials, p.outcome)));
                    }
                }
            }
            (Engine::Dmd(dmd), Shake::Dmd(tap, _)) => {
                dmd.begin_tap_with(tap)
                    .map_err(|e| format!("tap {t}: {e}"))?;
                let mut steps = 0;
                loop {
                    if stopping() {
                        return Ok(None);
                    }
                    let p = exec
                        .advance(dmd, DMD_SLICE)
                        .map_err(|e| format!("tap {t}: {e}"))?;
                    steps += p.used;
                    if p.done() {
                        return Ok(Some((steps, dmd_outcome(p.outcome))));
                    }
                }
            }
            _ => Err(format!("tap {t}: engine and tap do not match")),
        }
    }

    /// Keeps a snapshot of the state (after a completed tap).
    fn save(&mut self) -> Result<(), String> {
        let len = match &self.engine {
            Engine::Mc(mc) => mc.snapshot_size(),
            Engine::Dmd(dmd) => dmd.snapshot_size(),
        };
        self.snapshot.resize(len, 0);
        match &self.engine {
            Engine::Mc(mc) => mc.write_snapshot(&mut self.snapshot),
            Engine::Dmd(dmd) => dmd.write_snapshot(&mut self.snapshot),
        }
        .map(|_| ())
        .map_err(|e| format!("snapshot: {e}"))
    }

    /// Restores a saved state.
    fn restore(&mut self, snapshot: &[u8]) -> Result<(), String> {
        match &mut self.engine {
            Engine::Mc(mc) => mc.read_snapshot(snapshot),
            Engine::Dmd(dmd) => dmd.read_snapshot(snapshot),
        }
        .map_err(|e| format!("checkpoint: the kernel refuses the saved state: {e}"))?;
        self.snapshot = snapshot.to_vec();
        Ok(())
    }

    /// The state as a realization shows it (positions and velocities in d).
    fn fill(&self, r: &mut Realization) {
        r.positions = self.positions_in_d();
        r.state_hash = self.state_hash();
        r.grid_height = self.grid_height();
        if let Engine::Dmd(dmd) = &self.engine {
            let d = dmd.config().diameter;
            r.velocities = dmd
                .velocities()
                .iter()
                .map(|v| [v[0] / d, v[1] / d, v[2] / d])
                .collect();
            r.spins = dmd.angular_velocities().to_vec();
        }
    }

    /// One step of the ensemble: the pour (`t` = 0) or tap `t`, measured and saved.
    fn step(
        &mut self,
        shake: Shake,
        t: u32,
        settings: &Settings,
        exec: Exec<'_>,
    ) -> Result<Option<Step>, String> {
        let done = if t == 0 {
            self.pour(exec)?
        } else {
            self.tap(shake, t, exec)?
        };
        let Some((trials, outcome)) = done else {
            return Ok(None);
        };
        let record = self.record(trials, outcome)?;
        let profile = if settings.profile_at.binary_search(&t).is_ok() {
            Some(self.profile(t, settings.profile_bin)?)
        } else {
            None
        };
        self.save()?;
        self.records = t + 1;
        Ok(Some(Step { record, profile }))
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

/// Runs the study (or the rest of it, from `resume`: one saved state per realization, arm by
/// arm) and tells `sink` about every completed tap and checkpoint.
///
/// # Errors
/// Only failures to set up (thread pool, storage, a saved state the kernel refuses); kernel
/// errors during the run end it early and are reported in [`Run::failure`], with everything
/// done so far kept.
pub fn run(
    settings: &Settings,
    resume: Option<Vec<Option<Saved>>>,
    progress: Progress,
    sink: &mut dyn Sink,
) -> Result<Run, String> {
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
            records: 0,
            snapshot: Vec::new(),
        });
    }
    let empty = Realization::default();
    let mut run = Run {
        arms: settings
            .arms
            .iter()
            .map(|spec| Arm {
                spec: *spec,
                tap: Shake::Mc(spec.kernel_tap(0.0)),
                realizations: vec![empty.clone(); m],
            })
            .collect(),
        taps_done: 0,
        poured: false,
        interrupted: false,
        failure: None,
        poured_mean_height: 0.0,
        grid_height: 0.0,
        elapsed: Duration::ZERO,
        resumed_from: None,
    };
    if let Some(saved) = resume {
        if saved.len() != sims.len() {
            return Err(format!(
                "checkpoint: {} saved realizations for {} in this study",
                saved.len(),
                sims.len()
            ));
        }
        for (i, (s, saved)) in sims.iter_mut().zip(saved).enumerate() {
            let Some(saved) = saved else { continue };
            s.restore(&saved.snapshot)?;
            s.records = saved.records.len() as u32;
            let r = &mut run.arms[i / m].realizations[i % m];
            s.fill(r);
            r.records = saved.records;
            r.profiles = saved.profiles;
        }
        run.poured = sims.iter().all(|s| s.records > 0);
        run.taps_done = sims.iter().map(|s| s.records).min().unwrap_or(1).max(1) - 1;
        run.resumed_from = Some(run.taps_done);
        run.grid_height = grid_height(&run);
    }

    let total = u64::from(settings.taps + 1) * sims.len() as u64;
    let already: u64 = sims.iter().map(|s| u64::from(s.records)).sum();
    let bar = if progress == Progress::Bar {
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:32.cyan/blue}] {msg}  ETA {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_position(already);
        bar.reset_eta();
        bar.set_message(if run.poured {
            format!("resuming at tap {}", run.taps_done)
        } else {
            format!("pouring {} beds", sims.len())
        });
        bar.enable_steady_tick(Duration::from_millis(250));
        bar
    } else {
        ProgressBar::hidden()
    };
    let mut lines = Lines {
        on: progress == Progress::Lines,
        start,
        total,
        already,
        last_percent: None,
    };

    let first = if run.poured { run.taps_done + 1 } else { 0 };
    let mut taps: Vec<Shake> = Vec::new();
    if run.poured {
        taps = resolve_taps(settings, &mut run, m);
    }
    // What each realization's last assembled (or restored) tap left: its snapshot.
    let mut snapshots: Vec<Vec<u8>> = sims.iter().map(|s| s.snapshot.clone()).collect();
    // Taps each realization holds in `run` (restored ones may be a tap ahead).
    let held: Vec<u32> = sims.iter().map(|s| s.records).collect();
    let count = sims.len();
    // Fewer realizations than threads: each bed gets its share of the threads for its steps.
    let threads = settings.threads.max(1);
    let exec_of = |i: usize| -> Exec<'_> {
        if count >= threads || settings.dmd.is_none() {
            return Exec::Serial;
        }
        let workers = threads / count + usize::from(i < threads % count);
        if workers > 1 {
            Exec::Pool(&pool, workers)
        } else {
            Exec::Serial
        }
    };
    let queue = Mutex::new(Queue {
        idle: sims.into_iter().map(Some).collect(),
        next: first,
        taps: (!taps.is_empty()).then(|| taps.clone()),
        halt: false,
    });
    let wake = Condvar::new();
    let mut sink_error = None;
    let mut stop_at: Option<u32> = None;
    let mut next = first;
    let mut pending: Vec<BTreeMap<u32, Done>> = (0..count).map(|_| BTreeMap::new()).collect();
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<Message>();
        for _ in 0..threads.min(count) {
            let tx = tx.clone();
            let (queue, wake, bar, exec_of) = (&queue, &wake, &bar, &exec_of);
            scope.spawn(move || runner(queue, wake, settings, exec_of, bar, tx));
        }
        drop(tx);
        for msg in rx {
            match msg.done {
                Ok(Some(done)) => {
                    pending[msg.index].insert(msg.t, done);
                }
                Ok(None) => {}
                Err(e) => {
                    if run.failure.is_none() {
                        run.failure = Some(e);
                    }
                }
            }
            // Assemble every tap now complete in all realizations, in order.
            // A stop request: the tap now due still goes into the tables once every
            // realization has it (as in the lock step); those after it are abandoned, whatever
            // the runners have done ahead.
            if stop_at.is_none() && stopping() {
                stop_at = Some(next);
            }
            while stop_at.is_none_or(|last| next <= last)
                && sink_error.is_none()
                && next <= settings.taps
                && (0..count).all(|i| held[i] > next || pending[i].contains_key(&next))
            {
                let t = next;
                for (i, p) in pending.iter_mut().enumerate() {
                    if let Some(done) = p.remove(&t) {
                        apply(
                            &mut run.arms[i / m].realizations[i % m],
                            done,
                            &mut snapshots[i],
                        );
                    }
                }
                run.taps_done = t;
                run.poured = true;
                run.grid_height = grid_height(&run);
                if t == 0 {
                    taps = resolve_taps(settings, &mut run, m);
                }
                run.elapsed = start.elapsed();
                let saved = sink.tap_done(&run, t).and_then(|()| {
                    if t % settings.checkpoint_every == 0 || t == settings.taps {
                        sink.checkpoint(&run, &snapshots)
                    } else {
                        Ok(())
                    }
                });
                next = t + 1;
                {
                    let mut q = queue.lock().unwrap_or_else(|e| e.into_inner());
                    q.next = next;
                    if t == 0 {
                        q.taps = Some(taps.clone());
                    }
                    if saved.is_err() {
                        q.halt = true;
                    }
                }
                wake.notify_all();
                if let Err(e) = saved {
                    sink_error = Some(e);
                    break;
                }
                let work = u64::from(t + 1) * count as u64;
                bar.set_message(status(&run, t, settings.taps));
                lines.tap(&run, t, settings.taps, work);
            }
        }
    });
    if let Some(e) = sink_error {
        return Err(e);
    }
    bar.finish_and_clear();
    if next <= settings.taps {
        // Abandoned by a stop request, or failed. A realization may have completed the next tap
        // (not in the tables): keep it, so that each is saved at its own last tap, at most one
        // ahead of the tables (what it ran beyond is redone on resume, to the same bits).
        run.interrupted |= run.failure.is_none();
        for (i, p) in pending.iter_mut().enumerate() {
            if let Some(done) = p.remove(&next) {
                apply(
                    &mut run.arms[i / m].realizations[i % m],
                    done,
                    &mut snapshots[i],
                );
            }
        }
    }
    if taps.is_empty() && run.poured {
        resolve_taps(settings, &mut run, m);
    }
    run.grid_height = grid_height(&run);
    run.elapsed = start.elapsed();
    if run.interrupted || run.failure.is_some() {
        let all_poured = run
            .arms
            .iter()
            .flat_map(|a| &a.realizations)
            .all(|r| !r.records.is_empty());
        if all_poured {
            sink.checkpoint(&run, &snapshots)?;
        }
    }
    Ok(run)
}

/// The realizations not being run, and what decides which may run next.
struct Queue<'a> {
    /// Each realization, `None` while a runner has it.
    idle: Vec<Option<Sim<'a>>>,
    /// The first tap not yet in the tables.
    next: u32,
    /// The taps as run, once every bed has poured.
    taps: Option<Vec<Shake>>,
    /// Stop taking work (a stop request, a failure, a file that cannot be written).
    halt: bool,
}

/// What a realization's tap left: its record and profile, its state as the tables show it, and
/// its snapshot.
struct Done {
    step: Step,
    state: Realization,
    snapshot: Vec<u8>,
}

/// A runner's report of one tap of realization `index`: done, abandoned by a stop request
/// (`Ok(None)`), or failed.
struct Message {
    index: usize,
    t: u32,
    done: Result<Option<Done>, String>,
}

/// Puts a tap's results into the realization's history.
fn apply(r: &mut Realization, done: Done, snapshot: &mut Vec<u8>) {
    let Done {
        step,
        state,
        snapshot: snap,
    } = done;
    r.positions = state.positions;
    r.velocities = state.velocities;
    r.spins = state.spins;
    r.state_hash = state.state_hash;
    r.grid_height = state.grid_height;
    r.records.push(step.record);
    r.profiles.extend(step.profile);
    *snapshot = snap;
}

/// One runner: takes the realization furthest behind that may run (lowest tap, then lowest
/// index; a tap only once every bed has poured, and at most [`LEAD`] ahead of the tables), runs
/// its next tap, reports it, puts it back; until every realization is through or the queue halts.
fn runner<'a>(
    queue: &Mutex<Queue<'a>>,
    wake: &Condvar,
    settings: &Settings,
    exec_of: &(dyn Fn(usize) -> Exec<'a> + Sync),
    bar: &ProgressBar,
    tx: mpsc::Sender<Message>,
) {
    let lock = || queue.lock().unwrap_or_else(|e| e.into_inner());
    loop {
        let (i, mut sim, shake) = {
            let mut q = lock();
            loop {
                if q.halt || stopping() {
                    return;
                }
                let pick = q
                    .idle
                    .iter()
                    .enumerate()
                    .filter_map(|(i, s)| s.as_ref().map(|s| (s.records, i)))
                    .filter(|&(t, _)| {
                        t <= settings.taps && t <= q.next + LEAD && (t == 0 || q.taps.is_some())
                    })
                    .min();
                if let Some((_, i)) = pick {
                    let sim = q.idle[i].take();
                    let shake = q
                        .taps
                        .as_ref()
                        .and_then(|taps| sim.as_ref().and_then(|s| taps.get(s.arm)).copied())
                        .unwrap_or(Shake::Mc(Tap::Lift { gamma: 0.0 }));
                    if let Some(sim) = sim {
                        break (i, sim, shake);
                    }
                }
                let through = q
                    .idle
                    .iter()
                    .all(|s| s.as_ref().is_some_and(|s| s.records > settings.taps));
                if through {
                    return;
                }
                // Woken when a tap is assembled or a realization put back; the timeout notices a
                // stop request.
                q = wake
                    .wait_timeout(q, Duration::from_millis(100))
                    .unwrap_or_else(|e| e.into_inner())
                    .0;
            }
        };
        let t = sim.records;
        let step = sim.step(shake, t, settings, exec_of(i));
        let done = step.map(|s| {
            s.map(|step| {
                bar.inc(1);
                let mut state = Realization::default();
                sim.fill(&mut state);
                Done {
                    step,
                    state,
                    snapshot: sim.snapshot.clone(),
                }
            })
        });
        let stop = !matches!(done, Ok(Some(_)));
        let _ = tx.send(Message { index: i, t, done });
        {
            let mut q = lock();
            q.idle[i] = Some(sim);
            q.halt |= stop;
        }
        wake.notify_all();
    }
}

/// The poured ȳ, the automatic λ and each arm's tap as run, once every bed has poured.
fn resolve_taps(settings: &Settings, run: &mut Run, m: usize) -> Vec<Shake> {
    // Every arm pours the same M beds (stream k), so arm 0 gives the poured ȳ.
    run.poured_mean_height = run.arms[0]
        .realizations
        .iter()
        .filter_map(|r| r.records.first())
        .map(|r| r.mean_height)
        .sum::<f64>()
        / m as f64;
    let gamma = settings.arms.iter().find_map(|a| match a {
        TapSpec::Gamma(g) => Some(*g),
        TapSpec::Lambda(_) => None,
    });
    let auto_lambda = equal_energy_lambda(gamma.unwrap_or(0.0), run.poured_mean_height);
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
    for (arm, tap) in run.arms.iter_mut().zip(&taps) {
        arm.tap = *tap;
    }
    taps
}

/// The box height of the XYZ files: the largest over the realizations.
fn grid_height(run: &Run) -> f64 {
    run.arms
        .iter()
        .flat_map(|a| &a.realizations)
        .map(|r| r.grid_height)
        .fold(0.0, f64::max)
}

/// Progress lines for logs: one per completed tap, at most one per percent of the work.
struct Lines {
    on: bool,
    start: Instant,
    total: u64,
    already: u64,
    last_percent: Option<u64>,
}

impl Lines {
    fn tap(&mut self, run: &Run, t: u32, taps: u32, work: u64) {
        if !self.on {
            return;
        }
        let percent = 100 * u64::from(t) / u64::from(taps.max(1));
        if self.last_percent == Some(percent) && t != taps {
            return;
        }
        self.last_percent = Some(percent);
        let elapsed = self.start.elapsed().as_secs_f64();
        let done = work.saturating_sub(self.already);
        let left = self.total.saturating_sub(work);
        let eta = if done > 0 {
            clock(elapsed * left as f64 / done as f64)
        } else {
            "?".into()
        };
        let mut line = format!("tapsim: tap {t}/{taps} ({percent}%)");
        for arm in &run.arms {
            let v = arm
                .realizations
                .iter()
                .filter_map(|r| r.records.get(t as usize));
            let (sum, n) = v.fold((0.0, 0usize), |(s, n), r| (s + r.v, n + 1));
            line.push_str(&format!("  {} ⟨v⟩ {:.5}", arm.spec, sum / n.max(1) as f64));
        }
        say!("{line}  elapsed {}  ETA {eta}", clock(elapsed));
    }
}

/// `h:mm:ss`.
fn clock(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// The progress message: taps done and the current ⟨v⟩ of each arm.
fn status(run: &Run, t: u32, total: u32) -> String {
    let mut msg = format!("tap {t}/{total}");
    for arm in &run.arms {
        let v: Vec<f64> = arm
            .realizations
            .iter()
            .filter_map(|r| r.records.get(t as usize).map(|r| r.v))
            .collect();
        let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
        msg.push_str(&format!("  {} ⟨v⟩ {mean:.4}", arm.spec));
    }
    if stopping() {
        msg.push_str("  (stopping)");
    }
    msg
}
