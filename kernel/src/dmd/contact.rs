//! The contact laws of docs/model.md §2 as pure functions of a contact's history, so each can be
//! tested alone: Walton–Braun normal springs, the optional normal dashpot, and Walton's
//! Mindlin-like tangential spring with turning points.
//!
//! Conventions: `n` is the unit normal from sphere i to its partner j (for the floor, j is the
//! floor and `n = −ŷ`); the overlap α > 0 in contact; the tangential force `T` is the force *on i*
//! (on j it is −T), built from the tangential displacement `Δs` of j's contact point relative to
//! i's. The normal force magnitude N ≥ 0 pushes i along −n.

use super::pair::{Fx, Ux, W};

/// History of one contact, kept while α > 0 and deleted when α ≤ 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct History {
    /// Largest overlap α_max reached so far, in m.
    pub alpha_max: f64,
    /// Tangential force T on i, in N (a vector in the tangent plane).
    pub force: [f64; 3],
    /// Turning point T* along the current slip axis, in N.
    pub turning: f64,
    /// Normal force at the previous update (N_old), in N.
    pub normal_old: f64,
    /// Direction of the last slip along the axis: +1 increasing, −1 decreasing.
    pub sign: f64,
}

impl History {
    /// The history of a contact just created: no overlap yet, no tangential force, loading.
    pub const FRESH: History = History {
        alpha_max: 0.0,
        force: [0.0; 3],
        turning: 0.0,
        normal_old: 0.0,
        sign: 1.0,
    };

    /// Number of `f64` a history takes in storage.
    pub const FLOATS: usize = 7;

    /// The history stored in `a` (layout: α_max, T, T*, N_old, sign).
    #[inline]
    pub fn load(a: &[f64; 7]) -> History {
        History {
            alpha_max: a[0],
            force: [a[1], a[2], a[3]],
            turning: a[4],
            normal_old: a[5],
            sign: a[6],
        }
    }

    /// The storage form of this history (see [`History::load`]).
    #[inline]
    pub const fn store(&self) -> [f64; 7] {
        [
            self.alpha_max,
            self.force[0],
            self.force[1],
            self.force[2],
            self.turning,
            self.normal_old,
            self.sign,
        ]
    }
}

/// Walton–Braun normal force for overlap `alpha` (m), updating `alpha_max`:
/// `α_max ← max(α_max, α)`, `α0 = plastic · α_max` with `plastic = 1 − K1/K2`,
/// `F = max(0, min(K1 α, K2 (α − α0)))` (N). Loading runs along K1, unloading and reloading below
/// α_max along K2 (lossless); the force ends at the residual overlap α0 = (1 − e²) α_max.
#[inline]
pub fn normal_force(k1: f64, k2: f64, plastic: f64, alpha: f64, alpha_max: &mut f64) -> f64 {
    if alpha > *alpha_max {
        *alpha_max = alpha;
    }
    let alpha0 = plastic * *alpha_max;
    let f = (k1 * alpha).min(k2 * (alpha - alpha0));
    f.max(0.0)
}

/// Elastic energy recoverable from the normal spring (J): `½ K2 (α − α0)²` above α0, else 0. On
/// the loading line it is e² times the work done, the rest being what unloading will dissipate.
#[inline]
pub fn normal_energy(k2: f64, plastic: f64, alpha: f64, alpha_max: f64) -> f64 {
    let x = alpha - plastic * alpha_max.max(alpha);
    if x > 0.0 {
        0.5 * k2 * x * x
    } else {
        0.0
    }
}

/// Normal force with the optional dashpot: `max(0, F_el − η v_n)`, `v_n = (v_j − v_i)·n`
/// (negative while approaching). With η = 0 this is `elastic` unchanged.
#[inline]
pub fn damped(elastic: f64, eta: f64, normal_velocity: f64) -> f64 {
    if eta == 0.0 {
        elastic
    } else {
        (elastic - eta * normal_velocity).max(0.0)
    }
}

#[inline]
fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Walton's Mindlin-like tangential spring: one update of `h` for the tangential displacement
/// `ds` (m, in the tangent plane of `n`), normal force `normal` (N), friction `mu` and initial
/// stiffness `kt0` (N/m). `h.normal_old` becomes `normal`.
///
/// Along the slip axis (the direction of T; of `ds` when T = 0), with T* the turning point:
/// increasing slip `K_T = K_T0 (1 − (T − T*)/(μN − T*))^(1/3)`, decreasing slip
/// `K_T = K_T0 (1 − (T* − T)/(μN + T*))^(1/3)` (bases clamped to [0, 1]; a denominator ≤ 0 is
/// full sliding, K_T = 0). Across the axis the stiffness is K_T0. Then |T| ≤ μN (sliding): a
/// capped T has magnitude μN and the direction of the elastic trial `T_rot + K_T0 Δs` (T_rot the
/// rotated T; T = 0 where that trial is 0), which keeps it against the slip in sustained sliding.
///
/// Order and corner cases (docs/model.md §2): T is first rotated into the current tangent plane
/// keeping its magnitude; T* is scaled by N/N_old (left unchanged when N_old = 0); N = 0 forces
/// T = 0; a reversal of the slip direction sets T* to the current T; when T passes through zero
/// while unloading the axis flips, and T* and the stored slip sign are negated (so the crossing is
/// not taken for a reversal).
pub fn tangential(h: &mut History, n: &[f64; 3], ds: &[f64; 3], normal: f64, mu: f64, kt0: f64) {
    let t = &mut h.force;
    // Rotate T into the tangent plane keeping its magnitude: the slip axis is the direction of
    // T's in-plane part p, and |T| is reused as the rotated magnitude (no second norm).
    let t2 = dot(t, t);
    let (mut tmag, mut axis) = (0.0, [0.0; 3]);
    if t2 > 0.0 {
        let tn = dot(t, n);
        let p = [t[0] - tn * n[0], t[1] - tn * n[1], t[2] - tn * n[2]];
        let p2 = dot(&p, &p);
        if p2 > 0.0 {
            tmag = libm::sqrt(t2);
            let inv = 1.0 / libm::sqrt(p2);
            axis = [p[0] * inv, p[1] * inv, p[2] * inv];
        } else {
            *t = [0.0; 3];
        }
    }
    if h.normal_old > 0.0 {
        h.turning *= normal / h.normal_old;
    }
    h.normal_old = normal;
    if normal <= 0.0 {
        *t = [0.0; 3];
        return;
    }
    let limit = mu * normal;
    if tmag == 0.0 {
        // No force yet: the slip axis is the direction of Δs, all of Δs is along it, loading.
        let s2 = dot(ds, ds);
        if s2 == 0.0 {
            return;
        }
        if h.sign < 0.0 {
            h.turning = 0.0;
            h.sign = 1.0;
        }
        let k = stiffness(kt0, -h.turning, limit - h.turning);
        *t = [k * ds[0], k * ds[1], k * ds[2]];
    } else {
        // Along the axis (p/|p|) the law, across it K_T0: with `across = Δs − along·axis`,
        // T = scalar·axis + K_T0·across = K_T0·Δs + (scalar − K_T0·along)·axis.
        let along = dot(ds, &axis);
        // Written as selects, not branches: the slip direction of a ringing bed is a coin toss.
        let dir = 1.0f64.copysign(along);
        let reversal = along != 0.0 && dir != h.sign;
        // Increasing slip (sign +1): (T − T*)/(μN − T*); decreasing (−1): (T* − T)/(μN + T*).
        // Without a reversal this needs only the old sign and turning point, not `along`, so
        // the root runs alongside the projection onto the axis; after a reversal T* = |T|, the
        // base is exactly 1 and K_T = K_T0 (0 if there is no room, μN − sign·|T| ≤ 0).
        let sg = h.sign;
        let same = stiffness(kt0, sg * (tmag - h.turning), limit - sg * h.turning);
        let reversed = if limit - dir * tmag > 0.0 { kt0 } else { 0.0 };
        h.turning = if reversal { tmag } else { h.turning };
        h.sign = if reversal { dir } else { h.sign };
        let k = if along == 0.0 {
            0.0
        } else if reversal {
            reversed
        } else {
            same
        };
        let scalar = tmag + k * along;
        if scalar < 0.0 {
            // Through zero while unloading: the same physical slip now loads along −axis
            // (scalar·axis, hence T, is unchanged by the flip).
            h.turning = -h.turning;
            h.sign = -h.sign;
        }
        let c = scalar - kt0 * along;
        *t = [
            kt0 * ds[0] + c * axis[0],
            kt0 * ds[1] + c * axis[1],
            kt0 * ds[2] + c * axis[2],
        ];
    }
    // Sliding: |T| ≤ μN, compared squared (the root only when the cap applies). The capped T
    // takes its direction from the elastic trial T_rot + K_T0 Δs, not from the law's T: with
    // K_T = 0 along the axis and K_T0 across it, the law's T swings past the slip direction
    // once K_T0 |Δs| > 2μN and a misalignment grows each step (docs/model.md §2). Where the
    // trial vanishes (T_rot = −K_T0 Δs exactly) T = 0: its squared norm is floored at the
    // smallest normal double, so there is no 0/0.
    let m2 = dot(t, t);
    if m2 > limit * limit {
        let trial = [
            tmag * axis[0] + kt0 * ds[0],
            tmag * axis[1] + kt0 * ds[1],
            tmag * axis[2] + kt0 * ds[2],
        ];
        let s = limit / libm::sqrt(dot(&trial, &trial).max(f64::MIN_POSITIVE));
        *t = [trial[0] * s, trial[1] * s, trial[2] * s];
    }
}

/// `K_T0 (1 − travelled/room)^(1/3)`, base clamped to [0, 1]; `room ≤ 0` is full sliding.
/// Branch-free: the root is always taken (of 1 where the base is 0 or undefined) and the result
/// selected (+0 where not positive; `kt0 > 0`).
#[inline]
fn stiffness(kt0: f64, travelled: f64, room: f64) -> f64 {
    let base = (1.0 - travelled / room).clamp(0.0, 1.0);
    let positive = (base > 0.0) & (room > 0.0);
    let root = cube_root(if positive { base } else { 1.0 });
    // The result selected by a factor 1 or 0 (exact: kt0 · root is finite and positive), not
    // by a select, which LLVM turns into a branch around the root.
    (kt0 * root) * f64::from(u8::from(positive))
}

/// Binomial coefficients of (1 + t)^(1/3), t¹ to t⁶ (the cube root's series).
const SERIES: [f64; 6] = [
    1.0 / 3.0,
    -1.0 / 9.0,
    5.0 / 81.0,
    -10.0 / 243.0,
    22.0 / 729.0,
    -154.0 / 6561.0,
];

/// Cells per factor of 2 of the cube-root table.
const CELLS: usize = 128;

/// For r = 0, 1, 2 and cell k, the centre c = 2^r (1 + (k + ½)/128): `[1/c, c^(1/3)]`.
static CUBE_ROOT_TABLE: [[f64; 2]; 3 * CELLS] = cube_root_table();

/// Builds [`CUBE_ROOT_TABLE`] at compile time (Newton on y³ = c, converged).
const fn cube_root_table() -> [[f64; 2]; 3 * CELLS] {
    let mut t = [[0.0; 2]; 3 * CELLS];
    let mut r = 0;
    while r < 3 {
        let mut k = 0;
        while k < CELLS {
            let c = (1u32 << r) as f64 * (1.0 + (k as f64 + 0.5) / CELLS as f64);
            let mut y = 1.5;
            let mut i = 0;
            while i < 40 {
                y -= (y * y * y - c) / (3.0 * y * y);
                i += 1;
            }
            t[r * CELLS + k] = [1.0 / c, y];
            k += 1;
        }
        r += 1;
    }
    t
}

/// Cube root of a positive `x`, within 3 ulp of the correctly rounded one (2×10⁷ random
/// arguments over [2⁻⁵³, 1) and all exponents down to 2⁻⁵²; the unit test checks 2×10⁵ of them),
/// in plain f64 arithmetic with a short dependent chain: x = 2^(3q + r) m, a table of 3 × 128
/// cells over 2^r m ∈ [1, 8) gives a cell centre c with 1/c and c^(1/3), and
/// (1 + t)^(1/3), t = 2^r m/c − 1 (|t| ≤ 2⁻⁸), is its binomial series to t⁶ (remainder below
/// 2⁻⁵⁸). ≈ 30 instructions and ≈ 40 cycles of latency against ≈ 135 instructions for libm's
/// correctly rounded `cbrt`. Only for positive normal finite `x`, unchecked: the stiffness
/// passes its base 1 − q ≥ 2⁻⁵³ (or 1 where the root is not used).
#[inline(always)]
fn cube_root(x: f64) -> f64 {
    let [c1, c2, c3, c4, c5, c6] = SERIES;
    let bits = x.to_bits();
    // Biased exponent E = 3q + r, so x = 2^(3 (q − 341) + r) m.
    let biased = bits >> 52;
    let q = biased / 3;
    let r = biased - 3 * q;
    let mantissa = bits & ((1 << 52) - 1);
    let u = f64::from_bits(mantissa | ((1023 + r) << 52));
    let [inv_c, root_c] = CUBE_ROOT_TABLE[r as usize * CELLS + (mantissa >> 45) as usize];
    let t = u * inv_c - 1.0;
    // Estrin's scheme, small terms first.
    let t2 = t * t;
    let t4 = t2 * t2;
    let small = t2 * (c2 + t * c3) + t4 * ((c4 + t * c5) + t2 * c6);
    let series = 1.0 + (t * c1 + small);
    let scale = f64::from_bits((q + 1023 - 341) << 52);
    (root_c * scale) * series
}

/// Contacts [`contact_lanes`] takes at once (the batched law itself runs over a whole batch,
/// two lanes at a time, or four where the build has AVX2).
pub const LANES: usize = 4;

/// Contacts a [`Lanes`] holds: a multiple of [`LANES`] (and so of [`W`]), and room for a
/// particle's 64 pair contacts (the most [`crate::dmd::DmdConfig::contact_capacity`] allows) and
/// its floor contact.
pub(crate) const BATCH: usize = 96;
const _: () = assert!(BATCH.is_multiple_of(W) && LANES.is_multiple_of(W));

/// The spring constants of the normal and tangential laws (per step, shared by every lane).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Springs {
    /// Loading stiffness K1 (N/m).
    pub k1: f64,
    /// Unloading stiffness K2 (N/m).
    pub k2: f64,
    /// `1 − K1/K2`.
    pub plastic: f64,
    /// Initial tangential stiffness K_T0 (N/m).
    pub kt0: f64,
}

/// [`BATCH`] contacts' inputs and histories as a structure of arrays: the force pass gathers
/// contacts into it, [`Lanes::evaluate`] runs the whole contact law on every lane at once, stage
/// by stage and without a branch, and the pass scatters the results. Lane by lane it does exactly
/// the floating-point operations of [`normal_force`], [`damped`] and [`tangential`], so the
/// results are the same bits (checked against them in `tests/dmd_contact.rs`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Lanes {
    /// Overlap α (m).
    pub alpha: [f64; BATCH],
    /// Normal velocity v_n (m/s) for the dashpot.
    pub vn: [f64; BATCH],
    /// Dashpot coefficient η (0: none).
    pub eta: [f64; BATCH],
    /// Friction coefficient μ.
    pub mu: [f64; BATCH],
    /// Unit normal, by component.
    pub n: [[f64; BATCH]; 3],
    /// Tangential displacement Δs, by component.
    pub ds: [[f64; BATCH]; 3],
    /// History: α_max.
    pub alpha_max: [f64; BATCH],
    /// History: T, by component.
    pub t: [[f64; BATCH]; 3],
    /// History: T*.
    pub turning: [f64; BATCH],
    /// History: N_old.
    pub normal_old: [f64; BATCH],
    /// History: slip sign.
    pub sign: [f64; BATCH],
    /// Result: the normal force N (damped).
    pub normal: [f64; BATCH],
    /// The law's intermediates between its stages.
    work: Stages,
}

/// Intermediates of [`Lanes::evaluate`], lane by lane.
#[derive(Clone, Copy, Debug)]
struct Stages {
    /// |T| rotated into the tangent plane (0: no force yet).
    tmag: [f64; BATCH],
    /// The slip axis, by component.
    axis: [[f64; BATCH]; 3],
    /// T* scaled by N/N_old.
    turning1: [f64; BATCH],
    /// That T* for a fresh contact (0 after decreasing slip).
    turning2: [f64; BATCH],
    /// μN.
    limit: [f64; BATCH],
    /// Δs along the axis.
    along: [f64; BATCH],
    /// The stiffness's arguments and the stiffness.
    travelled: [f64; BATCH],
    room: [f64; BATCH],
    k: [f64; BATCH],
    /// The elastic trial T_rot + K_T0 Δs, by component, and μN/|trial| (the factor of a capped
    /// T).
    trial: [[f64; BATCH]; 3],
    slide: [f64; BATCH],
}

impl Lanes {
    /// All lanes zero (a lane's values only matter once a contact has been gathered into it).
    pub const ZERO: Lanes = Lanes {
        alpha: [0.0; BATCH],
        vn: [0.0; BATCH],
        eta: [0.0; BATCH],
        mu: [0.0; BATCH],
        n: [[0.0; BATCH]; 3],
        ds: [[0.0; BATCH]; 3],
        alpha_max: [0.0; BATCH],
        t: [[0.0; BATCH]; 3],
        turning: [0.0; BATCH],
        normal_old: [0.0; BATCH],
        sign: [0.0; BATCH],
        normal: [0.0; BATCH],
        work: Stages {
            tmag: [0.0; BATCH],
            axis: [[0.0; BATCH]; 3],
            turning1: [0.0; BATCH],
            turning2: [0.0; BATCH],
            limit: [0.0; BATCH],
            along: [0.0; BATCH],
            travelled: [0.0; BATCH],
            room: [0.0; BATCH],
            k: [0.0; BATCH],
            trial: [[0.0; BATCH]; 3],
            slide: [0.0; BATCH],
        },
    };

    /// Puts a contact's inputs and history into lane `l`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn set(
        &mut self,
        l: usize,
        alpha: f64,
        vn: f64,
        eta: f64,
        mu: f64,
        n: &[f64; 3],
        ds: &[f64; 3],
        h: &[f64; 7],
    ) {
        self.eta[l] = eta;
        self.mu[l] = mu;
        self.set_kinematics(l, alpha, vn, n, ds, h);
    }

    /// [`Lanes::set`] but for η and μ (which the pairs share, set once for all lanes).
    #[inline(always)]
    pub fn set_kinematics(
        &mut self,
        l: usize,
        alpha: f64,
        vn: f64,
        n: &[f64; 3],
        ds: &[f64; 3],
        h: &[f64; 7],
    ) {
        self.alpha[l] = alpha;
        self.vn[l] = vn;
        for a in 0..3 {
            self.n[a][l] = n[a];
            self.ds[a][l] = ds[a];
            self.t[a][l] = h[1 + a];
        }
        self.alpha_max[l] = h[0];
        self.turning[l] = h[4];
        self.normal_old[l] = h[5];
        self.sign[l] = h[6];
    }

    /// Lane `l`'s history in storage form (see [`History::load`]).
    #[inline(always)]
    pub fn history(&self, l: usize) -> [f64; 7] {
        [
            self.alpha_max[l],
            self.t[0][l],
            self.t[1][l],
            self.t[2][l],
            self.turning[l],
            self.normal_old[l],
            self.sign[l],
        ]
    }

    /// The pair lanes' inputs from the force pass's gathering, on the first `len` lanes: lane
    /// `l` is the pair of particles `i[l]` and `j[l]` (separation `s`, its length `dist` and
    /// `inv` = 1/`dist`), its history the old slot `src[l]` of `history` (fresh where that is
    /// past the end). Sets α = d − |s|, the unit normal n = s/|s| (ŷ where |s| = 0), the normal
    /// velocity v_n = (v_j − v_i)·n and the slip Δs = (v_rel − v_n n − R (ω_i + ω_j) × n)·`slip_dt`
    /// from the half-step velocities `half` (v, then ω), and the history; η and μ are left as
    /// they are. Packed ([`W`] lanes, the velocities and histories gathered into registers), with
    /// the scalar operations' order lane by lane.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn kinematics(
        &mut self,
        len: usize,
        (diameter, r, slip_dt): (f64, f64, f64),
        half: &[[f64; 6]],
        history: &[[f64; 7]],
        s: &[[f64; BATCH]; 3],
        (dist, inv): (&[f64; BATCH], &[f64; BATCH]),
        (i, j, src): (&[u32; BATCH], &[u32; BATCH], &[u32; BATCH]),
    ) {
        const FRESH: [f64; 7] = History::FRESH.store();
        let len = len.min(BATCH);
        // Cut to indices below `u32::MAX`, so that a new contact's `src` is past its end: one
        // bounds test selects the history.
        let history = &history[..history.len().min(u32::MAX as usize)];
        let (zero, one) = (Fx::splat(0.0), Fx::splat(1.0));
        let (diameter, r, slip_dt) = (Fx::splat(diameter), Fx::splat(r), Fx::splat(slip_dt));
        for b in 0..len.div_ceil(W).min(BATCH / W) {
            let o = W * b;
            let h: [&[f64; 7]; W] =
                core::array::from_fn(|l| history.get(src[o + l] as usize).unwrap_or(&FRESH));
            let field = |c: usize| Fx::from_array(core::array::from_fn(|l| h[l][c]));
            field(0).store(&mut self.alpha_max, o);
            for a in 0..3 {
                field(1 + a).store(&mut self.t[a], o);
            }
            field(4).store(&mut self.turning, o);
            field(5).store(&mut self.normal_old, o);
            field(6).store(&mut self.sign, o);
            let d = Fx::load(dist, o);
            (diameter - d).store(&mut self.alpha, o);
            let inv = Fx::load(inv, o);
            let sep = load3(s, o);
            let apart = d.gt(zero);
            let n = [
                apart.or_zero(sep[0] * inv),
                apart.select(sep[1] * inv, one),
                apart.or_zero(sep[2] * inv),
            ];
            let vi: [&[f64; 6]; W] = core::array::from_fn(|l| &half[i[o + l] as usize]);
            let vj: [&[f64; 6]; W] = core::array::from_fn(|l| &half[j[o + l] as usize]);
            let at =
                |v: &[&[f64; 6]; W], c: usize| Fx::from_array(core::array::from_fn(|l| v[l][c]));
            let omega = [
                at(&vi, 3) + at(&vj, 3),
                at(&vi, 4) + at(&vj, 4),
                at(&vi, 5) + at(&vj, 5),
            ];
            let spin = [
                omega[1] * n[2] - omega[2] * n[1],
                omega[2] * n[0] - omega[0] * n[2],
                omega[0] * n[1] - omega[1] * n[0],
            ];
            let dv = [
                at(&vj, 0) - at(&vi, 0),
                at(&vj, 1) - at(&vi, 1),
                at(&vj, 2) - at(&vi, 2),
            ];
            let vn = dotx(&dv, &n);
            vn.store(&mut self.vn, o);
            // The tangential part of v_rel = dv − R (ω_i + ω_j) × n: the spin term is already
            // in the tangent plane, so only dv loses its normal part.
            for a in 0..3 {
                n[a].store(&mut self.n[a], o);
                (((dv[a] - vn * n[a]) - r * spin[a]) * slip_dt).store(&mut self.ds[a], o);
            }
        }
    }

    /// Lane `l`'s tangential force T.
    #[inline(always)]
    pub fn force(&self, l: usize) -> [f64; 3] {
        [self.t[0][l], self.t[1][l], self.t[2][l]]
    }

    /// The contact law on the first `len` lanes (rounded up to a whole pair):
    /// [`normal_force`] (updating α_max), [`damped`] (the result in `normal`), then
    /// [`tangential`] (updating the history). Every case of the scalar law is computed and the
    /// lane's own selected by a mask; each stage runs over all lanes before the next, its
    /// intermediates kept in [`Stages`], so the lanes' long chains (roots, divisions, the cube
    /// root) overlap instead of following each other.
    pub fn evaluate(&mut self, s: &Springs, len: usize) {
        let blocks = len.div_ceil(W).min(BATCH / W);
        for b in 0..blocks {
            self.rotate(s, W * b);
        }
        for b in 0..blocks {
            let o = W * b;
            let w = &mut self.work;
            let k = stiffnessx(
                Fx::splat(s.kt0),
                Fx::load(&w.travelled, o),
                Fx::load(&w.room, o),
            );
            k.store(&mut w.k, o);
            // μN/|trial|, its squared norm floored (a zero trial gives T = 0, see `tangential`).
            let trial = load3(&w.trial, o);
            let q2 = dotx(&trial, &trial).max(Fx::splat(f64::MIN_POSITIVE));
            (Fx::load(&w.limit, o) / q2.sqrt()).store(&mut w.slide, o);
        }
        for b in 0..blocks {
            self.update(s, W * b);
        }
    }

    /// Lanes `o` to `o + W − 1`: the normal force and dashpot; T rotated into the tangent plane (its
    /// magnitude, the axis, T zeroed where it was along n); the turning point scaled by N/N_old;
    /// the projection of Δs on the axis and the arguments of the one stiffness a lane needs.
    #[inline(always)]
    fn rotate(&mut self, s: &Springs, o: usize) {
        let (zero, one) = (Fx::splat(0.0), Fx::splat(1.0));
        let alpha = Fx::load(&self.alpha, o);
        let old = Fx::load(&self.alpha_max, o);
        // `alpha > old ? alpha : old`, as the scalar law's `if`.
        let amax = alpha.max(old);
        amax.store(&mut self.alpha_max, o);
        let elastic = (Fx::splat(s.k1) * alpha)
            .min(Fx::splat(s.k2) * (alpha - Fx::splat(s.plastic) * amax))
            .max(zero);
        let eta = Fx::load(&self.eta, o);
        let damped = (elastic - eta * Fx::load(&self.vn, o)).max(zero);
        let normal = eta.eq(zero).select(elastic, damped);
        normal.store(&mut self.normal, o);
        let t = load3(&self.t, o);
        let n = load3(&self.n, o);
        let t2 = dotx(&t, &t);
        let tn = dotx(&t, &n);
        let q = [t[0] - tn * n[0], t[1] - tn * n[1], t[2] - tn * n[2]];
        let p2 = dotx(&q, &q);
        let (rt, rp) = (t2.sqrt(), p2.sqrt());
        let has = t2.gt(zero) & p2.gt(zero);
        let zeroed = has.and_not(t2.gt(zero));
        let inv = one / rp;
        let tmag = has.or_zero(rt);
        let axis = [
            has.or_zero(q[0] * inv),
            has.or_zero(q[1] * inv),
            has.or_zero(q[2] * inv),
        ];
        for (a, &t) in t.iter().enumerate() {
            zeroed.zero_or(t).store(&mut self.t[a], o);
        }
        let nold = Fx::load(&self.normal_old, o);
        let turning = Fx::load(&self.turning, o);
        let tr = nold.gt(zero).select(turning * (normal / nold), turning);
        let lim = Fx::load(&self.mu, o) * normal;
        let sign = Fx::load(&self.sign, o);
        // Fresh (T = 0): a decreasing sign restarts loading from T* = 0.
        let tr2 = sign.lt(zero).zero_or(tr);
        let ds = load3(&self.ds, o);
        let al = dotx(&ds, &axis);
        let fresh = tmag.eq(zero);
        let kt0 = Fx::splat(s.kt0);
        let trial = [
            tmag * axis[0] + kt0 * ds[0],
            tmag * axis[1] + kt0 * ds[1],
            tmag * axis[2] + kt0 * ds[2],
        ];
        let w = &mut self.work;
        tmag.store(&mut w.tmag, o);
        for (a, &x) in trial.iter().enumerate() {
            x.store(&mut w.trial[a], o);
        }
        for (a, &x) in axis.iter().enumerate() {
            x.store(&mut w.axis[a], o);
        }
        tr.store(&mut w.turning1, o);
        tr2.store(&mut w.turning2, o);
        lim.store(&mut w.limit, o);
        al.store(&mut w.along, o);
        fresh
            .select(-tr2, sign * (tmag - tr))
            .store(&mut w.travelled, o);
        fresh
            .select(lim - tr2, lim - sign * tr)
            .store(&mut w.room, o);
    }

    /// Lanes `o` to `o + W − 1`: T on both paths (fresh, and along the axis with its reversal and zero
    /// crossing), selected, capped at μN; the new history.
    #[inline(always)]
    fn update(&mut self, s: &Springs, o: usize) {
        let (zero, one) = (Fx::splat(0.0), Fx::splat(1.0));
        let kt0 = Fx::splat(s.kt0);
        let w = &self.work;
        let (al, tm, k, lim) = (
            Fx::load(&w.along, o),
            Fx::load(&w.tmag, o),
            Fx::load(&w.k, o),
            Fx::load(&w.limit, o),
        );
        let (turning1, turning2) = (Fx::load(&w.turning1, o), Fx::load(&w.turning2, o));
        let axis = load3(&w.axis, o);
        let d = al.sign_one();
        let sign = Fx::load(&self.sign, o);
        let ds = load3(&self.ds, o);
        let reversal = al.ne(zero) & d.ne(sign);
        let reversed = (lim - d * tm).gt(zero).or_zero(kt0);
        let kk = al.eq(zero).zero_or(reversal.select(reversed, k));
        let scalar = tm + kk * al;
        let flip = scalar.lt(zero);
        let tr3 = reversal.select(tm, turning1);
        let sg3 = reversal.select(d, sign);
        let turning3 = flip.negate(tr3);
        let sign3 = flip.negate(sg3);
        let c = scalar - kt0 * al;
        let fresh = tm.eq(zero);
        let f = [
            fresh.select(k * ds[0], kt0 * ds[0] + c * axis[0]),
            fresh.select(k * ds[1], kt0 * ds[1] + c * axis[1]),
            fresh.select(k * ds[2], kt0 * ds[2] + c * axis[2]),
        ];
        let m2 = dotx(&f, &f);
        // Capped, T is μN along the elastic trial T_rot + K_T0 Δs (`slide` = μN/|trial|), else
        // the law's T. A bit-mask select: no branch on `cap` (a third of a ringing bed's
        // contacts slide: a coin toss).
        let cap = m2.gt(lim * lim);
        let trial = load3(&w.trial, o);
        let slide = Fx::load(&w.slide, o);
        let normal = Fx::load(&self.normal, o);
        let still = fresh & dotx(&ds, &ds).eq(zero);
        let off = normal.le(zero);
        // N ≤ 0: T = 0; fresh without slip: T as rotated; else the new T.
        let kept = load3(&self.t, o);
        for a in 0..3 {
            let capped = cap.select(trial[a] * slide, f[a]);
            let out = off.zero_or(still.select(kept[a], capped));
            out.store(&mut self.t[a], o);
        }
        let tr_new = fresh.select(turning2, turning3);
        let sg_new = fresh.select(sign.lt(zero).select(one, sign), sign3);
        let kept_history = off | still;
        kept_history
            .select(turning1, tr_new)
            .store(&mut self.turning, o);
        kept_history.select(sign, sg_new).store(&mut self.sign, o);
        normal.store(&mut self.normal_old, o);
    }
}

/// `√r2` and `1/√r2` into `dist` and `inv` on the first `len` lanes (rounded up to a whole block
/// of [`W`]): the pair kinematics' root and reciprocal, packed (the same bits as `libm::sqrt` and
/// `1.0 / x` lane by lane).
#[inline(always)]
pub(crate) fn distances(
    r2: &[f64; BATCH],
    dist: &mut [f64; BATCH],
    inv: &mut [f64; BATCH],
    len: usize,
) {
    let one = Fx::splat(1.0);
    for b in 0..len.div_ceil(W).min(BATCH / W) {
        let d = Fx::load(r2, W * b).sqrt();
        d.store(dist, W * b);
        (one / d).store(inv, W * b);
    }
}

/// Lanes `o` to `o + W − 1` of three components.
#[inline(always)]
fn load3(a: &[[f64; BATCH]; 3], o: usize) -> [Fx; 3] {
    [Fx::load(&a[0], o), Fx::load(&a[1], o), Fx::load(&a[2], o)]
}

/// [`dot`] on [`W`] lanes.
#[inline(always)]
fn dotx(a: &[Fx; 3], b: &[Fx; 3]) -> Fx {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// [`stiffness`] on [`W`] lanes.
#[inline(always)]
fn stiffnessx(kt0: Fx, travelled: Fx, room: Fx) -> Fx {
    let (zero, one) = (Fx::splat(0.0), Fx::splat(1.0));
    // `max(0)` then `min(1)` for the scalar `clamp(0, 1)`: they differ only where the base is
    // −0 or NaN (0 here, kept there), which are not positive either way; every result is the
    // same.
    let base = (one - travelled / room).max(zero).min(one);
    let positive = base.gt(zero) & room.gt(zero);
    let root = cube_rootx(positive.select(base, one));
    positive.or_zero(kt0 * root)
}

/// [`cube_root`] on [`W`] lanes (the same operations; q = E/3 as (683 E) >> 11, exact for E < 2¹¹).
#[inline(always)]
fn cube_rootx(x: Fx) -> Fx {
    let [c1, c2, c3, c4, c5, c6] = SERIES.map(Fx::splat);
    let bits = x.bits();
    let biased = bits.shr::<52>();
    let q = biased.mul(Ux::splat(683)).shr::<11>();
    let r = biased.sub(q.mul(Ux::splat(3)));
    let mantissa = bits & Ux::splat((1 << 52) - 1);
    let u = Fx::from_bits(mantissa | r.add(Ux::splat(1023)).shl::<52>());
    let cell = r.shl::<7>().add(mantissa.shr::<45>()).to_array();
    // The table lookups stay one lane at a time (a gather would need AVX2 and is no faster).
    let e: [[f64; 2]; W] =
        core::array::from_fn(|l| CUBE_ROOT_TABLE[(cell[l] as usize).min(3 * CELLS - 1)]);
    let inv_c = Fx::from_array(core::array::from_fn(|l| e[l][0]));
    let root_c = Fx::from_array(core::array::from_fn(|l| e[l][1]));
    let t = u * inv_c - Fx::splat(1.0);
    let t2 = t * t;
    let t4 = t2 * t2;
    let small = t2 * (c2 + t * c3) + t4 * ((c4 + t * c5) + t2 * c6);
    let series = Fx::splat(1.0) + (t * c1 + small);
    let scale = Fx::from_bits(q.add(Ux::splat(1023 - 341)).shl::<52>());
    (root_c * scale) * series
}

/// The contact law on [`LANES`] contacts at once, through the force pass's batched law: for
/// each lane, [`normal_force`] on `alpha` updating `h.alpha_max`, [`damped`] with `eta` and
/// `vn`, then [`tangential`] with that normal force, `mu` and `n`, `ds`; returns the normal
/// forces. The same bits as the scalar functions lane by lane.
#[allow(clippy::too_many_arguments)]
pub fn contact_lanes(
    springs: &Springs,
    alpha: &[f64; LANES],
    vn: &[f64; LANES],
    eta: &[f64; LANES],
    mu: &[f64; LANES],
    n: &[[f64; 3]; LANES],
    ds: &[[f64; 3]; LANES],
    h: &mut [History; LANES],
) -> [f64; LANES] {
    // In the last lanes of a full batch, so that the offsets are exercised too.
    let o = BATCH - LANES;
    let mut lanes = Lanes::ZERO;
    for l in 0..LANES {
        lanes.set(
            o + l,
            alpha[l],
            vn[l],
            eta[l],
            mu[l],
            &n[l],
            &ds[l],
            &h[l].store(),
        );
    }
    lanes.evaluate(springs, BATCH);
    for (l, h) in h.iter_mut().enumerate() {
        *h = History::load(&lanes.history(o + l));
    }
    core::array::from_fn(|l| lanes.normal[o + l])
}

/// Elastic energy of the tangential spring, `|T|²/(2 K_T0)` (J): exact for the linear part of the
/// law, an estimate once K_T has softened.
#[inline]
pub fn tangential_energy(h: &History, kt0: f64) -> f64 {
    if kt0 > 0.0 {
        dot(&h.force, &h.force) / (2.0 * kt0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loading_then_unloading_ends_at_residual_overlap() {
        let (k1, e) = (1000.0, 0.8);
        let k2 = k1 / (e * e);
        let plastic = 1.0 - k1 / k2;
        let mut amax = 0.0;
        assert_eq!(normal_force(k1, k2, plastic, 0.01, &mut amax), 10.0);
        assert_eq!(amax, 0.01);
        let residual = (1.0 - e * e) * 0.01;
        assert_eq!(normal_force(k1, k2, plastic, residual, &mut amax), 0.0);
        let f = normal_force(k1, k2, plastic, 0.005, &mut amax);
        assert!((f - k2 * (0.005 - residual)).abs() < 1e-12, "{f}");
    }

    /// Distance in ulps between two finite positive doubles.
    fn ulps(a: f64, b: f64) -> u64 {
        a.to_bits().abs_diff(b.to_bits())
    }

    #[test]
    fn cube_root_is_within_three_ulp_of_libm() {
        // 10⁵ arguments uniform in (0, 1) and 10⁵ with uniform random bits over [2⁻⁵², 1),
        // against libm's correctly rounded cbrt; exact at the powers of 8.
        let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut worst = 0;
        for k in 0..200_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let x = if k % 2 == 0 {
                ((s >> 11) | 1) as f64 / (1u64 << 53) as f64
            } else {
                f64::from_bits(0x3cb0_0000_0000_0000 + s % 0x0340_0000_0000_0000)
            };
            worst = worst.max(ulps(cube_root(x), libm::cbrt(x)));
        }
        assert!(worst <= 3, "{worst} ulp");
        for e in -300..300 {
            let x = libm::exp2(f64::from(3 * e));
            assert_eq!(cube_root(x), libm::exp2(f64::from(e)), "8^{e}");
        }
        assert_eq!(cube_root(1.0), 1.0);
        for x in [f64::MIN_POSITIVE, f64::MAX] {
            assert!(ulps(cube_root(x), libm::cbrt(x)) <= 3, "{x}");
        }
    }

    #[test]
    fn zero_normal_force_zeroes_tangential() {
        let mut h = History::FRESH;
        h.force = [0.5, 0.0, 0.0];
        h.normal_old = 2.0;
        h.turning = 0.3;
        tangential(&mut h, &[0.0, 1.0, 0.0], &[1e-6, 0.0, 0.0], 0.0, 0.5, 100.0);
        assert_eq!(h.force, [0.0; 3]);
        assert_eq!(h.turning, 0.0);
    }
}
