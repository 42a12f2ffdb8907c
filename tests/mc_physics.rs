//! docs/model.md §4 Monte Carlo checks 1–4 against analytic results, each with a statistic and a
//! stated tolerance. Equilibrium runs use a fixed δ (adaptation off), finite β*, and a settle
//! that never converges, so the run goes on for as long as the test advances it.

use tapsim_kernel::mc::{Mc, McConfig, Tap};
use tapsim_suite::new_mc;

/// An equilibrium run: fixed δ, no adaptation, no convergence, no cap.
fn equilibrium(particles: u32, box_side: f64, beta: f64, delta: f64) -> McConfig {
    McConfig {
        particles,
        box_x: box_side,
        box_z: box_side,
        beta,
        delta_pour: delta,
        adapt: false,
        passes: u32::MAX,
        max_trials: u64::MAX,
        scale_intervals: false,
        sample_interval: 1 << 40,
        ..McConfig::default()
    }
}

/// Pours (the random placement, then the endless settle) and runs `burn_in` trials.
fn start(cfg: &McConfig, burn_in: u64) -> Mc<'static> {
    let mut mc = new_mc(cfg).unwrap();
    mc.begin_pour().unwrap();
    while mc.advance(1 << 20).unwrap().placed < cfg.particles {}
    mc.advance(burn_in).unwrap();
    mc
}

/// Mean and standard error of a set of (independent) batch values.
fn mean_and_error(batches: &[f64]) -> (f64, f64) {
    let m = batches.len() as f64;
    let mean = batches.iter().sum::<f64>() / m;
    let var = batches.iter().map(|b| (b - mean).powi(2)).sum::<f64>() / (m - 1.0);
    (mean, (var / m).sqrt())
}

#[test]
fn barometric_law_for_one_sphere() {
    // One sphere over the floor: p(y) = (1/ℓ) exp(−(y − R)/ℓ), ℓ = d/β*; ⟨y⟩ = R + ℓ, Var = ℓ².
    let (beta, ell) = (2.0, 0.5);
    let mut mc = start(&equilibrium(1, 12.0, beta, 0.5), 10_000);
    let mut heights = Vec::with_capacity(40_000);
    for _ in 0..40_000 {
        mc.advance(25).unwrap(); // ~15 accepted moves of ~0.25 d between samples
        heights.push(mc.positions()[0][1] - 0.5);
    }
    // Moments, with errors from 40 batch means of 1000 consecutive samples.
    let batch = |f: &dyn Fn(f64) -> f64| -> Vec<f64> {
        heights
            .chunks(1000)
            .map(|c| c.iter().map(|&h| f(h)).sum::<f64>() / 1000.0)
            .collect()
    };
    let (mean, se_mean) = mean_and_error(&batch(&|h| h));
    let (second, se_second) = mean_and_error(&batch(&|h| h * h));
    let var = second - mean * mean;
    println!(
        "⟨y⟩ − R = {mean:.5} ± {se_mean:.5} (want {ell}); Var = {var:.5} (want {})",
        ell * ell
    );
    assert!(
        (mean - ell).abs() < 4.0 * se_mean,
        "⟨y⟩ − R = {mean} ± {se_mean}, want {ell}"
    );
    // ⟨y²⟩ = 2ℓ² for the exponential.
    assert!(
        (second - 2.0 * ell * ell).abs() < 4.0 * se_second,
        "⟨(y − R)²⟩ = {second} ± {se_second}, want {}",
        2.0 * ell * ell
    );
    assert!(
        se_mean < 0.01 * ell,
        "too few samples to test anything: ± {se_mean}"
    );
    // Kolmogorov–Smirnov against the exponential CDF; 1.95/√n is the 0.1 % critical value for
    // independent samples (these are close to independent: see the batch errors above).
    let mut sorted = heights.clone();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len() as f64;
    let ks = sorted
        .iter()
        .enumerate()
        .map(|(k, &h)| {
            let f = 1.0 - (-h / ell).exp();
            (f - k as f64 / n).abs().max((f - (k + 1) as f64 / n).abs())
        })
        .fold(0.0, f64::max);
    println!(
        "KS D = {ks:.5}, 0.1 % critical value {:.5}",
        1.95 / n.sqrt()
    );
    assert!(
        ks < 1.95 / n.sqrt(),
        "KS statistic {ks} rejects the barometric law"
    );
}

#[test]
fn floor_carries_the_weight_contact_theorem() {
    // Contact theorem: the floor carries the whole weight, so the center density at contact is
    // n(R⁺) = n_A / ℓ = n_A β*, at any density. Here n_A = 8 d⁻², β* = 0.3: n(R⁺) = 2.4 d⁻³, a
    // dense fluid at the floor (an ideal gas at that density would not be hard-sphere-like).
    let (n, side, beta) = (200u32, 5.0, 0.3);
    let n_area = f64::from(n) / (side * side);
    let want = n_area * beta;
    let cfg = McConfig {
        grid_height: 80.0,
        ..equilibrium(n, side, beta, 0.5)
    };
    let mut mc = start(&cfg, 4_000_000);
    // Centers in 5 bins of 0.02 d just above contact; extrapolate linearly to y = R.
    let (bins, width) = (5usize, 0.02);
    let mut batches = Vec::new();
    for _ in 0..20 {
        let mut counts = vec![0u64; bins];
        let samples = 300;
        for _ in 0..samples {
            mc.advance(2_000).unwrap();
            for p in mc.positions() {
                let k = ((p[1] - 0.5) / width) as usize;
                if k < bins {
                    counts[k] += 1;
                }
            }
        }
        let dens: Vec<f64> = counts
            .iter()
            .map(|&c| c as f64 / (f64::from(samples) * side * side * width))
            .collect();
        // Least-squares line through (bin centre, density), evaluated at contact.
        let xs: Vec<f64> = (0..bins).map(|k| (k as f64 + 0.5) * width).collect();
        let (mx, my) = (xs.iter().sum::<f64>() / 5.0, dens.iter().sum::<f64>() / 5.0);
        let slope = xs
            .iter()
            .zip(&dens)
            .map(|(x, y)| (x - mx) * (y - my))
            .sum::<f64>()
            / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
        batches.push(my - slope * mx);
    }
    let (contact, se) = mean_and_error(&batches);
    println!("n(R⁺) = {contact:.4} ± {se:.4} d⁻³, contact theorem {want:.4}");
    assert!(se < 0.04 * want, "too noisy to test: ± {se}");
    assert!(
        (contact - want).abs() < 4.0 * se,
        "n(R⁺) = {contact} ± {se}, want {want}"
    );
}

#[test]
fn no_accepted_move_rises_at_infinite_beta() {
    // β* = ∞: every uphill trial is rejected, so between taps no height ever increases.
    let cfg = tapsim_suite::small_config(150, 6.0, 8);
    let mut mc = new_mc(&cfg).unwrap();
    mc.begin_pour().unwrap();
    while mc.advance(1).unwrap().placed < cfg.particles {}
    let checked = |mc: &mut Mc<'_>| {
        let mut before: Vec<f64> = mc.positions().iter().map(|p| p[1]).collect();
        let (mut falls, mut trials) = (0u64, 0u64);
        loop {
            let progress = mc.advance(1).unwrap();
            trials += progress.used;
            for (b, p) in before.iter_mut().zip(mc.positions()) {
                assert!(
                    p[1] <= *b,
                    "a height rose from {b} to {} at trial {trials}",
                    p[1]
                );
                falls += u64::from(p[1] < *b);
                *b = p[1];
            }
            if progress.done() {
                return (falls, trials);
            }
        }
    };
    let (falls, trials) = checked(&mut mc);
    assert!(
        falls > 1000,
        "only {falls} falls in {trials} trials: the check saw nothing"
    );
    mc.begin_tap(Tap::Lift { gamma: 0.25 }).unwrap();
    let (falls, trials) = checked(&mut mc);
    assert!(
        falls > 1000,
        "only {falls} falls in {trials} trials after the tap"
    );
}

/// Batch slopes of the center density over `[lo, hi)` (a least-squares line through 16 bins), for
/// 10 batches of `samples` samples each, `spacing` trials apart.
fn profile_slopes(mc: &mut Mc<'_>, lo: f64, hi: f64, samples: u32, spacing: u64) -> Vec<f64> {
    let bins = 16usize;
    let width = (hi - lo) / bins as f64;
    (0..10)
        .map(|_| {
            let mut counts = vec![0f64; bins];
            for _ in 0..samples {
                mc.advance(spacing).unwrap();
                for p in mc.positions() {
                    if p[1] >= lo && p[1] < hi {
                        counts[((p[1] - lo) / width) as usize] += 1.0;
                    }
                }
            }
            let total: f64 = counts.iter().sum();
            let ys: Vec<f64> = counts.iter().map(|c| c / total * bins as f64).collect();
            let xs: Vec<f64> = (0..bins).map(|k| lo + (k as f64 + 0.5) * width).collect();
            let mx = xs.iter().sum::<f64>() / bins as f64;
            let my = ys.iter().sum::<f64>() / bins as f64;
            xs.iter()
                .zip(&ys)
                .map(|(x, y)| (x - mx) * (y - my))
                .sum::<f64>()
                / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>()
        })
        .collect()
}

#[test]
fn profile_is_flat_without_gravity() {
    // Detailed balance: with gravity off (in a box closed by a ceiling at 12 d) the equilibrium
    // density is uniform away from the walls. The relative slope of the density over
    // [2 d, 10 d] must be zero within 4 standard errors; the same statistic must see the
    // slope of a weak gravity (ℓ = 20 d), so the test can fail. (Hydrostatic balance gives a
    // relative slope −(1/ℓ) / (∂βP/∂n); Carnahan–Starling at φ ≈ 0.13 makes that ≈ −0.018 per d,
    // not the ideal gas's −0.05.)
    let base = McConfig {
        ceiling: 12.0,
        ..equilibrium(100, 6.0, f64::INFINITY, 0.5)
    };
    let flat = McConfig {
        gravity: 0.0,
        ..base
    };
    let mut mc = start(&flat, 2_000_000);
    let (slope, se) = mean_and_error(&profile_slopes(&mut mc, 2.0, 10.0, 200, 5_000));
    println!("gravity off: relative slope {slope:.5} ± {se:.5} per d");
    assert!(
        slope.abs() < 4.0 * se,
        "slope {slope} ± {se}: the profile is not flat"
    );
    assert!(se < 0.004, "too noisy to see a slope: ± {se}");

    let weak = McConfig {
        gravity: 0.05,
        beta: 1.0,
        ..base
    };
    let mut mc = start(&weak, 2_000_000);
    let (slope, se) = mean_and_error(&profile_slopes(&mut mc, 2.0, 10.0, 200, 5_000));
    println!("ℓ = 20 d: relative slope {slope:.5} ± {se:.5} per d (Carnahan–Starling ≈ −0.018)");
    assert!(
        slope < -4.0 * se,
        "the statistic cannot see a barometric slope: {slope} ± {se}"
    );
}

#[test]
fn coordination_counts_partners_out_to_d_times_one_plus_epsilon() {
    // Simple cubic lattices: each bulk sphere has 6 partners at the lattice spacing a. They count
    // while a ≤ d (1 + ε) (ε = 0.02), and not beyond; the search must reach past d.
    for (a, want) in [(1.0, 6.0), (1.015, 6.0), (1.03, 0.0)] {
        let side = 6.0 * a;
        let cfg = McConfig {
            particles: 6 * 6 * 10,
            box_x: side,
            box_z: side,
            ..McConfig::default()
        };
        let mut mc = new_mc(&cfg).unwrap();
        let pos: Vec<[f64; 3]> = (0..360)
            .map(|k| {
                let (i, j, l) = ((k % 6) as f64, ((k / 6) % 6) as f64, (k / 36) as f64);
                [(i + 0.5) * a, 0.5 + l * a, (j + 0.5) * a]
            })
            .collect();
        mc.set_positions(&pos).unwrap();
        let bed = mc.measure().unwrap().bed;
        assert_eq!(
            bed.coordination, want,
            "spacing {a}: ⟨Nc⟩ = {}",
            bed.coordination
        );
        assert_eq!(bed.floor_contacts, 36);
        let v = std::f64::consts::PI / 6.0 / (a * a * a);
        assert!(
            (bed.bulk_fraction - v).abs() < 0.02,
            "v = {} want ≈ {v}",
            bed.bulk_fraction
        );
    }
}
