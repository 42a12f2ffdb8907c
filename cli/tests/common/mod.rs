//! Helpers shared by the `tapsim` command's integration tests (`cli.rs`, `dmd.rs`).

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `tapsim` binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_tapsim");

/// A fresh scratch directory for one test, named after the test binary so that binaries running
/// side by side never share one.
pub fn scratch(name: &str) -> PathBuf {
    let binary = module_path!().split("::").next().unwrap_or("tests");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{binary}-{name}"));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn tapsim(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run tapsim")
}

/// `tapsim study --out OUT BED... EXTRA...`.
pub fn study(bed: &[&str], out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["study", "--out", out.to_str().unwrap()];
    args.extend_from_slice(bed);
    args.extend_from_slice(extra);
    tapsim(&args)
}

pub fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "tapsim failed ({:?}): {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

pub fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Every file of `dir` (not recursing) by name, with its contents.
pub fn files(dir: &Path) -> BTreeMap<String, String> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.path().is_file())
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                read(&e.path()),
            )
        })
        .collect()
}

/// `tapsim study ARGS` must exit 2 with one line on stderr naming `flag`, writing nothing.
pub fn refused(args: &[&str], flag: &str) {
    let root = scratch(&format!("bad{}", flag.trim_start_matches('-')));
    let out = root.join("out");
    let mut all = vec!["study", "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    let o = tapsim(&all);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err}"
    );
    assert!(err.contains(flag), "{args:?}: '{err}' does not name {flag}");
    assert!(!out.exists(), "{args:?}: output written despite bad input");
}
