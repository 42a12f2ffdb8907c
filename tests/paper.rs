//! The paper's Monte Carlo numbers, reproduced at full size. Long: run them with
//! `cargo test --release --test paper -- --ignored --nocapture` (≈ 10 minutes on 2 cores).
//! They print our values beside the paper's; the assertions only check the runs completed and
//! the bed densified, never that we hit the paper's figures (see docs/model.md §1).
//!
//! `TAPSIM_PAPER_REALIZATIONS` sets the ensemble size M (default 2; realizations run on all cores).

use std::thread;
use tapsim_kernel::mc::{McConfig, Outcome, SettleRule, Tap};
use tapsim_suite::new_mc;

fn realizations() -> u64 {
    std::env::var("TAPSIM_PAPER_REALIZATIONS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2)
}

/// v(n) for n = 0..=taps of each realization (stream k of seed 1), run in parallel.
fn ensemble(cfg: McConfig, tap: fn(f64) -> Tap, taps: usize) -> Vec<Vec<f64>> {
    let handles: Vec<_> = (0..realizations())
        .map(|k| {
            thread::spawn(move || {
                let mut mc = new_mc(&McConfig { stream: k, ..cfg }).unwrap();
                assert_eq!(mc.pour().unwrap().outcome, Outcome::Converged);
                let m = mc.measure().unwrap();
                let mut v = vec![m.bed.bulk_fraction];
                let ybar = m.bed.mean_height;
                for _ in 0..taps {
                    mc.tap(tap(ybar)).unwrap();
                    v.push(mc.measure().unwrap().bed.bulk_fraction);
                }
                v
            })
        })
        .collect();
    handles.into_iter().map(|h| h.join().unwrap()).collect()
}

/// Ensemble mean and the paper's 1/M standard deviation at tap n.
fn stats(runs: &[Vec<f64>], n: usize) -> (f64, f64) {
    let m = runs.len() as f64;
    let mean = runs.iter().map(|r| r[n]).sum::<f64>() / m;
    (
        mean,
        (runs.iter().map(|r| (r[n] - mean).powi(2)).sum::<f64>() / m).sqrt(),
    )
}

#[test]
#[ignore = "long: cargo test --release --test paper -- --ignored --nocapture"]
fn gamma_quarter_taps_against_the_paper() {
    let runs = ensemble(McConfig::default(), |_| Tap::Lift { gamma: 0.25 }, 250);
    println!("γ = 0.25, N = 3456, 12 d × 12 d, M = {}", runs.len());
    println!("{:>5} {:>8} {:>8} {:>8}", "tap", "<v>", "sigma", "paper");
    for (n, paper) in [(0, "0.567"), (50, "0.578"), (250, "0.597")] {
        let (v, s) = stats(&runs, n);
        println!("{n:>5} {v:>8.4} {s:>8.4} {paper:>8}");
    }
    assert!(
        stats(&runs, 250).0 > stats(&runs, 0).0,
        "the bed did not densify"
    );
}

#[test]
#[ignore = "long: cargo test --release --test paper -- --ignored --nocapture"]
fn gamma_against_lambda_at_equal_energy() {
    // Equal injected energy: λ − 1 = γ d / ȳ. The paper pairs γ = 0.25 with λ = 1.025 (ȳ ≈ 10 d);
    // run both the paper's λ and the one our poured bed's ȳ implies.
    let taps = 50;
    let gamma = ensemble(McConfig::default(), |_| Tap::Lift { gamma: 0.25 }, taps);
    let paper_lambda = ensemble(McConfig::default(), |_| Tap::Dilate { lambda: 1.025 }, taps);
    let own_lambda = ensemble(
        McConfig::default(),
        |ybar| Tap::Dilate {
            lambda: 1.0 + 0.25 / ybar,
        },
        taps,
    );
    println!(
        "after {taps} taps, M = {}: paper (Fig. 3): γ-taps densify much more than λ-taps",
        gamma.len()
    );
    for (label, runs) in [
        ("γ = 0.25", &gamma),
        ("λ = 1.025", &paper_lambda),
        ("λ = 1 + γ/ȳ", &own_lambda),
    ] {
        let (v0, _) = stats(runs, 0);
        let (v, s) = stats(runs, taps);
        println!("{label:>12}: v0 {v0:.4} -> {v:.4} ± {s:.4}");
    }
}

#[test]
#[ignore = "long: cargo test --release --test paper -- --ignored --nocapture"]
fn sensitivity_to_the_chosen_defaults() {
    // v after 50 γ = 0.25 taps when one chosen default of docs/model.md §1 changes.
    let base = McConfig::default();
    let variants = [
        ("defaults", base),
        (
            "delta_tap 0.05",
            McConfig {
                delta_tap: 0.05,
                ..base
            },
        ),
        (
            "delta_tap 0.2",
            McConfig {
                delta_tap: 0.2,
                ..base
            },
        ),
        (
            "rule v only",
            McConfig {
                rule: SettleRule::FractionOnly,
                ..base
            },
        ),
        (
            "pour_fraction 0.15",
            McConfig {
                pour_fraction: 0.15,
                ..base
            },
        ),
        (
            "slab margin 3 d",
            McConfig {
                measure: tapsim_kernel::measure::MeasureConfig {
                    slab_margin: 3.0,
                    ..base.measure
                },
                ..base
            },
        ),
    ];
    for (label, cfg) in variants {
        let runs = ensemble(cfg, |_| Tap::Lift { gamma: 0.25 }, 50);
        let (v0, _) = stats(&runs, 0);
        let (v, s) = stats(&runs, 50);
        println!("{label:>20}: v0 {v0:.4}, v(50) {v:.4} ± {s:.4}");
    }
}

#[test]
#[ignore = "long: cargo test --release --test paper commensurate -- --ignored --nocapture"]
fn commensurate_box_over_many_taps() {
    // docs/model.md §4 (MC 5): in a box that holds a close-packed layer (12 d × 7√3 d) the layers should
    // approach 0.5 + k sqrt(2/3). This prints how far 1000 γ = 0.25 taps of an 800-sphere bed get:
    // the floor layer's count (168 when close-packed) and the first layer heights, every 100 taps.
    // (Measured: still the stretched ≈ 0.78–0.80 d spacing after 1000 taps, floor layer ≈ 140.)
    let lz = 7.0 * 3f64.sqrt();
    let cfg = McConfig {
        particles: 800,
        box_z: lz,
        seed: 3,
        ..McConfig::default()
    };
    let mut mc = new_mc(&cfg).unwrap();
    mc.pour().unwrap();
    let v0 = mc.measure().unwrap().bed.bulk_fraction;
    let mut prof = vec![0.0; 4096];
    for k in 0..=1000 {
        if k > 0 {
            mc.tap(Tap::Lift { gamma: 0.25 }).unwrap();
        }
        if k % 100 == 0 {
            let n = mc.profile(0.02, &mut prof).unwrap();
            // Centroid of n̄ in each window around the close-packed heights.
            let layers: Vec<f64> = (0..4)
                .map(|j| {
                    let c = 0.5 + f64::from(j) * (2.0f64 / 3.0).sqrt();
                    let (mut w, mut wy) = (0.0, 0.0);
                    for (b, f) in prof[..n].iter().enumerate() {
                        let y = (b as f64 + 0.5) * 0.02;
                        if (y - c).abs() < 0.3 {
                            w += f;
                            wy += f * y;
                        }
                    }
                    wy / w
                })
                .collect();
            let floor = mc.positions().iter().filter(|p| p[1] < 0.9).count();
            let v = mc.measure().unwrap().bed.bulk_fraction;
            println!("tap {k:>4}: v {v:.4}, floor layer {floor} of 168, layers {layers:.3?}");
        }
    }
    assert!(
        mc.measure().unwrap().bed.bulk_fraction > v0,
        "the bed did not densify"
    );
}
