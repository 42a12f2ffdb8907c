//! Sustained sliding, obliquely (docs/model.md §2 and §4 DMD 4): when the cap |T| ≤ μN applies,
//! the friction force must point against the slip, with magnitude μN, whatever the direction of
//! the slip in the tangent plane and whatever its speed. A slip along a coordinate axis hides a
//! lost direction (nothing seeds the error), so every slip here is oblique.
//!
//! Three settings: the law alone at constant N; a sphere launched along the floor without spin
//! (decelerates at μg, then rolls at 5/7 v₀ from t = 2 v₀/(7 μ g)); a ring of four spheres pressed
//! together through the periodic boundary, all spinning alike, so that every pair contact slides
//! at constant N until the spins stop.

use tapsim_kernel::dmd::contact::{tangential, History};
use tapsim_kernel::dmd::{Dmd, DmdConfig};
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

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: &[f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: &[f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Angle between two vectors (rad), accurate near 0.
fn angle(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    norm(&cross(a, b)).atan2(dot(a, b))
}

/// Relative excess of |T| over μN (≤ 0 when the cap holds).
fn excess(h: &History, mu: f64) -> f64 {
    norm(&h.force) / (mu * h.normal_old) - 1.0
}

#[test]
fn law_alone_slides_along_an_oblique_slip() {
    // Constant N, an oblique normal, and a constant oblique slip per step, from 0.01 to 1000
    // times the distance 3μN/(2 K_T0) over which the Mindlin spring loads to the limit: after
    // the loading T must be μN along Δs (the force on i points along the slip of j relative to
    // i). The paper's sphere under its own weight has μN/K_T0 ≈ 4.6×10⁻⁸ m, and slides at
    // 1 m/s with |Δs| ≈ 8×10⁻⁶ m per step: ≈ 120 loading distances.
    let (mu, normal, kt0) = (0.1, 0.103, 2.24e5);
    let n = {
        let v = [0.3, -0.8, 0.52];
        scale(&v, 1.0 / norm(&v))
    };
    // A tangent direction not along any axis.
    let u = {
        let w = cross(&n, &[0.6, 0.1, -0.79]);
        scale(&w, 1.0 / norm(&w))
    };
    let loading = 1.5 * mu * normal / kt0;
    let mut worst_angle = 0.0f64;
    for ratio in [0.01, 0.3, 1.0, 2.5, 10.0, 120.0, 1000.0] {
        let ds = scale(&u, ratio * loading);
        let mut h = History::FRESH;
        for k in 0..400 {
            tangential(&mut h, &n, &ds, normal, mu, kt0);
            assert!(
                excess(&h, mu) <= 1e-12,
                "ratio {ratio}, step {k}: |T| = {} above μN = {}",
                norm(&h.force),
                mu * normal
            );
            // Loaded after 1/ratio steps plus the Mindlin tail; 300 steps leave ~100 for the
            // steady state even at the smallest slip.
            if k >= 300 {
                let a = angle(&h.force, &ds);
                worst_angle = worst_angle.max(a);
                assert!(
                    a < 1e-6,
                    "ratio {ratio}, step {k}: T at {a:.3e} rad from Δs"
                );
                let m = norm(&h.force) / (mu * normal);
                assert!((m - 1.0).abs() < 1e-9, "ratio {ratio}: |T|/μN = {m}");
            }
        }
    }
    println!("worst angle of T from Δs in steady sliding: {worst_angle:.2e} rad");
}

/// What a sphere launched along the floor did.
struct Slide {
    /// Mean deceleration along the launch direction over [0.2, 0.8] t_roll, over μg.
    along: f64,
    /// The same across it (should be 0).
    across: f64,
    /// Largest angle of T from −(contact-point velocity) over [0.05, 0.95] t_roll (rad).
    angle: f64,
    /// Largest |T|/μN − 1 over all steps.
    excess: f64,
    /// Rolling onset over 2 v₀/(7 μ g), minus 1.
    onset: f64,
    /// Mean velocity after 1.3 t_roll (see [`slide`]): speed over 5/7 v₀ minus 1, angle from the launch (rad),
    /// and the mean contact-point speed over v₀ (v = ωR: 0).
    speed: f64,
    heading: f64,
    slip: f64,
}

/// A sphere at rest on the floor (static overlap m g/K1) launched at `v0` (m/s) at `theta`
/// (rad) from the x axis, without spin; runs to 1.3 t_roll and then averages the rolling over
/// 0.3 t_roll or 20 periods of the stick's ringing, whichever is longer.
fn slide(v0: f64, theta: f64) -> Slide {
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
    let u = [theta.cos(), 0.0, theta.sin()];
    sim.set_state(&[[6.0 * d, y, 6.0 * d]], &[scale(&u, v0)], &[[0.0; 3]])
        .unwrap();
    let t_roll = 2.0 * v0 / (7.0 * mu * g);
    let dt = sim.time_step();
    // The stick rings on the tangential spring with the rotation: effective mass 2m/7.
    let kt0 = config.tangential_ratio * config.stiffness;
    let ring = 2.0 * std::f64::consts::PI * (2.0 * m / (7.0 * kt0)).sqrt();
    let steps = ((1.3 * t_roll + (0.3 * t_roll).max(20.0 * ring)) / dt) as u64;
    let (k1, k2) = ((0.2 * t_roll / dt) as u64, (0.8 * t_roll / dt) as u64);
    let (mut v1, mut v2) = ([0.0; 3], [0.0; 3]);
    let (mut worst_angle, mut worst_excess) = (0.0f64, f64::NEG_INFINITY);
    let (mut slip_prev, mut onset) = (v0, None);
    let (mut late_v, mut late_slip, mut late_n) = ([0.0; 3], 0.0, 0.0);
    let down = [0.0, -r, 0.0];
    sim.begin_run(steps).unwrap();
    for k in 1..=steps {
        sim.advance(1).unwrap();
        let v = sim.velocities()[0];
        let w = sim.angular_velocities()[0];
        // Velocity of the sphere's contact point (the floor is at rest).
        let c = [
            v[0] + cross(&w, &down)[0],
            v[1] + cross(&w, &down)[1],
            v[2] + cross(&w, &down)[2],
        ];
        let h = sim.floor_history(0).expect("on the floor");
        worst_excess = worst_excess.max(excess(&h, mu));
        let t = k as f64 * dt;
        if t > 0.05 * t_roll && t < 0.95 * t_roll {
            worst_angle = worst_angle.max(angle(&h.force, &scale(&c, -1.0)));
        }
        if k == k1 {
            v1 = v;
        }
        if k == k2 {
            v2 = v;
        }
        let along = dot(&c, &u);
        if onset.is_none() && along <= 0.0 {
            onset = Some(dt * ((k - 1) as f64 + slip_prev / (slip_prev - along)));
        }
        slip_prev = along;
        if t > 1.3 * t_roll {
            late_v = [late_v[0] + v[0], late_v[1] + v[1], late_v[2] + v[2]];
            late_slip += norm(&c);
            late_n += 1.0;
        }
    }
    let a = scale(&sub(&v2, &v1), 1.0 / ((k2 - k1) as f64 * dt * mu * g));
    let along = -dot(&a, &u);
    let across = norm(&sub(&a, &scale(&u, -along)));
    let mean_v = scale(&late_v, 1.0 / late_n);
    Slide {
        along,
        across,
        angle: worst_angle,
        excess: worst_excess,
        onset: onset.expect("rolling starts") / t_roll - 1.0,
        speed: norm(&mean_v) / (5.0 / 7.0 * v0) - 1.0,
        heading: angle(&mean_v, &u),
        slip: late_slip / late_n / v0,
    }
}

#[test]
fn oblique_slide_on_the_floor_decelerates_at_mu_g_then_rolls() {
    let config = DmdConfig::default();
    let m = mass(&config);
    let (g, mu) = (config.gravity, config.floor_friction);
    let kt0 = config.tangential_ratio * config.stiffness;
    let mut failures = Vec::new();
    for (v0, degrees) in [(0.005, 30.0), (0.05, 30.0), (0.6, 30.0), (2.0, -115.0)] {
        let s = slide(v0, f64::to_radians(degrees));
        println!(
            "v0 = {v0} m/s at {degrees}°: deceleration {:.5} μg along, {:.1e} μg across; T \
             from −slip ≤ {:.1e} rad; |T|/μN − 1 ≤ {:.1e}; onset error {:.2e}; rolling speed \
             error {:.2e}, heading {:.1e} rad, contact-point speed {:.1e} v0",
            s.along, s.across, s.angle, s.excess, s.onset, s.speed, s.heading, s.slip
        );
        // Sliding: N = m g exactly (the sphere starts at the static overlap and the floor is
        // flat), T = μN against the slip every step once loaded, so the deceleration is μg to
        // rounding; 0.5 % as the issue asks.
        let ok_deceleration = (s.along - 1.0).abs() < 5e-3 && s.across < 5e-3;
        let ok_direction = s.angle < 1e-6;
        let ok_cap = s.excess <= 1e-12;
        // Onset: 10⁻³ for the step discretisation, plus the delay of the Mindlin loading (over
        // 3μN/(2K_T0) of slip at speed v₀, the force averages about a third of μN).
        let loading = 1.5 * mu * m * g / kt0 / v0 / (2.0 * v0 / (7.0 * mu * g));
        let ok_onset = s.onset.abs() < 1e-3 + loading;
        // Rolling: the stick rings (tangential spring with rotation, amplitude ≈ μg/ω_T ≈ 10⁻⁴
        // m/s, whatever v₀); the late mean is within 10⁻³ of 5/7 v₀ and v = ωR holds on average
        // to 10⁻³ v₀ plus that ringing.
        let ringing = 2e-4 / v0;
        let ok_rolling = s.speed.abs() < 1e-3 && s.heading < 1e-3 && s.slip < 1e-3 + ringing;
        if !(ok_deceleration && ok_direction && ok_cap && ok_onset && ok_rolling) {
            failures.push((v0, degrees));
        }
    }
    assert!(
        failures.is_empty(),
        "failed (v0 m/s, direction °): {failures:?}"
    );
}

#[test]
fn spinning_ring_of_pressed_spheres_slides_at_mu_n() {
    // Four spheres on a line along x, gravity off, pressed together through the periodic
    // boundary (box 4 (1 − ε) d: every contact overlaps by ε d, N = K1 ε d, constant by
    // symmetry). All spin alike about an oblique axis in the yz plane, so every contact slides
    // with v_rel = −2R ω × x̂: the contact forces on a sphere cancel, the torques add, and each
    // spin decays at dω/dt = −2 R μ N/I (I = m d²/10) against its direction until it stops.
    let eps = 1e-4;
    let config = DmdConfig {
        particles: 4,
        gravity: 0.0,
        box_x: 4.0 * (1.0 - eps),
        box_z: 4.0,
        ..DmdConfig::default()
    };
    let mut sim = new_dmd(&config);
    let d = config.diameter;
    let r = 0.5 * d;
    let m = mass(&config);
    let inertia = m * d * d / 10.0;
    let mu = config.friction;
    let spacing = config.box_x * d / 4.0;
    let axis = {
        let a = [0.0, 0.42, -0.9];
        scale(&a, 1.0 / norm(&a))
    };
    // Slip speed 2Rω = 0.5 m/s: |Δs| ≈ 4×10⁻⁶ m per step against μN/K_T0 ≈ 2.3×10⁻⁷ m.
    let w0 = 0.5 / (2.0 * r);
    let positions: Vec<[f64; 3]> = (0..4)
        .map(|i| [(i as f64 + 0.5) * spacing, 3.0 * d, 2.0 * d])
        .collect();
    sim.set_state(&positions, &[[0.0; 3]; 4], &[scale(&axis, w0); 4])
        .unwrap();
    let normal = config.stiffness * (d - spacing);
    let rate = 2.0 * r * mu * normal / inertia;
    let t_stop = w0 / rate;
    let dt = sim.time_step();
    let steps = (1.2 * t_stop / dt) as u64;
    let (k1, k2) = ((0.2 * t_stop / dt) as u64, (0.8 * t_stop / dt) as u64);
    let (mut w1, mut w2) = (vec![[0.0; 3]; 4], vec![[0.0; 3]; 4]);
    let (mut worst_angle, mut worst_excess, mut worst_normal) = (0.0f64, f64::NEG_INFINITY, 0.0f64);
    let x = [1.0, 0.0, 0.0];
    sim.begin_run(steps).unwrap();
    for k in 1..=steps {
        sim.advance(1).unwrap();
        let w = sim.angular_velocities().to_vec();
        let v = sim.velocities().to_vec();
        let t = k as f64 * dt;
        for i in 0..4 {
            let j = (i + 1) % 4;
            let h = sim.pair_history(i, j).expect("pressed together");
            // The stored force is on the lower index; for the pair (3, 0) that is sphere 0, for
            // which the normal to its partner is −x̂.
            let (lo, hi, n) = if i < j {
                (i, j, x)
            } else {
                (j, i, scale(&x, -1.0))
            };
            worst_excess = worst_excess.max(excess(&h, mu));
            worst_normal = worst_normal.max((h.normal_old / normal - 1.0).abs());
            if t > 0.05 * t_stop && t < 0.95 * t_stop {
                // v_rel = (v_j − v_i) − R (ω_i + ω_j) × n; T on i points along it.
                let spin = [
                    w[lo][0] + w[hi][0],
                    w[lo][1] + w[hi][1],
                    w[lo][2] + w[hi][2],
                ];
                let rel = sub(&sub(&v[hi], &v[lo]), &scale(&cross(&spin, &n), r));
                let tangent = sub(&rel, &scale(&n, dot(&rel, &n)));
                worst_angle = worst_angle.max(angle(&h.force, &tangent));
            }
        }
        if k == k1 {
            w1 = w.clone();
        }
        if k == k2 {
            w2 = w.clone();
        }
    }
    let span = (k2 - k1) as f64 * dt;
    let mut worst_rate = 0.0f64;
    let mut worst_across = 0.0f64;
    for i in 0..4 {
        let a = scale(&sub(&w2[i], &w1[i]), 1.0 / (span * rate));
        let along = -dot(&a, &axis);
        worst_rate = worst_rate.max((along - 1.0).abs());
        worst_across = worst_across.max(norm(&sub(&a, &scale(&axis, -along))));
    }
    let left = sim
        .angular_velocities()
        .iter()
        .map(norm)
        .fold(0.0, f64::max)
        / w0;
    println!(
        "spin decay rate error ≤ {worst_rate:.2e} (across {worst_across:.1e}); T from slip ≤ \
         {worst_angle:.1e} rad; |T|/μN − 1 ≤ {worst_excess:.1e}; N/(K1 ε d) − 1 ≤ \
         {worst_normal:.1e}; spin left at 1.2 t_stop: {left:.1e} ω0"
    );
    // N stays K1 ε d (the ring only breathes by rounding).
    assert!(
        worst_normal < 1e-6,
        "normal force drifted by {worst_normal:.3e}"
    );
    assert!(worst_excess <= 1e-12, "|T| above μN by {worst_excess:.3e}");
    assert!(
        worst_angle < 1e-6,
        "T at {worst_angle:.3e} rad from the slip"
    );
    assert!(
        worst_rate < 5e-3 && worst_across < 5e-3,
        "spin decay rate error {worst_rate:.3e}, across {worst_across:.3e}"
    );
    // Stopped (stuck, ringing on the spring at most): a hundredth of the start.
    assert!(left < 1e-2, "spin left {left:.3e} ω0");
}
