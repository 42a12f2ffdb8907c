//! `tapsim reproduce FIGURE`: each figure and number of the paper that docs/validation.md compares
//! with, as one command.
//!
//! A figure is a fixed set of `tapsim study` (or `compare`) flags: `reproduce` prints the
//! equivalent command, runs it through the same code path (so its outputs are bit for bit those of
//! that command), then adds its own plots where the study's are not the figure (⟨Nc⟩ against v).
//! Flags after `--` are passed on and override the figure's (`-- --realizations 4 --quiet`).

use std::ffi::OsString;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, ValueEnum};

use crate::plot::{Plot, Series};

/// A figure or number of the paper (docs/validation.md has one row for each).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Figure {
    /// ⟨Nc⟩ against v (Fig. 2): the taps of the fig4 arms, one point per tap and γ.
    Fig2,
    /// Fig. 3: γ = 0.25 against λ = 1.025, 50 taps.
    Fig3,
    /// What else was tried for Fig. 3: γ = 0.25 against the λ of exactly equal energy, 50 taps.
    Fig3Auto,
    /// What else was tried for Fig. 3: λ = 1.025 with a height-proportional lateral kick, 50 taps.
    Fig3Height,
    /// Fig. 4: ⟨v⟩(n) for γ = 0.1 … 0.5 and the final ⟨v⟩ against γ, 50 taps (with Fig. 2's plot).
    Fig4,
    /// Poured v, ⟨v⟩(n) of γ = 0.25 over 250 taps with the inverse-log fit, Fig. 5's profiles.
    Fig5,
    /// The settle rule: the paper's v-only rule, 40 γ = 0.25 taps (beside the default's).
    SettleRule,
    /// DMD on the paper's bed: the μ = 0.1 pour and half-sine taps, profiles.
    Dmd,
    /// DMD on the paper's bed: a pour with the pour friction μ_pour = 0.5.
    DmdPourFriction,
}

impl Figure {
    /// The `tapsim` subcommand and flags of this figure.
    pub fn command(self) -> &'static [&'static str] {
        match self {
            Figure::Fig2 | Figure::Fig4 => &[
                "study",
                "--preset",
                "fig4",
                "--taps",
                "50",
                "--realizations",
                "2",
            ],
            Figure::Fig3 => &[
                "compare",
                "--preset",
                "fig3",
                "--taps",
                "50",
                "--realizations",
                "2",
            ],
            Figure::Fig3Auto => &[
                "compare",
                "--preset",
                "fig3",
                "--lambda",
                "auto",
                "--taps",
                "50",
                "--realizations",
                "2",
            ],
            Figure::Fig3Height => &[
                "study",
                "--tap",
                "lambda=1.025",
                "--lateral-amplitude",
                "height-proportional",
                "--taps",
                "50",
                "--realizations",
                "2",
            ],
            Figure::Fig5 => &["study", "--preset", "fig5", "--realizations", "2"],
            Figure::SettleRule => &[
                "study",
                "--settle-rule",
                "fraction-only",
                "--taps",
                "40",
                "--realizations",
                "2",
            ],
            Figure::Dmd => &[
                "study",
                "--engine",
                "dmd",
                "--particles",
                "3456",
                "--box-x",
                "12",
                "--box-z",
                "12",
                "--taps",
                "10",
                "--realizations",
                "2",
                "--profile-at",
                "0,10",
            ],
            Figure::DmdPourFriction => &[
                "study",
                "--engine",
                "dmd",
                "--particles",
                "3456",
                "--box-x",
                "12",
                "--box-z",
                "12",
                "--pour-friction",
                "0.5",
                "--taps",
                "0",
                "--realizations",
                "2",
            ],
        }
    }

    /// The figure's name on the command line.
    fn name(self) -> String {
        self.to_possible_value()
            .map(|v| v.get_name().to_owned())
            .unwrap_or_default()
    }
}

/// Arguments of `tapsim reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// The figure or number of the paper (docs/validation.md).
    #[arg(value_enum)]
    pub figure: Figure,
    /// Output directory (default `tapsim-reproduce/FIGURE`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the equivalent `tapsim` command and exit.
    #[arg(long)]
    pub print: bool,
    /// Run nothing: redo only reproduce's own plots from the outputs already in --out.
    #[arg(long)]
    pub replot: bool,
    /// Further `tapsim study` flags, after `--`; they override the figure's.
    #[arg(last = true, value_name = "FLAGS")]
    pub rest: Vec<OsString>,
}

/// Runs `tapsim reproduce`; returns the exit status.
pub fn main(args: &ReproduceArgs) -> ExitCode {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("tapsim-reproduce").join(args.figure.name()));
    let mut argv: Vec<OsString> = vec!["tapsim".into()];
    argv.extend(args.figure.command().iter().map(OsString::from));
    argv.push("--out".into());
    argv.push(out.clone().into_os_string());
    argv.extend(args.rest.iter().cloned());
    let shown: Vec<String> = argv
        .iter()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    if args.print {
        println!("{}", shown.join(" "));
        return ExitCode::SUCCESS;
    }
    if !args.replot {
        eprintln!(
            "tapsim: reproduce {} = {}",
            args.figure.name(),
            shown.join(" ")
        );
        let status = crate::app::main(argv);
        if status != ExitCode::SUCCESS {
            return status;
        }
    }
    if matches!(args.figure, Figure::Fig2 | Figure::Fig4) {
        if let Err(e) = coordination_plot(&out) {
            eprintln!("tapsim: {e}");
            return ExitCode::FAILURE;
        }
    }
    ExitCode::SUCCESS
}

/// Fig. 2: ⟨Nc⟩ against ⟨v⟩, one point per tap of every arm found in `out` (its own taps.csv or
/// those of its arm subdirectories), and the least-squares line through all of them. Writes
/// `nc_vs_v.csv` and `nc_vs_v.svg`.
fn coordination_plot(out: &Path) -> Result<(), String> {
    let mut arms: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    let mut dirs: Vec<PathBuf> = fs::read_dir(out)
        .map_err(|e| format!("{}: {e}", out.display()))?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.join("taps.csv").is_file())
        .collect();
    dirs.sort();
    if out.join("taps.csv").is_file() {
        dirs.insert(0, out.to_path_buf());
    }
    for dir in &dirs {
        let label = if dir == out {
            "study".to_owned()
        } else {
            dir.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        arms.push((label, read_nc_v(&dir.join("taps.csv"))?));
    }
    let all: Vec<(f64, f64)> = arms.iter().flat_map(|a| a.1.iter().copied()).collect();
    if all.len() < 2 {
        return Err(format!(
            "{}: no taps.csv with two rows or more",
            out.display()
        ));
    }
    let (slope, intercept) = line(&all);
    let mut csv = format!(
        "# least squares over all points: nc = {intercept} + {slope} v\narm,v_mean,nc_mean\n"
    );
    for (label, points) in &arms {
        for (v, nc) in points {
            let _ = writeln!(csv, "{label},{v},{nc}");
        }
    }
    fs::write(out.join("nc_vs_v.csv"), csv).map_err(|e| format!("nc_vs_v.csv: {e}"))?;
    let (lo, hi) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    let mut series: Vec<Series> = arms
        .iter()
        .enumerate()
        .map(|(k, (label, points))| Series {
            label: label.clone(),
            points: points.clone(),
            markers: true,
            colour: Some(k),
            ..Series::default()
        })
        .collect();
    series.push(Series {
        label: format!("fit: ⟨Nc⟩ = {intercept:.2} + {slope:.2} v"),
        points: vec![(lo, intercept + slope * lo), (hi, intercept + slope * hi)],
        dashed: true,
        colour: Some(6),
        ..Series::default()
    });
    let plot = Plot {
        title: "Mean coordination ⟨Nc⟩ (ε = 0.02) against bulk solids fraction, every tap".into(),
        x_label: "⟨v⟩".into(),
        y_label: "⟨Nc⟩".into(),
        series,
        ..Plot::default()
    };
    fs::write(out.join("nc_vs_v.svg"), plot.to_svg()).map_err(|e| format!("nc_vs_v.svg: {e}"))
}

/// (v_mean, nc_mean) of every row of a taps.csv.
fn read_nc_v(path: &Path) -> Result<Vec<(f64, f64)>, String> {
    let text = fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("{}: no column {name}", path.display()))
    };
    let (cv, cn) = (col("v_mean")?, col("nc_mean")?);
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let get = |c: usize| {
                f.get(c)
                    .and_then(|s| s.parse::<f64>().ok())
                    .ok_or_else(|| format!("{}: bad row '{l}'", path.display()))
            };
            Ok((get(cv)?, get(cn)?))
        })
        .collect()
}

/// Least-squares line y = intercept + slope x.
fn line(points: &[(f64, f64)]) -> (f64, f64) {
    let n = points.len() as f64;
    let (mx, my) = (
        points.iter().map(|p| p.0).sum::<f64>() / n,
        points.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (slope, my - slope * mx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_figure_is_a_valid_command() {
        for f in Figure::value_variants() {
            let cmd = f.command();
            assert!(matches!(cmd[0], "study" | "compare"), "{f:?}: {cmd:?}");
            let mut argv = vec!["tapsim"];
            argv.extend(cmd);
            argv.extend(["--out", "/nonexistent/tapsim-reproduce-test", "--dry-run"]);
            assert_eq!(
                crate::app::main(argv),
                ExitCode::SUCCESS,
                "{f:?}: the figure's flags are refused"
            );
        }
    }

    #[test]
    fn coordination_plot_reads_every_arm() {
        let dir = std::env::temp_dir().join(format!("tapsim-reproduce-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        for (arm, rows) in [
            ("gamma_0.1", "0,0.57,5.3\n1,0.58,5.5\n"),
            ("gamma_0.5", "0,0.57,5.3\n"),
        ] {
            fs::create_dir_all(dir.join(arm)).unwrap();
            fs::write(
                dir.join(arm).join("taps.csv"),
                format!("tap,v_mean,nc_mean\n{rows}"),
            )
            .unwrap();
        }
        coordination_plot(&dir).unwrap();
        let csv = fs::read_to_string(dir.join("nc_vs_v.csv")).unwrap();
        assert_eq!(
            csv.lines().filter(|l| l.starts_with("gamma_")).count(),
            3,
            "{csv}"
        );
        assert!(fs::read_to_string(dir.join("nc_vs_v.svg"))
            .unwrap()
            .starts_with("<svg"));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn least_squares_line() {
        let (s, i) = line(&[(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)]);
        assert!((s - 2.0).abs() < 1e-12 && (i - 1.0).abs() < 1e-12);
    }
}
