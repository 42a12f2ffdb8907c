//! Hard-sphere Monte Carlo under gravity (docs/model.md §1): Metropolis trial moves with an adaptive
//! step, a random pour, γ-lift and λ-dilation taps, and settling until v (and ȳ) stop changing.
//!
//! Units: d = 1, m g = 1. Pour and tap are state machines: `begin_*` starts one, [`Mc::advance`]
//! runs it for at most a budget of work units (trial moves, or placement attempts), and the
//! blocking [`Mc::pour`] and [`Mc::tap`] loop over `advance`. Events (adaptation, samples, the cap)
//! fall on fixed trial counts, so slicing a run into any budgets gives the same bits.

mod cells;
mod config;
mod draws;
mod replay;
mod verlet;

pub use config::{LateralAmplitude, McConfig, SettleRule, PAPER_PARTICLES};

use crate::grid::NeighbourGrid;
use crate::hint;
use crate::measure::{self, Bed};
use crate::rng::Rng;
use crate::storage::Carver;
use crate::{Error, Storage, StorageSize, World};
use cells::SlotCells;
use config::Derived;
use draws::{Draw, Drawer};
use verlet::{Scan, VerletLists};

/// A tap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tap {
    /// The paper's tap: lift the whole bed by γ d (`y ← y + γ`), then settle. γ > 0.
    Lift {
        /// Lift γ, in d.
        gamma: f64,
    },
    /// Dilation from the floor (`y ← λ y`) with random lateral perturbations, then settle. λ > 1.
    Dilate {
        /// Dilation factor λ.
        lambda: f64,
    },
}

/// What a pour or tap is doing, or how it ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Still running.
    Running,
    /// v (and ȳ) stopped changing: the settle converged.
    Converged,
    /// The settle reached `max_trials` before converging.
    Capped,
    /// δ fell below `delta_min` before the settle converged.
    Frozen,
    /// The pour could not place every particle without overlap within its attempts.
    PlacementFailed,
    /// The host stopped the operation with [`Mc::cancel`].
    Cancelled,
}

/// Which operation a settle belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Operation {
    /// No operation has run yet.
    None,
    /// A pour.
    Pour,
    /// A tap.
    Tap,
    /// A settle of the bed as it is (after an import), started by [`Mc::begin_settle`].
    Settle,
}

/// Progress of the current (or just finished) operation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Work units this call used (trial moves and placement attempts).
    pub used: u64,
    /// The operation.
    pub operation: Operation,
    /// Particles placed so far (a pour's placement stage; N once settling).
    pub placed: u32,
    /// Trial moves of the settle so far.
    pub trials: u64,
    /// Samples of v taken so far in the settle (the first at trial 0).
    pub samples: u32,
    /// The latest sampled bulk solids fraction (0 before the first sample).
    pub fraction: f64,
    /// Current δ, in d.
    pub delta: f64,
    /// `Running` until the operation ends.
    pub outcome: Outcome,
}

impl Progress {
    /// Whether the operation has ended.
    pub fn done(&self) -> bool {
        self.outcome != Outcome::Running
    }
}

/// Measures of the bed plus the engine's own figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measures {
    /// Bed measures (heights and lengths in d).
    pub bed: Bed,
    /// Potential energy Σ m g y, in m g d.
    pub potential_energy: f64,
    /// Accepted over attempted trials in the current or last settle (0 before any).
    pub acceptance: f64,
    /// Current δ, in d.
    pub delta: f64,
    /// Trial moves since creation.
    pub trials: u64,
    /// Accepted trial moves since creation.
    pub accepted: u64,
    /// Taps begun since the last pour.
    pub taps: u64,
    /// Samples of v taken since creation.
    pub samples: u64,
    /// The last operation and how it ended (`Running` while it runs).
    pub operation: Operation,
    /// Outcome of the current or last operation.
    pub outcome: Outcome,
    /// Trials of the current or last settle.
    pub settle_trials: u64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Idle,
    Placing { attempts: u64 },
    Settling,
}

/// The settle in progress or the last one.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Settle {
    operation: Operation,
    outcome: Outcome,
    trials: u64,
    accepted: u64,
    window_accepted: u64,
    samples: u32,
    passes: u32,
    fraction: f64,
    height: f64,
}

impl Settle {
    const NONE: Settle = Settle {
        operation: Operation::None,
        outcome: Outcome::Running,
        trials: 0,
        accepted: 0,
        window_accepted: 0,
        samples: 0,
        passes: 0,
        fraction: 0.0,
        height: 0.0,
    };
}

/// How many trials ahead of its run a trial's cell slot is requested (see `Mc::run_batch`).
const SLOT_AHEAD: usize = 4;

/// The trials of one batch that the draws did not reject: (index in the batch, draws).
type Batch = heapless::Vec<(u32, Draw), { draws::BATCH }>;

/// A hard-sphere Monte Carlo simulation over host-lent storage (docs/model.md §1).
///
/// Pour a bed, tap it, measure it. The blocking calls ([`Mc::pour`], [`Mc::tap`]) are loops over
/// [`Mc::advance`], which a host with a time budget calls itself; any slicing gives the same bits.
///
/// ```
/// use tapsim_kernel::mc::{Mc, McConfig, Outcome, Tap};
/// use tapsim_kernel::Storage;
///
/// # fn main() -> Result<(), tapsim_kernel::Error> {
/// let config = McConfig { particles: 150, box_x: 4.0, box_z: 4.0, ..McConfig::default() };
/// let size = Mc::storage_size(&config)?;
/// let (mut floats, mut words) = (vec![0.0; size.floats], vec![0; size.words]);
/// let mut mc = Mc::new(&config, Storage { floats: &mut floats, words: &mut words })?;
///
/// mc.pour()?;
/// let poured = mc.measure()?.bed.bulk_fraction;
///
/// // One γ = 0.25 tap, advanced in slices of at most 50 000 trial moves.
/// mc.begin_tap(Tap::Lift { gamma: 0.25 })?;
/// let progress = loop {
///     let p = mc.advance(50_000)?;
///     if p.done() {
///         break p;
///     }
/// };
/// assert_eq!(progress.outcome, Outcome::Converged);
/// let tapped = mc.measure()?.bed;
/// assert!(poured > 0.5 && tapped.bulk_fraction > 0.5);
/// # Ok(())
/// # }
/// ```
#[derive(Debug)]
pub struct Mc<'a> {
    config: McConfig,
    derived: Derived,
    positions: &'a mut [[f64; 3]],
    cells: SlotCells<'a>,
    grid: NeighbourGrid<'a>,
    columns: &'a mut [f64],
    order: &'a mut [u32],
    lists: VerletLists<'a>,
    rng: Rng,
    placed: u32,
    delta: f64,
    phase: Phase,
    settle: Settle,
    trials: u64,
    accepted: u64,
    taps: u64,
    samples: u64,
}

impl<'a> Mc<'a> {
    /// Storage a simulation of `config` needs.
    ///
    /// # Errors
    /// The configuration's validation errors ([`Error::InvalidConfig`], [`Error::BoxTooSmall`]).
    pub fn storage_size(config: &McConfig) -> Result<StorageSize, Error> {
        Ok(config.derive()?.storage(config.particles as usize))
    }

    /// A simulation of `config` over `storage`, with no particles placed yet: pour or import
    /// positions next.
    ///
    /// # Errors
    /// The configuration's validation errors, or [`Error::StorageTooSmall`].
    pub fn new(config: &McConfig, storage: Storage<'a>) -> Result<Self, Error> {
        let derived = config.derive()?;
        let n = config.particles as usize;
        let mut carve = Carver::new(storage, derived.storage(n))?;
        let slots = derived.cells.cells() * derived.cell_capacity;
        let positions = carve.vectors(n);
        let slot_positions = carve.vectors(slots);
        let columns = carve.floats(derived.columns);
        let cell_at = carve.words(2 * n).as_chunks_mut::<2>().0;
        let counts = carve.words(derived.cells.cells());
        let ids = carve.words(slots);
        let grid_words = carve.words(NeighbourGrid::words(&derived.measure_grid, n));
        let order = carve.words(n);
        let list_floats = carve.floats(VerletLists::floats(n));
        let list_words = carve.words(VerletLists::words(n));
        positions.fill([0.0; 3]);
        Ok(Mc {
            config: *config,
            derived,
            positions,
            cells: SlotCells::new(
                derived.cells,
                derived.cell_capacity,
                counts,
                ids,
                slot_positions,
                cell_at,
            ),
            grid: NeighbourGrid::new(derived.measure_grid, grid_words),
            columns,
            order,
            lists: VerletLists::new(&derived.world, n, list_floats, list_words),
            rng: Rng::new(config.seed, config.stream),
            placed: 0,
            delta: config.delta_pour,
            phase: Phase::Idle,
            settle: Settle::NONE,
            trials: 0,
            accepted: 0,
            taps: 0,
            samples: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &McConfig {
        &self.config
    }

    /// The box.
    pub fn world(&self) -> &World {
        &self.derived.world
    }

    /// Trials between adaptations, after scaling with N.
    pub fn adapt_every(&self) -> u64 {
        self.derived.adapt_every
    }

    /// Trials between samples of v, after scaling with N.
    pub fn sample_every(&self) -> u64 {
        self.derived.sample_every
    }

    /// Height the cell grid covers, in d.
    pub fn grid_height(&self) -> f64 {
        self.derived.grid_height
    }

    /// Centers of the placed particles (N of them once poured or imported), in d.
    pub fn positions(&self) -> &[[f64; 3]] {
        &self.positions[..self.placed as usize]
    }

    /// Current maximum displacement δ, in d.
    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// Whether an operation is in progress.
    pub fn busy(&self) -> bool {
        self.phase != Phase::Idle
    }

    /// Starts a pour: N centers placed uniformly at random without overlap in
    /// `[0, Lx) × [R, H0] × [0, Lz)` (H0 gives the configured packing fraction), then a settle at
    /// δ = `delta_pour`. Any previous bed is discarded and the tap count reset.
    ///
    /// # Errors
    /// [`Error::Busy`] while another operation runs.
    pub fn begin_pour(&mut self) -> Result<Progress, Error> {
        self.ensure_idle()?;
        self.placed = 0;
        self.cells.clear();
        self.taps = 0;
        self.delta = self.config.delta_pour;
        self.settle = Settle {
            operation: Operation::Pour,
            ..Settle::NONE
        };
        self.phase = Phase::Placing { attempts: 0 };
        Ok(self.progress(0))
    }

    /// Starts a tap, then a settle at δ = `delta_tap`.
    ///
    /// # Errors
    /// [`Error::Busy`] while another operation runs, [`Error::Empty`] before a pour or import,
    /// [`Error::InvalidArgument`] for γ ≤ 0, λ ≤ 1 or a non-finite value, [`Error::OutsideBox`] if
    /// the tapped bed would pass the ceiling, [`Error::GridTooLow`] if it would reach the top layer
    /// of the cell grid.
    pub fn begin_tap(&mut self, tap: Tap) -> Result<Progress, Error> {
        self.ensure_idle()?;
        self.ensure_placed()?;
        let top = self.positions.iter().map(|p| p[1]).fold(0.0, f64::max);
        let new_top = match tap {
            Tap::Lift { gamma } if gamma.is_finite() && gamma > 0.0 => top + gamma,
            Tap::Dilate { lambda } if lambda.is_finite() && lambda > 1.0 => top * lambda,
            _ => return Err(Error::InvalidArgument),
        };
        // Below the top layer every cell holds at most its hard-sphere bound: no move can overflow.
        if new_top > self.derived.top {
            return Err(Error::OutsideBox);
        }
        if new_top.partial_cmp(&(self.derived.grid_height - self.derived.cells.sy))
            != Some(core::cmp::Ordering::Less)
        {
            return Err(Error::GridTooLow);
        }
        // Move every sphere first, then rebuild the cells: moving them one at a time would pass
        // through states where a raised sphere overlaps one above it that has not moved yet.
        for p in self.positions.iter_mut() {
            p[1] = match tap {
                Tap::Lift { gamma } => p[1] + gamma,
                Tap::Dilate { lambda } => p[1] * lambda,
            };
        }
        self.rebuild_cells();
        if let Tap::Dilate { lambda } = tap {
            self.perturb_laterally(lambda);
        }
        self.taps += 1;
        self.delta = self.config.delta_tap;
        self.start_settle(Operation::Tap);
        Ok(self.progress(0))
    }

    /// Starts a settle of the bed as it is, at δ = `delta_pour`: what an imported loose bed needs
    /// before it is tapped (a tap's smaller δ would freeze it mid-air).
    ///
    /// # Errors
    /// [`Error::Busy`] while another operation runs, [`Error::Empty`] before a pour or import.
    pub fn begin_settle(&mut self) -> Result<Progress, Error> {
        self.ensure_idle()?;
        self.ensure_placed()?;
        self.delta = self.config.delta_pour;
        self.start_settle(Operation::Settle);
        Ok(self.progress(0))
    }

    /// Settles the bed as it is, blocking until done.
    ///
    /// # Errors
    /// As [`Mc::begin_settle`] and [`Mc::advance`].
    pub fn settle(&mut self) -> Result<Progress, Error> {
        self.begin_settle()?;
        self.finish()
    }

    /// Stops the operation in progress; the bed stays as it is. Does nothing when idle.
    pub fn cancel(&mut self) {
        if self.phase != Phase::Idle {
            self.phase = Phase::Idle;
            if self.settle.outcome == Outcome::Running {
                self.settle.outcome = Outcome::Cancelled;
            }
        }
    }

    /// Runs the operation in progress for at most `budget` work units (trial moves; placement
    /// attempts during a pour's placement). Samples and adaptation happen at fixed trial counts,
    /// so any slicing of the same run gives the same bits.
    ///
    /// # Errors
    /// [`Error::Idle`] when no operation is in progress. [`Error::Capacity`] if an accepted move
    /// would overflow a cell of the open top layer (only possible far above the configured grid
    /// height); the simulation is then left just before that trial, with the operation still open.
    pub fn advance(&mut self, budget: u64) -> Result<Progress, Error> {
        if self.phase == Phase::Idle {
            return Err(Error::Idle);
        }
        let mut used = 0u64;
        while used < budget && self.phase != Phase::Idle {
            match self.phase {
                Phase::Placing { attempts } => {
                    used += self.place_some(attempts, budget - used);
                }
                Phase::Settling => {
                    let run = (budget - used).min(self.until_event());
                    let done = self.run_trials(run);
                    used += done;
                    if done < run {
                        return Err(Error::Capacity);
                    }
                    self.events();
                }
                Phase::Idle => {}
            }
        }
        Ok(self.progress(used))
    }

    /// Pours and settles, blocking until done.
    ///
    /// # Errors
    /// As [`Mc::begin_pour`] and [`Mc::advance`].
    pub fn pour(&mut self) -> Result<Progress, Error> {
        self.begin_pour()?;
        self.finish()
    }

    /// Taps and settles, blocking until done.
    ///
    /// # Errors
    /// As [`Mc::begin_tap`] and [`Mc::advance`].
    pub fn tap(&mut self, tap: Tap) -> Result<Progress, Error> {
        self.begin_tap(tap)?;
        self.finish()
    }

    fn finish(&mut self) -> Result<Progress, Error> {
        let mut used = 0;
        loop {
            let p = self.advance(u64::MAX)?;
            used += p.used;
            if p.done() {
                return Ok(Progress { used, ..p });
            }
        }
    }

    /// Measures the bed.
    ///
    /// # Errors
    /// [`Error::Empty`] before a pour or import has placed the particles.
    pub fn measure(&mut self) -> Result<Measures, Error> {
        self.ensure_placed()?;
        let bed = self.bed()?;
        let s = &self.settle;
        Ok(Measures {
            bed,
            potential_energy: self.config.gravity
                * self.positions.iter().map(|p| p[1]).sum::<f64>(),
            acceptance: if s.trials > 0 {
                s.accepted as f64 / s.trials as f64
            } else {
                0.0
            },
            delta: self.delta,
            trials: self.trials,
            accepted: self.accepted,
            taps: self.taps,
            samples: self.samples,
            operation: s.operation,
            outcome: s.outcome,
            settle_trials: s.trials,
        })
    }

    /// Density profile n̄(y/d) at bin width `bin` (in d) into `out`; returns the bins written.
    ///
    /// # Errors
    /// As [`measure::profile`], and [`Error::Empty`] before the bed is placed.
    pub fn profile(&self, bin: f64, out: &mut [f64]) -> Result<usize, Error> {
        self.ensure_placed()?;
        measure::profile(&self.derived.world, self.positions(), bin, out)
    }

    /// Bins the profile at width `bin` needs.
    ///
    /// # Errors
    /// As [`measure::profile_len`], and [`Error::Empty`] before the bed is placed.
    pub fn profile_len(&self, bin: f64) -> Result<usize, Error> {
        self.ensure_placed()?;
        measure::profile_len(&self.derived.world, self.positions(), bin)
    }

    /// Replaces the bed with `positions` (N centers, in d).
    ///
    /// # Errors
    /// [`Error::Busy`] during an operation, [`Error::WrongLength`] unless exactly N positions,
    /// [`Error::NotFinite`], [`Error::OutsideBox`] (x or z outside [0, L) or y < R),
    /// [`Error::Overlap`] if two spheres overlap, [`Error::Capacity`] if a cell of the open top
    /// layer would overflow. Nothing changes on error.
    pub fn set_positions(&mut self, positions: &[[f64; 3]]) -> Result<(), Error> {
        self.ensure_idle()?;
        if positions.len() != self.positions.len() {
            return Err(Error::WrongLength);
        }
        if positions.iter().flatten().any(|c| !c.is_finite()) {
            return Err(Error::NotFinite);
        }
        let top = self.derived.top;
        if !positions
            .iter()
            .all(|p| self.derived.world.contains(p) && p[1] <= top)
        {
            return Err(Error::OutsideBox);
        }
        self.grid.build(positions)?;
        for i in 0..positions.len() {
            let mut overlap = false;
            self.grid
                .for_each_within(positions, i, 1.0, |_, r2| overlap |= r2 < 1.0);
            if overlap {
                return Err(Error::Overlap);
            }
        }
        self.cells.clear();
        for (i, p) in positions.iter().enumerate() {
            if self.cells.insert(i, *p).is_err() {
                // Put the old bed back: it fitted before, so it fits again.
                self.rebuild_cells();
                return Err(Error::Capacity);
            }
        }
        self.positions.copy_from_slice(positions);
        self.placed = self.positions.len() as u32;
        self.lists.invalidate();
        Ok(())
    }

    // ---- operations -----------------------------------------------------------------------

    fn ensure_idle(&self) -> Result<(), Error> {
        if self.phase == Phase::Idle {
            Ok(())
        } else {
            Err(Error::Busy)
        }
    }

    fn ensure_placed(&self) -> Result<(), Error> {
        if self.placed as usize == self.positions.len() {
            Ok(())
        } else {
            Err(Error::Empty)
        }
    }

    /// Rebuilds the cells from the positions. Callers guarantee the positions fit: they fitted
    /// before (an undo), or they lie below the grid's top layer, where no cell can overflow.
    fn rebuild_cells(&mut self) {
        self.cells.clear();
        for i in 0..self.placed as usize {
            let _ = self.cells.insert(i, self.positions[i]);
        }
    }

    /// Moves particle `i` to `p` in both copies; the caller has checked the cell has room.
    #[inline]
    fn place(&mut self, i: usize, p: [f64; 3]) {
        self.positions[i] = p;
        self.cells.relocate(i, p);
    }

    /// Random sequential placement: up to `budget` attempts. Returns attempts used.
    fn place_some(&mut self, attempts: u64, budget: u64) -> u64 {
        let w = self.derived.world;
        let (r, h0) = (w.radius(), self.derived.pour_height);
        let n = self.positions.len() as u32;
        let limit = u64::from(self.config.pour_attempts) * u64::from(n);
        let mut used = 0;
        while used < budget && self.placed < n {
            if attempts + used >= limit {
                self.phase = Phase::Idle;
                self.settle.outcome = Outcome::PlacementFailed;
                return used;
            }
            used += 1;
            let p = [
                self.rng.uniform() * w.lx,
                r + self.rng.uniform() * (h0 - r),
                self.rng.uniform() * w.lz,
            ];
            let p = [World::wrap(p[0], w.lx), p[1], World::wrap(p[2], w.lz)];
            let i = self.placed as usize;
            if !self.cells.overlaps(i, &p) && self.cells.insert(i, p).is_ok() {
                self.positions[i] = p;
                self.placed += 1;
            }
        }
        if self.placed == n {
            self.start_settle(Operation::Pour);
        } else {
            self.phase = Phase::Placing {
                attempts: attempts + used,
            };
        }
        used
    }

    /// The lateral perturbation of a λ-tap: one trial of `x, z += U(−A, A)` for every particle,
    /// in random order, each kept if it overlaps nothing.
    fn perturb_laterally(&mut self, lambda: f64) {
        let n = self.positions.len();
        for (k, o) in self.order.iter_mut().enumerate() {
            *o = k as u32;
        }
        for k in (1..n).rev() {
            let j = self.rng.below(k as u32 + 1) as usize;
            self.order.swap(k, j);
        }
        let w = self.derived.world;
        for k in 0..n {
            let i = self.order[k] as usize;
            let p = self.positions[i];
            let a = match self.config.lateral_amplitude {
                LateralAmplitude::Uniform => lambda - 1.0,
                LateralAmplitude::HeightProportional => (lambda - 1.0) * p[1],
            };
            let q = [
                World::wrap(p[0] + self.rng.symmetric(a), w.lx),
                p[1],
                World::wrap(p[2] + self.rng.symmetric(a), w.lz),
            ];
            if !self.cells.overlaps(i, &q) && self.cells.has_room(i, &q) {
                self.place(i, q);
            }
        }
    }

    fn start_settle(&mut self, operation: Operation) {
        self.lists.invalidate();
        self.phase = Phase::Settling;
        self.settle = Settle {
            operation,
            ..Settle::NONE
        };
        self.events();
    }

    /// Trials until the next event (adaptation, sample, cap) of the settle.
    fn until_event(&self) -> u64 {
        let t = self.settle.trials;
        let to_next = |every: u64| every - t % every;
        let mut n = to_next(self.derived.sample_every);
        if self.config.adapt {
            n = n.min(to_next(self.derived.adapt_every));
        }
        n.min(self.config.max_trials.saturating_sub(t))
    }

    /// Handles the events due at the current trial count: sample, adaptation, cap, in that order.
    fn events(&mut self) {
        let t = self.settle.trials;
        if t.is_multiple_of(self.derived.sample_every) && self.sample() {
            return self.end_settle(Outcome::Converged);
        }
        if self.config.adapt && t > 0 && t.is_multiple_of(self.derived.adapt_every) {
            let s = &mut self.settle;
            if 2 * s.window_accepted < self.derived.adapt_every {
                self.delta *= self.config.adapt_factor;
            }
            s.window_accepted = 0;
            if self.delta < self.config.delta_min {
                return self.end_settle(Outcome::Frozen);
            }
        }
        if t >= self.config.max_trials {
            self.end_settle(Outcome::Capped);
        }
    }

    fn end_settle(&mut self, outcome: Outcome) {
        self.settle.outcome = outcome;
        self.phase = Phase::Idle;
    }

    /// Samples v and ȳ; returns whether the settle has converged.
    fn sample(&mut self) -> bool {
        let w = self.derived.world;
        let hs = measure::surface_height(&w, self.positions, self.columns);
        let margin = self.config.measure.slab_margin;
        let v = measure::slab_fraction(&w, self.positions, margin, hs - margin);
        let y = measure::mean_height(self.positions);
        let s = &mut self.settle;
        if s.samples > 0 {
            let still = (v - s.fraction).abs() < self.config.fraction_tolerance
                && (self.config.rule == SettleRule::FractionOnly
                    || (y - s.height).abs() < self.config.height_tolerance);
            s.passes = if still { s.passes + 1 } else { 0 };
        }
        s.samples += 1;
        s.fraction = v;
        s.height = y;
        self.samples += 1;
        s.passes >= self.config.passes
    }

    /// Runs up to `n` trial moves; returns how many ran (fewer only if a cell would overflow).
    ///
    /// Trials are drawn a batch at a time (see [`draws`]): the survivors of the draws are packed
    /// without a branch, then run in order. Batches are drawn two ahead of the one that runs. On a
    /// big bed, the lines of each kept trial (its mover's position and list block, which holds
    /// the neighbours' positions, see [`verlet`]) are requested by cache prefetches a batch ahead,
    /// one trial's worth as each trial runs: the prefetches do not wait for their lines, so about
    /// a batch of trials' misses are in flight while trials run. The generator ends after the
    /// draws of the trials that ran, exactly as if each trial had drawn for itself.
    fn run_trials(&mut self, n: u64) -> u64 {
        if !self.lists.valid() && self.delta <= verlet::MAX_DELTA && self.cells.wide_enough() {
            self.lists
                .build(&self.derived.world, &self.cells, self.positions);
        }
        let drawer = Drawer {
            n: self.positions.len() as u32,
            delta: self.delta,
            gravity: self.config.gravity,
            beta: self.config.beta,
        };
        let warm = self.positions.len() >= draws::WARM_FROM;
        let start = self.rng.clone();
        let mut batches = [const { Batch::new() }; 3];
        let total = n.div_ceil(draws::BATCH as u64);
        let size = |b: u64| (n - b * draws::BATCH as u64).min(draws::BATCH as u64) as usize;
        for b in 0..total.min(2) {
            self.draw_batch(&drawer, &mut batches[b as usize], size(b));
        }
        if warm {
            for &(_, draw) in &batches[0] {
                self.request(draw.particle as usize);
            }
        }
        // Count in registers; the counters are settled once per call.
        let mut accepted = 0u64;
        let mut done = 0u64;
        for b in 0..total {
            if b + 2 < total {
                let slot = &mut batches[((b + 2) % 3) as usize];
                self.draw_batch(&drawer, slot, size(b + 2));
            }
            let (now, next) = (&batches[(b % 3) as usize], &batches[((b + 1) % 3) as usize]);
            if let Err(t) = self.run_batch(now, next, warm, &mut accepted) {
                // Rare (a full cell): replay the draws of the trials that ran.
                done += u64::from(t);
                self.rng = start;
                for _ in 0..done {
                    drawer.draw(&mut self.rng);
                }
                return self.count_trials(done, accepted);
            }
            done += size(b) as u64;
        }
        self.count_trials(done, accepted)
    }

    fn count_trials(&mut self, done: u64, accepted: u64) -> u64 {
        self.settle.accepted += accepted;
        self.settle.window_accepted += accepted;
        self.accepted += accepted;
        self.settle.trials += done;
        self.trials += done;
        done
    }

    /// Runs the trials of `now`, counting the accepted ones into `accepted`; with `warm`, requests
    /// the lines of the trials of `next` meanwhile, one as each trial runs. A trial that would
    /// overflow a cell stops the batch: `Err` of its index in the batch.
    #[inline(always)]
    fn run_batch(
        &mut self,
        now: &Batch,
        next: &Batch,
        warm: bool,
        accepted: &mut u64,
    ) -> Result<(), u32> {
        for (k, &(t, draw)) in now.iter().enumerate() {
            if warm {
                if let Some(&(_, ahead)) = next.get(k) {
                    self.request(ahead.particle as usize);
                }
                // A few trials ahead, the slot an accepted move writes: found through the
                // mover's cell and slot indices, requested a batch ago.
                if let Some(&(_, soon)) = now.get(k + SLOT_AHEAD) {
                    self.cells.prefetch_slot(soon.particle as usize);
                }
            }
            match self.trial(&draw) {
                Ok(a) => *accepted += u64::from(a),
                Err(_) => return Err(t),
            }
        }
        if warm {
            for &(_, ahead) in next.iter().skip(now.len()) {
                self.request(ahead.particle as usize);
            }
        }
        Ok(())
    }

    /// Draws the next `m` trials into `batch`, keeping those the draws do not reject.
    #[inline(always)]
    fn draw_batch(&mut self, drawer: &Drawer, batch: &mut Batch, m: usize) {
        // Every trial is written at the kept count, which then moves on only if the trial is
        // kept: no branch on a coin toss. So the slots up to `m` must exist first (`m` ≤ BATCH,
        // so `resize` cannot fail).
        let _ = batch.resize(m, (0, Draw::NONE));
        let mut kept = 0;
        for t in 0..m {
            let draw = drawer.draw(&mut self.rng);
            batch[kept] = (t as u32, draw);
            kept += usize::from(!draw.rejected);
        }
        batch.truncate(kept);
    }

    /// Asks for the lines a trial of particle `i` reads: its position, its reference, list
    /// length and list block (see [`verlet`]), and (for an accepted move) its cell and slot
    /// indices.
    #[inline(always)]
    fn request(&self, i: usize) {
        hint::prefetch(self.positions, i);
        self.lists.prefetch(i);
        self.cells.prefetch_index(i);
    }

    /// One Metropolis trial move (docs/model.md §1) with the given draws. Returns whether it was
    /// accepted.
    #[inline]
    fn trial(&mut self, draw: &Draw) -> Result<bool, Error> {
        let i = draw.particle as usize;
        let p = self.positions[i];
        let step = draw.step;
        let y = p[1] + step[1];
        if y < 0.5 || y > self.derived.top {
            return Ok(false);
        }
        let w = &self.derived.world;
        let q = [
            World::wrap(p[0] + step[0], w.lx),
            y,
            World::wrap(p[2] + step[2], w.lz),
        ];
        // The mover's list answers first (see `verlet`): a listed blocker is a real one, and within
        // the skin a clear list means a free position. Only a trial beyond the skin, or one within
        // rounding of contact, needs an exact test.
        let mut listed = false;
        if self.lists.valid() {
            let (d, inside) = self.lists.frame(w, i, &q);
            match self.lists.scan(i, &d) {
                Scan::Blocked => return Ok(false),
                Scan::Unsure => {
                    if self
                        .cells
                        .any_blocks(self.positions, self.lists.partners(i), &q)
                    {
                        return Ok(false);
                    }
                }
                Scan::Clear => {}
            }
            listed = inside;
        }
        if !listed {
            // The particle that blocked i last time often blocks it again: try it first. `order`
            // is dilation scratch, so a hint may be any index; it only ever saves time.
            let hint = self.order[i] as usize;
            if hint != i
                && hint < self.positions.len()
                && self.cells.wide_enough()
                && self.cells.blocks(&self.positions[hint], &q)
            {
                return Ok(false);
            }
            if let Some(j) = self.cells.overlapper(i, &q) {
                self.order[i] = j as u32;
                return Ok(false);
            }
        }
        let Some(cell) = self.cells.room(i, &q) else {
            return Err(Error::Capacity);
        };
        self.positions[i] = q;
        self.cells.relocate_into(i, q, cell);
        if self.lists.valid() {
            let w = self.derived.world;
            self.lists
                .moved(&w, &self.cells, self.positions, i, &p, q, listed);
        }
        Ok(true)
    }

    fn bed(&mut self) -> Result<Bed, Error> {
        measure::bed(
            &self.derived.world,
            &self.config.measure,
            &self.positions[..self.placed as usize],
            &mut self.grid,
            self.columns,
        )
    }

    fn progress(&self, used: u64) -> Progress {
        let s = &self.settle;
        Progress {
            used,
            operation: s.operation,
            placed: self.placed,
            trials: s.trials,
            samples: s.samples,
            fraction: s.fraction,
            delta: self.delta,
            outcome: s.outcome,
        }
    }
}
