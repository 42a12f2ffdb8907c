//! DMD configuration: the paper preset of docs/model.md §2 (SI units), validation, derived values.

use crate::error::{check, positive};
use crate::grid::{GridDims, NeighbourGrid};
use crate::measure::{self, MeasureConfig};
use crate::{ConfigField, Error, StorageSize, World};

use super::contact::History;

/// Standard gravity, m/s².
pub const STANDARD_GRAVITY: f64 = 9.81;

/// A half-sine tap: the floor follows `y_f(t) = a sin(π t/τ)` for `0 ≤ t ≤ τ`, then rests at 0
/// for `t_r`. A tap lasts `round((τ + t_r)/Δt)` whole steps, the floor evaluated at step times.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfSine {
    /// Amplitude a, in m. Paper: 8.97 mm (a/d = 0.35, Γ = 2.03).
    pub amplitude: f64,
    /// Duration τ of the half sine, in s. Paper: 1/15 s.
    pub duration: f64,
    /// Rest t_r after it, in s. Paper: 0.3 s.
    pub rest: f64,
}

impl HalfSine {
    /// The paper's tap: a = 8.97 mm, τ = 1/15 s, t_r = 0.3 s.
    pub const PAPER: HalfSine = HalfSine {
        amplitude: 8.97e-3,
        duration: 1.0 / 15.0,
        rest: 0.3,
    };

    /// The tap of peak acceleration Γ g (Γ = a (π/τ)²/g) for duration τ and rest t_r, gravity g.
    pub fn from_gamma(gamma: f64, duration: f64, rest: f64, gravity: f64) -> HalfSine {
        let w = core::f64::consts::PI / duration;
        HalfSine {
            amplitude: gamma * gravity / (w * w),
            duration,
            rest,
        }
    }

    /// Γ = a (π/τ)²/g of this tap under gravity g (m/s²).
    pub fn gamma(&self, gravity: f64) -> f64 {
        let w = core::f64::consts::PI / self.duration;
        self.amplitude * w * w / gravity
    }

    /// Floor height (m) and velocity (m/s) at time `t` (s) after the tap began.
    pub fn floor(&self, t: f64) -> (f64, f64) {
        if (0.0..=self.duration).contains(&t) {
            let w = core::f64::consts::PI / self.duration;
            (
                self.amplitude * libm::sin(w * t),
                self.amplitude * w * libm::cos(w * t),
            )
        } else {
            (0.0, 0.0)
        }
    }

    /// The floor `(y_f, ẏ_f)` the tap sets at the end of its step `k` (1 ..= [`HalfSine::steps`])
    /// of `dt` (s): the half sine at t = k Δt, and at rest at 0 on the last step (so a tap always
    /// ends with the floor home, whatever the rounding of its length).
    pub fn floor_at_step(&self, k: u64, dt: f64) -> (f64, f64) {
        if k >= self.steps(dt) {
            (0.0, 0.0)
        } else {
            self.floor(k as f64 * dt)
        }
    }

    /// Whole steps of `dt` (s) in one tap, `round((τ + t_r)/Δt)`.
    pub fn steps(&self, dt: f64) -> u64 {
        libm::round((self.duration + self.rest) / dt) as u64
    }

    pub(crate) fn valid(&self) -> Result<(), ConfigField> {
        let ok = |x: f64| x.is_finite() && x >= 0.0;
        if !ok(self.amplitude) || self.amplitude > 1e3 {
            return Err(ConfigField::TapAmplitude);
        }
        if !(ok(self.duration) && self.duration > 0.0 && self.duration <= 1e6) {
            return Err(ConfigField::TapDuration);
        }
        if !(ok(self.rest) && self.rest <= 1e6) {
            return Err(ConfigField::TapRest);
        }
        Ok(())
    }
}

/// Configuration of a DMD simulation, in SI units (m, kg, s). [`DmdConfig::default`] is the
/// paper preset (docs/model.md §2); change what you need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DmdConfig {
    /// Number of spheres N. Default 3456. Range 1..=2²⁴.
    pub particles: u32,
    /// Periodic box side along x, in units of d. Default 12; at least 3 (1 + skin) (cell list).
    pub box_x: f64,
    /// Periodic box side along z, in units of d. Default 12.
    pub box_z: f64,
    /// Sphere diameter d, in m. Default 25.6 mm.
    pub diameter: f64,
    /// Material density ρ, in kg/m³. Default 1200 (acrylic).
    pub density: f64,
    /// Gravity g, in m/s² (finite, ≥ 0; 0 switches it off). Default 9.81.
    pub gravity: f64,
    /// Loading stiffness K1, in N/m. Default 2.8×10⁵ (overlaps under 1% of d at ~1 m/s).
    pub stiffness: f64,
    /// Restitution e = sqrt(K1/K2), in (0, 1]: the unloading stiffness is K2 = K1/e². Default 0.9.
    pub restitution: f64,
    /// Initial tangential stiffness over K1, K_T0/K1, ≥ 0. Default 0.8.
    pub tangential_ratio: f64,
    /// Sliding friction μ between spheres, ≥ 0. Default 0.1.
    pub friction: f64,
    /// Sliding friction μ between spheres and floor, ≥ 0. Default 0.1.
    pub floor_friction: f64,
    /// Friction used during a pour, for sphere pairs and the floor alike, ≥ 0. Default 0.1 (the
    /// default μ): a larger value gives looser poured beds (docs/model.md §2: μ = 0.1 pours to
    /// v ≈ 0.624, far denser than the paper's 0.568).
    pub pour_friction: f64,
    /// Normal dashpot ζ ≥ 0: `F_n ← max(0, F_el − η v_n)`, `η = ζ 2 sqrt(m_eff K1)`. Default 0
    /// (off, as in the paper); it lowers the restitution (ζ = 0.01 ⇒ e ≈ 0.874).
    pub damping: f64,
    /// Time step Δt, in s; 0 = automatic `t_c/50` (t_c of a pair collision; a fifth of the bound
    /// below where that is smaller). A Δt above [`DmdConfig::time_step_limit`] is refused: above
    /// `t_c/10`, or above 1/12 of the period of the stiffest contact mode (unloading on
    /// K2 = K1/e², or the tangential spring K_T0 with the rotation); at the paper preset t_c/10
    /// is the tighter.
    pub time_step: f64,
    /// The tap [`super::Dmd::begin_tap`] applies. Default [`HalfSine::PAPER`].
    pub tap: HalfSine,
    /// A pour has settled when the kinetic energy per particle is below this, in m g d. Default
    /// 10⁻⁵ (a settled bed rings at ≈ 2×10⁻⁶ without a dashpot, so keep it above that).
    pub settle_energy: f64,
    /// Steps between the kinetic-energy checks of a pour, ≥ 1. Default 100.
    pub settle_interval: u32,
    /// Step cap of a pour: one reaching it ends as capped. Default 10⁶ (≈ 8 s at the default Δt).
    pub max_pour_steps: u64,
    /// Packing fraction of the random placement that starts a pour, in (0, 0.3]. Default 0.25.
    pub pour_fraction: f64,
    /// Placement attempts allowed per particle before a pour is refused. Default 1000.
    pub pour_attempts: u32,
    /// Contact slots per particle (pairs are stored once, at the lower index), 1..=64. Default 16.
    /// A step that would need more is refused with [`Error::Capacity`].
    pub contact_capacity: u32,
    /// Verlet skin, in d, in [0, 1]. With a skin > 0 each sphere keeps a list of the partners
    /// within d + skin, rebuilt only once some sphere has moved skin/2; 0 = search the cells every
    /// step. Results do not depend on it (each particle's contacts are taken by ascending partner
    /// index). Default 0.1.
    pub skin: f64,
    /// Neighbour-list entries per particle (partners of higher index within d + skin), 1..=1024.
    /// Default 32. A rebuild that needs more is refused with [`Error::Capacity`].
    pub neighbour_capacity: u32,
    /// Height covered by the cell grid, in d; 0 = automatic (the pour's placement height plus
    /// 2 d). Particles above it still work (the top layer is open), only slower.
    pub grid_height: f64,
    /// Measures: bulk slab margin (d) and contact tolerance. Default margin 2, tolerance 0, so
    /// ⟨Nc⟩ counts geometric contacts |r_i − r_j| ≤ d.
    pub measure: MeasureConfig,
    /// Seed of the random stream (pour placement).
    pub seed: u64,
    /// Stream of the seed.
    pub stream: u64,
}

impl Default for DmdConfig {
    fn default() -> Self {
        DmdConfig {
            particles: 3456,
            box_x: 12.0,
            box_z: 12.0,
            diameter: 0.0256,
            density: 1200.0,
            gravity: STANDARD_GRAVITY,
            stiffness: 2.8e5,
            restitution: 0.9,
            tangential_ratio: 0.8,
            friction: 0.1,
            floor_friction: 0.1,
            pour_friction: 0.1,
            damping: 0.0,
            time_step: 0.0,
            tap: HalfSine::PAPER,
            settle_energy: 1e-5,
            settle_interval: 100,
            max_pour_steps: 1_000_000,
            pour_fraction: 0.25,
            pour_attempts: 1000,
            contact_capacity: 16,
            skin: 0.1,
            neighbour_capacity: 32,
            grid_height: 0.0,
            measure: MeasureConfig {
                slab_margin: 2.0,
                contact_tolerance: 0.0,
            },
            seed: 1,
            stream: 0,
        }
    }
}

/// Values that follow from a valid configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Derived {
    pub world: World,
    pub mass: f64,
    pub inertia: f64,
    pub k1: f64,
    pub k2: f64,
    /// 1 − K1/K2: the residual overlap over α_max.
    pub plastic: f64,
    pub kt0: f64,
    /// Dashpot coefficients η for pairs and for the floor, in kg/s.
    pub eta_pair: f64,
    pub eta_floor: f64,
    pub dt: f64,
    pub collision_time: f64,
    pub cells: GridDims,
    pub measure_grid: GridDims,
    pub columns: usize,
    pub capacity: usize,
    /// Verlet skin in m, and neighbour-list entries per particle.
    pub skin: f64,
    pub neighbour_capacity: usize,
    pub pour_height: f64,
    pub grid_height: f64,
    /// m g d, the energy unit of the settle threshold, in J.
    pub energy_unit: f64,
}

fn non_negative(x: f64, field: ConfigField) -> Result<(), Error> {
    check(x.is_finite() && x >= 0.0, field)
}

/// Collision duration `t_c = (π/2) sqrt(m_eff/K1) (1 + e)` of the Walton–Braun law.
pub fn collision_time(effective_mass: f64, k1: f64, restitution: f64) -> f64 {
    core::f64::consts::FRAC_PI_2 * libm::sqrt(effective_mass / k1) * (1.0 + restitution)
}

/// `π/(6 ω)` (s) for the stiffest contact mode ω of spheres of mass `mass` (kg) with K1 (N/m),
/// restitution e and tangential stiffness K_T0 (N/m), `frictional` if any μ > 0: 12 steps per
/// period of that mode.
///
/// The modes of one pair contact (the floor's are softer: m in place of m/2 and 2m/7 in place of
/// m/7, a factor √2 in frequency):
/// - normal, reduced mass m/2: ω1 = sqrt(2 K1/m) loading, ω2 = sqrt(2 K2/m) = ω1/e on the
///   unloading line K2 = K1/e² (ω2 ≥ ω1, as e ≤ 1);
/// - tangential: the slip u = (v_j − v_i) − R (ω_i + ω_j) × n under T on i, −T on j and the
///   torque R n × T on each sphere changes at du/dt = −(2/m + 2 R²/I) T = −(7/m) T, since
///   I = m d²/10 = (2/5) m R² gives R²/I = 5/(2m): the rotation makes the effective mass m/7,
///   3.5 times lighter than the normal m/2, and with T = K_T0 s, ω_t = sqrt(7 K_T0/m). With no
///   friction T stays 0 and the mode is not used.
///
/// Leapfrog is stable for ω Δt < 2; 12 steps per period is ω Δt ≤ π/6, a quarter of that. At the
/// paper preset (e = 0.9, K_T0 = 0.8 K1) the stiffest mode is the tangential one,
/// ω_t = sqrt(2.8) ω1 ≈ 1.67 ω1, and this bound is ≈ t_c/9.5, so t_c/10 binds there; it binds
/// once K_T0 > 0.88 K1 (at e = 0.9) or e < 3/7.
fn mode_bound(mass: f64, k1: f64, restitution: f64, kt0: f64, frictional: bool) -> f64 {
    let unloading = 2.0 * k1 / (restitution * restitution) / mass;
    let tangential = if frictional { 7.0 * kt0 / mass } else { 0.0 };
    core::f64::consts::FRAC_PI_6 / libm::sqrt(unloading.max(tangential))
}

impl DmdConfig {
    /// The largest time step (s) this configuration accepts: the smaller of `t_c/10` (t_c of a
    /// pair collision) and 1/12 of the period of the stiffest contact mode, unloading on
    /// K2 = K1/e² at `sqrt(2 K2/m)` or, with friction, the tangential spring with the rotation at
    /// `sqrt(7 K_T0/m)` (I = m d²/10 makes the tangential effective mass m/7). At the paper
    /// preset it is t_c/10. Meaningful for a configuration whose diameter, density, stiffness,
    /// restitution and tangential ratio are valid (NaN otherwise).
    pub fn time_step_limit(&self) -> f64 {
        let (collision, bound) = self.step_bounds();
        (collision / 10.0).min(bound)
    }

    /// The time step (s) taken when `time_step` is 0: t_c/50, or a fifth of the stiffest mode's
    /// bound (see [`DmdConfig::time_step_limit`]) where that is smaller, so that the automatic
    /// step is never refused. At the paper preset t_c/50 ≈ 8.19 µs.
    pub fn automatic_time_step(&self) -> f64 {
        let (collision, bound) = self.step_bounds();
        (collision / 50.0).min(bound / 5.0)
    }

    /// The pair collision time t_c and [`mode_bound`] (s).
    fn step_bounds(&self) -> (f64, f64) {
        let sphere = World {
            lx: self.box_x * self.diameter,
            lz: self.box_z * self.diameter,
            diameter: self.diameter,
        };
        // As in `derive`, to the bit.
        let mass = self.density * sphere.sphere_volume();
        let frictional =
            self.friction > 0.0 || self.floor_friction > 0.0 || self.pour_friction > 0.0;
        let kt0 = self.tangential_ratio * self.stiffness;
        (
            collision_time(0.5 * mass, self.stiffness, self.restitution),
            mode_bound(mass, self.stiffness, self.restitution, kt0, frictional),
        )
    }

    /// Validates every field and derives the layout.
    pub(crate) fn derive(&self) -> Result<Derived, Error> {
        use ConfigField as F;
        check(
            self.particles >= 1 && self.particles <= 1 << 24,
            F::Particles,
        )?;
        positive(self.box_x, F::BoxX)?;
        positive(self.box_z, F::BoxZ)?;
        check(self.box_x <= 1e5, F::BoxX)?;
        check(self.box_z <= 1e5, F::BoxZ)?;
        positive(self.diameter, F::Diameter)?;
        check((1e-9..=1e3).contains(&self.diameter), F::Diameter)?;
        positive(self.density, F::Density)?;
        non_negative(self.gravity, F::Gravity)?;
        positive(self.stiffness, F::Stiffness)?;
        check(
            self.restitution.is_finite() && self.restitution > 0.0 && self.restitution <= 1.0,
            F::Restitution,
        )?;
        non_negative(self.tangential_ratio, F::TangentialStiffness)?;
        non_negative(self.friction, F::Friction)?;
        non_negative(self.floor_friction, F::FloorFriction)?;
        non_negative(self.pour_friction, F::PourFriction)?;
        non_negative(self.damping, F::Damping)?;
        non_negative(self.time_step, F::TimeStep)?;
        self.tap.valid().map_err(Error::InvalidConfig)?;
        positive(self.settle_energy, F::SettleEnergy)?;
        check(self.settle_interval >= 1, F::SettleInterval)?;
        check(self.max_pour_steps >= 1, F::MaxPourSteps)?;
        check(
            self.pour_fraction.is_finite() && self.pour_fraction > 0.0 && self.pour_fraction <= 0.3,
            F::PourFraction,
        )?;
        check(self.pour_attempts >= 1, F::PourAttempts)?;
        check(
            (1..=64).contains(&self.contact_capacity),
            F::ContactCapacity,
        )?;
        check(
            self.skin.is_finite() && (0.0..=1.0).contains(&self.skin),
            F::Skin,
        )?;
        check(
            (1..=1024).contains(&self.neighbour_capacity),
            F::NeighbourCapacity,
        )?;
        check(
            self.grid_height.is_finite() && self.grid_height >= 0.0 && self.grid_height <= 1e5,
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

        let d = self.diameter;
        let world = World {
            lx: self.box_x * d,
            lz: self.box_z * d,
            diameter: d,
        };
        let mass = self.density * world.sphere_volume();
        let k1 = self.stiffness;
        let e = self.restitution;
        let k2 = k1 / (e * e);
        let collision = collision_time(0.5 * mass, k1, e);
        let dt = if self.time_step == 0.0 {
            self.automatic_time_step()
        } else {
            self.time_step
        };
        check(dt <= self.time_step_limit() && dt > 0.0, F::TimeStep)?;
        let tap_steps = self.tap.steps(dt);
        check((1..1 << 53).contains(&tap_steps), F::TapDuration)?;

        let n = f64::from(self.particles);
        let pour_height = 0.5 * d + n * world.sphere_volume() / (world.area() * self.pour_fraction);
        let grid_height = if self.grid_height > 0.0 {
            self.grid_height * d
        } else {
            pour_height + 2.0 * d
        };
        let cells = GridDims::new(&world, d * (1.0 + self.skin), grid_height)?;
        let measure_grid = GridDims::new(
            &world,
            d * (1.0 + self.measure.contact_tolerance),
            grid_height,
        )?;
        check(cells.cells() < 1 << 28, F::GridHeight)?;
        check(measure_grid.cells() < 1 << 28, F::GridHeight)?;
        let (cx, cz) = measure::columns(&world);
        let critical = |m_eff: f64| 2.0 * self.damping * libm::sqrt(m_eff * k1);
        Ok(Derived {
            world,
            mass,
            inertia: mass * d * d / 10.0,
            k1,
            k2,
            plastic: 1.0 - k1 / k2,
            kt0: self.tangential_ratio * k1,
            eta_pair: critical(0.5 * mass),
            eta_floor: critical(mass),
            dt,
            collision_time: collision,
            cells,
            measure_grid,
            columns: cx * cz,
            capacity: self.contact_capacity as usize,
            skin: self.skin * d,
            neighbour_capacity: self.neighbour_capacity as usize,
            pour_height,
            grid_height,
            energy_unit: mass * self.gravity * d,
        })
    }
}

impl Derived {
    /// Storage layout, in the order [`super::Dmd::new`] carves it.
    pub(crate) fn storage(&self, n: usize) -> StorageSize {
        let slots = n * self.capacity;
        StorageSize {
            // 5 state vectors (x, v, ω, F, torque) + 6 scratch (next x, v½ and ω½, force and
            // torque sums, list reference positions), pair and floor histories, the pair
            // histories being written, column scratch.
            // The parallel step's scratch (v, ω, F, torque and floor contacts being written,
            // the pair loads by slot).
            floats: 11 * 3 * n
                + History::FLOATS * (2 * slots + n)
                + self.columns
                + 4 * 3 * n
                + History::FLOATS * n
                + 6 * slots,
            // slot counts and starts, partners, floor flags; the starts and partners being
            // written; both grids; the placement cell list (heads, links); the neighbour list
            // (counts, entries).
            words: 2 * n
                + slots
                + n
                + n
                + slots
                + NeighbourGrid::words(&self.cells, n)
                + NeighbourGrid::words(&self.measure_grid, n)
                + self.cells.cells()
                + n
                + n
                + n * self.neighbour_capacity
                // The parallel step's scratch: counts and floor flags being written; the
                // lists' packed entry numbers and the entries by partner (starts, entries);
                // each entry's new slot.
                + 2 * n
                + 2 * (n + 1)
                + 2 * n * self.neighbour_capacity,
        }
    }
}
