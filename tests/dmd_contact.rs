//! The tangential law alone (docs/model.md §4 DMD 3): Walton's Mindlin-like spring at constant N,
//! loading from zero and unloading from a turning point through zero.

use tapsim_kernel::dmd::contact::{
    contact_lanes, damped, normal_force, tangential, History, Springs, LANES,
};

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

/// xorshift64 stream for the random histories below.
struct Stream(u64);

impl Stream {
    fn word(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.word() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [−1, 1).
    fn signed(&mut self) -> f64 {
        2.0 * self.unit() - 1.0
    }
    fn pick(&mut self, k: u64) -> u64 {
        self.word() % k
    }
}

/// One random contact: overlap, normal velocity, η, μ, n, Δs and a history, drawn so that every
/// case of the law comes up: fresh contacts (T = 0, also −0), T along n (dropped by the rotation),
/// T in and out of the tangent plane, Δs = 0 and Δs across the axis (along = 0), N_old = 0,
/// unloading to N = 0, both slip signs, turning points on both sides, slips large enough to
/// reverse, cross zero and slide.
fn random_contact(s: &mut Stream) -> (f64, f64, f64, f64, [f64; 3], [f64; 3], History) {
    let k1 = 2.8e5;
    let mu = [0.1, 0.5, 0.0][s.pick(3) as usize];
    // Normals: ŷ exactly (so T along n and along = 0 can be exact), or random unit vectors.
    let n = if s.pick(2) == 0 {
        [0.0, 1.0, 0.0]
    } else {
        let v = [s.signed(), s.signed(), s.signed()];
        let m = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / m, v[1] / m, v[2] / m]
    };
    let alpha = 1e-5 * (0.01 + s.unit());
    // α_max below α (loading), a little above (unloading), or far above (N = 0).
    let alpha_max = match s.pick(4) {
        0 => 0.0,
        1 => alpha * (0.5 + 0.5 * s.unit()),
        2 => alpha * (1.0 + 0.1 * s.unit()),
        _ => alpha * 20.0,
    };
    let normal_scale = k1 * alpha;
    let limit = mu * normal_scale;
    let eta = if s.pick(2) == 0 { 0.0 } else { 10.0 * s.unit() };
    let vn = 0.1 * s.signed();
    let magnitude = limit * s.unit();
    let force = match s.pick(7) {
        0 => [0.0; 3],
        1 => [-0.0, 0.0, -0.0],
        // Along n: the rotation drops it.
        2 => [magnitude * n[0], magnitude * n[1], magnitude * n[2]],
        // In the xz plane (in the tangent plane when n = ŷ), possibly on an axis.
        3 => [magnitude, 0.0, 0.0],
        4 => [0.0, 0.0, -magnitude],
        _ => [
            magnitude * s.signed(),
            magnitude * s.signed(),
            magnitude * s.signed(),
        ],
    };
    let turning = match s.pick(3) {
        0 => 0.0,
        _ => limit * s.signed(),
    };
    let normal_old = match s.pick(3) {
        0 => 0.0,
        _ => normal_scale * (0.5 + s.unit()),
    };
    let sign = if s.pick(2) == 0 { 1.0 } else { -1.0 };
    // Slips: none, along x or z only (along = 0 against an axis on the other one), or random of
    // any size up to beyond sliding.
    let size = limit / 1e5 * [1e-3, 0.1, 1.0, 3.0][s.pick(4) as usize];
    let ds = match s.pick(6) {
        0 => [0.0; 3],
        1 => [size * s.signed(), 0.0, 0.0],
        2 => [0.0, 0.0, size * s.signed()],
        _ => [size * s.signed(), size * s.signed(), size * s.signed()],
    };
    let h = History {
        alpha_max,
        force,
        turning,
        normal_old,
        sign,
    };
    (alpha, vn, eta, mu, n, ds, h)
}

#[test]
fn batched_law_matches_the_scalar_one_bit_for_bit() {
    let springs = Springs {
        k1: 2.8e5,
        k2: 2.8e5 / 0.81,
        plastic: 1.0 - 0.81,
        kt0: 1e5,
    };
    let mut s = Stream(0x2545_f491_4f6c_dd1d);
    // How often each case came up: N ≤ 0, T = 0 without slip, T = 0 with slip, T along n,
    // along = 0, N_old = 0, a slip reversal, a zero crossing while unloading, sliding.
    let mut cases = [0u32; 9];
    // 160 000 contacts, LANES at a time.
    for _ in 0..160_000 / LANES {
        let mut alpha = [0.0; LANES];
        let mut vn = [0.0; LANES];
        let mut eta = [0.0; LANES];
        let mut mu = [0.0; LANES];
        let mut n = [[0.0; 3]; LANES];
        let mut ds = [[0.0; 3]; LANES];
        let mut h = [History::FRESH; LANES];
        for l in 0..LANES {
            (alpha[l], vn[l], eta[l], mu[l], n[l], ds[l], h[l]) = random_contact(&mut s);
        }
        let mut batched = h;
        let normal = contact_lanes(&springs, &alpha, &vn, &eta, &mu, &n, &ds, &mut batched);
        for l in 0..LANES {
            let mut scalar = h[l];
            let elastic = normal_force(
                springs.k1,
                springs.k2,
                springs.plastic,
                alpha[l],
                &mut scalar.alpha_max,
            );
            let nf = damped(elastic, eta[l], vn[l]);
            tangential(&mut scalar, &n[l], &ds[l], nf, mu[l], springs.kt0);
            assert_eq!(
                (
                    normal[l].to_bits(),
                    scalar.store().map(f64::to_bits),
                    batched[l].store().map(f64::to_bits)
                ),
                (
                    nf.to_bits(),
                    scalar.store().map(f64::to_bits),
                    scalar.store().map(f64::to_bits)
                ),
                "lane {l}: {:?} {:?} {:?} {:?} gave {:?}, scalar {:?}",
                alpha[l],
                n[l],
                ds[l],
                h[l],
                batched[l],
                scalar
            );
            let t = h[l].force;
            let t2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
            let tn = t[0] * n[l][0] + t[1] * n[l][1] + t[2] * n[l][2];
            let p = [
                t[0] - tn * n[l][0],
                t[1] - tn * n[l][1],
                t[2] - tn * n[l][2],
            ];
            let p2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
            let slip = ds[l] != [0.0; 3];
            let fresh = !(t2 > 0.0 && p2 > 0.0);
            let along = ds[l][0] * p[0] + ds[l][1] * p[1] + ds[l][2] * p[2];
            let dir = 1.0f64.copysign(along);
            let on = nf > 0.0;
            let limit = mu[l] * nf;
            let m = scalar.force.iter().map(|x| x * x).sum::<f64>().sqrt();
            for (k, hit) in [
                !on,
                on && fresh && !slip,
                on && fresh && slip,
                t2 > 0.0 && p2 == 0.0,
                on && !fresh && along == 0.0,
                h[l].normal_old == 0.0,
                on && !fresh && along != 0.0 && dir != h[l].sign && scalar.sign == dir,
                on && !fresh && along != 0.0 && dir == h[l].sign && scalar.sign != dir,
                on && limit > 0.0 && (m - limit).abs() <= 1e-12 * limit,
            ]
            .into_iter()
            .enumerate()
            {
                cases[k] += u32::from(hit);
            }
        }
    }
    println!("cases: {cases:?}");
    assert!(
        cases.iter().all(|&c| c >= 1000),
        "a case rarely met: {cases:?}"
    );
}

#[test]
fn capped_force_with_a_vanishing_trial_is_zero() {
    // T_rot = −K_T0 Δs exactly (T = ¼ x̂, Δs = −¼/1024 x̂, K_T0 = 1024: all exact), decreasing
    // slip far below a turning point T* = 100, so K_T ≈ 0.15 K_T0 and the law's T (≈ 0.21 x̂)
    // exceeds μN = 0.1: the cap applies with an elastic trial of zero, whose direction is
    // undefined. T = 0 then (no NaN), in the scalar law and the batched one alike.
    let kt0 = 1024.0;
    let h = History {
        alpha_max: 1.0 / 2.8e5,
        force: [0.25, 0.0, 0.0],
        turning: 100.0,
        normal_old: 1.0,
        sign: -1.0,
    };
    let ds = [-0.25 / kt0, 0.0, 0.0];
    let mut scalar = h;
    tangential(&mut scalar, &N_HAT, &ds, 1.0, 0.1, kt0);
    assert_eq!(scalar.force.map(f64::abs), [0.0; 3], "{scalar:?}");
    let springs = Springs {
        k1: 2.8e5,
        k2: 2.8e5,
        plastic: 0.0,
        kt0,
    };
    let mut batched = [h; LANES];
    let normal = contact_lanes(
        &springs,
        &[1.0 / 2.8e5; LANES],
        &[0.0; LANES],
        &[0.0; LANES],
        &[0.1; LANES],
        &[N_HAT; LANES],
        &[ds; LANES],
        &mut batched,
    );
    for (l, b) in batched.iter().enumerate() {
        assert_eq!(normal[l], 1.0, "lane {l}");
        assert_eq!(
            b.store().map(f64::to_bits),
            scalar.store().map(f64::to_bits),
            "lane {l}"
        );
    }
}
