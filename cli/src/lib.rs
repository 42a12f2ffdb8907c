//! # tapsim-cli
//!
//! The `tapsim` command: tapping studies of granular beds with the hard-sphere Monte Carlo kernel.
//! `tapsim study` pours and taps M realizations of a bed and writes tables, extended XYZ files, a
//! JSON summary and SVG plots; `tapsim compare` runs the paper's Fig. 3 (a γ-lift against a
//! λ-dilation at equal injected energy). The modules, top down:
//!
//! - [`app`]: command line, layering of defaults, preset, `--config` file and flags; exit codes.
//! - [`params`]: the keys shared by flags and the TOML file.
//! - [`settings`]: resolved, validated settings (before any work starts).
//! - [`run`]: the ensemble, in parallel and in lock step tap by tap.
//! - [`signals`]: SIGINT, SIGTERM and SIGHUP stop a study cleanly.
//! - [`output`]: taps.csv and the other tables as they grow, profiles, extended XYZ, summary.json,
//!   plots.
//! - [`checkpoint`]: each realization's saved state, for `--resume`.
//! - [`fit`]: the inverse-log law fitted by least squares.
//! - [`plot`]: hand-written SVG line plots.
//! - [`reproduce`]: `tapsim reproduce FIGURE`, the paper's figures as fixed studies.
#![deny(missing_docs)]

/// A line on stderr that never panics: after SIGHUP the terminal may be gone, and a log pipe may be
/// closed, and a study must still write its outputs (`eprintln!` would panic on the error).
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

pub mod app;
pub mod checkpoint;
pub mod fit;
pub mod output;
pub mod params;
pub mod plot;
pub mod reproduce;
pub mod run;
pub mod settings;
pub mod signals;
