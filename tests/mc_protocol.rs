//! Monte Carlo protocol guarantees: slicing invariance, refused calls change nothing, every bad
//! configuration is refused with its own error, and the poured bed matches the paper.

use tapsim_kernel::mc::{McConfig, Outcome, SettleRule, Tap};
use tapsim_kernel::{ConfigField, Error};
use tapsim_suite::{bits, new_mc, small_config};

/// Runs pour, a γ-tap and a λ-tap, advancing with budgets taken in turn from `slices`.
fn run_sliced(slices: &[u64]) -> (Vec<u64>, tapsim_kernel::mc::Measures) {
    let mut mc = new_mc(&small_config(300, 6.0, 11)).unwrap();
    let mut k = 0;
    let mut drive = |mc: &mut tapsim_kernel::mc::Mc<'_>| loop {
        let p = mc.advance(slices[k % slices.len()]).unwrap();
        k += 1;
        if p.done() {
            assert_eq!(p.outcome, Outcome::Converged);
            break;
        }
    };
    mc.begin_pour().unwrap();
    drive(&mut mc);
    mc.begin_tap(Tap::Lift { gamma: 0.25 }).unwrap();
    drive(&mut mc);
    mc.begin_tap(Tap::Dilate { lambda: 1.05 }).unwrap();
    drive(&mut mc);
    let m = mc.measure().unwrap();
    (bits(mc.positions()), m)
}

#[test]
fn slicing_never_changes_the_bits() {
    let whole = run_sliced(&[u64::MAX]);
    for slices in [&[1_000_000][..], &[1, 7, 999, 12_345, 3], &[4_321, 1]] {
        let sliced = run_sliced(slices);
        assert!(
            whole.0 == sliced.0,
            "positions differ for slices {slices:?}"
        );
        assert_eq!(whole.1, sliced.1, "measures differ for slices {slices:?}");
    }
}

#[test]
fn blocking_calls_equal_advance_loops() {
    let mut mc = new_mc(&small_config(300, 6.0, 11)).unwrap();
    mc.pour().unwrap();
    mc.tap(Tap::Lift { gamma: 0.25 }).unwrap();
    mc.tap(Tap::Dilate { lambda: 1.05 }).unwrap();
    assert!(bits(mc.positions()) == run_sliced(&[777]).0);
}

#[test]
fn refused_calls_change_nothing() {
    let cfg = small_config(200, 6.0, 5);
    let mut mc = new_mc(&cfg).unwrap();
    let mut twin = new_mc(&cfg).unwrap();
    // Before any pour.
    assert_eq!(mc.measure().unwrap_err(), Error::Empty);
    assert_eq!(
        mc.begin_tap(Tap::Lift { gamma: 0.25 }).unwrap_err(),
        Error::Empty
    );
    assert_eq!(mc.advance(10).unwrap_err(), Error::Idle);
    mc.pour().unwrap();
    twin.pour().unwrap();
    let before = (bits(mc.positions()), mc.measure().unwrap());

    for bad in [
        Tap::Lift { gamma: 0.0 },
        Tap::Lift { gamma: -0.1 },
        Tap::Lift { gamma: f64::NAN },
        Tap::Lift {
            gamma: f64::INFINITY,
        },
        Tap::Dilate { lambda: 1.0 },
        Tap::Dilate { lambda: 0.5 },
        Tap::Dilate { lambda: f64::NAN },
    ] {
        assert_eq!(
            mc.begin_tap(bad).unwrap_err(),
            Error::InvalidArgument,
            "{bad:?}"
        );
    }
    assert_eq!(
        mc.begin_tap(Tap::Lift { gamma: 1e4 }).unwrap_err(),
        Error::GridTooLow
    );
    assert_eq!(mc.advance(1).unwrap_err(), Error::Idle);

    let good = mc.positions().to_vec();
    assert_eq!(
        mc.set_positions(&good[1..]).unwrap_err(),
        Error::WrongLength
    );
    let mut p = good.clone();
    p[3][0] = f64::NAN;
    assert_eq!(mc.set_positions(&p).unwrap_err(), Error::NotFinite);
    for (axis, value) in [(0, -0.1), (0, 6.0), (2, 6.5), (1, 0.49)] {
        let mut p = good.clone();
        p[7][axis] = value;
        assert_eq!(
            mc.set_positions(&p).unwrap_err(),
            Error::OutsideBox,
            "{axis} {value}"
        );
    }
    let mut p = good.clone();
    p[9] = [p[8][0], p[8][1] + 0.999, p[8][2]];
    p[9][1] = p[9][1].max(0.5);
    assert_eq!(mc.set_positions(&p).unwrap_err(), Error::Overlap);

    let mut out = [0.0; 4];
    assert_eq!(
        mc.profile(0.05, &mut out).unwrap_err(),
        Error::BufferTooSmall
    );
    assert_eq!(
        mc.profile(0.0, &mut out).unwrap_err(),
        Error::InvalidArgument
    );
    assert_eq!(
        mc.profile(f64::NAN, &mut out).unwrap_err(),
        Error::InvalidArgument
    );

    // Busy: a second operation while one runs.
    mc.begin_tap(Tap::Lift { gamma: 0.25 }).unwrap();
    twin.begin_tap(Tap::Lift { gamma: 0.25 }).unwrap();
    assert_eq!(mc.begin_pour().unwrap_err(), Error::Busy);
    assert_eq!(
        mc.begin_tap(Tap::Lift { gamma: 0.25 }).unwrap_err(),
        Error::Busy
    );
    assert_eq!(mc.set_positions(&good).unwrap_err(), Error::Busy);
    let a = mc.advance(u64::MAX).unwrap();
    let b = twin.advance(u64::MAX).unwrap();
    assert_eq!(a, b);
    // The refusals consumed no random numbers: both runs went on identically.
    assert!(bits(mc.positions()) == bits(twin.positions()));
    assert_ne!(bits(mc.positions()), before.0, "the tap moved the bed");
}

#[test]
fn importing_positions_round_trips() {
    let mut mc = new_mc(&small_config(200, 6.0, 5)).unwrap();
    mc.pour().unwrap();
    let p = mc.positions().to_vec();
    let mut other = new_mc(&small_config(200, 6.0, 99)).unwrap();
    other.set_positions(&p).unwrap();
    assert!(bits(other.positions()) == bits(&p));
    assert_eq!(other.measure().unwrap().bed, mc.measure().unwrap().bed);
}

#[test]
fn every_bad_configuration_is_refused_with_its_field() {
    use ConfigField as F;
    let ok = McConfig::default();
    let cases: Vec<(McConfig, Error)> = vec![
        (
            McConfig { particles: 0, ..ok },
            Error::InvalidConfig(F::Particles),
        ),
        (
            McConfig {
                box_x: f64::NAN,
                ..ok
            },
            Error::InvalidConfig(F::BoxX),
        ),
        (
            McConfig { box_x: -12.0, ..ok },
            Error::InvalidConfig(F::BoxX),
        ),
        (McConfig { box_z: 0.0, ..ok }, Error::InvalidConfig(F::BoxZ)),
        (
            McConfig {
                box_z: f64::INFINITY,
                ..ok
            },
            Error::InvalidConfig(F::BoxZ),
        ),
        (McConfig { box_x: 2.5, ..ok }, Error::BoxTooSmall),
        (McConfig { beta: 0.0, ..ok }, Error::InvalidConfig(F::Beta)),
        (McConfig { beta: -1.0, ..ok }, Error::InvalidConfig(F::Beta)),
        (
            McConfig {
                beta: f64::NAN,
                ..ok
            },
            Error::InvalidConfig(F::Beta),
        ),
        (
            McConfig {
                gravity: -1.0,
                ..ok
            },
            Error::InvalidConfig(F::Gravity),
        ),
        (
            McConfig {
                gravity: f64::INFINITY,
                ..ok
            },
            Error::InvalidConfig(F::Gravity),
        ),
        (
            McConfig {
                delta_pour: 0.0,
                ..ok
            },
            Error::InvalidConfig(F::DeltaPour),
        ),
        (
            McConfig {
                delta_pour: 7.0,
                ..ok
            },
            Error::InvalidConfig(F::DeltaPour),
        ),
        (
            McConfig {
                delta_tap: f64::NAN,
                ..ok
            },
            Error::InvalidConfig(F::DeltaTap),
        ),
        (
            McConfig {
                delta_min: -1.0,
                ..ok
            },
            Error::InvalidConfig(F::DeltaMin),
        ),
        (
            McConfig {
                adapt_interval: 0,
                ..ok
            },
            Error::InvalidConfig(F::AdaptInterval),
        ),
        (
            McConfig {
                adapt_factor: 1.5,
                ..ok
            },
            Error::InvalidConfig(F::AdaptFactor),
        ),
        (
            McConfig {
                adapt_factor: 0.0,
                ..ok
            },
            Error::InvalidConfig(F::AdaptFactor),
        ),
        (
            McConfig {
                sample_interval: 0,
                ..ok
            },
            Error::InvalidConfig(F::SampleInterval),
        ),
        (
            McConfig {
                reference_particles: 0,
                ..ok
            },
            Error::InvalidConfig(F::ReferenceParticles),
        ),
        (
            McConfig {
                fraction_tolerance: 0.0,
                ..ok
            },
            Error::InvalidConfig(F::FractionTolerance),
        ),
        (
            McConfig {
                height_tolerance: f64::NAN,
                ..ok
            },
            Error::InvalidConfig(F::HeightTolerance),
        ),
        (
            McConfig { passes: 0, ..ok },
            Error::InvalidConfig(F::Passes),
        ),
        (
            McConfig {
                max_trials: 0,
                ..ok
            },
            Error::InvalidConfig(F::MaxTrials),
        ),
        (
            McConfig {
                pour_fraction: 0.5,
                ..ok
            },
            Error::InvalidConfig(F::PourFraction),
        ),
        (
            McConfig {
                pour_fraction: 0.0,
                ..ok
            },
            Error::InvalidConfig(F::PourFraction),
        ),
        (
            McConfig {
                pour_attempts: 0,
                ..ok
            },
            Error::InvalidConfig(F::PourAttempts),
        ),
        (
            McConfig {
                ceiling: 10.0,
                ..ok
            },
            Error::InvalidConfig(F::Ceiling),
        ),
        (
            McConfig {
                ceiling: f64::NAN,
                ..ok
            },
            Error::InvalidConfig(F::Ceiling),
        ),
        (
            McConfig {
                grid_height: -1.0,
                ..ok
            },
            Error::InvalidConfig(F::GridHeight),
        ),
        (
            McConfig {
                grid_height: 5.0,
                ..ok
            },
            Error::InvalidConfig(F::GridHeight),
        ),
        (
            McConfig {
                cell_capacity: 3,
                ..ok
            },
            Error::InvalidConfig(F::CellCapacity),
        ),
        (
            McConfig {
                measure: tapsim_kernel::measure::MeasureConfig {
                    slab_margin: -1.0,
                    ..ok.measure
                },
                ..ok
            },
            Error::InvalidConfig(F::SlabMargin),
        ),
        (
            McConfig {
                measure: tapsim_kernel::measure::MeasureConfig {
                    contact_tolerance: f64::NAN,
                    ..ok.measure
                },
                ..ok
            },
            Error::InvalidConfig(F::ContactTolerance),
        ),
    ];
    for (cfg, want) in cases {
        assert_eq!(
            tapsim_kernel::mc::Mc::storage_size(&cfg).unwrap_err(),
            want,
            "{cfg:?}"
        );
        assert_eq!(new_mc(&cfg).unwrap_err(), want);
    }
}

#[test]
fn too_little_storage_is_refused() {
    let cfg = small_config(100, 6.0, 1);
    let need = tapsim_kernel::mc::Mc::storage_size(&cfg).unwrap();
    let mut f = vec![0.0; need.floats];
    let mut w = vec![0u32; need.words - 1];
    let storage = tapsim_kernel::Storage {
        floats: &mut f,
        words: &mut w,
    };
    assert_eq!(
        tapsim_kernel::mc::Mc::new(&cfg, storage).unwrap_err(),
        Error::StorageTooSmall
    );
    let mut f = vec![0.0; need.floats - 1];
    let mut w = vec![0u32; need.words];
    let storage = tapsim_kernel::Storage {
        floats: &mut f,
        words: &mut w,
    };
    assert_eq!(
        tapsim_kernel::mc::Mc::new(&cfg, storage).unwrap_err(),
        Error::StorageTooSmall
    );
}

#[test]
fn intervals_scale_with_particle_count() {
    let mc = new_mc(&small_config(1728, 12.0, 1)).unwrap();
    assert_eq!((mc.adapt_every(), mc.sample_every()), (5_000, 500_000));
    let cfg = McConfig {
        scale_intervals: false,
        ..small_config(1728, 12.0, 1)
    };
    let mc = new_mc(&cfg).unwrap();
    assert_eq!((mc.adapt_every(), mc.sample_every()), (10_000, 1_000_000));
}

#[test]
fn a_settle_stops_at_its_cap_and_says_so() {
    let cfg = McConfig {
        max_trials: 12_345,
        ..small_config(200, 6.0, 2)
    };
    let mut mc = new_mc(&cfg).unwrap();
    let p = mc.pour().unwrap();
    assert_eq!((p.outcome, p.trials), (Outcome::Capped, 12_345));
}

#[test]
fn a_frozen_settle_is_reported() {
    // δ shrinks by half at every window: it passes delta_min long before v settles.
    let cfg = McConfig {
        adapt_factor: 0.5,
        delta_min: 1e-3,
        passes: 1000,
        ..small_config(200, 6.0, 2)
    };
    let mut mc = new_mc(&cfg).unwrap();
    let p = mc.pour().unwrap();
    assert_eq!(p.outcome, Outcome::Frozen);
    assert!(p.delta < 1e-3 && p.delta >= 0.5e-3, "{}", p.delta);
}

#[test]
fn the_letter_exact_rule_ends_no_later() {
    let strict = McConfig {
        rule: SettleRule::FractionOnly,
        ..small_config(400, 8.0, 4)
    };
    let mut a = new_mc(&strict).unwrap();
    let mut b = new_mc(&small_config(400, 8.0, 4)).unwrap();
    let (pa, pb) = (a.pour().unwrap(), b.pour().unwrap());
    assert_eq!(
        (pa.outcome, pb.outcome),
        (Outcome::Converged, Outcome::Converged)
    );
    assert!(pa.trials <= pb.trials, "{} > {}", pa.trials, pb.trials);
}

#[test]
fn poured_beds_match_the_paper() {
    // Paper: poured assemblies have bulk solids fractions 0.56–0.58, about 22 d deep.
    for seed in [1, 2, 3] {
        let mut mc = new_mc(&McConfig {
            seed,
            ..McConfig::default()
        })
        .unwrap();
        let p = mc.pour().unwrap();
        let m = mc.measure().unwrap();
        assert_eq!(p.outcome, Outcome::Converged, "seed {seed}");
        let v = m.bed.bulk_fraction;
        assert!((0.56..=0.58).contains(&v), "seed {seed}: poured v = {v}");
        let h = m.bed.surface_height;
        assert!((20.0..=24.0).contains(&h), "seed {seed}: bed height {h} d");
    }
}

#[test]
fn cancel_ends_the_operation_and_keeps_the_bed() {
    let mut mc = new_mc(&small_config(200, 6.0, 3)).unwrap();
    mc.pour().unwrap();
    mc.begin_tap(Tap::Lift { gamma: 0.25 }).unwrap();
    mc.advance(1000).unwrap();
    let before = bits(mc.positions());
    mc.cancel();
    assert!(!mc.busy());
    assert_eq!(mc.measure().unwrap().outcome, Outcome::Cancelled);
    assert!(bits(mc.positions()) == before);
    assert_eq!(mc.advance(1).unwrap_err(), Error::Idle);
    assert_eq!(
        mc.tap(Tap::Lift { gamma: 0.25 }).unwrap().outcome,
        Outcome::Converged
    );
}

#[test]
fn a_lambda_tap_dilates_from_the_floor_and_shakes_sideways_within_its_amplitude() {
    let mut mc = new_mc(&small_config(300, 6.0, 4)).unwrap();
    mc.pour().unwrap();
    let before = mc.positions().to_vec();
    let lambda = 1.05;
    mc.begin_tap(Tap::Dilate { lambda }).unwrap();
    let (a, l) = (lambda - 1.0, 6.0);
    let mut moved = 0;
    for (p, q) in before.iter().zip(mc.positions()) {
        assert_eq!(q[1], p[1] * lambda, "heights scale from the floor");
        for axis in [0, 2] {
            let d = tapsim_kernel::World::min_image(q[axis] - p[axis], l);
            assert!(d.abs() <= a, "lateral step {d} beyond A = {a}");
        }
        moved += usize::from(q[0] != p[0]);
    }
    // Dilation opens vertical gaps only; spheres side by side stay in contact, so in a dense bed
    // most lateral trials collide (≈ 15 % succeed here). Some must.
    assert!(moved > 10, "only {moved} of 300 spheres moved sideways");
}
