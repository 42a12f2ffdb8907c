//! `tapsim study --engine dmd` on tiny beds: the outputs, units of d, thread independence bit for
//! bit, the DMD flags and TOML keys, and bad input refused naming the flag.

use std::fs;
use std::path::Path;
use std::process::Output;

use serde_json::Value;

mod common;
use common::{files, ok, read, refused, scratch, tapsim};

/// A tiny DMD bed: 60 spheres in a 4 d × 4 d box, the pour capped at 20 000 steps (≈ 0.16 s),
/// 2 taps with a 0.05 s rest (≈ 14 000 steps each), 2 realizations: ≈ 6×10⁶ particle-steps.
const TINY: &[&str] = &[
    "--engine",
    "dmd",
    "--particles",
    "60",
    "--box-x",
    "4",
    "--box-z",
    "4",
    "--max-pour-steps",
    "20000",
    "--tap-rest",
    "0.05",
    "--taps",
    "2",
    "--realizations",
    "2",
    "--quiet",
];

const HEADER: &str = "tap,v_mean,v_std,v_global_mean,nc_mean,height_mean,steps_mean,converged_fraction,kinetic_mean,kinetic_max,max_overlap_mean,force_bearing_mean,v_sem";

fn study(out: &Path, extra: &[&str]) -> Output {
    common::study(TINY, out, extra)
}

/// Checks the outputs of a TINY study; returns the realization hashes.
fn check(dir: &Path) -> Vec<String> {
    let text = read(&dir.join("taps.csv"));
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(HEADER));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3, "row 0 is the poured bed");
    // 2 taps of round((1/15 + 0.05)/Δt) steps, Δt = t_c/50.
    let dt = read(&dir.join("summary.json"));
    let summary: Value = serde_json::from_str(&dt).unwrap();
    let steps = summary["dmd"]["steps_per_tap"].as_u64().unwrap() as f64;
    let time_step = summary["dmd"]["time_step_s"].as_f64().unwrap();
    assert_eq!(steps, ((1.0 / 15.0 + 0.05) / time_step).round());
    for (t, r) in rows.iter().enumerate() {
        assert_eq!(r[0], t as f64);
        assert!(r[3] > 0.2 && r[3] < 0.75, "v_global_mean {}", r[3]);
        // Heights in d (not m): 60 spheres on 16 d² stand a few d high.
        assert!(
            r[5] > 2.0 && r[5] < 10.0,
            "height_mean {} is not in d",
            r[5]
        );
        assert_eq!(r[6], if t == 0 { 20_000.0 } else { steps }, "steps");
        assert!(
            r[8] >= 0.0 && r[8] <= r[9],
            "kinetic mean {} max {}",
            r[8],
            r[9]
        );
        assert!(r[10] >= 0.0 && r[10] < 0.05, "max overlap {} d", r[10]);
    }
    assert_eq!(summary["engine"], "dmd");
    assert_eq!(summary["configuration"]["engine"], "dmd");
    assert_eq!(summary["configuration"]["particles"], 60);
    assert_eq!(summary["configuration"]["tap_rest_s"], 0.05);
    assert_eq!(summary["taps_done"], 2);
    assert_eq!(summary["tap"]["kind"], "half-sine");
    let kinetic = summary["dmd"]["kinetic_end_of_rest_mean"]
        .as_array()
        .unwrap();
    assert_eq!(kinetic.len(), 3);
    for svg in ["v_vs_taps.svg", "profile.svg"] {
        assert!(read(&dir.join(svg)).trim_end().ends_with("</svg>"), "{svg}");
    }
    for t in [0, 2] {
        let p = read(&dir.join(format!("profile_{t}.csv")));
        let total: f64 = p
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(1).unwrap().parse::<f64>().unwrap())
            .sum();
        assert!((total - 1.0).abs() < 1e-9, "profile_{t} sums to {total}");
    }
    let mut hashes = Vec::new();
    for (k, h) in summary["realization_hashes"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let xyz = read(&dir.join(format!("final_{k}.xyz")));
        let mut lines = xyz.lines();
        assert_eq!(lines.next(), Some("60"));
        assert!(lines.next().unwrap().starts_with("Lattice=\"4 0 0 0 "));
        for l in lines {
            let p: Vec<f64> = l.split(' ').skip(1).map(|x| x.parse().unwrap()).collect();
            // Positions in d: inside the 4 d box, above the floor by about a radius.
            assert!(
                p[0] >= 0.0 && p[0] < 4.0 && p[2] >= 0.0 && p[2] < 4.0,
                "{l}"
            );
            assert!(p[1] > 0.4 && p[1] < 20.0, "{l}");
            assert_eq!(p[3], 0.5);
        }
        hashes.push(format!("{}:{}", h["state_hash"], h["positions_fnv1a64"]));
    }
    assert_eq!(hashes.len(), 2);
    hashes
}

#[test]
fn dmd_study_writes_the_outputs_in_units_of_d_and_threads_do_not_change_a_bit() {
    let root = scratch("threads");
    let (one, two) = (root.join("one"), root.join("two"));
    ok(&study(&one, &["--threads", "1"]));
    ok(&study(&two, &["--threads", "2"]));
    let (h1, h2) = (check(&one), check(&two));
    assert_eq!(h1, h2, "hashes differ between --threads 1 and 2");
    assert_ne!(h1[0], h1[1], "realizations are different streams");
    let (f1, f2) = (files(&one), files(&two));
    assert_eq!(f1.keys().collect::<Vec<_>>(), f2.keys().collect::<Vec<_>>());
    for (name, text) in &f1 {
        if name != "summary.json" {
            assert!(
                text == &f2[name],
                "{name} differs between --threads 1 and 2"
            );
        }
    }
    // One bed on 2 and 3 threads (its steps' parts on every thread), and two beds on 3 threads
    // (one on 2 workers, one on 1): the same bits again.
    let single: Vec<_> = ["1", "2", "3"]
        .iter()
        .map(|k| {
            let dir = root.join(format!("single{k}"));
            ok(&study(&dir, &["--threads", k, "--realizations", "1"]));
            files(&dir)
        })
        .collect();
    let uneven = root.join("uneven");
    ok(&study(&uneven, &["--threads", "3"]));
    for (name, text) in files(&uneven).iter().filter(|(n, _)| *n != "summary.json") {
        assert!(
            text == &f1[name],
            "{name} differs between --threads 1 and 3"
        );
    }
    for other in &single[1..] {
        for (name, text) in single[0].iter().filter(|(n, _)| *n != "summary.json") {
            assert!(
                text == &other[name],
                "{name} of one bed differs with its steps on several threads"
            );
        }
    }
    // Another seed, another bed.
    let three = root.join("three");
    ok(&study(&three, &["--seed", "7"]));
    assert_ne!(check(&three), h1);
}

fn dry_run(args: &[&str]) -> Value {
    let mut all = vec!["study", "--dry-run", "--engine", "dmd"];
    all.extend_from_slice(args);
    let o = tapsim(&all);
    ok(&o);
    serde_json::from_str(&String::from_utf8_lossy(&o.stdout)).unwrap()
}

#[test]
fn dmd_flags_and_toml_keys_reach_the_kernel_configuration() {
    let d = dry_run(&[]);
    let c = &d["configuration"];
    assert_eq!(d["engine"], "dmd");
    assert_eq!(
        (d["taps"].as_u64(), d["realizations"].as_u64()),
        (Some(5), Some(2))
    );
    assert_eq!(c["particles"], 600);
    assert_eq!(
        (c["box_x"].as_f64(), c["box_z"].as_f64()),
        (Some(6.0), Some(6.0))
    );
    assert_eq!(c["tap_amplitude_m"], 8.97e-3, "the paper's tap by default");
    assert_eq!(c["friction"], 0.1);

    let d = dry_run(&[
        "--friction",
        "0.3",
        "--floor-friction",
        "0.2",
        "--pour-friction",
        "0.5",
        "--restitution",
        "0.8",
        "--stiffness",
        "1e5",
        "--time-step",
        "1e-5",
        "--tap-amplitude",
        "0.5",
        "--tap-duration",
        "0.05",
        "--tap-rest",
        "0.2",
        "--settle-energy",
        "1e-4",
        "--damping",
        "0.01",
        "--diameter",
        "0.01",
        "--density",
        "2500",
        "--particles",
        "300",
        "--box-x",
        "5",
        "--box-z",
        "7",
        "--gravity",
        "0.5",
    ]);
    let c = &d["configuration"];
    for (key, value) in [
        ("friction", 0.3),
        ("floor_friction", 0.2),
        ("pour_friction", 0.5),
        ("restitution", 0.8),
        ("stiffness_n_m", 1e5),
        ("time_step_s", 1e-5),
        ("tap_amplitude_d", 0.5),
        ("tap_duration_s", 0.05),
        ("tap_rest_s", 0.2),
        ("settle_energy_mgd", 1e-4),
        ("damping", 0.01),
        ("diameter_m", 0.01),
        ("density_kg_m3", 2500.0),
        ("box_x", 5.0),
        ("box_z", 7.0),
        ("gravity_g", 0.5),
    ] {
        assert_eq!(c[key].as_f64(), Some(value), "{key}: {c}");
    }
    assert_eq!(c["particles"], 300);

    // Γ instead of an amplitude: a = Γ g (τ/π)².
    let d = dry_run(&["--tap", "gamma=2", "--tap-duration", "0.1"]);
    let a = d["configuration"]["tap_amplitude_m"].as_f64().unwrap();
    let want = 2.0 * 9.81 * (0.1 / std::f64::consts::PI).powi(2);
    assert!((a - want).abs() < 1e-15, "{a} vs {want}");

    // The same keys in a TOML file; flags override it.
    let root = scratch("toml");
    let file = root.join("dmd.toml");
    fs::write(
        &file,
        "engine = \"dmd\"\nfriction = 0.4\nrestitution = 0.7\ntap-amplitude = 0.2\nparticles = 100\n",
    )
    .unwrap();
    let o = tapsim(&[
        "study",
        "--dry-run",
        "--config",
        file.to_str().unwrap(),
        "--restitution",
        "0.95",
    ]);
    ok(&o);
    let d: Value = serde_json::from_str(&String::from_utf8_lossy(&o.stdout)).unwrap();
    let c = &d["configuration"];
    assert_eq!(d["engine"], "dmd");
    assert_eq!(c["friction"], 0.4);
    assert_eq!(c["restitution"], 0.95);
    assert_eq!(c["tap_amplitude_d"], 0.2);
    assert_eq!(c["particles"], 100);
}

/// Bad input: exit status 2, one line on stderr naming `flag`, no output written.
#[test]
fn bad_dmd_input_is_refused_naming_the_flag() {
    let dmd = |extra: &[&str], flag: &str| {
        let mut args = vec!["--engine", "dmd"];
        args.extend_from_slice(extra);
        refused(&args, flag);
    };
    dmd(&["--friction", "-0.1"], "--friction");
    dmd(&["--floor-friction", "nan"], "--floor-friction");
    dmd(&["--pour-friction", "-1"], "--pour-friction");
    dmd(&["--restitution", "0"], "--restitution");
    dmd(&["--restitution", "1.5"], "--restitution");
    dmd(&["--stiffness", "0"], "--stiffness");
    dmd(&["--time-step", "1e-3"], "--time-step");
    // Below t_c/10 (4.1e-5 s) but above 1/12 period of the K_T0 = 4 K1 tangential mode (1.9e-5 s).
    dmd(
        &["--tangential-ratio", "4", "--time-step", "3e-5"],
        "--time-step",
    );
    dmd(&["--tap-amplitude", "-1"], "--tap-amplitude");
    dmd(&["--tap-duration", "0"], "--tap-duration");
    dmd(&["--tap-rest", "-1"], "--tap-rest");
    dmd(&["--settle-energy", "0"], "--settle-energy");
    dmd(&["--damping", "-1"], "--damping");
    dmd(&["--diameter", "0"], "--diameter");
    dmd(&["--density", "-5"], "--density");
    dmd(&["--box-x", "2"], "--box-x");
    dmd(&["--particles", "0"], "--particles");
    dmd(&["--tap", "lambda=1.02"], "--tap");
    dmd(
        &["--tap", "gamma=2", "--tap-amplitude", "0.3"],
        "--tap-amplitude",
    );
    dmd(&["--beta", "10"], "--beta");
    dmd(&["--preset", "fig3"], "--preset");
    dmd(&["--engine", "gpu"], "--engine");
    refused(&["--friction", "0.2"], "--friction");
    let o = tapsim(&["compare", "--engine", "dmd"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--engine"));
}
