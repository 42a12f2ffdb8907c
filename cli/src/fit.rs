//! The inverse-log law of Knight et al. (docs/model.md §3), fitted by least squares:
//! `v(n) = v_f − Δv / (1 + B ln(1 + n/τ))`.
//!
//! For fixed (B, τ) the model is linear in (v_f, Δv), so those two come from an exact 2 × 2 solve
//! (variable projection). The remaining two are searched in (ln B, ln τ): a coarse grid over wide
//! bounds, then a grid repeatedly shrunk around the best point. No derivative, no starting guess,
//! and the result is a deterministic function of the data.

/// Largest v_f allowed: the densest packing of equal spheres, π/(3√2). Data that only show
/// logarithmic growth would otherwise send v_f (and Δv) off to infinity as B → 0.
pub const V_FINAL_MAX: f64 = 0.740_480_489_693_061;

/// Bounds of the search: B in [1e-3, 1e3], τ in [1e-2, 1e4] taps.
const LN_B: (f64, f64) = (-6.907_755_278_982_137, 6.907_755_278_982_137);
const LN_TAU: (f64, f64) = (-4.605_170_185_988_091, 9.210_340_371_976_184);

/// A fitted inverse-log law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InverseLogFit {
    /// Asymptotic fraction v_f.
    pub v_final: f64,
    /// Δv = v_f − v(0).
    pub delta_v: f64,
    /// B (dimensionless).
    pub b: f64,
    /// τ, in taps.
    pub tau: f64,
    /// Root mean square residual.
    pub rms: f64,
    /// Points fitted.
    pub points: usize,
    /// Whether B or τ ended at a bound of the search, or v_f at [`V_FINAL_MAX`] (the data do not
    /// pin them down; the curve may still describe the data well).
    pub at_bound: bool,
    /// Whether τ exceeds ten times the last tap fitted: then `ln(1 + n/τ) ≈ n/τ` over the data
    /// and only B/τ is determined, not B and τ apart.
    pub tau_beyond_data: bool,
}

impl InverseLogFit {
    /// The fitted law at tap `n`.
    pub fn eval(&self, n: f64) -> f64 {
        self.v_final - self.delta_v / (1.0 + self.b * (1.0 + n / self.tau).ln())
    }
}

/// Fits `v(n)` to the points `(n, v)`. `None` with fewer than 5 points (4 parameters), non-finite
/// data, or data the law cannot describe (all points at one n).
pub fn fit_inverse_log(points: &[(f64, f64)]) -> Option<InverseLogFit> {
    if points.len() < 5 || points.iter().any(|(n, v)| !n.is_finite() || !v.is_finite()) {
        return None;
    }
    let grid = |lo: f64, hi: f64, k: usize, i: usize| lo + (hi - lo) * i as f64 / (k - 1) as f64;
    let mut best: Option<(f64, f64, f64)> = None; // (sse, ln B, ln τ)
    let consider = |u: f64, w: f64, best: &mut Option<(f64, f64, f64)>| {
        if let Some((sse, _, _)) = solve(points, u.exp(), w.exp()) {
            if best.is_none_or(|(s, _, _)| sse < s) {
                *best = Some((sse, u, w));
            }
        }
    };
    const COARSE: usize = 61;
    for i in 0..COARSE {
        for j in 0..COARSE {
            let u = grid(LN_B.0, LN_B.1, COARSE, i);
            let w = grid(LN_TAU.0, LN_TAU.1, COARSE, j);
            consider(u, w, &mut best);
        }
    }
    let (_, mut u0, mut w0) = best?;
    let mut hu = (LN_B.1 - LN_B.0) / (COARSE - 1) as f64;
    let mut hw = (LN_TAU.1 - LN_TAU.0) / (COARSE - 1) as f64;
    const FINE: usize = 11;
    for _ in 0..120 {
        let (cu, cw) = (u0, w0);
        for i in 0..FINE {
            for j in 0..FINE {
                let u = grid(cu - hu, cu + hu, FINE, i).clamp(LN_B.0, LN_B.1);
                let w = grid(cw - hw, cw + hw, FINE, j).clamp(LN_TAU.0, LN_TAU.1);
                consider(u, w, &mut best);
            }
        }
        (_, u0, w0) = best?;
        hu *= 0.6;
        hw *= 0.6;
    }
    let (sse, u, w) = best?;
    let (b, tau) = (u.exp(), w.exp());
    let (_, v_final, delta_v) = solve(points, b, tau)?;
    let near = |x: f64, (lo, hi): (f64, f64)| x - lo < 1e-3 || hi - x < 1e-3;
    let last = points.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    Some(InverseLogFit {
        v_final,
        delta_v,
        b,
        tau,
        rms: (sse / points.len() as f64).sqrt(),
        points: points.len(),
        at_bound: near(u, LN_B) || near(w, LN_TAU) || v_final >= V_FINAL_MAX,
        tau_beyond_data: tau > 10.0 * last,
    })
}

/// For fixed B and τ: the least-squares (v_f, Δv) and the sum of squared residuals.
fn solve(points: &[(f64, f64)], b: f64, tau: f64) -> Option<(f64, f64, f64)> {
    let basis = |n: f64| 1.0 / (1.0 + b * (1.0 + n / tau).ln());
    let m = points.len() as f64;
    let (mut sf, mut sv) = (0.0, 0.0);
    for &(n, v) in points {
        sf += basis(n);
        sv += v;
    }
    let (mf, mv) = (sf / m, sv / m);
    let (mut sff, mut sfv) = (0.0, 0.0);
    for &(n, v) in points {
        let f = basis(n) - mf;
        sff += f * f;
        sfv += f * (v - mv);
    }
    if sff.is_nan() || sff <= 1e-300 {
        return None;
    }
    // v ≈ v_f − Δv f  ⇒  slope −Δv.
    let mut delta_v = -sfv / sff;
    let mut v_final = mv + delta_v * mf;
    if v_final > V_FINAL_MAX {
        // The quadratic's constrained minimum lies on the bound: fit Δv alone with v_f fixed.
        v_final = V_FINAL_MAX;
        let (mut sfr, mut sf2) = (0.0, 0.0);
        for &(n, v) in points {
            let f = basis(n);
            sfr += f * (v_final - v);
            sf2 += f * f;
        }
        delta_v = sfr / sf2;
    }
    let mut sse = 0.0;
    for &(n, v) in points {
        let r = v - (v_final - delta_v * basis(n));
        sse += r * r;
    }
    sse.is_finite().then_some((sse, v_final, delta_v))
}

/// Standard errors of a fit's parameters, from the curvature of the sum of squares at the
/// optimum: `cov = s² (JᵀJ)⁻¹` with `s² = SSE / (n − 4)` and J the derivatives of the law by
/// (v_f, Δv, B, τ). They assume independent residuals; the taps of one ensemble are correlated
/// (the same beds tap after tap), so read them as lower bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct Uncertainty {
    /// Standard error of v_f (`None`: not determined by the data).
    pub v_final: Option<f64>,
    /// Standard error of Δv.
    pub delta_v: Option<f64>,
    /// Standard error of B.
    pub b: Option<f64>,
    /// Standard error of τ, in taps.
    pub tau: Option<f64>,
    /// What the numbers mean and which parameters the data do not determine, and why.
    pub note: String,
}

/// The standard errors of `fit` over the `points` it was fitted to.
pub fn uncertainty(points: &[(f64, f64)], fit: &InverseLogFit) -> Uncertainty {
    const INDEPENDENT: &str = "standard errors from the least-squares curvature, assuming independent residuals (successive taps of one ensemble are correlated: read them as lower bounds)";
    let none = |why: &str| Uncertainty {
        v_final: None,
        delta_v: None,
        b: None,
        tau: None,
        note: why.to_string(),
    };
    let n = points.len();
    if n <= 4 {
        return none("not determined: no more points than parameters");
    }
    let (b, tau, dv) = (fit.b, fit.tau, fit.delta_v);
    let s2 = fit.rms * fit.rms * n as f64 / (n - 4) as f64;
    // Rows of J: ∂v/∂(v_f, Δv, B, τ) at each n.
    let rows: Vec<[f64; 4]> = points
        .iter()
        .map(|&(x, _)| {
            let l = (1.0 + x / tau).ln();
            let q = 1.0 + b * l;
            [
                1.0,
                -1.0 / q,
                dv * l / (q * q),
                -dv * b / (q * q) * x / (tau * (tau + x)),
            ]
        })
        .collect();
    let errors = |cols: &[usize]| -> Option<Vec<f64>> {
        let k = cols.len();
        let mut a = vec![vec![0.0; k]; k];
        for r in &rows {
            for (i, &ci) in cols.iter().enumerate() {
                for (j, &cj) in cols.iter().enumerate() {
                    a[i][j] += r[ci] * r[cj];
                }
            }
        }
        let inv = invert(a)?;
        let e: Vec<f64> = (0..k).map(|i| (s2 * inv[i][i]).sqrt()).collect();
        e.iter().all(|x| x.is_finite()).then_some(e)
    };
    let v_f_on_bound = fit.v_final >= V_FINAL_MAX;
    if fit.at_bound || fit.tau_beyond_data {
        let why = if fit.tau_beyond_data {
            "B and tau not determined: tau is beyond the data, where ln(1 + n/tau) ≈ n/tau and only B/tau is fixed"
        } else {
            "B and tau not determined: the best fit lies on a bound of the search"
        };
        if v_f_on_bound {
            let e = errors(&[1]);
            return Uncertainty {
                delta_v: e.map(|e| e[0]),
                note: format!(
                    "{why}; v_f not determined: held at close packing {V_FINAL_MAX}; the delta_v error is for B and tau held fixed; {INDEPENDENT}"
                ),
                ..none("")
            };
        }
        let e = errors(&[0, 1]);
        return Uncertainty {
            v_final: e.as_ref().map(|e| e[0]),
            delta_v: e.as_ref().map(|e| e[1]),
            note: format!("{why}; the v_f and delta_v errors are for B and tau held fixed (so too small); {INDEPENDENT}"),
            ..none("")
        };
    }
    match errors(&[0, 1, 2, 3]) {
        Some(e) => Uncertainty {
            v_final: Some(e[0]),
            delta_v: Some(e[1]),
            b: Some(e[2]),
            tau: Some(e[3]),
            note: INDEPENDENT.to_string(),
        },
        None => none("not determined: the four parameters are degenerate on these data"),
    }
}

/// The inverse of a small symmetric positive matrix by Gauss–Jordan with partial pivoting;
/// `None` if it is singular to working precision.
fn invert(mut a: Vec<Vec<f64>>) -> Option<Vec<Vec<f64>>> {
    let k = a.len();
    let scale = (0..k).map(|i| a[i][i].abs()).fold(0.0, f64::max);
    let mut inv: Vec<Vec<f64>> = (0..k)
        .map(|i| (0..k).map(|j| f64::from(u8::from(i == j))).collect())
        .collect();
    for c in 0..k {
        let p = (c..k).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c].abs().is_nan() || a[p][c].abs() <= 1e-13 * scale {
            return None;
        }
        a.swap(c, p);
        inv.swap(c, p);
        let d = a[c][c];
        for j in 0..k {
            a[c][j] /= d;
            inv[c][j] /= d;
        }
        for i in 0..k {
            if i != c {
                let f = a[i][c];
                for j in 0..k {
                    a[i][j] -= f * a[c][j];
                    inv[i][j] -= f * inv[c][j];
                }
            }
        }
    }
    Some(inv)
}
