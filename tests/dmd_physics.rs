//! DMD physics against analytic results (docs/model.md §4, DMD 1–5), energy bookkeeping, and a short
//! tapped bed whose bulk solids fraction rises. Each check states its tolerance and why.

use tapsim_kernel::dmd::{collision_time, Dmd, DmdConfig, HalfSine, Outcome};
use tapsim_kernel::Storage;

fn new_dmd(config: &DmdConfig) -> Dmd<'static> {
    let size = Dmd::storage_size(config).expect("valid config");
    let floats = Box::leak(vec![0.0f64; size.floats].into_boxed_slice());
    let words = Box::leak(vec![0u32; size.words].into_boxed_slice());
    Dmd::new(config, Storage { floats, words }).expect("storage")
}

fn mass(c: &DmdConfig) -> f64 {
    c.density * std::f64::consts::PI * c.diameter.powi(3) / 6.0
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// One head-on impact, recorded step by step: overlap α_k and normal force F_k after each step.
struct Impact {
    dt: f64,
    alpha: Vec<f64>,
    force: Vec<f64>,
    alpha_max: f64,
    /// Relative normal velocity after the contact (separation positive).
    after: f64,
}

impl Impact {
    /// Time at which the contact began: α crosses 0 upwards (α'' = 0 there, so linear
    /// interpolation is third-order accurate).
    fn start(&self) -> f64 {
        let k = self.alpha.iter().position(|&a| a > 0.0).expect("contact");
        let (a0, a1) = (self.alpha[k - 1], self.alpha[k]);
        self.dt * ((k - 1) as f64 + -a0 / (a1 - a0))
    }

    /// Time at which the force ended: α crosses the residual overlap α0 downwards (again α'' = 0).
    fn end(&self, alpha0: f64) -> f64 {
        let first = self.alpha.iter().position(|&a| a > 0.0).unwrap();
        let k = (first..self.force.len())
            .find(|&k| self.force[k] == 0.0)
            .expect("force ends");
        let (a0, a1) = (self.alpha[k - 1], self.alpha[k]);
        self.dt * ((k - 1) as f64 + (a0 - alpha0) / (a0 - a1))
    }

    /// Overlap where the unloading force reaches zero, by linear extrapolation of the last two
    /// force-bearing steps (exact on the K2 line).
    fn residual(&self) -> f64 {
        let first = self.alpha.iter().position(|&a| a > 0.0).unwrap();
        let k = (first..self.force.len())
            .find(|&k| self.force[k] == 0.0)
            .unwrap();
        let (a1, a2, f1, f2) = (
            self.alpha[k - 2],
            self.alpha[k - 1],
            self.force[k - 2],
            self.force[k - 1],
        );
        a2 - f2 * (a1 - a2) / (f1 - f2)
    }
}

fn base_config(particles: u32) -> DmdConfig {
    DmdConfig {
        particles,
        gravity: 0.0,
        ..DmdConfig::default()
    }
}

/// Runs a head-on impact (pair or floor) at Δt = t_c/100 and records it.
fn impact(pair: bool, speed: f64) -> (Impact, DmdConfig, f64) {
    let mut config = base_config(if pair { 2 } else { 1 });
    let m = mass(&config);
    let m_eff = if pair { 0.5 * m } else { m };
    let tc = collision_time(m_eff, config.stiffness, config.restitution);
    config.time_step = tc / 100.0;
    let mut sim = new_dmd(&config);
    let d = config.diameter;
    let gap = 0.01 * d;
    let (pos, vel): (Vec<[f64; 3]>, Vec<[f64; 3]>) = if pair {
        (
            vec![
                [3.0 * d, 5.0 * d, 3.0 * d],
                [4.0 * d + gap, 5.0 * d, 3.0 * d],
            ],
            vec![[0.5 * speed, 0.0, 0.0], [-0.5 * speed, 0.0, 0.0]],
        )
    } else {
        (
            vec![[3.0 * d, 0.5 * d + gap, 3.0 * d]],
            vec![[0.0, -speed, 0.0]],
        )
    };
    let spin = vec![[0.0; 3]; pos.len()];
    sim.set_state(&pos, &vel, &spin).unwrap();
    let mut rec = Impact {
        dt: config.time_step,
        alpha: vec![overlap(&sim, pair)],
        force: vec![0.0],
        alpha_max: 0.0,
        after: 0.0,
    };
    let steps = (3.0 * tc / config.time_step) as u64 + (gap / speed / config.time_step) as u64;
    sim.begin_run(steps).unwrap();
    for _ in 0..steps {
        sim.advance(1).unwrap();
        rec.alpha.push(overlap(&sim, pair));
        let f = sim.forces()[0];
        rec.force.push(if pair { -f[0] } else { f[1] });
        let h = if pair {
            sim.pair_history(0, 1)
        } else {
            sim.floor_history(0)
        };
        if let Some(h) = h {
            rec.alpha_max = rec.alpha_max.max(h.alpha_max);
        }
    }
    let v = sim.velocities();
    rec.after = if pair { v[1][0] - v[0][0] } else { v[0][1] };
    (rec, config, tc)
}

fn overlap(sim: &Dmd<'_>, pair: bool) -> f64 {
    let p = sim.positions();
    let d = sim.world().diameter;
    if pair {
        d - (p[1][0] - p[0][0])
    } else {
        0.5 * d - p[0][1]
    }
}

fn check_impact(pair: bool) {
    let speed = 1.0;
    let (rec, config, tc) = impact(pair, speed);
    let m = mass(&config);
    let m_eff = if pair { 0.5 * m } else { m };
    let e = config.restitution;
    let alpha_max = speed * (m_eff / config.stiffness).sqrt();
    let alpha0 = (1.0 - e * e) * rec.alpha_max;
    let duration = rec.end(alpha0) - rec.start();
    let errors = [
        ("restitution", rel(rec.after / speed, e)),
        ("contact time", rel(duration, tc)),
        ("alpha_max", rel(rec.alpha_max, alpha_max)),
        (
            "residual overlap",
            rel(rec.residual(), (1.0 - e * e) * alpha_max),
        ),
    ];
    let which = if pair { "pair" } else { "floor" };
    for (name, err) in errors {
        println!("{which} impact {name}: relative error {err:.2e}");
        // docs/model.md §4 DMD 1: error ≲ 1e-3 at Δt = t_c/100.
        assert!(
            err < 1e-3,
            "{which} impact {name}: relative error {err:.3e} ≥ 1e-3"
        );
    }
}

#[test]
fn pair_impact_restitution_contact_time_and_overlaps() {
    check_impact(true);
}

#[test]
fn floor_impact_restitution_contact_time_and_overlaps() {
    check_impact(false);
}

#[test]
fn sphere_lowered_slowly_rests_at_static_overlap() {
    // "Lowered slowly": released at rest just touching the floor with an overdamped dashpot
    // (ζ = 1.5), so the overlap grows monotonically along K1 to m g/K1 and never unloads.
    let config = DmdConfig {
        particles: 1,
        damping: 1.5,
        ..DmdConfig::default()
    };
    let mut sim = new_dmd(&config);
    let d = config.diameter;
    sim.set_state(&[[3.0 * d, 0.5 * d, 3.0 * d]], &[[0.0; 3]], &[[0.0; 3]])
        .unwrap();
    // 0.05 s is ~100 decay times of the slow overdamped mode.
    let steps = (0.05 / sim.time_step()) as u64;
    sim.run(steps).unwrap();
    let m = mass(&config);
    let expected = m * config.gravity / config.stiffness;
    let alpha = 0.5 * d - sim.positions()[0][1];
    let h = sim.floor_history(0).expect("on the floor");
    let err = rel(alpha, expected);
    println!(
        "static overlap {alpha:.6e} m, m g/K1 = {expected:.6e} m, error {err:.2e}; α_max/α − 1 = {:.1e}",
        h.alpha_max / alpha - 1.0
    );
    // Equilibrium K1 α = m g is exact in the integrator; 1e-9 leaves room for rounding only.
    assert!(err < 1e-9, "static overlap error {err:.3e}");
    // Monotonic loading: α_max is the final overlap (no overshoot onto the K2 line).
    assert!(
        rel(h.alpha_max, alpha) < 1e-9,
        "overshoot: α_max {}",
        h.alpha_max
    );
}

#[test]
fn sliding_sphere_rolls_at_five_sevenths() {
    // A sphere resting on the floor (static overlap, fresh contact) launched at v₀ with no spin
    // slides, then rolls at 5/7 v₀ from t = 2 v₀/(7 μ g) on (docs/model.md §4 DMD 4).
    let config = DmdConfig {
        particles: 1,
        ..DmdConfig::default()
    };
    let mut sim = new_dmd(&config);
    let d = config.diameter;
    let r = 0.5 * d;
    let m = mass(&config);
    let (g, mu) = (config.gravity, config.floor_friction);
    let y = r - m * g / config.stiffness;
    let v0 = 1.0;
    sim.set_state(&[[3.0 * d, y, 3.0 * d]], &[[v0, 0.0, 0.0]], &[[0.0; 3]])
        .unwrap();
    let t_roll = 2.0 * v0 / (7.0 * mu * g);
    let dt = sim.time_step();
    let steps = (2.0 * t_roll / dt) as u64;
    sim.begin_run(steps).unwrap();
    let mut slip_prev = v0;
    let mut onset = None;
    let mut late = Vec::new();
    for k in 1..=steps {
        sim.advance(1).unwrap();
        let v = sim.velocities()[0][0];
        let slip = v + r * sim.angular_velocities()[0][2];
        if onset.is_none() && slip <= 0.0 {
            onset = Some(dt * ((k - 1) as f64 + slip_prev / (slip_prev - slip)));
        }
        slip_prev = slip;
        if k as f64 * dt > 1.5 * t_roll {
            late.push(v);
        }
    }
    let onset = onset.expect("rolling starts");
    let v_roll = late.iter().sum::<f64>() / late.len() as f64;
    let spread = late.iter().fold(0.0f64, |a, &v| a.max((v - v_roll).abs()));
    let (e_t, e_v) = (rel(onset, t_roll), rel(v_roll, 5.0 / 7.0 * v0));
    println!(
        "rolling from t = {onset:.6} s (2v0/7μg = {t_roll:.6}, error {e_t:.2e}) at v = {v_roll:.6} \
         (5/7 v0, error {e_v:.2e}, spread {spread:.1e})"
    );
    // The Mindlin spring loads over 3μN/(2K_T0) ≈ 7e-8 m and rings by ~1e-4 v0 after the stick:
    // both far below 1e-3.
    assert!(e_t < 1e-3, "onset error {e_t:.3e}");
    assert!(e_v < 1e-3, "rolling speed error {e_v:.3e}");
}

#[test]
fn floor_follows_half_sine_and_tap_timing() {
    let tap = HalfSine::PAPER;
    let config = DmdConfig {
        particles: 1,
        box_x: 4.0,
        box_z: 4.0,
        ..DmdConfig::default()
    };
    let mut sim = new_dmd(&config);
    let d = config.diameter;
    sim.set_state(&[[d, 0.5 * d, d]], &[[0.0; 3]], &[[0.0; 3]])
        .unwrap();
    let dt = sim.time_step();
    let period = sim.tap_steps(&tap);
    assert_eq!(period, ((tap.duration + tap.rest) / dt).round() as u64);
    // The floor at every step of two taps against a sin(π t/τ) on [0, τ], 0 after.
    let w = std::f64::consts::PI / tap.duration;
    let mut worst = 0.0f64;
    for _ in 0..2 {
        sim.begin_tap().unwrap();
        for k in 1..=period {
            sim.advance(1).unwrap();
            let t = k as f64 * dt;
            let expected = if t <= tap.duration {
                tap.amplitude * (w * t).sin()
            } else {
                0.0
            };
            worst = worst.max((sim.floor().height - expected).abs());
        }
        assert_eq!(sim.floor().height, 0.0);
        assert!(!sim.busy());
    }
    println!("floor path: worst deviation {worst:.1e} m");
    // Only the last step (set to exactly 0) may differ from the formula, by a sin(π·ε) ≲ 1e-16 a.
    assert!(worst < 1e-15, "floor path deviates by {worst:.3e} m");
    assert!((tap.gamma(config.gravity) - 2.03).abs() < 0.005);
    let from_gamma = HalfSine::from_gamma(2.03, tap.duration, tap.rest, config.gravity);
    // a = Γ g (τ/π)² = 8.968 mm for Γ = 2.03 (a/d = 0.350).
    assert!(
        (from_gamma.amplitude - 8.968e-3).abs() < 1e-6,
        "{from_gamma:?}"
    );

    // 1000 taps end at t = 1000 · round((τ + t_r)/Δt) · Δt, within 1000 Δt/2 of 366.7 s.
    for _ in 2..1000 {
        let p = sim.tap().unwrap();
        assert_eq!(p.outcome, Outcome::Done);
        assert_eq!(p.steps, period);
    }
    let t = sim.time();
    let paper = 1000.0 * (tap.duration + tap.rest);
    println!(
        "1000 taps end at {t:.4} s (paper 366.7 s, 1000(τ + t_r) = {paper:.4} s, Δt = {dt:.3e} s)"
    );
    assert_eq!(sim.steps(), 1000 * period);
    assert!((t - paper).abs() <= 500.0 * dt, "{t} vs {paper}");
    assert!((t - 366.7).abs() < 0.05, "{t}");
}

#[test]
fn energy_is_conserved_without_dissipation() {
    // e = 1, μ = 0, no dashpot: the only dissipation left is integration error. A small poured
    // bed falls, bounces and collides for 0.2 s; total energy KE + PE + elastic must stay put.
    let config = DmdConfig {
        particles: 40,
        box_x: 4.0,
        box_z: 4.0,
        restitution: 1.0,
        friction: 0.0,
        floor_friction: 0.0,
        pour_friction: 0.0,
        ..DmdConfig::default()
    };
    let mut sim = new_dmd(&config);
    sim.begin_pour().unwrap();
    let energy = |sim: &mut Dmd<'_>| {
        let m = sim.measure().unwrap();
        m.kinetic_translational + m.kinetic_rotational + m.potential + m.elastic
    };
    let e0 = energy(&mut sim);
    let unit = sim.energy_unit() * f64::from(config.particles);
    let steps = (0.2 / sim.time_step()) as u64;
    let (mut worst, mut kinetic_max, mut contacts) = (0.0f64, 0.0f64, 0u64);
    for _ in 0..steps / 50 {
        sim.advance(50).unwrap();
        let m = sim.measure().unwrap();
        worst = worst.max((energy(&mut sim) - e0).abs());
        kinetic_max = kinetic_max.max(m.kinetic_translational);
        contacts += u64::from(m.pair_contacts + m.floor_contacts);
    }
    let drift = (energy(&mut sim) - e0).abs();
    println!(
        "energy: worst |ΔE| = {:.2e} N m g d, final {:.2e}, max KE {:.2e}, contact samples {contacts}",
        worst / unit,
        drift / unit,
        kinetic_max / unit
    );
    assert!(contacts > 100, "the bed must actually collide");
    assert!(kinetic_max > 1.0 * unit, "the bed must actually fall");
    // Velocity Verlet at Δt = t_c/50 (ω Δt ≈ 0.06): the shadow-energy error of a contact is
    // ~(ωΔt)²/8 ≈ 5e-4 of its energy and does not accumulate; 1e-3 of the kinetic scale.
    assert!(worst < 1e-3 * kinetic_max, "energy error {worst:.3e} J");
}

#[test]
fn tapping_a_loose_bed_raises_its_density() {
    // A bed poured with high friction (μ_pour = 0.5) is loose; paper taps at μ = 0.1 compact it.
    let config = DmdConfig {
        particles: 300,
        box_x: 5.0,
        box_z: 5.0,
        pour_friction: 0.5,
        ..DmdConfig::default()
    };
    let mut sim = new_dmd(&config);
    let pour = sim.pour().unwrap();
    assert_eq!(pour.outcome, Outcome::Settled, "{pour:?}");
    let v0 = sim.measure().unwrap().bed.bulk_fraction;
    println!("poured v0 = {v0:.4} ({} steps)", pour.steps);
    let mut v = Vec::new();
    for _ in 0..2 {
        let p = sim.tap().unwrap();
        let m = sim.measure().unwrap();
        println!(
            "tap {}: v = {:.4}, KE at end of rest {:.2e} m g d",
            m.taps, m.bed.bulk_fraction, p.kinetic
        );
        v.push(m.bed.bulk_fraction);
    }
    // Measured on this bed: v0 = 0.602, then 0.616 and 0.621 after taps 1 and 2 (a 500-sphere
    // 6 d × 6 d bed: 0.599 -> 0.624, 0.630). A rise of 0.01 is several times the tap-to-tap
    // scatter of such small beds.
    let last = *v.last().unwrap();
    assert!(last > v0 + 0.01, "v did not rise: {v0:.4} -> {v:?}");
}
