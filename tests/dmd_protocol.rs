//! DMD protocols and API rules: slicing a run never changes its bits, a host path that replays the
//! half sine equals the tap, refused calls change nothing, capacity overflow is an error, every
//! configuration field is validated.

use tapsim_kernel::dmd::{Dmd, DmdConfig, FloorTable, HalfSine, Operation, Outcome};
use tapsim_kernel::{ConfigField, Error, Storage};
use tapsim_suite::dmd_bits as bits;

fn new_dmd(config: &DmdConfig) -> Dmd<'static> {
    let size = Dmd::storage_size(config).expect("valid config");
    let floats = Box::leak(vec![0.0f64; size.floats].into_boxed_slice());
    let words = Box::leak(vec![0u32; size.words].into_boxed_slice());
    Dmd::new(config, Storage { floats, words }).expect("storage")
}

fn small() -> DmdConfig {
    DmdConfig {
        particles: 60,
        box_x: 4.0,
        box_z: 4.0,
        ..DmdConfig::default()
    }
}

/// Advances the current operation to its end with the budgets cycled from `budgets`.
fn finish(sim: &mut Dmd<'_>, budgets: &[u64]) -> u64 {
    let mut k = 0;
    loop {
        let p = sim.advance(budgets[k % budgets.len()]).unwrap();
        k += 1;
        if p.done() {
            return p.steps;
        }
    }
}

#[test]
fn slicing_a_run_gives_the_same_bits() {
    let config = small();
    let mut whole = new_dmd(&config);
    let mut sliced = new_dmd(&config);
    whole.begin_pour().unwrap();
    sliced.begin_pour().unwrap();
    let a = finish(&mut whole, &[u64::MAX]);
    let b = finish(&mut sliced, &[1, 7, 333, 1000, 2]);
    assert_eq!(a, b);
    assert_eq!(whole.measure().unwrap().outcome, Outcome::Settled);
    assert_eq!(bits(&whole), bits(&sliced));
    whole.begin_tap().unwrap();
    sliced.begin_tap().unwrap();
    finish(&mut whole, &[u64::MAX]);
    finish(&mut sliced, &[4999, 1, 12345]);
    assert_eq!(bits(&whole), bits(&sliced));
}

#[test]
fn verlet_lists_give_the_same_bits_as_a_cell_sweep_every_step() {
    // New contacts are ordered by partner index, so how they were found cannot matter.
    let sweep = DmdConfig {
        skin: 0.0,
        ..small()
    };
    let listed = DmdConfig {
        skin: 0.3,
        ..small()
    };
    let mut a = new_dmd(&sweep);
    let mut b = new_dmd(&listed);
    a.pour().unwrap();
    b.pour().unwrap();
    assert_eq!(bits(&a), bits(&b));
    a.begin_tap().unwrap();
    b.begin_tap().unwrap();
    a.advance(12_000).unwrap();
    b.advance(12_000).unwrap();
    assert_eq!(bits(&a), bits(&b));
}

#[test]
fn host_path_replaying_the_half_sine_equals_the_tap() {
    let config = small();
    let mut tapped = new_dmd(&config);
    tapped.pour().unwrap();
    let mut closure = new_dmd(&config);
    closure.pour().unwrap();
    let mut table = new_dmd(&config);
    table.pour().unwrap();
    assert_eq!(bits(&tapped), bits(&closure));

    let tap = HalfSine::PAPER;
    let dt = tapped.time_step();
    let steps = tapped.tap_steps(&tap);
    let floor = |k: u64| tap.floor_at_step(k, dt);
    assert_eq!(floor(steps), (0.0, 0.0), "a tap ends with the floor home");
    assert_eq!(floor(1), tap.floor(dt));
    tapped.tap().unwrap();
    closure.begin_path(steps).unwrap();
    let mut drive = floor;
    while !closure.advance_path(1000, &mut drive).unwrap().done() {}
    assert_eq!(bits(&tapped), bits(&closure));

    let rows: Vec<[f64; 2]> = (1..=steps)
        .map(|k| {
            let (y, v) = floor(k);
            [y, v]
        })
        .collect();
    table.begin_path(steps).unwrap();
    let p = table
        .advance_path(u64::MAX, &mut FloorTable(&rows))
        .unwrap();
    assert_eq!(p.outcome, Outcome::Done);
    assert_eq!(p.operation, Operation::Path);
    assert_eq!(bits(&tapped), bits(&table));
}

#[test]
fn refused_path_steps_change_nothing() {
    let config = small();
    let mut sim = new_dmd(&config);
    sim.pour().unwrap();
    assert_eq!(sim.path_steps(), None);
    sim.begin_path(10).unwrap();
    assert_eq!(sim.path_steps(), Some((0, 10)));
    let mut good = |_k: u64| (1e-4, 0.0);
    sim.advance_path(3, &mut good).unwrap();
    assert_eq!(sim.path_steps(), Some((3, 10)));
    let before = bits(&sim);
    let mut bad = |_k: u64| (f64::NAN, 0.0);
    assert_eq!(sim.advance_path(3, &mut bad), Err(Error::NotFinite));
    assert_eq!(bits(&sim), before);
    let rows = [[0.0, 0.0]; 3];
    assert_eq!(
        sim.advance_path(5, &mut FloorTable(&rows)),
        Err(Error::WrongLength)
    );
    assert_eq!(bits(&sim), before);
    assert_eq!(sim.advance(1), Err(Error::InvalidArgument));
    assert_eq!(
        sim.path_steps(),
        Some((3, 10)),
        "refused steps are not counted"
    );
    assert!(sim.advance_path(u64::MAX, &mut good).unwrap().done());
    assert_eq!(sim.path_steps(), None);
    // The floor is left at 1e-4 m: a half-sine tap must start from rest at 0.
    assert_eq!(sim.begin_tap(), Err(Error::InvalidArgument));
}

#[test]
fn protocol_errors() {
    let config = small();
    let mut sim = new_dmd(&config);
    assert_eq!(sim.advance(1), Err(Error::Idle));
    assert_eq!(sim.begin_tap(), Err(Error::Empty));
    assert_eq!(sim.measure(), Err(Error::Empty));
    sim.begin_pour().unwrap();
    assert_eq!(sim.begin_tap(), Err(Error::Busy));
    sim.cancel();
    assert_eq!(sim.measure().unwrap().outcome, Outcome::Capped);
    let bad = HalfSine {
        duration: 0.0,
        ..HalfSine::PAPER
    };
    assert_eq!(sim.begin_tap_with(bad), Err(Error::InvalidArgument));
    assert_eq!(sim.begin_run(0), Err(Error::InvalidArgument));
    let n = config.particles as usize;
    let d = config.diameter;
    let mut pos = sim.positions().to_vec();
    pos[3][0] = 4.0 * d; // x = Lx is outside [0, Lx)
    let zero = vec![[0.0; 3]; n];
    let before = bits(&sim);
    assert_eq!(sim.set_state(&pos, &zero, &zero), Err(Error::OutsideBox));
    assert_eq!(
        sim.set_state(&pos[..n - 1], &zero, &zero),
        Err(Error::WrongLength)
    );
    pos[3][0] = f64::INFINITY;
    assert_eq!(sim.set_state(&pos, &zero, &zero), Err(Error::NotFinite));
    assert_eq!(bits(&sim), before);
}

#[test]
fn contact_overflow_is_refused_and_changes_nothing() {
    let d = 0.0256;
    let config = DmdConfig {
        particles: 3,
        gravity: 0.0,
        contact_capacity: 1,
        ..DmdConfig::default()
    };
    let mut sim = new_dmd(&config);
    // Sphere 0 touches 1 (one slot used); 2 approaches 0 from the other side and would need a
    // second slot of 0 (pairs are stored at the lower index).
    let y = 5.0 * d;
    let pos = [
        [5.0 * d, y, 5.0 * d],
        [6.0 * d - 1e-6, y, 5.0 * d],
        [4.0 * d - 1e-5, y, 5.0 * d],
    ];
    let vel = [[0.0; 3], [0.0; 3], [1.0, 0.0, 0.0]];
    sim.set_state(&pos, &vel, &[[0.0; 3]; 3]).unwrap();
    assert!(sim.pair_history(0, 1).is_some());
    sim.begin_run(1000).unwrap();
    let mut refused = None;
    for _ in 0..1000 {
        let before = bits(&sim);
        match sim.advance(1) {
            Ok(_) => {}
            Err(e) => {
                assert_eq!(bits(&sim), before, "a refused step changed the state");
                refused = Some(e);
                break;
            }
        }
    }
    assert_eq!(refused, Some(Error::Capacity));
    assert!(sim.busy(), "the operation stays open after a refused step");
    // Importing a state that needs more slots is refused too.
    let mut other = new_dmd(&config);
    let crowded = [pos[0], pos[1], [4.0 * d + 1e-6, y, 5.0 * d]];
    assert_eq!(
        other.set_state(&crowded, &[[0.0; 3]; 3], &[[0.0; 3]; 3]),
        Err(Error::Capacity)
    );
    assert_eq!(other.measure(), Err(Error::Empty));
}

#[test]
fn every_field_is_validated() {
    use ConfigField as F;
    type Breaker = Box<dyn Fn(&mut DmdConfig)>;
    let cases: Vec<(ConfigField, Breaker)> = vec![
        (F::Particles, Box::new(|c| c.particles = 0)),
        (F::BoxX, Box::new(|c| c.box_x = f64::NAN)),
        (F::BoxZ, Box::new(|c| c.box_z = -1.0)),
        (F::Diameter, Box::new(|c| c.diameter = 0.0)),
        (F::Density, Box::new(|c| c.density = f64::INFINITY)),
        (F::Gravity, Box::new(|c| c.gravity = -9.81)),
        (F::Stiffness, Box::new(|c| c.stiffness = 0.0)),
        (F::Restitution, Box::new(|c| c.restitution = 1.1)),
        (F::Restitution, Box::new(|c| c.restitution = 0.0)),
        (
            F::TangentialStiffness,
            Box::new(|c| c.tangential_ratio = -0.1),
        ),
        (F::Friction, Box::new(|c| c.friction = f64::NAN)),
        (F::FloorFriction, Box::new(|c| c.floor_friction = -1.0)),
        (F::PourFriction, Box::new(|c| c.pour_friction = -1.0)),
        (F::Damping, Box::new(|c| c.damping = -0.01)),
        (F::TimeStep, Box::new(|c| c.time_step = -1e-6)),
        (F::TapAmplitude, Box::new(|c| c.tap.amplitude = -1.0)),
        (F::TapDuration, Box::new(|c| c.tap.duration = 0.0)),
        (F::TapRest, Box::new(|c| c.tap.rest = f64::NAN)),
        (F::SettleEnergy, Box::new(|c| c.settle_energy = 0.0)),
        (F::SettleInterval, Box::new(|c| c.settle_interval = 0)),
        (F::MaxPourSteps, Box::new(|c| c.max_pour_steps = 0)),
        (F::PourFraction, Box::new(|c| c.pour_fraction = 0.5)),
        (F::PourAttempts, Box::new(|c| c.pour_attempts = 0)),
        (F::ContactCapacity, Box::new(|c| c.contact_capacity = 0)),
        (F::ContactCapacity, Box::new(|c| c.contact_capacity = 65)),
        (F::Skin, Box::new(|c| c.skin = -0.1)),
        (F::Skin, Box::new(|c| c.skin = 1.5)),
        (F::NeighbourCapacity, Box::new(|c| c.neighbour_capacity = 0)),
        (F::GridHeight, Box::new(|c| c.grid_height = -1.0)),
        (F::SlabMargin, Box::new(|c| c.measure.slab_margin = -1.0)),
        (
            F::ContactTolerance,
            Box::new(|c| c.measure.contact_tolerance = 2.0),
        ),
    ];
    for (field, break_it) in cases {
        let mut c = DmdConfig::default();
        break_it(&mut c);
        assert_eq!(
            Dmd::storage_size(&c),
            Err(Error::InvalidConfig(field)),
            "{field:?}"
        );
    }
    let small_box = DmdConfig {
        box_x: 2.5,
        ..DmdConfig::default()
    };
    assert_eq!(Dmd::storage_size(&small_box), Err(Error::BoxTooSmall));
}

#[test]
fn time_step_defaults_to_a_fiftieth_and_refuses_above_a_tenth() {
    let sim = new_dmd(&DmdConfig {
        particles: 1,
        ..DmdConfig::default()
    });
    let tc = sim.collision_time();
    assert_eq!(sim.time_step(), tc / 50.0);
    // Paper preset: m = 10.54 g, t_c = (π/2) sqrt(m/(2 K1)) · 1.9 ≈ 0.409 ms.
    assert!((sim.mass() - 0.010541).abs() < 1e-5, "{}", sim.mass());
    assert!((tc - 4.094e-4).abs() < 1e-6, "{tc}");
    let at_limit = DmdConfig {
        time_step: tc / 10.0,
        ..DmdConfig::default()
    };
    assert!(Dmd::storage_size(&at_limit).is_ok());
    let above = DmdConfig {
        time_step: tc / 9.99,
        ..DmdConfig::default()
    };
    assert_eq!(
        Dmd::storage_size(&above),
        Err(Error::InvalidConfig(ConfigField::TimeStep))
    );
}

#[test]
fn time_step_is_bounded_by_the_stiffest_contact_mode() {
    // The modes of a pair contact (docs/model.md §2, derived in kernel/src/dmd/config.rs):
    // normal ω1 = sqrt(2 K1/m), unloading ω2 = ω1/e, tangential with the rotation
    // ω_t = sqrt(7 K_T0/m). The limit is t_c/10 and π/(6 ω) for the stiffest (12 steps a period).
    let paper = DmdConfig::default();
    let sim = new_dmd(&DmdConfig {
        particles: 1,
        ..paper
    });
    let (m, k1, tc) = (sim.mass(), paper.stiffness, sim.collision_time());
    let refused = Err(Error::InvalidConfig(ConfigField::TimeStep));
    let bound = |omega2: f64| std::f64::consts::FRAC_PI_6 / omega2.sqrt();
    // Paper preset: ω_t = sqrt(2.8) ω1 is the stiffest, its bound ≈ t_c/9.5, so t_c/10 binds
    // and the default Δt = t_c/50 and t_c/10 itself are still accepted.
    assert!(bound(7.0 * 0.8 * k1 / m) > tc / 10.0);
    assert_eq!(paper.time_step_limit(), tc / 10.0);
    assert!(Dmd::storage_size(&paper).is_ok());
    assert_eq!(sim.time_step(), tc / 50.0);
    assert_eq!(paper.automatic_time_step(), tc / 50.0);
    let cases = [
        // A stiff tangential spring: K_T0 = 4 K1, ω_t = sqrt(14) ω1.
        (
            "K_T0 = 4 K1",
            DmdConfig {
                tangential_ratio: 4.0,
                ..paper
            },
            7.0 * 4.0 * k1 / m,
        ),
        // A small restitution: e = 0.2, K2 = 25 K1, ω2 = 5 ω1 (ω_t = 1.67 ω1 is softer).
        (
            "e = 0.2",
            DmdConfig {
                restitution: 0.2,
                ..paper
            },
            2.0 * 25.0 * k1 / m,
        ),
    ];
    for (name, config, omega2) in cases {
        let limit = config.time_step_limit();
        let expected = bound(omega2);
        assert!(
            (limit / expected - 1.0).abs() < 1e-12,
            "{name}: limit {limit:e} s, π/(6ω) = {expected:e} s"
        );
        // t_c/10 of this configuration (accepted before the mode bound) is refused now.
        let e = config.restitution;
        let tc = std::f64::consts::FRAC_PI_2 * (0.5 * m / k1).sqrt() * (1.0 + e);
        assert!(expected < 0.6 * tc / 10.0, "{name}: the mode bound binds");
        for (dt, ok) in [
            (tc / 10.0, false),
            (1.001 * expected, false),
            (0.999 * expected, true),
        ] {
            let c = DmdConfig {
                time_step: dt,
                ..config
            };
            assert_eq!(Dmd::storage_size(&c).is_ok(), ok, "{name}: Δt = {dt:e} s");
            if !ok {
                assert_eq!(Dmd::storage_size(&c), refused, "{name}: Δt = {dt:e} s");
            }
        }
        // The automatic step is a fifth of the bound there, never refused.
        let auto = new_dmd(&DmdConfig {
            particles: 1,
            ..config
        });
        assert_eq!(auto.time_step(), config.automatic_time_step(), "{name}");
        let ratio = auto.time_step() / (expected / 5.0);
        assert!(
            (ratio - 1.0).abs() < 1e-12,
            "{name}: automatic Δt {ratio} × bound/5"
        );
    }
    // Without friction the tangential spring never loads: its mode does not bound Δt.
    let smooth = DmdConfig {
        tangential_ratio: 4.0,
        friction: 0.0,
        floor_friction: 0.0,
        pour_friction: 0.0,
        time_step: tc / 10.0,
        ..paper
    };
    assert!(Dmd::storage_size(&smooth).is_ok());
}

#[test]
fn pour_settles_below_the_threshold() {
    let config = small();
    let mut sim = new_dmd(&config);
    let p = sim.pour().unwrap();
    let m = sim.measure().unwrap();
    println!(
        "small pour: {} steps ({:.3} s), KE {:.2e} m g d, v = {:.4}, max overlap {:.2e} d",
        p.steps,
        p.time,
        p.kinetic,
        m.bed.bulk_fraction,
        m.max_overlap / config.diameter
    );
    assert_eq!(p.outcome, Outcome::Settled);
    assert!(p.kinetic < config.settle_energy);
    assert!(m.kinetic_per_particle < config.settle_energy);
    assert_eq!(sim.taps(), 0);
    // A settled bed carries its weight through the floor: every sphere's weight is balanced.
    assert!(m.floor_force_bearing > 0 && m.force_bearing > 0);
    // Overlaps under 1% of d at these speeds (the reason for K1, docs/model.md §2).
    assert!(m.max_overlap < 0.01 * config.diameter, "{}", m.max_overlap);
}
