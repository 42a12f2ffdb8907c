//! Soft-sphere dissipative molecular dynamics (docs/model.md §2): inelastic, frictional spheres with
//! Walton–Braun normal springs and Walton's Mindlin-like tangential spring, a floor that moves as a
//! plane of infinite mass, a laterally periodic box, and velocity-Verlet integration.
//!
//! Units are SI (m, kg, s); the world's lengths are in metres and `diameter` = d. Protocols are
//! state machines advanced by a budget of time steps: a pour ([`Dmd::begin_pour`]), the paper's
//! half-sine tap ([`Dmd::begin_tap`]), a host-given floor path ([`Dmd::begin_path`] with
//! [`Dmd::advance_path`]) and a free run with the floor at rest ([`Dmd::begin_run`]). Every event
//! falls on a fixed step count and the floor is evaluated at step times, so slicing a run into
//! any budgets gives the same bits.
//!
//! Contact history lives in the host-lent storage: each pair once, with its lower index (partner,
//! α_max, T, T*, N_old, slip sign; packed in particle order, at most
//! [`DmdConfig::contact_capacity`] per particle), and one floor contact
//! per particle. A step that would need more slots than [`DmdConfig::contact_capacity`] is refused
//! with [`Error::Capacity`] and leaves the simulation exactly as before it.

mod config;
pub mod contact;
mod integrate;
mod pair;
mod protocol;
mod replay;
mod simd;
pub mod tasks;

pub use config::{collision_time, DmdConfig, HalfSine, STANDARD_GRAVITY};
pub use integrate::Floor;
pub use protocol::{FloorDrive, FloorTable};
pub use tasks::{Executor, Part, Serial, PARTS};

use crate::grid::NeighbourGrid;
use crate::measure::{self, Bed};
use crate::rng::Rng;
use crate::storage::Carver;
use crate::world::HEIGHT_LIMIT;
use crate::{Error, Storage, StorageSize, World};
use config::Derived;
use contact::History;
use integrate::{separation, Bodies, Contacts, Inertia, Law, Neighbours};

/// Which operation is running, or ran last.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Operation {
    /// No operation has run yet.
    None,
    /// A pour: random placement, then fall and settle.
    Pour,
    /// A half-sine tap (lift, then rest).
    Tap,
    /// A host-given floor path.
    Path,
    /// A free run with the floor at rest.
    Run,
}

/// How an operation is doing, or how it ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Still running.
    Running,
    /// A pour whose kinetic energy per particle fell below the threshold.
    Settled,
    /// A pour that reached its step cap first, or an operation cancelled.
    Capped,
    /// A tap, path or run that completed its steps.
    Done,
}

/// Where the floor is in its motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FloorPhase {
    /// At rest (outside a tap, or in a tap's rest).
    Rest,
    /// In the half sine of a tap.
    Lift,
    /// Following a host-given path.
    Host,
}

/// Progress of the current (or just finished) operation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Steps this call ran.
    pub used: u64,
    /// The operation.
    pub operation: Operation,
    /// Steps of the operation so far.
    pub steps: u64,
    /// Time into the operation, in s (`steps · Δt`).
    pub time: f64,
    /// Kinetic energy per particle (translational + rotational) at the last check of a pour or at
    /// the end of a tap, path or run, in m g d (in J when g = 0); 0 before any.
    pub kinetic: f64,
    /// `Running` until the operation ends.
    pub outcome: Outcome,
}

impl Progress {
    /// Whether the operation has ended.
    pub fn done(&self) -> bool {
        self.outcome != Outcome::Running
    }
}

/// Measures of the bed plus the engine's own figures. Energies in J, lengths in m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measures {
    /// The shared bed measures (heights in m; ⟨Nc⟩ counts |r_i − r_j| ≤ d (1 + ε), ε = 0 by
    /// default, i.e. geometric contacts; the floor is taken at y = 0).
    pub bed: Bed,
    /// Translational kinetic energy ½ m Σ v², in J.
    pub kinetic_translational: f64,
    /// Rotational kinetic energy ½ I Σ ω², in J.
    pub kinetic_rotational: f64,
    /// Kinetic energy per particle, in m g d (in J when g = 0).
    pub kinetic_per_particle: f64,
    /// Elastic energy stored in the contacts, in J: normal `½ K2 (α − α0)²` (recoverable part)
    /// plus tangential `|T|²/(2 K_T0)`.
    pub elastic: f64,
    /// Potential energy m g Σ y, in J.
    pub potential: f64,
    /// Sphere–sphere contacts with α > 0.
    pub pair_contacts: u32,
    /// Sphere–sphere contacts carrying a normal force (F_n > 0).
    pub force_bearing: u32,
    /// Geometric contacts per particle, 2 · pair_contacts / N.
    pub contacts_per_particle: f64,
    /// Force-bearing contacts per particle, 2 · force_bearing / N.
    pub force_bearing_per_particle: f64,
    /// Spheres overlapping the floor (α > 0).
    pub floor_contacts: u32,
    /// Spheres pressed on the floor (F_n > 0).
    pub floor_force_bearing: u32,
    /// Largest overlap of any contact (pairs and floor), in m.
    pub max_overlap: f64,
    /// Time since creation, in s (steps · Δt).
    pub time: f64,
    /// Steps since creation.
    pub steps: u64,
    /// The floor now.
    pub floor: Floor,
    /// What the floor is doing.
    pub floor_phase: FloorPhase,
    /// Time into the current or last operation (the tap phase time during a tap), in s.
    pub phase_time: f64,
    /// Taps begun since the last pour.
    pub taps: u64,
    /// The current or last operation.
    pub operation: Operation,
    /// Its outcome.
    pub outcome: Outcome,
}

/// The range of every DMD state value (docs/model.md §2), fixed by the configuration: what
/// [`Dmd::set_state`], [`Dmd::set_velocities`], a host floor path and [`Dmd::read_snapshot`]
/// accept, each refusing a value outside it with [`Error::OutOfRange`]. Every state inside it can
/// be stepped without overflow, measured, saved and restored: [`Dmd::write_snapshot`] and the
/// step refuse a state outside it (which only the dynamics themselves could reach, e.g. a floor
/// path pumping energy into the bed), so a snapshot the simulation writes is always one it reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Largest speed |v| of a sphere, and |ẏ_f| of the floor, in m/s: `R/Δt`, a sphere moves at
    /// most its radius per step. Faster, the contact law (which sees overlaps only at step times)
    /// no longer resolves an impact at all (with the default Δt = t_c/50 an impact at this speed
    /// would overlap ≈ 12 d); the paper's taps move at ≈ 1 m/s, 10⁻³ of it.
    pub speed: f64,
    /// Largest angular speed |ω|, in rad/s: `1/Δt`, at most one radian per step (a surface speed
    /// R|ω| up to [`Limits::speed`]).
    pub spin: f64,
    /// Largest |y| of a center and of the floor, in m: [`crate::world::HEIGHT_LIMIT`] d (2²⁰ d).
    pub height: f64,
    /// Largest contact force |F| on a sphere and largest force of a contact's history (|T|, |T*|,
    /// N_old), in N: 2²⁰ m (R/Δt)/Δt, a force that would change a sphere's speed by 2²⁰ times
    /// [`Limits::speed`] in one step. Contacts of spheres inside the other limits stay far below
    /// it (a full-diameter overlap pushes with K1 d, below 10⁻⁵ of it at any allowed Δt); it only
    /// keeps a crafted snapshot from feeding an overflowing force into the next step.
    pub force: f64,
    /// Largest contact torque |τ| on a sphere, in N m: 2²⁰ I (1/Δt)/Δt, likewise.
    pub torque: f64,
}

impl Limits {
    fn vector(limit: f64, v: &[f64; 3]) -> bool {
        v[0] * v[0] + v[1] * v[1] + v[2] * v[2] <= limit * limit
    }

    /// Whether a velocity (m/s) is inside the range.
    pub fn velocity(&self, v: &[f64; 3]) -> bool {
        Self::vector(self.speed, v)
    }

    /// Whether an angular velocity (rad/s) is inside the range.
    pub fn angular(&self, w: &[f64; 3]) -> bool {
        Self::vector(self.spin, w)
    }

    /// Whether a center or floor height (m) is inside the range.
    pub fn height(&self, y: f64) -> bool {
        y.abs() <= self.height
    }

    /// Whether a floor state (m, m/s) is inside the range.
    pub fn floor(&self, y: f64, v: f64) -> bool {
        self.height(y) && v.abs() <= self.speed
    }

    /// Whether a sphere's contact force (N) and torque (N m) are inside the range.
    pub fn load(&self, force: &[f64; 3], torque: &[f64; 3]) -> bool {
        Self::vector(self.force, force) && Self::vector(self.torque, torque)
    }

    /// Whether a contact history is inside the range: its forces (|T|, |T*|, N_old) up to
    /// [`Limits::force`], α_max up to the largest overlap the heights allow (d + 2 height).
    pub fn history(&self, h: &History, diameter: f64) -> bool {
        Self::vector(self.force, &h.force)
            && h.turning.abs() <= self.force
            && h.normal_old <= self.force
            && h.alpha_max <= diameter + 2.0 * self.height
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Idle,
    Pour,
    Tap(HalfSine),
    Path(u64),
    Run(u64),
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct OpState {
    operation: Operation,
    outcome: Outcome,
    steps: u64,
    kinetic: f64,
    /// A pour counts as settled only after its kinetic energy has been above the threshold once.
    armed: bool,
}

/// A soft-sphere DMD simulation over host-lent storage (docs/model.md §2), in SI units.
///
/// ```
/// use tapsim_kernel::dmd::{Dmd, DmdConfig, Outcome};
/// use tapsim_kernel::Storage;
///
/// # fn main() -> Result<(), tapsim_kernel::Error> {
/// // The paper's spheres, contact law and tap (DmdConfig::default()), on a tiny bed.
/// let config = DmdConfig { particles: 20, box_x: 3.5, box_z: 3.5, ..DmdConfig::default() };
/// let size = Dmd::storage_size(&config)?;
/// let (mut floats, mut words) = (vec![0.0; size.floats], vec![0; size.words]);
/// let mut dmd = Dmd::new(&config, Storage { floats: &mut floats, words: &mut words })?;
///
/// assert_eq!(dmd.pour()?.outcome, Outcome::Settled);
/// let tap = dmd.tap()?; // a = 8.97 mm, τ = 1/15 s, then a rest of 0.3 s
/// assert_eq!(tap.steps, dmd.tap_steps(&config.tap));
/// let m = dmd.measure()?;
/// println!("kinetic energy at the end of the rest: {:.1e} m g d", m.kinetic_per_particle);
/// # Ok(())
/// # }
/// ```
#[derive(Debug)]
pub struct Dmd<'a> {
    config: DmdConfig,
    derived: Derived,
    bodies: Bodies<'a>,
    contacts: Contacts<'a>,
    neighbours: Neighbours<'a>,
    grid: NeighbourGrid<'a>,
    measure_grid: NeighbourGrid<'a>,
    columns: &'a mut [f64],
    place_head: &'a mut [u32],
    place_link: &'a mut [u32],
    rng: Rng,
    placed: bool,
    floor: Floor,
    steps: u64,
    taps: u64,
    phase: Phase,
    op: OpState,
}

impl<'a> Dmd<'a> {
    /// Storage a simulation of `config` needs.
    ///
    /// # Errors
    /// The configuration's validation errors ([`Error::InvalidConfig`], [`Error::BoxTooSmall`]).
    pub fn storage_size(config: &DmdConfig) -> Result<StorageSize, Error> {
        Ok(config.derive()?.storage(config.particles as usize))
    }

    /// A simulation of `config` over `storage`, with no particles placed yet: pour or import a
    /// state next. The floor is at rest at y = 0.
    ///
    /// # Errors
    /// The configuration's validation errors, or [`Error::StorageTooSmall`].
    pub fn new(config: &DmdConfig, storage: Storage<'a>) -> Result<Self, Error> {
        let derived = config.derive()?;
        let n = config.particles as usize;
        let cap = derived.capacity;
        let mut carve = Carver::new(storage, derived.storage(n))?;
        let mut vector = || {
            let v = carve.vectors(n);
            v.fill([0.0; 3]);
            v
        };
        let bodies = Bodies {
            pos: vector(),
            vel: vector(),
            omega: vector(),
            force: vector(),
            torque: vector(),
            next: vector(),
            half: {
                let v = carve.floats(6 * n).as_chunks_mut::<6>().0;
                v.fill([0.0; 6]);
                v
            },
            sums: {
                let v = carve.floats(6 * n).as_chunks_mut::<6>().0;
                v.fill([0.0; 6]);
                v
            },
            next_vel: carve.vectors(n),
            next_omega: carve.vectors(n),
            next_force: carve.vectors(n),
            next_torque: carve.vectors(n),
        };
        let history = carve
            .floats(History::FLOATS * n * cap)
            .as_chunks_mut::<7>()
            .0;
        let floor = carve.floats(History::FLOATS * n).as_chunks_mut::<7>().0;
        let next_history = carve
            .floats(History::FLOATS * n * cap)
            .as_chunks_mut::<7>()
            .0;
        let columns = carve.floats(derived.columns);
        let count = carve.words(n);
        count.fill(0);
        let contacts = Contacts {
            capacity: cap,
            count,
            start: {
                let s = carve.words(n);
                s.fill(0);
                s
            },
            partner: carve.words(n * cap),
            history,
            floor_on: {
                let f = carve.words(n);
                f.fill(0);
                f
            },
            floor,
            next_count: carve.words(n),
            next_start: carve.words(n),
            next_partner: carve.words(n * cap),
            next_history,
            next_floor_on: carve.words(n),
            next_floor: carve.floats(History::FLOATS * n).as_chunks_mut::<7>().0,
            load: carve.floats(6 * n * cap).as_chunks_mut::<6>().0,
            slot_of: carve.words(n * derived.neighbour_capacity),
        };
        let grid = NeighbourGrid::new(
            derived.cells,
            carve.words(NeighbourGrid::words(&derived.cells, n)),
        );
        let measure_grid = NeighbourGrid::new(
            derived.measure_grid,
            carve.words(NeighbourGrid::words(&derived.measure_grid, n)),
        );
        let place_head = carve.words(derived.cells.cells());
        let place_link = carve.words(n);
        let neighbours = Neighbours {
            skin: derived.skin,
            capacity: derived.neighbour_capacity,
            count: carve.words(n),
            list: carve.words(n * derived.neighbour_capacity),
            first: carve.words(n + 1),
            rev_start: carve.words(n + 1),
            rev: carve.words(n * derived.neighbour_capacity),
            reference: carve.vectors(n),
            longest: 0,
            valid: false,
        };
        Ok(Dmd {
            config: *config,
            derived,
            bodies,
            contacts,
            neighbours,
            grid,
            measure_grid,
            columns,
            place_head,
            place_link,
            rng: Rng::new(config.seed, config.stream),
            placed: false,
            floor: Floor {
                height: 0.0,
                velocity: 0.0,
            },
            steps: 0,
            taps: 0,
            phase: Phase::Idle,
            op: OpState {
                operation: Operation::None,
                outcome: Outcome::Running,
                steps: 0,
                kinetic: 0.0,
                armed: false,
            },
        })
    }

    // ---- introspection --------------------------------------------------------------------

    /// The configuration.
    pub fn config(&self) -> &DmdConfig {
        &self.config
    }

    /// The box, in m.
    pub fn world(&self) -> &World {
        &self.derived.world
    }

    /// Time step Δt, in s.
    pub fn time_step(&self) -> f64 {
        self.derived.dt
    }

    /// The range of every state value ([`Limits`]).
    pub fn limits(&self) -> Limits {
        let d = &self.derived;
        let (speed, spin) = (d.world.radius() / d.dt, 1.0 / d.dt);
        const MARGIN: f64 = 1_048_576.0;
        Limits {
            speed,
            spin,
            height: HEIGHT_LIMIT * d.world.diameter,
            force: MARGIN * d.mass * speed / d.dt,
            torque: MARGIN * d.inertia * spin / d.dt,
        }
    }

    /// Whether every state value is inside [`Dmd::limits`]: the floor, each sphere's height,
    /// velocity, angular velocity, force and torque, and every contact history (O(N)). The same
    /// test [`Dmd::read_snapshot`] makes of a snapshot's values.
    pub fn in_range(&self) -> bool {
        let l = self.limits();
        let b = &self.bodies;
        let c = &self.contacts;
        let d = self.derived.world.diameter;
        let n = b.pos.len();
        l.floor(self.floor.height, self.floor.velocity)
            && b.pos.iter().all(|p| l.height(p[1]))
            && b.vel.iter().all(|v| l.velocity(v))
            && b.omega.iter().all(|w| l.angular(w))
            && b.force
                .iter()
                .zip(b.torque.iter())
                .all(|(f, t)| l.load(f, t))
            && (0..n).all(|i| {
                c.slots(i)
                    .all(|k| l.history(&History::load(&c.history[k]), d))
                    && (c.floor_on[i] == 0 || l.history(&History::load(&c.floor[i]), d))
            })
    }

    /// Collision time of a pair, `t_c = (π/2) sqrt(m/(2 K1)) (1 + e)`, in s.
    pub fn collision_time(&self) -> f64 {
        self.derived.collision_time
    }

    /// Mass m of a sphere, in kg.
    pub fn mass(&self) -> f64 {
        self.derived.mass
    }

    /// Moment of inertia I = m d²/10 of a sphere, in kg m².
    pub fn inertia(&self) -> f64 {
        self.derived.inertia
    }

    /// Unloading stiffness K2 = K1/e², in N/m.
    pub fn unloading_stiffness(&self) -> f64 {
        self.derived.k2
    }

    /// Energy unit m g d of the settle threshold, in J.
    pub fn energy_unit(&self) -> f64 {
        self.derived.energy_unit
    }

    /// Steps in one tap of `tap`, `round((τ + t_r)/Δt)`.
    pub fn tap_steps(&self, tap: &HalfSine) -> u64 {
        tap.steps(self.derived.dt)
    }

    /// Steps since creation.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Time since creation, `steps · Δt`, in s.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.derived.dt
    }

    /// The floor now.
    pub fn floor(&self) -> Floor {
        self.floor
    }

    /// Taps begun since the last pour.
    pub fn taps(&self) -> u64 {
        self.taps
    }

    /// Whether an operation is in progress.
    pub fn busy(&self) -> bool {
        self.phase != Phase::Idle
    }

    /// Centers, in m (meaningful once poured or imported).
    pub fn positions(&self) -> &[[f64; 3]] {
        self.bodies.pos
    }

    /// Velocities, in m/s.
    pub fn velocities(&self) -> &[[f64; 3]] {
        self.bodies.vel
    }

    /// Angular velocities, in rad/s.
    pub fn angular_velocities(&self) -> &[[f64; 3]] {
        self.bodies.omega
    }

    /// Contact forces on each sphere at the current positions (gravity excluded), in N.
    pub fn forces(&self) -> &[[f64; 3]] {
        self.bodies.force
    }

    /// History of the contact of `i` with a higher-indexed partner `j`, if they touch.
    pub fn pair_history(&self, i: usize, j: usize) -> Option<History> {
        let (i, j) = if i < j { (i, j) } else { (j, i) };
        let c = &self.contacts;
        if i >= c.count.len() {
            return None;
        }
        c.slots(i)
            .find(|&k| c.partner[k] as usize == j)
            .map(|k| History::load(&c.history[k]))
    }

    /// History of the floor contact of `i`, if it touches the floor.
    pub fn floor_history(&self, i: usize) -> Option<History> {
        let c = &self.contacts;
        (*c.floor_on.get(i)? == 1).then(|| History::load(&c.floor[i]))
    }

    // ---- protocols ------------------------------------------------------------------------

    /// Starts a pour: N centers placed uniformly at random without overlap in
    /// `[0, Lx) × [R, H0] × [0, Lz)` (H0 gives the configured packing fraction), at rest, the
    /// floor at rest at 0, all history cleared; then the bed falls and settles with friction
    /// `pour_friction` until the kinetic energy per particle, checked every `settle_interval`
    /// steps, is below `settle_energy` (after having been above it once), or `max_pour_steps`.
    /// The tap count is reset.
    ///
    /// # Errors
    /// [`Error::Busy`] while another operation runs; [`Error::Capacity`] if the spheres cannot be
    /// placed within `pour_attempts` tries each; [`Error::OutOfRange`] if the placement height
    /// is above [`Limits::height`]. Nothing changes on error.
    pub fn begin_pour(&mut self) -> Result<Progress, Error> {
        self.ensure_idle()?;
        if !self.limits().height(self.derived.pour_height) {
            return Err(Error::OutOfRange);
        }
        let saved = self.rng.clone();
        let n = self.bodies.pos.len() as u64;
        let placed = protocol::place(
            &self.derived.world,
            &self.derived.cells,
            self.derived.pour_height,
            &mut self.rng,
            u64::from(self.config.pour_attempts).saturating_mul(n),
            self.bodies.next,
            self.place_head,
            self.place_link,
        );
        if let Err(e) = placed {
            self.rng = saved;
            return Err(e);
        }
        let rest = Floor {
            height: 0.0,
            velocity: 0.0,
        };
        let law = self.law(true);
        let imported = integrate::import(
            &mut self.bodies,
            &mut self.contacts,
            &mut self.neighbours,
            &mut self.grid,
            &law,
            rest,
            None,
        );
        if let Err(e) = imported {
            self.rng = saved;
            return Err(e);
        }
        self.placed = true;
        self.floor = rest;
        self.taps = 0;
        self.start(Phase::Pour, Operation::Pour);
        Ok(self.progress(0))
    }

    /// Starts the configured tap ([`DmdConfig::tap`]).
    ///
    /// # Errors
    /// As [`Dmd::begin_tap_with`].
    pub fn begin_tap(&mut self) -> Result<Progress, Error> {
        self.begin_tap_with(self.config.tap)
    }

    /// Starts a half-sine tap: for steps k = 1 ..= `round((τ + t_r)/Δt)` the floor is set to
    /// `a sin(π kΔt/τ)` for kΔt ≤ τ and to 0 after (the last step leaves it at rest at 0).
    ///
    /// # Errors
    /// [`Error::Busy`], [`Error::Empty`] before a pour or import, [`Error::InvalidArgument`] for a
    /// bad tap (non-finite, negative, τ ≤ 0, fewer than 1 step) or if the floor is not at rest at 0,
    /// [`Error::OutOfRange`] if the floor would move faster than [`Limits::speed`] (a π/τ) or
    /// higher than [`Limits::height`], or the state is outside [`Dmd::limits`] (it could not be
    /// advanced).
    pub fn begin_tap_with(&mut self, tap: HalfSine) -> Result<Progress, Error> {
        self.ensure_idle()?;
        self.ensure_placed()?;
        self.ensure_in_range()?;
        let steps = tap.steps(self.derived.dt);
        let ok = tap.valid().is_ok() && (1..1 << 53).contains(&steps);
        let at_rest = self.floor.height == 0.0 && self.floor.velocity == 0.0;
        if !ok || !at_rest {
            return Err(Error::InvalidArgument);
        }
        // The floor's peak speed a π/τ (its velocity a (π/τ) cos(π t/τ) never rounds above it)
        // and height a must be in range.
        let peak = tap.amplitude * (core::f64::consts::PI / tap.duration);
        if !self.limits().floor(tap.amplitude, peak) {
            return Err(Error::OutOfRange);
        }
        self.taps += 1;
        self.start(Phase::Tap(tap), Operation::Tap);
        Ok(self.progress(0))
    }

    /// Starts a host-given floor path of `steps` steps, advanced with [`Dmd::advance_path`].
    ///
    /// # Errors
    /// [`Error::Busy`], [`Error::Empty`], [`Error::InvalidArgument`] for 0 steps,
    /// [`Error::OutOfRange`] for a state outside [`Dmd::limits`] (it could not be advanced).
    pub fn begin_path(&mut self, steps: u64) -> Result<Progress, Error> {
        self.ensure_idle()?;
        self.ensure_placed()?;
        self.ensure_in_range()?;
        if steps == 0 {
            return Err(Error::InvalidArgument);
        }
        self.start(Phase::Path(steps), Operation::Path);
        Ok(self.progress(0))
    }

    /// `(steps done, steps in all)` of the host path in progress, or `None` if no path is.
    pub fn path_steps(&self) -> Option<(u64, u64)> {
        match self.phase {
            Phase::Path(steps) => Some((self.op.steps, steps)),
            _ => None,
        }
    }

    /// Starts a free run of `steps` steps with the floor held where it is, at rest.
    ///
    /// # Errors
    /// [`Error::Busy`], [`Error::Empty`], [`Error::InvalidArgument`] for 0 steps,
    /// [`Error::OutOfRange`] for a state outside [`Dmd::limits`] (it could not be advanced).
    pub fn begin_run(&mut self, steps: u64) -> Result<Progress, Error> {
        self.ensure_idle()?;
        self.ensure_placed()?;
        self.ensure_in_range()?;
        if steps == 0 {
            return Err(Error::InvalidArgument);
        }
        self.floor.velocity = 0.0;
        self.start(Phase::Run(steps), Operation::Run);
        Ok(self.progress(0))
    }

    /// Stops the operation in progress (outcome `Capped`); the bed stays as it is, the floor where
    /// it is (at rest). Does nothing when idle.
    pub fn cancel(&mut self) {
        if self.phase != Phase::Idle {
            self.phase = Phase::Idle;
            self.op.outcome = Outcome::Capped;
            self.floor.velocity = 0.0;
        }
    }

    /// Runs a pour, tap or run for at most `budget` steps.
    ///
    /// # Errors
    /// [`Error::Idle`] with no operation, [`Error::InvalidArgument`] for a host path (use
    /// [`Dmd::advance_path`]), [`Error::Capacity`] if a step would overflow the contact slots: the
    /// simulation is then left just before that step, the operation still open;
    /// [`Error::OutOfRange`] if the state is outside [`Dmd::limits`] (only the dynamics can have
    /// put it there): nothing changes then.
    pub fn advance(&mut self, budget: u64) -> Result<Progress, Error> {
        self.advance_on(budget, &mut Serial)
    }

    /// [`Dmd::advance`] with each step's parts run by `exec` (the host's task system, see
    /// [`tasks`]): the same bits as [`Serial`], for any executor and number of workers.
    ///
    /// # Errors
    /// As [`Dmd::advance`], and [`Error::InvalidArgument`] if `exec` returned with a part of a
    /// step unrun: the simulation is then left just before that step.
    pub fn advance_on(&mut self, budget: u64, exec: &mut dyn Executor) -> Result<Progress, Error> {
        if self.phase != Phase::Idle && !matches!(self.phase, Phase::Path(_)) {
            self.ensure_in_range()?;
        }
        let mut used = 0;
        loop {
            let floor = match self.phase {
                Phase::Idle if used == 0 => return Err(Error::Idle),
                Phase::Path(_) => return Err(Error::InvalidArgument),
                _ if used >= budget || self.phase == Phase::Idle => return Ok(self.progress(used)),
                Phase::Tap(tap) => tap.floor_at_step(self.op.steps + 1, self.derived.dt),
                _ => (self.floor.height, 0.0),
            };
            self.step_to(floor.0, floor.1, exec)?;
            used += 1;
        }
    }

    /// Runs a host-given floor path for at most `budget` steps, asking `drive` for the floor at the
    /// end of each step (step numbers 1 ..= the path's steps).
    ///
    /// # Errors
    /// [`Error::Idle`], [`Error::InvalidArgument`] if the operation is not a path, the drive's
    /// error, [`Error::NotFinite`] for a non-finite floor, [`Error::OutOfRange`] for a floor
    /// outside [`Limits::floor`] (or a state outside [`Dmd::limits`] before the first step),
    /// [`Error::Capacity`]; on any error the simulation is left just before the refused step.
    pub fn advance_path(
        &mut self,
        budget: u64,
        drive: &mut impl FloorDrive,
    ) -> Result<Progress, Error> {
        self.advance_path_on(budget, drive, &mut Serial)
    }

    /// [`Dmd::advance_path`] with each step's parts run by `exec`, as [`Dmd::advance_on`].
    ///
    /// # Errors
    /// As [`Dmd::advance_path`], and [`Error::InvalidArgument`] as [`Dmd::advance_on`].
    pub fn advance_path_on(
        &mut self,
        budget: u64,
        drive: &mut impl FloorDrive,
        exec: &mut dyn Executor,
    ) -> Result<Progress, Error> {
        match self.phase {
            Phase::Idle => return Err(Error::Idle),
            Phase::Path(_) => {}
            _ => return Err(Error::InvalidArgument),
        }
        self.ensure_in_range()?;
        let limits = self.limits();
        let mut used = 0;
        while used < budget && self.phase != Phase::Idle {
            let (y, v) = drive.floor(self.op.steps + 1)?;
            if !(y.is_finite() && v.is_finite()) {
                return Err(Error::NotFinite);
            }
            if !limits.floor(y, v) {
                return Err(Error::OutOfRange);
            }
            self.step_to(y, v, exec)?;
            used += 1;
        }
        Ok(self.progress(used))
    }

    /// Pours and settles, blocking until done.
    ///
    /// # Errors
    /// As [`Dmd::begin_pour`] and [`Dmd::advance`].
    pub fn pour(&mut self) -> Result<Progress, Error> {
        self.begin_pour()?;
        self.finish()
    }

    /// Runs one configured tap, blocking until done.
    ///
    /// # Errors
    /// As [`Dmd::begin_tap`] and [`Dmd::advance`].
    pub fn tap(&mut self) -> Result<Progress, Error> {
        self.begin_tap()?;
        self.finish()
    }

    /// Runs `steps` free steps, blocking.
    ///
    /// # Errors
    /// As [`Dmd::begin_run`] and [`Dmd::advance`].
    pub fn run(&mut self, steps: u64) -> Result<Progress, Error> {
        self.begin_run(steps)?;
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

    // ---- state in and out -----------------------------------------------------------------

    /// Replaces the bed: N centers (m), velocities (m/s) and angular velocities (rad/s). All
    /// contact history is dropped; touching spheres start fresh contacts at their current overlap
    /// (α_max = α, T = 0). Overlaps are allowed (soft spheres). The floor stays where it is.
    ///
    /// # Errors
    /// [`Error::Busy`], [`Error::WrongLength`] unless N of each, [`Error::NotFinite`],
    /// [`Error::OutsideBox`] (x or z outside [0, L) or a center below the floor plane),
    /// [`Error::OutOfRange`] (a center above [`Limits::height`], a speed above [`Limits::speed`]
    /// or a spin above [`Limits::spin`]), [`Error::Capacity`] if a sphere would need more contact
    /// slots. Nothing changes on error.
    pub fn set_state(
        &mut self,
        positions: &[[f64; 3]],
        velocities: &[[f64; 3]],
        angular: &[[f64; 3]],
    ) -> Result<(), Error> {
        self.ensure_idle()?;
        let n = self.bodies.pos.len();
        if positions.len() != n || velocities.len() != n || angular.len() != n {
            return Err(Error::WrongLength);
        }
        let all = positions.iter().chain(velocities).chain(angular);
        if all.flatten().any(|c| !c.is_finite()) {
            return Err(Error::NotFinite);
        }
        let w = &self.derived.world;
        let inside = |p: &[f64; 3]| {
            (0.0..w.lx).contains(&p[0]) && (0.0..w.lz).contains(&p[2]) && p[1] >= self.floor.height
        };
        if !positions.iter().all(inside) {
            return Err(Error::OutsideBox);
        }
        let l = self.limits();
        if !(positions.iter().all(|p| l.height(p[1]))
            && velocities.iter().all(|v| l.velocity(v))
            && angular.iter().all(|w| l.angular(w)))
        {
            return Err(Error::OutOfRange);
        }
        self.bodies.next.copy_from_slice(positions);
        let law = self.law(false);
        let floor = self.floor;
        integrate::import(
            &mut self.bodies,
            &mut self.contacts,
            &mut self.neighbours,
            &mut self.grid,
            &law,
            floor,
            Some((velocities, angular)),
        )?;
        self.placed = true;
        Ok(())
    }

    /// Replaces velocities (m/s) and angular velocities (rad/s), keeping positions, contact history
    /// and the forces already evaluated (with a dashpot these used the old velocities).
    ///
    /// # Errors
    /// [`Error::Busy`], [`Error::Empty`], [`Error::WrongLength`], [`Error::NotFinite`],
    /// [`Error::OutOfRange`] (as [`Dmd::set_state`]); nothing changes on error.
    pub fn set_velocities(
        &mut self,
        velocities: &[[f64; 3]],
        angular: &[[f64; 3]],
    ) -> Result<(), Error> {
        self.ensure_idle()?;
        self.ensure_placed()?;
        let n = self.bodies.pos.len();
        if velocities.len() != n || angular.len() != n {
            return Err(Error::WrongLength);
        }
        if velocities
            .iter()
            .chain(angular)
            .flatten()
            .any(|c| !c.is_finite())
        {
            return Err(Error::NotFinite);
        }
        let l = self.limits();
        if !(velocities.iter().all(|v| l.velocity(v)) && angular.iter().all(|w| l.angular(w))) {
            return Err(Error::OutOfRange);
        }
        self.bodies.vel.copy_from_slice(velocities);
        self.bodies.omega.copy_from_slice(angular);
        Ok(())
    }

    // ---- measures -------------------------------------------------------------------------

    /// Measures the bed.
    ///
    /// # Errors
    /// [`Error::Empty`] before a pour or import.
    pub fn measure(&mut self) -> Result<Measures, Error> {
        self.ensure_placed()?;
        let d = &self.derived;
        let bed = measure::bed(
            &d.world,
            &self.config.measure,
            self.bodies.pos,
            &mut self.measure_grid,
            self.columns,
        )?;
        let (kt, kr) = self.kinetic();
        let n = self.bodies.pos.len();
        let potential =
            d.mass * self.config.gravity * self.bodies.pos.iter().map(|p| p[1]).sum::<f64>();
        let c = &self.contacts;
        let w = &d.world;
        let mut elastic = 0.0;
        let (mut pairs, mut bearing, mut max_overlap) = (0u32, 0u32, 0.0f64);
        for i in 0..n {
            for k in c.slots(i) {
                let j = c.partner[k] as usize;
                let h = History::load(&c.history[k]);
                let s = separation(w, &self.bodies.pos[i], &self.bodies.pos[j]);
                let alpha = w.diameter - libm::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
                elastic += contact::normal_energy(d.k2, d.plastic, alpha, h.alpha_max)
                    + contact::tangential_energy(&h, d.kt0);
                pairs += 1;
                bearing += u32::from(h.normal_old > 0.0);
                max_overlap = max_overlap.max(alpha);
            }
        }
        let (mut floor_contacts, mut floor_bearing) = (0u32, 0u32);
        for i in 0..n {
            if c.floor_on[i] == 1 {
                let h = History::load(&c.floor[i]);
                let alpha = w.radius() - (self.bodies.pos[i][1] - self.floor.height);
                elastic += contact::normal_energy(d.k2, d.plastic, alpha, h.alpha_max)
                    + contact::tangential_energy(&h, d.kt0);
                floor_contacts += 1;
                floor_bearing += u32::from(h.normal_old > 0.0);
                max_overlap = max_overlap.max(alpha);
            }
        }
        let phase_time = self.op.steps as f64 * d.dt;
        let floor_phase = match self.phase {
            Phase::Tap(tap) if phase_time < tap.duration => FloorPhase::Lift,
            Phase::Path(_) => FloorPhase::Host,
            _ => FloorPhase::Rest,
        };
        Ok(Measures {
            bed,
            kinetic_translational: kt,
            kinetic_rotational: kr,
            kinetic_per_particle: self.per_particle(kt + kr),
            elastic,
            potential,
            pair_contacts: pairs,
            force_bearing: bearing,
            contacts_per_particle: 2.0 * f64::from(pairs) / n as f64,
            force_bearing_per_particle: 2.0 * f64::from(bearing) / n as f64,
            floor_contacts,
            floor_force_bearing: floor_bearing,
            max_overlap,
            time: self.time(),
            steps: self.steps,
            floor: self.floor,
            floor_phase,
            phase_time,
            taps: self.taps,
            operation: self.op.operation,
            outcome: self.op.outcome,
        })
    }

    /// Density profile n̄(y/d) at bin width `bin` (in d) into `out`; returns the bins written.
    ///
    /// # Errors
    /// As [`measure::profile`], and [`Error::Empty`] before the bed is placed.
    pub fn profile(&self, bin: f64, out: &mut [f64]) -> Result<usize, Error> {
        self.ensure_placed()?;
        measure::profile(&self.derived.world, self.bodies.pos, bin, out)
    }

    /// Bins the profile at width `bin` needs.
    ///
    /// # Errors
    /// As [`measure::profile_len`], and [`Error::Empty`] before the bed is placed.
    pub fn profile_len(&self, bin: f64) -> Result<usize, Error> {
        self.ensure_placed()?;
        measure::profile_len(&self.derived.world, self.bodies.pos, bin)
    }

    // ---- helpers --------------------------------------------------------------------------

    fn ensure_idle(&self) -> Result<(), Error> {
        if self.phase == Phase::Idle {
            Ok(())
        } else {
            Err(Error::Busy)
        }
    }

    fn ensure_in_range(&self) -> Result<(), Error> {
        if self.in_range() {
            Ok(())
        } else {
            Err(Error::OutOfRange)
        }
    }

    fn ensure_placed(&self) -> Result<(), Error> {
        if self.placed {
            Ok(())
        } else {
            Err(Error::Empty)
        }
    }

    fn start(&mut self, phase: Phase, operation: Operation) {
        self.phase = phase;
        self.op = OpState {
            operation,
            outcome: Outcome::Running,
            steps: 0,
            kinetic: 0.0,
            armed: false,
        };
    }

    fn law(&self, pour: bool) -> Law {
        let d = &self.derived;
        let (mu, mu_floor) = if pour {
            (self.config.pour_friction, self.config.pour_friction)
        } else {
            (self.config.friction, self.config.floor_friction)
        };
        Law {
            world: d.world,
            k1: d.k1,
            k2: d.k2,
            plastic: d.plastic,
            kt0: d.kt0,
            mu,
            mu_floor,
            eta_pair: d.eta_pair,
            eta_floor: d.eta_floor,
        }
    }

    /// Translational and rotational kinetic energy, in J.
    fn kinetic(&self) -> (f64, f64) {
        let sq = |v: &[f64; 3]| v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        let t: f64 = self.bodies.vel.iter().map(sq).sum();
        let r: f64 = self.bodies.omega.iter().map(sq).sum();
        (0.5 * self.derived.mass * t, 0.5 * self.derived.inertia * r)
    }

    fn per_particle(&self, energy: f64) -> f64 {
        let unit = if self.derived.energy_unit > 0.0 {
            self.derived.energy_unit
        } else {
            1.0
        };
        energy / (self.bodies.pos.len() as f64 * unit)
    }

    /// One step of the current operation to the floor state `(y, v)`, then its events.
    fn step_to(&mut self, y: f64, v: f64, exec: &mut dyn Executor) -> Result<(), Error> {
        let law = self.law(self.phase == Phase::Pour);
        let floor = Floor {
            height: y,
            velocity: v,
        };
        let inertia = Inertia {
            mass: self.derived.mass,
            inertia: self.derived.inertia,
            gravity: self.config.gravity,
        };
        integrate::step(
            &mut self.bodies,
            &mut self.contacts,
            &mut self.neighbours,
            &mut self.grid,
            &law,
            &inertia,
            floor,
            self.derived.dt,
            exec,
        )?;
        self.floor = floor;
        self.steps += 1;
        self.op.steps += 1;
        let k = self.op.steps;
        match self.phase {
            Phase::Pour => {
                if k.is_multiple_of(u64::from(self.config.settle_interval)) {
                    let (kt, kr) = self.kinetic();
                    let e = self.per_particle(kt + kr);
                    self.op.kinetic = e;
                    if e >= self.config.settle_energy {
                        self.op.armed = true;
                    } else if self.op.armed {
                        self.end(Outcome::Settled, false);
                        return Ok(());
                    }
                }
                if k >= self.config.max_pour_steps {
                    self.end(Outcome::Capped, true);
                }
            }
            Phase::Tap(tap) => {
                if k >= tap.steps(self.derived.dt) {
                    self.end(Outcome::Done, true);
                }
            }
            Phase::Path(n) | Phase::Run(n) => {
                if k >= n {
                    self.end(Outcome::Done, true);
                }
            }
            Phase::Idle => {}
        }
        Ok(())
    }

    fn end(&mut self, outcome: Outcome, measure_kinetic: bool) {
        if measure_kinetic {
            let (kt, kr) = self.kinetic();
            self.op.kinetic = self.per_particle(kt + kr);
        }
        self.op.outcome = outcome;
        self.phase = Phase::Idle;
    }

    fn progress(&self, used: u64) -> Progress {
        Progress {
            used,
            operation: self.op.operation,
            steps: self.op.steps,
            time: self.op.steps as f64 * self.derived.dt,
            kinetic: self.op.kinetic,
            outcome: self.op.outcome,
        }
    }
}
