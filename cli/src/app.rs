//! The command line: subcommands, layering (defaults < preset < `--config` file < flags), the
//! checks before any work, resuming, and exit codes (0 done, 1 failed while running, 2 bad
//! input, 128 + signal (130 SIGINT, 143 SIGTERM, 129 SIGHUP) stopped after writing the outputs of
//! the taps done).

use std::ffi::OsString;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

use crate::checkpoint::{self, differences, identity, Loaded};
use crate::output::{rows, settings_config_json, trajectory_path, write_run, Writer};
use crate::params::{EngineArg, Params, Preset, TapSpec};
use crate::run::{run, Progress};
use crate::settings::Settings;
use crate::signals;

/// Exit status for bad input.
pub const EXIT_USAGE: u8 = 2;

#[derive(Debug, Parser)]
#[command(
    name = "tapsim",
    version,
    about = "Density relaxation of granular beds by tapping (hard-sphere Monte Carlo or soft-sphere DMD)",
    long_about = None,
    args_override_self = true
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Pour and tap M realizations of a bed; write taps.csv, profiles, XYZ, summary and plots.
    Study(StudyArgs),
    /// The paper's Fig. 3: a γ-lift against a λ-dilation at equal injected energy.
    Compare(CompareArgs),
    /// One figure or number of the paper, as docs/validation.md compares it (runs a study).
    Reproduce(crate::reproduce::ReproduceArgs),
}

#[derive(Debug, Args)]
struct Common {
    /// TOML file with the same keys as the flags (kebab-case, e.g. `box-x = 6`); flags override it
    /// [default: none]
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Preset sizes and taps for one of the paper's figures [default: none]
    #[arg(long, value_enum)]
    preset: Option<Preset>,
    /// Write into an existing non-empty --out (replacing tapsim's own files there) [default: off]
    #[arg(long)]
    force: bool,
    /// No progress bar or progress lines, and no closing summary line [default: off]
    #[arg(long)]
    quiet: bool,
    /// Check the input and print the resolved settings as JSON; run nothing, write nothing
    /// [default: off]
    #[arg(long)]
    dry_run: bool,
    #[command(flatten)]
    params: Params,
}

#[derive(Debug, Args)]
struct StudyArgs {
    /// Continue the study in DIR from its checkpoints (its settings come from DIR/study.toml; with
    /// --taps N, extend a finished study to N taps) [default: none, a new study]
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
    #[command(flatten)]
    common: Common,
}

#[derive(Debug, Args)]
struct CompareArgs {
    #[command(flatten)]
    common: Common,
    /// Lift of the γ arm, in d [default: 0.25]
    #[arg(long, allow_negative_numbers = true)]
    gamma: Option<f64>,
    /// Dilation of the λ arm, or `auto` for the λ that injects the same energy as the γ-tap into
    /// the poured bed (λ − 1 = γ d / ȳ) [default: the paper's 1.025]
    #[arg(long, value_parser = parse_lambda, allow_negative_numbers = true)]
    lambda: Option<LambdaArg>,
}

#[derive(Clone, Copy, Debug)]
struct LambdaArg(Option<f64>);

fn parse_lambda(s: &str) -> Result<LambdaArg, String> {
    if s.trim() == "auto" {
        return Ok(LambdaArg(None));
    }
    s.trim()
        .parse::<f64>()
        .map(|l| LambdaArg(Some(l)))
        .map_err(|_| format!("expected a number or 'auto', got '{s}'"))
}

/// Bad input, reported as one line with exit status 2.
struct Usage(String);

/// Runs the command line `args` (program name first); returns the exit status.
pub fn main<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind as K;
            if matches!(e.kind(), K::DisplayHelp | K::DisplayVersion)
                || e.kind() == K::DisplayHelpOnMissingArgumentOrSubcommand
            {
                let _ = e.print();
                return if e.kind() == K::DisplayHelpOnMissingArgumentOrSubcommand {
                    ExitCode::from(EXIT_USAGE)
                } else {
                    ExitCode::SUCCESS
                };
            }
            // clap's message is several lines; its first names the flag and the problem.
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("error: bad arguments");
            let first = first.strip_prefix("error: ").unwrap_or(first);
            say!("tapsim: {first} (see tapsim --help)");
            return ExitCode::from(EXIT_USAGE);
        }
    };
    let command = match cli.command {
        Command::Reproduce(args) => return crate::reproduce::main(&args),
        command => command,
    };
    let prepared = match prepare(command) {
        Ok(s) => s,
        Err(Usage(msg)) => {
            say!("tapsim: {msg}");
            return ExitCode::from(EXIT_USAGE);
        }
    };
    let settings = &prepared.settings;
    if prepared.dry_run {
        println!("{}", settings_json(settings));
        return ExitCode::SUCCESS;
    }
    let loaded = if prepared.resume {
        match check_resume(settings) {
            Ok(Some(l)) => Some(l),
            Ok(None) => return ExitCode::SUCCESS,
            Err(Usage(msg)) => {
                say!("tapsim: {msg}");
                return ExitCode::from(EXIT_USAGE);
            }
        }
    } else {
        if let Err(Usage(msg)) = check_out(&settings.out, prepared.force) {
            say!("tapsim: {msg}");
            return ExitCode::from(EXIT_USAGE);
        }
        None
    };
    execute(settings, prepared.quiet, loaded)
}

/// What the command line asks for.
struct Prepared {
    settings: Settings,
    quiet: bool,
    force: bool,
    dry_run: bool,
    resume: bool,
}

/// Resolves the layers of one subcommand into settings.
fn prepare(command: Command) -> Result<Prepared, Usage> {
    let (common, defaults, compare) = match command {
        Command::Study(StudyArgs {
            resume: Some(dir),
            common,
        }) => return prepare_resume(&dir, common),
        Command::Study(a) => (a.common, Params::study_defaults(), None),
        Command::Reproduce(_) => return Err(Usage("reproduce: handled before".into())),
        Command::Compare(a) => {
            if a.common.params.tap.is_some() {
                return Err(Usage(
                    "--tap: not used by compare; give --gamma and --lambda".into(),
                ));
            }
            if matches!(a.common.preset, Some(Preset::Fig4 | Preset::Fig5)) {
                return Err(Usage(
                    "--preset: compare runs fig3 only; use `tapsim study --preset fig4|fig5`"
                        .into(),
                ));
            }
            (
                a.common,
                Params::compare_defaults(),
                Some((a.gamma, a.lambda)),
            )
        }
    };
    let file = match &common.config {
        Some(path) => read_config(path)?,
        None => Params::default(),
    };
    let preset = common.preset.map(Params::preset).unwrap_or_default();
    let given = common.params.merge(file);
    let dmd = given.engine == Some(EngineArg::Dmd);
    if dmd && compare.is_some() {
        return Err(Usage(
            "--engine dmd: compare runs the Monte Carlo engine only; use `tapsim study --engine dmd`"
                .into(),
        ));
    }
    if dmd && common.preset.is_some() {
        return Err(Usage(
            "--preset: the presets are the paper's Monte Carlo figures; not used with --engine dmd"
                .into(),
        ));
    }
    let defaults = if dmd {
        Params::dmd_study_defaults()
    } else {
        defaults
    };
    let mut params = given.merge(preset).merge(defaults);
    if let Some((gamma, lambda)) = compare {
        let arms = params.tap.clone().unwrap_or_default();
        let g = arms.iter().find_map(|a| match a {
            TapSpec::Gamma(g) => Some(*g),
            TapSpec::Lambda(_) => None,
        });
        let l = arms.iter().find_map(|a| match a {
            TapSpec::Lambda(l) => Some(*l),
            TapSpec::Gamma(_) => None,
        });
        if arms.len() != 2 || g.is_none() || l.is_none() {
            return Err(Usage(
                "--config: compare needs `tap` to hold one gamma and one lambda".into(),
            ));
        }
        let g = gamma.or(g).unwrap_or(0.25);
        let l = lambda.map_or(l.flatten(), |x| x.0);
        if !(g.is_finite() && g > 0.0) {
            return Err(Usage(format!("--gamma {g}: γ must be a finite number > 0")));
        }
        if let Some(l) = l.filter(|l| !(l.is_finite() && *l > 1.0)) {
            return Err(Usage(format!(
                "--lambda {l}: λ must be a finite number > 1"
            )));
        }
        params.tap = Some(vec![TapSpec::Gamma(g), TapSpec::Lambda(l)]);
    }
    let settings = Settings::resolve(params).map_err(Usage)?;
    Ok(Prepared {
        settings,
        quiet: common.quiet,
        force: common.force,
        dry_run: common.dry_run,
        resume: false,
    })
}

/// The settings of `--resume DIR`: DIR/study.toml under the flags given now, which may change
/// only what changes no result (`--taps` to extend, `--threads`, `--checkpoint-every`).
fn prepare_resume(dir: &Path, common: Common) -> Result<Prepared, Usage> {
    let shown = dir.display();
    if common.config.is_some() || common.preset.is_some() || common.force {
        return Err(Usage(format!(
            "--resume {shown}: the settings come from {shown}/study.toml; --config, --preset and --force are not used with it"
        )));
    }
    if let Some(out) = common.params.out.as_ref().filter(|o| o.as_path() != dir) {
        return Err(Usage(format!(
            "--out {}: a resumed study writes into its own directory {shown}",
            out.display()
        )));
    }
    let toml = dir.join("study.toml");
    if !toml.is_file() {
        return Err(Usage(format!(
            "--resume {shown}: not a tapsim study (no study.toml there)"
        )));
    }
    let file = read_config(&toml)?;
    let base = Params {
        out: Some(dir.to_path_buf()),
        ..Params::default()
    };
    let saved = Settings::resolve(file.clone().merge(base.clone())).map_err(Usage)?;
    let mut params = common.params.merge(file).merge(base);
    // Profiles that were not given follow --taps (the first and the last tap).
    if !saved.profile_at_given && params.profile_at.is_none() {
        params.profile_at = None;
    }
    let settings = Settings::resolve(params).map_err(Usage)?;
    let differ = differences(&identity(&saved), &identity(&settings));
    if !differ.is_empty() {
        return Err(Usage(format!(
            "--resume {shown}: a resumed study keeps its settings; this asks for other ones ({}); start a new study with --out for them",
            differ.join(", ")
        )));
    }
    Ok(Prepared {
        settings,
        quiet: common.quiet,
        force: false,
        dry_run: common.dry_run,
        resume: true,
    })
}

/// Reads the checkpoints of a resumed study and checks the resume makes sense; cuts each
/// trajectory back to its checkpoint. `None`: nothing to do (the study is complete).
fn check_resume(settings: &Settings) -> Result<Option<Loaded>, Usage> {
    let mut loaded = checkpoint::load(settings).map_err(Usage)?;
    let done: Vec<u32> = loaded
        .saved
        .iter()
        .map(|s| s.as_ref().map_or(0, |s| s.records.len() as u32))
        .collect();
    let (least, most) = (
        done.iter().copied().min().unwrap_or(0),
        done.iter().copied().max().unwrap_or(0),
    );
    let shown = settings.out.display();
    if most > settings.taps + 1 {
        return Err(Usage(format!(
            "--taps {}: the study in {shown} has already done {} taps (a resume can only extend it)",
            settings.taps,
            most - 1
        )));
    }
    if least == settings.taps + 1 {
        say!(
            "tapsim: the study in {shown} is complete at {} taps; give --taps N to extend it",
            settings.taps
        );
        return Ok(None);
    }
    // A profile tap already passed must have been profiled then.
    for (s, &n) in loaded.saved.iter().zip(&done) {
        let Some(s) = s else { continue };
        if let Some(t) = settings
            .profile_at
            .iter()
            .find(|&&t| t < n && !s.profiles.iter().any(|p| p.0 == t))
        {
            return Err(Usage(format!(
                "--profile-at: tap {t} of the study in {shown} is done and was not profiled"
            )));
        }
    }
    // Profiles of a shorter study that an extended one does not write (by default the last tap's).
    for s in loaded.saved.iter_mut().flatten() {
        s.profiles.retain(|p| settings.profile_at.contains(&p.0));
    }
    checkpoint::rewrite_logs(settings, &mut loaded).map_err(Usage)?;
    for a in 0..settings.arms.len() {
        let Ok(entries) = fs::read_dir(crate::output::arm_dir(settings, a)) else {
            continue;
        };
        for e in entries.filter_map(Result::ok) {
            let name = e.file_name().to_string_lossy().into_owned();
            let tap = name
                .strip_prefix("profile_")
                .and_then(|n| n.strip_suffix(".csv"))
                .and_then(|n| n.parse::<u32>().ok());
            if tap.is_some_and(|t| !settings.profile_at.contains(&t)) {
                let _ = fs::remove_file(e.path());
            }
        }
    }
    for (i, (through, bytes)) in loaded.trajectories.iter().enumerate() {
        let m = settings.realizations as usize;
        let path = trajectory_path(settings, i / m, i % m);
        let cut = match through {
            Some(_) => fs::OpenOptions::new()
                .write(true)
                .open(&path)
                .and_then(|f| f.set_len(*bytes)),
            None => match fs::remove_file(&path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
                _ => Ok(()),
            },
        };
        cut.map_err(|e| Usage(format!("--resume: {}: {e}", path.display())))?;
    }
    Ok(Some(loaded))
}

/// The resolved settings, as `--dry-run` prints them.
fn settings_json(s: &Settings) -> String {
    let v = serde_json::json!({
        "arms": s.arms.iter().map(TapSpec::to_string).collect::<Vec<_>>(),
        "taps": s.taps,
        "realizations": s.realizations,
        "threads": s.threads,
        "profile_at": s.profile_at,
        "profile_bin": s.profile_bin,
        "out": s.out.display().to_string(),
        "engine": if s.dmd.is_some() { "dmd" } else { "mc" },
        "configuration": settings_config_json(s),
    });
    serde_json::to_string_pretty(&v).unwrap_or_default()
}

fn read_config(path: &Path) -> Result<Params, Usage> {
    let text =
        fs::read_to_string(path).map_err(|e| Usage(format!("--config {}: {e}", path.display())))?;
    toml::from_str::<Params>(&text).map_err(|e| {
        let msg = e.message().lines().next().unwrap_or("invalid TOML");
        let Some(span) = e.span() else {
            return Usage(format!("--config {}: {msg}", path.display()));
        };
        let start = span.start.min(text.len());
        let line = text[..start].matches('\n').count() + 1;
        // Name the key when the error is about a value (`key = value` on that line).
        let key = text
            .lines()
            .nth(line - 1)
            .and_then(|l| l.split_once('='))
            .map(|(k, _)| k.trim())
            .filter(|k| !k.is_empty() && text[..start].ends_with(|c: char| c != '\n'));
        Usage(match key {
            Some(k) if !msg.contains(k) => {
                format!("--config {}: line {line}, key `{k}`: {msg}", path.display())
            }
            _ => format!("--config {}: line {line}: {msg}", path.display()),
        })
    })
}

fn ours(name: &str) -> bool {
    matches!(
        name,
        "taps.csv"
            | "taps_by_realization.csv"
            | "study.toml"
            | "summary.json"
            | "v_vs_taps.svg"
            | "profile.svg"
            | "compare.csv"
            | "compare.svg"
            | "final_v.csv"
            | "final_v.svg"
    ) || (name.starts_with("profile_") && name.ends_with(".csv"))
        || (name.starts_with("final_") && name.ends_with(".xyz"))
        || (name.starts_with("trajectory_") && name.ends_with(".xyz"))
        || (name.starts_with('.') && name.ends_with(".tmp"))
}

/// Removes tapsim's checkpoint files (and their directory if that empties it).
fn remove_checkpoints(out: &Path) {
    let dir = checkpoint::dir(out);
    if let Ok(entries) = fs::read_dir(&dir) {
        for e in entries.filter_map(Result::ok) {
            let name = e.file_name().to_string_lossy().into_owned();
            if name == "study.json"
                || name.ends_with(".ckpt")
                || name.ends_with(".log")
                || ours(&name)
            {
                let _ = fs::remove_file(e.path());
            }
        }
    }
    let _ = fs::remove_dir(&dir);
}

/// Refuses an existing non-empty `--out` unless `--force`; with `--force`, removes tapsim's own
/// earlier outputs there (and in arm subdirectories) so no stale file survives.
fn check_out(out: &Path, force: bool) -> Result<(), Usage> {
    if !out.exists() {
        return Ok(());
    }
    if !out.is_dir() {
        return Err(Usage(format!(
            "--out {}: exists and is not a directory",
            out.display()
        )));
    }
    let entries: Vec<_> = fs::read_dir(out)
        .map_err(|e| Usage(format!("--out {}: {e}", out.display())))?
        .filter_map(Result::ok)
        .collect();
    if entries.is_empty() {
        return Ok(());
    }
    if !force {
        return Err(Usage(format!(
            "--out {}: exists and is not empty (add --force to write into it)",
            out.display()
        )));
    }
    remove_checkpoints(out);
    for e in entries {
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if path.is_dir() && (name.starts_with("gamma_") || name.starts_with("lambda_")) {
            if let Ok(inner) = fs::read_dir(&path) {
                for f in inner.filter_map(Result::ok) {
                    if ours(&f.file_name().to_string_lossy()) {
                        let _ = fs::remove_file(f.path());
                    }
                }
            }
            let _ = fs::remove_dir(&path); // only if now empty
        } else if path.is_file() && ours(&name) {
            let _ = fs::remove_file(&path);
        }
    }
    Ok(())
}

fn execute(settings: &Settings, quiet: bool, loaded: Option<Loaded>) -> ExitCode {
    if let Err(e) = signals::install() {
        say!("tapsim: cannot watch for stop signals: {e}");
        return ExitCode::FAILURE;
    }
    let m = settings.arms.len() * settings.realizations as usize;
    let (resume, frames, logs) = match loaded {
        Some(l) => (
            Some(l.saved),
            l.trajectories.into_iter().map(|t| t.0).collect(),
            l.logs,
        ),
        None => (None, vec![None; m], vec![(0, 0); m]),
    };
    let mut writer = Writer::new(settings, frames, logs);
    let result = match run(settings, resume, Progress::for_stderr(quiet), &mut writer) {
        Ok(r) => r,
        Err(e) => {
            say!("tapsim: {e}");
            return ExitCode::FAILURE;
        }
    };
    if !result.poured {
        if result.interrupted {
            // Stopped in the pour: keep the settings, so that --resume can start it again.
            if let Err(e) = writer.prepare() {
                say!("tapsim: {e}");
            }
            say!(
                "tapsim: stopped before the pour ended; `tapsim study --resume {}` starts it again",
                settings.out.display()
            );
            return ExitCode::from(signals::exit_status());
        }
        // Not even the pour finished: there is nothing to write.
        say!(
            "tapsim: {}",
            result
                .failure
                .as_deref()
                .unwrap_or("stopped before the pour ended")
        );
        return ExitCode::FAILURE;
    }
    if let Err(e) = write_run(settings, &result) {
        say!("tapsim: {e}");
        return ExitCode::FAILURE;
    }
    if !quiet {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(
            out,
            "tapsim: {} realization(s) × {} tap(s) in {:.1} s; outputs in {}",
            settings.realizations,
            result.taps_done,
            result.elapsed.as_secs_f64(),
            settings.out.display()
        );
        for arm in &result.arms {
            let r = rows(arm);
            if let (Some(first), Some(last)) = (r.first(), r.last()) {
                let _ = writeln!(
                    out,
                    "  {}: ⟨v⟩ {:.4} (poured) → {:.4} ± {:.4} after {} taps",
                    arm.spec, first.v_mean, last.v_mean, last.v_std, last.tap
                );
            }
        }
    }
    if let Some(f) = &result.failure {
        say!(
            "tapsim: stopped by an error after {} taps (outputs written): {f}",
            result.taps_done
        );
        return ExitCode::FAILURE;
    }
    if result.interrupted {
        say!(
            "tapsim: interrupted after {} taps; outputs written; `tapsim study --resume {}` continues",
            result.taps_done,
            settings.out.display()
        );
        return ExitCode::from(signals::exit_status());
    }
    ExitCode::SUCCESS
}
