//! Monte Carlo configuration: docs/model.md §1 defaults, validation, and the values derived from it.

use crate::error::{check, positive};
use crate::grid::{GridDims, NeighbourGrid};
use crate::measure::{self, MeasureConfig};
use crate::world::HEIGHT_LIMIT;
use crate::{ConfigField, Error, StorageSize, World};

/// The paper's particle count; the default intervals are stated for it.
pub const PAPER_PARTICLES: u32 = 3456;

/// When a settle has converged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SettleRule {
    /// Both the bulk solids fraction and the mean center height have stopped changing (default;
    /// docs/model.md §1: with v alone a bed still falling as a whole is taken as settled).
    FractionAndHeight,
    /// The paper's rule to the letter: only the bulk solids fraction.
    FractionOnly,
}

/// Amplitude of the lateral perturbation of a λ-tap.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LateralAmplitude {
    /// `A = (λ − 1) d` for every particle (default).
    Uniform,
    /// `A_i = (λ − 1) y_i`: grows with height like the dilation itself.
    HeightProportional,
}

/// Configuration of a Monte Carlo simulation. Lengths are in units of d; energies in m g d.
/// Start from [`McConfig::default`] (the paper's bed) and change what you need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct McConfig {
    /// Number of spheres N. Default 3456. Range 1..=2³¹.
    pub particles: u32,
    /// Periodic box side along x, in d. Default 12. At least 3 d (1 + ε) for the cell lists.
    pub box_x: f64,
    /// Periodic box side along z, in d. Default 12.
    pub box_z: f64,
    /// Reduced inverse temperature β* = β m g d. Default +∞ (no uphill move is ever accepted).
    /// Any positive value, or +∞.
    pub beta: f64,
    /// Gravity in units of m g: 1 = on (default), 0 = off (no potential energy). Finite, ≥ 0.
    pub gravity: f64,
    /// Maximum displacement δ at the start of a pour, in d. Default 0.5.
    pub delta_pour: f64,
    /// δ reset at the start of every tap, in d. Default 0.1.
    pub delta_tap: f64,
    /// A settle whose δ falls below this (in d) before converging ends as frozen. Default 1e-6.
    pub delta_min: f64,
    /// Whether δ adapts (`δ ← factor·δ` when fewer than half of a window's trials were accepted).
    /// Default true; switch off for equilibrium measurements at a fixed δ.
    pub adapt: bool,
    /// Adaptation window in trials, stated for [`McConfig::reference_particles`]. Default 10⁴.
    pub adapt_interval: u64,
    /// Adaptation factor, in (0, 1]. Default 0.995.
    pub adapt_factor: f64,
    /// Trials between samples of v (and ȳ) in a settle, stated for
    /// [`McConfig::reference_particles`]. Default 10⁶.
    pub sample_interval: u64,
    /// Scale both intervals by `N / reference_particles` (rounded, at least 1), so the protocol
    /// means the same per particle at any N. Default true.
    pub scale_intervals: bool,
    /// The N the intervals are stated for. Default 3456 (the paper's bed).
    pub reference_particles: u32,
    /// Convergence rule. Default [`SettleRule::FractionAndHeight`].
    pub rule: SettleRule,
    /// A sample passes when |Δv| is below this. Default 0.001.
    pub fraction_tolerance: f64,
    /// ... and |Δȳ| is below this, in d (rule `FractionAndHeight` only). Default 0.001.
    pub height_tolerance: f64,
    /// Consecutive passing samples that end a settle. Default 2 (the paper's "enforced twice").
    pub passes: u32,
    /// Trial cap of one settle: a settle reaching it ends as capped. Default 10⁹.
    pub max_trials: u64,
    /// Packing fraction of the random placement that starts a pour, in (0, 0.3]. Default 0.25.
    pub pour_fraction: f64,
    /// Placement attempts allowed per particle before a pour gives up. Default 1000.
    pub pour_attempts: u32,
    /// Lateral perturbation amplitude of λ-taps. Default [`LateralAmplitude::Uniform`].
    pub lateral_amplitude: LateralAmplitude,
    /// Optional hard ceiling at this height, in d (centers stay at or below `ceiling − R`). Default
    /// +∞: an open top, where centers still stay at or below [`crate::world::HEIGHT_LIMIT`]
    /// (2²⁰ d; a trial above it is rejected as at a ceiling). A closed box is what an equilibrium
    /// with gravity off needs.
    pub ceiling: f64,
    /// Height covered by the cell grid, in d; 0 = automatic (the pour's placement height plus 2 d).
    /// Particles above it still work (the top layer is open) but a tap that would lift the bed
    /// there is refused.
    pub grid_height: f64,
    /// Slots per cell; 0 = automatic: the most hard spheres a cell can hold, so a cell can never
    /// overflow below the grid's top layer.
    pub cell_capacity: u32,
    /// Measures: bulk slab margin and contact tolerance ε.
    pub measure: MeasureConfig,
    /// Seed of the random stream.
    pub seed: u64,
    /// Stream of the seed (realization k of an ensemble uses stream k).
    pub stream: u64,
}

impl Default for McConfig {
    fn default() -> Self {
        McConfig {
            particles: PAPER_PARTICLES,
            box_x: 12.0,
            box_z: 12.0,
            beta: f64::INFINITY,
            gravity: 1.0,
            delta_pour: 0.5,
            delta_tap: 0.1,
            delta_min: 1e-6,
            adapt: true,
            adapt_interval: 10_000,
            adapt_factor: 0.995,
            sample_interval: 1_000_000,
            scale_intervals: true,
            reference_particles: PAPER_PARTICLES,
            rule: SettleRule::FractionAndHeight,
            fraction_tolerance: 0.001,
            height_tolerance: 0.001,
            passes: 2,
            max_trials: 1_000_000_000,
            pour_fraction: 0.25,
            pour_attempts: 1000,
            lateral_amplitude: LateralAmplitude::Uniform,
            ceiling: f64::INFINITY,
            grid_height: 0.0,
            cell_capacity: 0,
            measure: MeasureConfig::default(),
            seed: 1,
            stream: 0,
        }
    }
}

/// Values that follow from a valid configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Derived {
    pub world: World,
    pub cells: GridDims,
    pub cell_capacity: usize,
    pub measure_grid: GridDims,
    pub columns: usize,
    pub adapt_every: u64,
    pub sample_every: u64,
    /// Top of the random placement of a pour.
    pub pour_height: f64,
    /// Highest allowed center height, `ceiling − R`, at most [`HEIGHT_LIMIT`] (the implicit
    /// ceiling of an open top).
    pub top: f64,
    pub grid_height: f64,
}

impl McConfig {
    /// Validates every field and derives the layout.
    pub(crate) fn derive(&self) -> Result<Derived, Error> {
        use ConfigField as F;
        check(
            self.particles >= 1 && self.particles <= 1 << 31,
            F::Particles,
        )?;
        positive(self.box_x, F::BoxX)?;
        positive(self.box_z, F::BoxZ)?;
        check(self.box_x <= 1e6, F::BoxX)?;
        check(self.box_z <= 1e6, F::BoxZ)?;
        check(self.beta > 0.0 && !self.beta.is_nan(), F::Beta)?;
        check(self.gravity.is_finite() && self.gravity >= 0.0, F::Gravity)?;
        positive(self.delta_pour, F::DeltaPour)?;
        positive(self.delta_tap, F::DeltaTap)?;
        check(
            self.delta_pour <= 0.5 * self.box_x.min(self.box_z),
            F::DeltaPour,
        )?;
        check(
            self.delta_tap <= 0.5 * self.box_x.min(self.box_z),
            F::DeltaTap,
        )?;
        check(
            self.delta_min.is_finite() && self.delta_min >= 0.0,
            F::DeltaMin,
        )?;
        check(self.adapt_interval >= 1, F::AdaptInterval)?;
        check(
            self.adapt_factor.is_finite() && self.adapt_factor > 0.0 && self.adapt_factor <= 1.0,
            F::AdaptFactor,
        )?;
        check(self.sample_interval >= 1, F::SampleInterval)?;
        check(self.reference_particles >= 1, F::ReferenceParticles)?;
        positive(self.fraction_tolerance, F::FractionTolerance)?;
        positive(self.height_tolerance, F::HeightTolerance)?;
        check(self.passes >= 1, F::Passes)?;
        check(self.max_trials >= 1, F::MaxTrials)?;
        check(
            self.pour_fraction.is_finite() && self.pour_fraction > 0.0 && self.pour_fraction <= 0.3,
            F::PourFraction,
        )?;
        check(self.pour_attempts >= 1, F::PourAttempts)?;
        check(
            self.grid_height.is_finite() && self.grid_height >= 0.0 && self.grid_height <= 1e6,
            F::GridHeight,
        )?;
        check(
            self.measure.slab_margin.is_finite() && self.measure.slab_margin >= 0.0,
            F::SlabMargin,
        )?;
        check(
            self.measure.contact_tolerance.is_finite()
                && self.measure.contact_tolerance >= 0.0
                && self.measure.contact_tolerance <= 1.0,
            F::ContactTolerance,
        )?;

        let world = World {
            lx: self.box_x,
            lz: self.box_z,
            diameter: 1.0,
        };
        let n = f64::from(self.particles);
        let pour_height = 0.5 + n * world.sphere_volume() / (world.area() * self.pour_fraction);
        let grid_height = if self.grid_height > 0.0 {
            self.grid_height
        } else {
            pour_height + 2.0
        };
        check(grid_height >= pour_height, F::GridHeight)?;
        // The pour must place its spheres below the height limit of every center.
        check(pour_height <= HEIGHT_LIMIT, F::PourFraction)?;
        check(!self.ceiling.is_nan(), F::Ceiling)?;
        let top = (self.ceiling - 0.5).min(HEIGHT_LIMIT);
        check(top >= pour_height, F::Ceiling)?;
        let cells = GridDims::new(&world, 1.0, grid_height)?;
        let reach = 1.0 + self.measure.contact_tolerance;
        let measure_grid = GridDims::new(&world, reach, grid_height)?;
        let bound = hard_sphere_bound(&cells);
        let cell_capacity = match self.cell_capacity {
            0 => bound,
            k => k as usize,
        };
        check(
            cell_capacity >= bound && cell_capacity <= 4096,
            F::CellCapacity,
        )?;
        // Everything must be indexable by u32 and sized without overflow.
        let slots = cells.cells().checked_mul(cell_capacity);
        check(slots.is_some_and(|s| s < (1 << 31)), F::GridHeight)?;
        check(measure_grid.cells() < (1 << 31), F::GridHeight)?;
        let (cx, cz) = measure::columns(&world);

        Ok(Derived {
            world,
            cells,
            cell_capacity,
            measure_grid,
            columns: cx * cz,
            adapt_every: self.scaled(self.adapt_interval),
            sample_every: self.scaled(self.sample_interval),
            pour_height,
            top,
            grid_height,
        })
    }

    /// An interval in trials for this N: scaled by `N / reference_particles` unless switched off.
    fn scaled(&self, interval: u64) -> u64 {
        if !self.scale_intervals {
            return interval;
        }
        let (n, r) = (
            u128::from(self.particles),
            u128::from(self.reference_particles),
        );
        let scaled = (u128::from(interval) * n + r / 2) / r;
        scaled.clamp(1, u128::from(u64::MAX)) as u64
    }
}

/// The most hard spheres of diameter 1 whose centers fit in one cell: split the cell into
/// sub-boxes of diagonal ≤ d, each of which holds at most one center.
fn hard_sphere_bound(cells: &GridDims) -> usize {
    let k = |side: f64| libm::ceil(side * libm::sqrt(3.0)) as usize;
    k(cells.sx) * k(cells.sy) * k(cells.sz)
}

impl Derived {
    /// Storage layout, in the order [`super::Mc::new`] carves it.
    pub(crate) fn storage(&self, n: usize) -> StorageSize {
        let slots = self.cells.cells() * self.cell_capacity;
        StorageSize {
            // positions, slot positions, column scratch, neighbour-list references and lengths
            floats: 3 * n + 3 * slots + self.columns + super::verlet::VerletLists::floats(n),
            // cell and slot of each particle, cell counts, slot ids, measure grid, shuffle order,
            // neighbour lists
            words: n
                + n
                + self.cells.cells()
                + slots
                + NeighbourGrid::words(&self.measure_grid, n)
                + n
                + super::verlet::VerletLists::words(n),
        }
    }
}
