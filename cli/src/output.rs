//! Output files of a study (formats in cli/README.md): tables, extended XYZ, summary, plots.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use serde_json::{json, Value};
use tapsim_kernel::dmd::{DmdConfig, STANDARD_GRAVITY};
use tapsim_kernel::mc::{LateralAmplitude, McConfig, Outcome, SettleRule, Tap};

use crate::fit::{fit_inverse_log, uncertainty, InverseLogFit};
use crate::plot::{Plot, Series};
use crate::run::{equal_energy_lambda, Arm, Realization, Run, Shake, Sink};
use crate::settings::Settings;

/// The paper's λ for Fig. 3.
pub const PAPER_LAMBDA: f64 = 1.025;

/// Close-packed layer spacing `sqrt(2/3)` d.
const LAYER_SPACING: f64 = 0.816_496_580_927_726;

/// Ensemble averages of one tap (one row of taps.csv).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// Tap number (0 = poured).
    pub tap: u32,
    /// ⟨v⟩.
    pub v_mean: f64,
    /// The paper's 1/M standard deviation of v.
    pub v_std: f64,
    /// Standard error of ⟨v⟩, `v_std / sqrt(M − 1)` (NaN for M = 1).
    pub v_sem: f64,
    /// Mean global solids fraction.
    pub v_global_mean: f64,
    /// Mean coordination number.
    pub nc_mean: f64,
    /// Mean bed surface height H_s, in d.
    pub height_mean: f64,
    /// Mean trial moves of the settle.
    pub trials_mean: f64,
    /// Fraction of realizations whose settle converged.
    pub converged_fraction: f64,
    /// Mean center height ȳ, in d (not in taps.csv; used for the injected energy).
    pub mean_height: f64,
    /// DMD: mean kinetic energy per particle at the end of the pour or tap rest, in m g d.
    pub kinetic_mean: f64,
    /// DMD: the largest of the realizations' kinetic energies per particle, in m g d.
    pub kinetic_max: f64,
    /// DMD: mean of the realizations' largest overlap, in d.
    pub max_overlap_mean: f64,
    /// DMD: mean force-bearing contacts per particle.
    pub force_bearing_mean: f64,
}

/// The rows of taps.csv for one arm: averages over realizations, taken in realization order.
pub fn rows(arm: &Arm) -> Vec<Row> {
    let taps = arm
        .realizations
        .iter()
        .map(|x| x.records.len())
        .min()
        .unwrap_or(0);
    (0..taps).filter_map(|t| row(arm, t)).collect()
}

/// Row `t` of taps.csv for one arm, once every realization has reached tap `t`.
pub fn row(arm: &Arm, t: usize) -> Option<Row> {
    let r = &arm.realizations;
    if r.is_empty() || r.iter().any(|x| x.records.len() <= t) {
        return None;
    }
    let m = r.len() as f64;
    let mean = |f: &dyn Fn(usize) -> f64| (0..r.len()).map(f).sum::<f64>() / m;
    let v_mean = mean(&|k| r[k].records[t].v);
    let var = mean(&|k| (r[k].records[t].v - v_mean).powi(2));
    let v_std = var.sqrt();
    Some(Row {
        tap: t as u32,
        v_mean,
        v_std,
        v_sem: if r.len() > 1 {
            v_std / (m - 1.0).sqrt()
        } else {
            f64::NAN
        },
        v_global_mean: mean(&|k| r[k].records[t].v_global),
        nc_mean: mean(&|k| r[k].records[t].nc),
        height_mean: mean(&|k| r[k].records[t].surface_height),
        trials_mean: mean(&|k| r[k].records[t].trials as f64),
        converged_fraction: mean(&|k| {
            f64::from(u8::from(r[k].records[t].outcome == Outcome::Converged))
        }),
        mean_height: mean(&|k| r[k].records[t].mean_height),
        kinetic_mean: mean(&|k| r[k].records[t].kinetic),
        kinetic_max: r.iter().map(|x| x.records[t].kinetic).fold(0.0, f64::max),
        max_overlap_mean: mean(&|k| r[k].records[t].max_overlap),
        force_bearing_mean: mean(&|k| r[k].records[t].force_bearing),
    })
}

/// Realization-averaged profiles at the taps of `profile_at` that every realization has reached:
/// (tap, n̄ per bin), bins padded with zeros to the longest.
pub fn profiles(arm: &Arm, profile_at: &[u32]) -> Vec<(u32, Vec<f64>)> {
    let m = arm.realizations.len() as f64;
    fn of(r: &Realization, tap: u32) -> Option<&Vec<f64>> {
        r.profiles.iter().find(|p| p.0 == tap).map(|p| &p.1)
    }
    profile_at
        .iter()
        .filter_map(|&tap| {
            let all: Option<Vec<&Vec<f64>>> = arm.realizations.iter().map(|r| of(r, tap)).collect();
            let all = all.filter(|a| !a.is_empty())?;
            let len = all.iter().map(|p| p.len()).max().unwrap_or(0);
            let mut sum = vec![0.0; len];
            for p in &all {
                for (s, x) in sum.iter_mut().zip(p.iter()) {
                    *s += x;
                }
            }
            Some((tap, sum.into_iter().map(|s| s / m).collect()))
        })
        .collect()
}

/// FNV-1a 64 over the little-endian bits of the positions (x, y, z per particle, −0.0 as +0.0):
/// ties summary.json to the `final_<k>.xyz` files (the state hash covers the whole state).
pub fn positions_fnv1a64(positions: &[[f64; 3]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for c in positions.iter().flatten() {
        let c = if *c == 0.0 { 0.0f64 } else { *c };
        for byte in c.to_bits().to_le_bytes() {
            h ^= u64::from(byte);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// The taps.csv header. New columns are only ever added at the end (hosts that reproduce the
/// table compare it column by column by name).
pub const TAPS_HEADER: &str =
    "tap,v_mean,v_std,v_global_mean,nc_mean,height_mean,trials_mean,converged_fraction,v_sem";

/// The taps.csv header of a DMD study: `steps_mean` for `trials_mean`, and the DMD extras.
pub const DMD_TAPS_HEADER: &str = "tap,v_mean,v_std,v_global_mean,nc_mean,height_mean,steps_mean,converged_fraction,kinetic_mean,kinetic_max,max_overlap_mean,force_bearing_mean,v_sem";

/// One line of taps.csv.
fn taps_row(r: &Row, dmd: bool) -> String {
    let mut s = format!(
        "{},{},{},{},{},{},{},{}",
        r.tap,
        r.v_mean,
        r.v_std,
        r.v_global_mean,
        r.nc_mean,
        r.height_mean,
        r.trials_mean,
        r.converged_fraction
    );
    if dmd {
        let _ = write!(
            s,
            ",{},{},{},{}",
            r.kinetic_mean, r.kinetic_max, r.max_overlap_mean, r.force_bearing_mean
        );
    }
    let _ = writeln!(s, ",{}", r.v_sem);
    s
}

fn taps_csv(rows: &[Row], dmd: bool) -> String {
    let mut s = format!("{}\n", if dmd { DMD_TAPS_HEADER } else { TAPS_HEADER });
    for r in rows {
        s.push_str(&taps_row(r, dmd));
    }
    s
}

/// The taps_by_realization.csv header.
pub const BY_REALIZATION_HEADER: &str =
    "tap,realization,v,v_global,nc,height,trials,outcome,mean_height";

/// The taps_by_realization.csv header of a DMD study.
pub const DMD_BY_REALIZATION_HEADER: &str = "tap,realization,v,v_global,nc,height,steps,outcome,mean_height,kinetic,max_overlap,force_bearing";

/// The name of a settle outcome in taps_by_realization.csv.
pub fn outcome_name(o: Outcome) -> &'static str {
    match o {
        Outcome::Converged => "converged",
        Outcome::Capped => "capped",
        Outcome::Frozen => "frozen",
        Outcome::PlacementFailed => "placement-failed",
        Outcome::Running => "running",
        Outcome::Cancelled => "cancelled",
    }
}

/// The lines of taps_by_realization.csv for tap `t`, realization by realization.
fn by_realization_rows(arm: &Arm, t: usize, dmd: bool) -> String {
    let mut s = String::new();
    for (k, r) in arm.realizations.iter().enumerate() {
        let Some(x) = r.records.get(t) else { continue };
        let _ = write!(
            s,
            "{t},{k},{},{},{},{},{},{},{}",
            x.v,
            x.v_global,
            x.nc,
            x.surface_height,
            x.trials,
            outcome_name(x.outcome),
            x.mean_height
        );
        if dmd {
            let _ = write!(s, ",{},{},{}", x.kinetic, x.max_overlap, x.force_bearing);
        }
        s.push('\n');
    }
    s
}

fn by_realization_csv(arm: &Arm, taps: usize, dmd: bool) -> String {
    let mut s = format!(
        "{}\n",
        if dmd {
            DMD_BY_REALIZATION_HEADER
        } else {
            BY_REALIZATION_HEADER
        }
    );
    for t in 0..=taps {
        s.push_str(&by_realization_rows(arm, t, dmd));
    }
    s
}

fn profile_csv(bin: f64, nbar: &[f64]) -> String {
    let mut s = String::from("y_over_d,nbar\n");
    for (k, n) in nbar.iter().enumerate() {
        let _ = writeln!(s, "{},{}", bin_center(k, bin), n);
    }
    s
}

/// Center of profile bin `k`, rounded to 12 decimals so `0.075` does not print as
/// `0.07500000000000001`.
fn bin_center(k: usize, bin: f64) -> f64 {
    let c = (k as f64 + 0.5) * bin;
    format!("{c:.12}").parse().unwrap_or(c)
}

/// The species of every sphere in the XYZ files: `X`, which ASE reads as its dummy atom (atomic
/// number 0) and OVITO as a particle type named X; a made-up name such as `G` stops ASE.
pub const SPECIES: &str = "X";

/// One extended XYZ frame that OVITO and ASE read: a box of height `height` above the floor;
/// DMD frames add the velocities (d/s) and angular velocities (rad/s).
pub fn xyz(r: &Realization, settings: &Settings, height: f64, tap: u32, k: usize) -> String {
    let (box_x, box_z, seed) = match &settings.dmd {
        Some(c) => (c.box_x, c.box_z, c.seed),
        None => (settings.mc.box_x, settings.mc.box_z, settings.mc.seed),
    };
    let dmd = !r.velocities.is_empty();
    let mut s = String::with_capacity(if dmd { 160 } else { 64 } * r.positions.len() + 256);
    let _ = writeln!(s, "{}", r.positions.len());
    let _ = writeln!(
        s,
        "Lattice=\"{} 0 0 0 {} 0 0 0 {}\" Properties=species:S:1:pos:R:3:radius:R:1{} pbc=\"T F T\" tap={} realization={} seed={} stream={}{}",
        box_x,
        height,
        box_z,
        if dmd { ":velo:R:3:omega:R:3" } else { "" },
        tap,
        k,
        seed,
        k,
        if dmd { " units=\"length d, velo d/s, omega rad/s\"" } else { "" }
    );
    for (i, p) in r.positions.iter().enumerate() {
        let _ = write!(s, "{SPECIES} {} {} {} 0.5", p[0], p[1], p[2]);
        if let (Some(v), Some(w)) = (r.velocities.get(i), r.spins.get(i)) {
            let _ = write!(s, " {} {} {} {} {} {}", v[0], v[1], v[2], w[0], w[1], w[2]);
        }
        s.push('\n');
    }
    s
}

/// Writes `text` to `path` atomically: into a temporary file beside it, then renamed over it, so
/// a reader (or a study killed at any moment) sees the old file or the new one, never a part.
///
/// # Errors
/// A file that cannot be written.
pub fn write(path: &Path, text: impl AsRef<[u8]>) -> Result<(), String> {
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    fs::write(&tmp, text)
        .and_then(|()| fs::rename(&tmp, path))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Appends `text` to `path` with one write (whole rows or frames at a time).
fn append(path: &Path, text: &str) -> Result<(), String> {
    use std::io::Write as _;
    fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(path)
        .and_then(|mut f| f.write_all(text.as_bytes()))
        .map_err(|e| format!("cannot append to {}: {e}", path.display()))
}

/// The kernel configuration as JSON (β* = ∞ as the string "inf").
pub fn config_json(c: &McConfig) -> Value {
    json!({
        "particles": c.particles,
        "box_x": c.box_x,
        "box_z": c.box_z,
        "beta": if c.beta.is_finite() { json!(c.beta) } else { json!("inf") },
        "gravity": c.gravity,
        "delta_pour": c.delta_pour,
        "delta_tap": c.delta_tap,
        "delta_min": c.delta_min,
        "adapt": c.adapt,
        "adapt_interval": c.adapt_interval,
        "adapt_factor": c.adapt_factor,
        "sample_interval": c.sample_interval,
        "scale_intervals": c.scale_intervals,
        "reference_particles": c.reference_particles,
        "settle_rule": match c.rule {
            SettleRule::FractionAndHeight => "fraction-and-height",
            SettleRule::FractionOnly => "fraction-only",
        },
        "fraction_tolerance": c.fraction_tolerance,
        "height_tolerance": c.height_tolerance,
        "passes": c.passes,
        "max_trials": c.max_trials,
        "pour_fraction": c.pour_fraction,
        "pour_attempts": c.pour_attempts,
        "lateral_amplitude": match c.lateral_amplitude {
            LateralAmplitude::Uniform => "uniform",
            LateralAmplitude::HeightProportional => "height-proportional",
        },
        "grid_height": c.grid_height,
        "ceiling": c.ceiling, // null: an open top
        "cell_capacity": c.cell_capacity,
        "slab_margin": c.measure.slab_margin,
        "contact_tolerance": c.measure.contact_tolerance,
        "seed": c.seed,
    })
}

/// The DMD configuration as JSON: SI units as the kernel takes them, plus the derived lengths
/// in d and gravity in g so that it reads next to a Monte Carlo summary.
pub fn dmd_config_json(c: &DmdConfig) -> Value {
    json!({
        "engine": "dmd",
        "units": "SI (m, kg, s); box_x, box_z, skin, grid_height and slab_margin in d",
        "particles": c.particles,
        "box_x": c.box_x,
        "box_z": c.box_z,
        "diameter_m": c.diameter,
        "density_kg_m3": c.density,
        "gravity_m_s2": c.gravity,
        "gravity_g": c.gravity / STANDARD_GRAVITY,
        "stiffness_n_m": c.stiffness,
        "restitution": c.restitution,
        "tangential_ratio": c.tangential_ratio,
        "friction": c.friction,
        "floor_friction": c.floor_friction,
        "pour_friction": c.pour_friction,
        "damping": c.damping,
        "time_step_s": c.time_step, // 0: automatic t_c/50
        "tap_amplitude_m": c.tap.amplitude,
        "tap_amplitude_d": c.tap.amplitude / c.diameter,
        "tap_duration_s": c.tap.duration,
        "tap_rest_s": c.tap.rest,
        "settle_energy_mgd": c.settle_energy,
        "settle_interval": c.settle_interval,
        "max_pour_steps": c.max_pour_steps,
        "pour_fraction": c.pour_fraction,
        "pour_attempts": c.pour_attempts,
        "contact_capacity": c.contact_capacity,
        "skin": c.skin,
        "neighbour_capacity": c.neighbour_capacity,
        "grid_height": c.grid_height,
        "slab_margin": c.measure.slab_margin,
        "contact_tolerance": c.measure.contact_tolerance,
        "seed": c.seed,
    })
}

/// The configuration of the study's engine as JSON.
pub fn settings_config_json(s: &Settings) -> Value {
    match &s.dmd {
        Some(c) => dmd_config_json(c),
        None => config_json(&s.mc),
    }
}

fn tap_json(tap: &Shake) -> Value {
    match tap {
        Shake::Mc(Tap::Lift { gamma }) => json!({ "kind": "gamma", "gamma": gamma }),
        Shake::Mc(Tap::Dilate { lambda }) => json!({ "kind": "lambda", "lambda": lambda }),
        Shake::Dmd(h, g) => json!({
            "kind": "half-sine",
            "gamma_peak_acceleration_g": gamma_of(h, *g),
            "amplitude_m": h.amplitude,
            "duration_s": h.duration,
            "rest_s": h.rest,
        }),
    }
}

fn fit_json(fit: Option<InverseLogFit>, points: &[(f64, f64)]) -> Value {
    match fit {
        Some(f) => {
            let u = uncertainty(points, &f);
            json!({
                "model": "v(n) = v_f - delta_v / (1 + B ln(1 + n/tau))",
                "v_f": f.v_final,
                "delta_v": f.delta_v,
                "B": f.b,
                "tau": f.tau,
                "rms_residual": f.rms,
                "points": f.points,
                "at_search_bound": f.at_bound,
                "tau_beyond_data": f.tau_beyond_data,
                "standard_errors": {
                    "v_f": u.v_final,
                    "delta_v": u.delta_v,
                    "B": u.b,
                    "tau": u.tau,
                },
                "standard_errors_note": u.note,
            })
        }
        None => Value::Null,
    }
}

fn outcome_counts(arm: &Arm) -> Value {
    let mut counts = [0u64; 6];
    for r in &arm.realizations {
        for rec in &r.records {
            counts[match rec.outcome {
                Outcome::Converged => 0,
                Outcome::Capped => 1,
                Outcome::Frozen => 2,
                Outcome::PlacementFailed => 3,
                Outcome::Running => 4,
                Outcome::Cancelled => 5,
            }] += 1;
        }
    }
    json!({
        "converged": counts[0], "capped": counts[1], "frozen": counts[2],
        "placement_failed": counts[3], "running": counts[4], "cancelled": counts[5],
    })
}

/// Settings common to every summary.
fn study_json(settings: &Settings, run: &Run) -> Value {
    json!({
        "tapsim_version": env!("CARGO_PKG_VERSION"),
        "kernel_version": tapsim_kernel::VERSION,
        "engine": if settings.dmd.is_some() { "dmd" } else { "mc" },
        "seed": settings.dmd.as_ref().map_or(settings.mc.seed, |c| c.seed),
        "configuration": settings_config_json(settings),
        "taps_requested": settings.taps,
        "taps_done": run.taps_done,
        "realizations": settings.realizations,
        "threads": settings.threads,
        "profile_at": settings.profile_at,
        "profile_bin": settings.profile_bin,
        "interrupted": run.interrupted,
        "failure": run.failure,
        "run_time_s": run.elapsed.as_secs_f64(),
        "resumed_from_tap": run.resumed_from,
        "checkpoint_every": settings.checkpoint_every,
        "frames_every": settings.frames_every,
    })
}

/// The points the inverse-log law is fitted to: (tap, ⟨v⟩).
fn fit_points(rows: &[Row]) -> Vec<(f64, f64)> {
    rows.iter().map(|r| (f64::from(r.tap), r.v_mean)).collect()
}

/// What was written for one arm.
pub struct ArmOutput {
    /// Ensemble rows.
    pub rows: Vec<Row>,
    /// Fit of v_mean.
    pub fit: Option<InverseLogFit>,
}

/// Writes the full outputs of one arm into `dir`.
///
/// # Errors
/// A file that cannot be written.
pub fn write_arm(
    dir: &Path,
    settings: &Settings,
    run: &Run,
    arm: &Arm,
) -> Result<ArmOutput, String> {
    fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let rows = rows(arm);
    let profiles = profiles(arm, &settings.profile_at);
    for (tap, nbar) in &profiles {
        write(
            &dir.join(format!("profile_{tap}.csv")),
            profile_csv(settings.profile_bin, nbar),
        )?;
    }
    for (k, r) in arm.realizations.iter().enumerate() {
        let tap = r.tap().unwrap_or(0);
        write(
            &dir.join(format!("final_{k}.xyz")),
            xyz(r, settings, run.grid_height, tap, k),
        )?;
    }
    let points = fit_points(&rows);
    let fit = fit_inverse_log(&points);
    let hashes: Vec<Value> = arm
        .realizations
        .iter()
        .enumerate()
        .map(|(k, r)| {
            json!({
                "realization": k,
                "stream": k,
                "tap": r.tap(),
                "state_hash": format!("{:016x}", r.state_hash),
                "positions_fnv1a64": format!("{:016x}", positions_fnv1a64(&r.positions)),
                "final_v": r.records.last().map(|x| x.v),
            })
        })
        .collect();
    let mut summary = study_json(settings, run);
    let obj = summary.as_object_mut().expect("json! object");
    obj.insert("tap".into(), tap_json(&arm.tap));
    obj.insert("realization_hashes".into(), Value::Array(hashes));
    obj.insert("settle_outcomes".into(), outcome_counts(arm));
    obj.insert("inverse_log_fit".into(), fit_json(fit, &points));
    if let Some(c) = &settings.dmd {
        obj.insert("dmd".into(), dmd_json(c, arm, &rows));
    }
    if let Some(last) = rows.last() {
        obj.insert(
            "final".into(),
            json!({
                "tap": last.tap,
                "v_mean": last.v_mean,
                "v_std": last.v_std,
                "v_sem": finite(last.v_sem),
            }),
        );
    }
    write(
        &dir.join("summary.json"),
        &(serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())? + "\n"),
    )?;
    write(
        &dir.join("v_vs_taps.svg"),
        v_plot(&[(arm, &rows, fit)], "").to_svg(),
    )?;
    write(
        &dir.join("profile.svg"),
        profile_plot(arm, &profiles, settings.profile_bin).to_svg(),
    )?;
    Ok(ArmOutput { rows, fit })
}

/// The DMD extras of a summary: what the state hash covers, and the kinetic energy left
/// at the end of each tap's rest (docs/model.md §2: the paper's 0.3 s rest is not quiescent).
fn dmd_json(c: &DmdConfig, arm: &Arm, rows: &[Row]) -> Value {
    json!({
        "state_hash": "the DMD engine's state hash (positions, velocities, spins, forces, contact history, floor, counters)",
        "lengths": "converted from m to units of d = diameter_m in every output",
        "diameter_m": c.diameter,
        "steps_per_tap": match arm.tap {
            Shake::Dmd(h, _) => Some(h.steps(dmd_time_step(c))),
            Shake::Mc(_) => None,
        },
        "time_step_s": dmd_time_step(c),
        "kinetic_energy_unit": "m g d per particle (translational + rotational)",
        "kinetic_end_of_rest_mean": rows.iter().map(|r| r.kinetic_mean).collect::<Vec<_>>(),
        "kinetic_end_of_rest_max": rows.iter().map(|r| r.kinetic_max).collect::<Vec<_>>(),
        "max_overlap_mean_d": rows.iter().map(|r| r.max_overlap_mean).collect::<Vec<_>>(),
        "force_bearing_per_particle_mean": rows.iter().map(|r| r.force_bearing_mean).collect::<Vec<_>>(),
        "poured_kinetic_per_realization": arm.realizations.iter().map(|r| r.records.first().map(|x| x.kinetic)).collect::<Vec<_>>(),
    })
}

/// Γ = a (π/τ)²/g of a DMD tap under gravity `g` (m/s²); none without gravity.
fn gamma_of(h: &tapsim_kernel::dmd::HalfSine, g: f64) -> Option<f64> {
    (g > 0.0).then(|| h.gamma(g))
}

/// The time step a DMD configuration runs at (the automatic one, t_c/50 at the paper preset,
/// resolved as the kernel does).
pub fn dmd_time_step(c: &DmdConfig) -> f64 {
    if c.time_step > 0.0 {
        return c.time_step;
    }
    c.automatic_time_step()
}

fn tap_title(tap: &Shake) -> String {
    match tap {
        Shake::Mc(Tap::Lift { gamma }) => format!("γ = {gamma}"),
        Shake::Mc(Tap::Dilate { lambda }) => format!("λ = {}", round(*lambda, 6)),
        Shake::Dmd(h, g) => match gamma_of(h, *g) {
            Some(gamma) => format!("DMD Γ = {}", round(gamma, 4)),
            None => format!("DMD a = {} mm", round(h.amplitude * 1e3, 4)),
        },
    }
}

fn round(x: f64, digits: i32) -> f64 {
    let s = 10f64.powi(digits);
    (x * s).round() / s
}

fn v_plot(arms: &[(&Arm, &[Row], Option<InverseLogFit>)], title: &str) -> Plot {
    let mut series = Vec::new();
    for (k, (arm, rows, fit)) in arms.iter().enumerate() {
        series.push(Series {
            label: format!("{} ⟨v⟩ ± σ", tap_title(&arm.tap)),
            points: rows.iter().map(|r| (f64::from(r.tap), r.v_mean)).collect(),
            band: rows
                .iter()
                .map(|r| (f64::from(r.tap), r.v_mean - r.v_std, r.v_mean + r.v_std))
                .collect(),
            markers: true,
            colour: Some(k),
            ..Series::default()
        });
        if let (Some(f), true) = (fit, arms.len() == 1) {
            let last = rows.last().map_or(0.0, |r| f64::from(r.tap));
            series.push(Series {
                label: format!(
                    "fit v_f {:.4}, Δv {:.4}, B {:.3}, τ {:.3}{}",
                    f.v_final,
                    f.delta_v,
                    f.b,
                    f.tau,
                    if f.at_bound || f.tau_beyond_data {
                        " (B, τ not pinned down)"
                    } else {
                        ""
                    }
                ),
                points: (0..=200)
                    .map(|i| last * i as f64 / 200.0)
                    .map(|n| (n, f.eval(n)))
                    .collect(),
                dashed: true,
                colour: Some(6),
                ..Series::default()
            });
        }
    }
    let m = arms.first().map_or(0, |a| a.0.realizations.len());
    Plot {
        title: if title.is_empty() {
            format!(
                "Bulk solids fraction, {} (M = {m})",
                arms.iter()
                    .map(|a| tap_title(&a.0.tap))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        } else {
            title.to_string()
        },
        x_label: "tap n".into(),
        y_label: "bulk solids fraction ⟨v⟩".into(),
        series,
        ..Plot::default()
    }
}

fn profile_plot(arm: &Arm, profiles: &[(u32, Vec<f64>)], bin: f64) -> Plot {
    let series: Vec<Series> = profiles
        .iter()
        .enumerate()
        .map(|(k, (tap, nbar))| Series {
            label: if *tap == 0 {
                "poured (tap 0)".into()
            } else {
                format!("tap {tap}")
            },
            points: nbar
                .iter()
                .enumerate()
                .map(|(i, n)| (bin_center(i, bin), *n))
                .collect(),
            colour: Some(k),
            ..Series::default()
        })
        .collect();
    let top = series
        .iter()
        .flat_map(|s| s.points.last().map(|p| p.0))
        .fold(0.0, f64::max);
    let marks = (0..)
        .map(|k| 0.5 + k as f64 * LAYER_SPACING)
        .take_while(|y| *y <= top)
        .collect();
    Plot {
        title: format!(
            "Density profile n̄(y/d), {} (M = {}, bins {} d)",
            tap_title(&arm.tap),
            arm.realizations.len(),
            bin
        ),
        x_label: "height above the floor y/d".into(),
        y_label: "fraction of centers n̄".into(),
        series,
        x_marks: marks,
        x_marks_label: "close-packed layers y/d = 0.5 + k·√(2/3)".into(),
    }
}

/// Writes every output of a run into `settings.out`: one arm directly there, several arms each
/// in a subdirectory plus `compare.csv`, `compare.svg`, `final_v.csv` and `final_v.svg`.
///
/// # Errors
/// A file that cannot be written.
pub fn write_run(settings: &Settings, run: &Run) -> Result<Vec<PathBuf>, String> {
    let out = &settings.out;
    fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    if let [arm] = run.arms.as_slice() {
        write_arm(out, settings, run, arm)?;
        return Ok(vec![out.clone()]);
    }
    let mut written = Vec::new();
    let mut results = Vec::new();
    for arm in &run.arms {
        let dir = out.join(arm.spec.label());
        results.push(write_arm(&dir, settings, run, arm)?);
        written.push(dir);
    }
    // compare.csv: every arm's ⟨v⟩ and σ side by side.
    let labels: Vec<String> = run.arms.iter().map(|a| a.spec.label()).collect();
    let mut csv = String::from("tap");
    for l in &labels {
        let _ = write!(csv, ",{l}_v_mean,{l}_v_std");
    }
    csv.push('\n');
    let n = results.iter().map(|r| r.rows.len()).min().unwrap_or(0);
    for t in 0..n {
        let _ = write!(csv, "{t}");
        for r in &results {
            let _ = write!(csv, ",{},{}", r.rows[t].v_mean, r.rows[t].v_std);
        }
        csv.push('\n');
    }
    write(&out.join("compare.csv"), &csv)?;
    let plotted: Vec<(&Arm, &[Row], Option<InverseLogFit>)> = run
        .arms
        .iter()
        .zip(&results)
        .map(|(a, r)| (a, r.rows.as_slice(), r.fit))
        .collect();
    write(&out.join("compare.svg"), v_plot(&plotted, "").to_svg())?;

    // final_v.csv: ⟨v⟩ at the last tap against the intensity (the paper's Fig. 4 inset).
    let mut fin = String::from("arm,kind,intensity,tap,v_mean,v_std,fit_v_f\n");
    for (arm, r) in run.arms.iter().zip(&results) {
        let (kind, x) = match arm.tap {
            Shake::Mc(Tap::Lift { gamma }) => ("gamma", gamma),
            Shake::Mc(Tap::Dilate { lambda }) => ("lambda", lambda),
            Shake::Dmd(h, g) => ("half-sine-gamma", gamma_of(&h, g).unwrap_or(0.0)),
        };
        if let Some(last) = r.rows.last() {
            let _ = writeln!(
                fin,
                "{},{kind},{x},{},{},{},{}",
                arm.spec.label(),
                last.tap,
                last.v_mean,
                last.v_std,
                r.fit.map_or(String::new(), |f| f.v_final.to_string())
            );
        }
    }
    write(&out.join("final_v.csv"), &fin)?;
    let gammas: Vec<(f64, &Row)> = run
        .arms
        .iter()
        .zip(&results)
        .filter_map(|(a, r)| match a.tap {
            Shake::Mc(Tap::Lift { gamma }) => r.rows.last().map(|row| (gamma, row)),
            Shake::Dmd(h, g) => gamma_of(&h, g).and_then(|x| r.rows.last().map(|row| (x, row))),
            Shake::Mc(Tap::Dilate { .. }) => None,
        })
        .collect();
    if gammas.len() >= 2 {
        let plot = Plot {
            title: format!("⟨v⟩ after {} taps against γ", run.taps_done),
            x_label: "tap intensity γ".into(),
            y_label: "bulk solids fraction ⟨v⟩".into(),
            series: vec![Series {
                label: "⟨v⟩ ± σ".into(),
                points: gammas.iter().map(|(g, r)| (*g, r.v_mean)).collect(),
                band: gammas
                    .iter()
                    .map(|(g, r)| (*g, r.v_mean - r.v_std, r.v_mean + r.v_std))
                    .collect(),
                markers: true,
                ..Series::default()
            }],
            ..Plot::default()
        };
        write(&out.join("final_v.svg"), plot.to_svg())?;
    }

    // Top-level summary, with the equal-energy comparison when a γ and a λ arm run together.
    let mut summary = study_json(settings, run);
    let obj = summary.as_object_mut().expect("json! object");
    obj.insert(
        "arms".into(),
        Value::Array(
            run.arms
                .iter()
                .zip(&results)
                .map(|(a, r)| {
                    json!({
                        "label": a.spec.label(),
                        "tap": tap_json(&a.tap),
                        "final_v_mean": r.rows.last().map(|x| x.v_mean),
                        "final_v_std": r.rows.last().map(|x| x.v_std),
                        "inverse_log_fit": fit_json(r.fit, &fit_points(&r.rows)),
                        "injected_energy_per_particle_mean": injected_energy(&a.tap, &r.rows),
                    })
                })
                .collect(),
        ),
    );
    let gamma = run.arms.iter().find_map(|a| match a.tap {
        Shake::Mc(Tap::Lift { gamma }) => Some(gamma),
        Shake::Mc(Tap::Dilate { .. }) | Shake::Dmd(..) => None,
    });
    if let Some(gamma) = gamma {
        obj.insert(
            "equal_energy".into(),
            json!({
                "rule": "lambda - 1 = gamma d / mean_height (docs/model.md §1)",
                "gamma": gamma,
                "poured_mean_height": run.poured_mean_height,
                "lambda_from_mean_height": equal_energy_lambda(gamma, run.poured_mean_height),
                "lambda_paper": PAPER_LAMBDA,
            }),
        );
    }
    write(
        &out.join("summary.json"),
        &(serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())? + "\n"),
    )?;
    Ok(written)
}

/// A finite number as JSON, else `null` (JSON has no NaN).
fn finite(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// Mean potential energy a tap injects per particle, in m g d, over the taps run: γ for a lift,
/// `(λ − 1) ȳ` (ȳ before the tap) for a dilation.
fn injected_energy(tap: &Shake, rows: &[Row]) -> Option<f64> {
    if rows.len() < 2 {
        return None;
    }
    let before = &rows[..rows.len() - 1];
    Some(match tap {
        Shake::Dmd(..) => return None,
        Shake::Mc(Tap::Lift { gamma }) => *gamma,
        Shake::Mc(Tap::Dilate { lambda }) => {
            before
                .iter()
                .map(|r| (lambda - 1.0) * r.mean_height)
                .sum::<f64>()
                / before.len() as f64
        }
    })
}

/// The directory of arm `a`: `--out` itself for a single arm, else `--out/<label>`.
pub fn arm_dir(settings: &Settings, a: usize) -> PathBuf {
    if settings.arms.len() == 1 {
        settings.out.clone()
    } else {
        settings.out.join(settings.arms[a].label())
    }
}

/// The trajectory file of realization `k` of arm `a`.
pub fn trajectory_path(settings: &Settings, a: usize, k: usize) -> PathBuf {
    arm_dir(settings, a).join(format!("trajectory_{k}.xyz"))
}

/// Writes a study's files as it runs: appends the rows of each completed tap (and the
/// trajectory frames), and at each checkpoint rewrites the summary, plots, profiles and final
/// frames atomically and saves every realization's state (see [`crate::checkpoint`]).
pub struct Writer<'s> {
    settings: &'s Settings,
    /// Per realization (arm by arm): the last tap whose frame is in its trajectory file.
    frames_through: Vec<Option<u32>>,
    /// Per realization: how far its checkpoint log goes.
    logs: crate::checkpoint::Logs,
    started: bool,
    /// When the summary and plots were last rewritten, and what that cost.
    last_outputs: Option<(std::time::Instant, std::time::Duration)>,
}

impl<'s> Writer<'s> {
    /// A writer for a new study (`frames_through` all `None`) or a resumed one (the values
    /// saved in the checkpoints; the trajectory files already cut back to them).
    pub fn new(
        settings: &'s Settings,
        frames_through: Vec<Option<u32>>,
        logs: crate::checkpoint::Logs,
    ) -> Self {
        Writer {
            settings,
            frames_through,
            logs,
            started: false,
            last_outputs: None,
        }
    }

    /// Creates `--out` and writes the settings (`study.toml`, the checkpoint's study file).
    ///
    /// # Errors
    /// A file that cannot be written.
    pub fn prepare(&self) -> Result<(), String> {
        let out = &self.settings.out;
        fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
        for a in 0..self.settings.arms.len() {
            let dir = arm_dir(self.settings, a);
            fs::create_dir_all(&dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
        crate::checkpoint::prepare(self.settings)
    }

    /// The whole tables up to tap `t`, written at once (a new study's first tap, or a resumed
    /// study's first tap after the checkpoint: rows past the checkpoint are replaced).
    fn start(&mut self, run: &Run, t: u32) -> Result<(), String> {
        self.prepare()?;
        // The summary before the tables: a study killed at any moment after this has both.
        let at = std::time::Instant::now();
        write_run(self.settings, run)?;
        self.last_outputs = Some((at, at.elapsed()));
        let dmd = self.settings.dmd.is_some();
        for (a, arm) in run.arms.iter().enumerate() {
            let dir = arm_dir(self.settings, a);
            let rows = rows(arm);
            write(&dir.join("taps.csv"), taps_csv(&rows[..=t as usize], dmd))?;
            write(
                &dir.join("taps_by_realization.csv"),
                by_realization_csv(arm, t as usize, dmd),
            )?;
        }
        self.started = true;
        Ok(())
    }
}

impl Sink for Writer<'_> {
    fn tap_done(&mut self, run: &Run, t: u32) -> Result<(), String> {
        if !self.started {
            self.start(run, t)?;
        } else {
            let dmd = self.settings.dmd.is_some();
            for (a, arm) in run.arms.iter().enumerate() {
                let dir = arm_dir(self.settings, a);
                if let Some(row) = row(arm, t as usize) {
                    append(&dir.join("taps.csv"), &taps_row(&row, dmd))?;
                }
                append(
                    &dir.join("taps_by_realization.csv"),
                    &by_realization_rows(arm, t as usize, dmd),
                )?;
            }
        }
        let every = self.settings.frames_every;
        if every > 0 && t.is_multiple_of(every) {
            let m = self.settings.realizations as usize;
            for (a, arm) in run.arms.iter().enumerate() {
                for (k, r) in arm.realizations.iter().enumerate() {
                    let through = &mut self.frames_through[a * m + k];
                    // A realization restored a tap ahead of the others already has this frame.
                    if through.is_some_and(|f| f >= t) || r.tap() != Some(t) {
                        continue;
                    }
                    let frame = xyz(r, self.settings, run.grid_height, t, k);
                    append(&trajectory_path(self.settings, a, k), &frame)?;
                    *through = Some(t);
                }
            }
        }
        Ok(())
    }

    fn checkpoint(&mut self, run: &Run, snapshots: &[Vec<u8>]) -> Result<(), String> {
        if !self.started {
            self.prepare()?;
        }
        // The summary and plots (with the fit, whose cost grows with the taps) are rewritten at
        // a checkpoint once 20 times their last cost has passed: at most 5 % of the run. The
        // final ones are written at the end whatever happens.
        let due = self
            .last_outputs
            .is_none_or(|(at, cost)| at.elapsed() >= cost * 20);
        if due {
            let at = std::time::Instant::now();
            write_run(self.settings, run)?;
            self.last_outputs = Some((at, at.elapsed()));
        }
        crate::checkpoint::save(
            self.settings,
            run,
            snapshots,
            &self.frames_through,
            &mut self.logs,
        )
    }
}
