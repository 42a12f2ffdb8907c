//! The tangential law alone (PHYSICS.md §4 DMD 3): Walton's Mindlin-like spring at constant N,
//! loading from zero and unloading from a turning point through zero.

use tapsim_kernel::dmd::contact::{normal_force, tangential, History};

const MU: f64 = 0.5;
const NORMAL: f64 = 2.0;
const KT0: f64 = 1000.0;
const N_HAT: [f64; 3] = [0.0, 1.0, 0.0];

/// `T(s) = L [1 − (1 − 2 K_T0 s/(3 L))^(3/2)]` for a curve that ends in sliding at force L.
fn mindlin(s: f64, limit: f64) -> f64 {
    let x = (1.0 - 2.0 * KT0 * s / (3.0 * limit)).max(0.0);
    limit * (1.0 - x.powf(1.5))
}

/// Applies `steps` equal slips `ds` along x, returning T_x after each.
fn drive(h: &mut History, ds: f64, steps: usize) -> Vec<f64> {
    (0..steps)
        .map(|_| {
            tangential(h, &N_HAT, &[ds, 0.0, 0.0], NORMAL, MU, KT0);
            h.force[0]
        })
        .collect()
}

#[test]
fn monotonic_loading_follows_mindlin_curve() {
    let limit = MU * NORMAL;
    let s_full = 3.0 * limit / (2.0 * KT0);
    let steps = 20_000;
    let ds = s_full / steps as f64;
    let mut h = History::FRESH;
    let t = drive(&mut h, ds, steps + 100);
    let worst = (0..steps)
        .map(|k| (t[k] - mindlin((k + 1) as f64 * ds, limit)).abs())
        .fold(0.0f64, f64::max);
    println!(
        "Mindlin loading: worst |T − T(s)| = {:.2e} μN",
        worst / limit
    );
    // Explicit Euler in s with s_full/2e4 steps: first order, error ~1e-4 μN (largest near
    // sliding where dK/ds diverges); 1e-3 μN bounds it.
    assert!(worst < 1e-3 * limit, "worst error {worst:.3e} N");
    // Full sliding at s = 3 μN/(2 K_T0), not before.
    assert!(t[(0.99 * steps as f64) as usize] < limit);
    assert_eq!(t[steps + 50], limit);
    assert_eq!(h.turning, 0.0);
}

#[test]
fn unloading_from_turning_point_through_zero() {
    let limit = MU * NORMAL;
    // Load to T* ≈ μN/2, then reverse: with x = T* − T the curve is Mindlin's with the limit
    // μN + T*, through T = 0 (axis flip) down to T = −μN.
    let s_full = 3.0 * limit / (2.0 * KT0);
    let ds = s_full / 20_000.0;
    let mut h = History::FRESH;
    let mut t_star = 0.0;
    while t_star < 0.5 * limit {
        tangential(&mut h, &N_HAT, &[ds, 0.0, 0.0], NORMAL, MU, KT0);
        t_star = h.force[0];
    }
    let room = limit + t_star;
    let back = 3.0 * room / (2.0 * KT0);
    let steps = (back / ds) as usize;
    let t = drive(&mut h, -ds, steps + 200);
    let worst = (0..steps)
        .map(|k| {
            let x = mindlin((k + 1) as f64 * ds, room);
            (t[k] - (t_star - x)).abs()
        })
        .fold(0.0f64, f64::max);
    let crossed = t
        .iter()
        .position(|&f| f < 0.0)
        .expect("passes through zero");
    println!(
        "Mindlin unloading from T* = {:.3} μN: worst error {:.2e} μN, zero crossed at step {crossed}",
        t_star / limit,
        worst / limit
    );
    assert!(worst < 1e-3 * limit, "worst error {worst:.3e} N");
    assert_eq!(t[steps + 150], -limit);
    // The crossing was not a reversal: the turning point is still T* (now on the flipped axis).
    assert!((h.turning + t_star).abs() < 1e-12, "{}", h.turning);
}

#[test]
fn turning_point_scales_with_normal_force() {
    let mut h = History::FRESH;
    for _ in 0..10 {
        tangential(&mut h, &N_HAT, &[1e-5, 0.0, 0.0], NORMAL, MU, KT0);
    }
    tangential(&mut h, &N_HAT, &[-1e-5, 0.0, 0.0], NORMAL, MU, KT0);
    let t_star = h.turning;
    assert!(t_star > 0.0);
    tangential(&mut h, &N_HAT, &[-1e-9, 0.0, 0.0], 2.0 * NORMAL, MU, KT0);
    assert!(
        (h.turning - 2.0 * t_star).abs() < 1e-15,
        "{} vs {}",
        h.turning,
        t_star
    );
}

#[test]
fn stored_force_rotates_into_the_tangent_plane() {
    let mut h = History::FRESH;
    tangential(&mut h, &N_HAT, &[1e-5, 0.0, 0.0], NORMAL, MU, KT0);
    let before = h.force[0];
    // The normal tilts by 45° towards x: T must lie in the new plane with its magnitude kept.
    let n = [
        std::f64::consts::FRAC_1_SQRT_2,
        std::f64::consts::FRAC_1_SQRT_2,
        0.0,
    ];
    tangential(&mut h, &n, &[0.0; 3], NORMAL, MU, KT0);
    let m = h.force.iter().map(|x| x * x).sum::<f64>().sqrt();
    let along = h.force[0] * n[0] + h.force[1] * n[1];
    assert!(
        (m - before).abs() < 1e-15 && along.abs() < 1e-15,
        "{:?}",
        h.force
    );
}

#[test]
fn walton_braun_unloads_along_k2() {
    let (k1, e) = (2.8e5, 0.9);
    let k2 = k1 / (e * e);
    let plastic = 1.0 - k1 / k2;
    let mut amax = 0.0;
    let peak = normal_force(k1, k2, plastic, 1e-4, &mut amax);
    assert_eq!(peak, k1 * 1e-4);
    let half = normal_force(k1, k2, plastic, 0.5e-4, &mut amax);
    assert!((half - k2 * (0.5e-4 - (1.0 - e * e) * 1e-4)).abs() < 1e-9);
    // Reloading below α_max stays on K2, beyond it continues along K1.
    let beyond = normal_force(k1, k2, plastic, 1.2e-4, &mut amax);
    assert_eq!(beyond, k1 * 1.2e-4);
    assert_eq!(amax, 1.2e-4);
}
