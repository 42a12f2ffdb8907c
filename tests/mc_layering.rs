//! PHYSICS.md §4 MC check 5: after tapping, the density profile n̄(y/d) shows evenly spaced peaks
//! from the floor up, at a spacing set by whether a close-packed layer fits the box.

use tapsim_kernel::mc::{Mc, McConfig, Tap};
use tapsim_suite::new_mc;

const BIN: f64 = 0.02;

/// Centroids of the first `count` layers of the profile: local maxima of the profile smoothed
/// over ±2 bins that stand above twice the mean level, each refined to the centroid of n̄ within
/// ±0.15 d of it.
fn layer_heights(mc: &Mc<'_>, count: usize) -> Vec<f64> {
    let mut prof = vec![0.0; mc.profile_len(BIN).unwrap()];
    let n = mc.profile(BIN, &mut prof).unwrap();
    let prof = &prof[..n];
    let smooth: Vec<f64> = (0..n)
        .map(|i| {
            prof[i.saturating_sub(2)..(i + 3).min(n)]
                .iter()
                .sum::<f64>()
        })
        .collect();
    let level = 2.0 * 5.0 / n as f64;
    let mut peaks = Vec::new();
    let mut i = 1;
    while i + 1 < n && peaks.len() < count {
        if smooth[i] > level && smooth[i] >= smooth[i - 1] && smooth[i] > smooth[i + 1] {
            let y0 = (i as f64 + 0.5) * BIN;
            let (lo, hi) = (((y0 - 0.15) / BIN) as usize, ((y0 + 0.15) / BIN) as usize);
            let (mut w, mut wy) = (0.0, 0.0);
            for (k, f) in prof.iter().enumerate().take(hi.min(n - 1) + 1).skip(lo) {
                w += f;
                wy += f * (k as f64 + 0.5) * BIN;
            }
            peaks.push(wy / w);
            i += (0.5 / BIN) as usize; // layers are at least ~0.7 d apart
        } else {
            i += 1;
        }
    }
    peaks
}

fn taps(mc: &mut Mc<'_>, n: u32) {
    for _ in 0..n {
        mc.tap(Tap::Lift { gamma: 0.25 }).unwrap();
    }
}

fn report(label: &str, peaks: &[f64], spacing: f64) -> f64 {
    let mean = (peaks[3] - peaks[0]) / 3.0;
    println!(
        "{label}: layer heights {peaks:.4?}, mean spacing {mean:.4} d (expected {spacing:.4})"
    );
    mean
}

#[test]
fn paper_box_layers_stack_at_the_stretched_spacing() {
    // 12 d × 12 d cannot hold a close-packed layer (13.86 rows needed): floor layers are
    // stretched hexagonal, ~145 spheres at nearest-neighbour distance a ≈ 1.07 d, and a sphere
    // resting in a hollow of such a layer sits sqrt(1 − a²/3) ≈ 0.78 d above it (a prototype
    // measured peaks 0.5, 1.28, 2.07, 2.86: spacing 0.787 d).
    let cfg = McConfig {
        particles: 1200,
        seed: 3,
        ..McConfig::default()
    };
    let mut mc = new_mc(&cfg).unwrap();
    mc.pour().unwrap();
    taps(&mut mc, 100);
    let peaks = layer_heights(&mc, 4);
    assert_eq!(peaks.len(), 4, "layers found: {peaks:?}");
    let close_packed = (2.0f64 / 3.0).sqrt();
    let mean = report("12 d × 12 d", &peaks, 0.787);
    assert!((peaks[0] - 0.5).abs() < 0.02, "floor layer at {}", peaks[0]);
    assert!((mean - 0.787).abs() < 0.015, "spacing {mean}");
    assert!(
        mean < close_packed - 0.015,
        "spacing {mean} is close-packed, not stretched"
    );
}
