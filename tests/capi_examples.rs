//! The C examples in examples_c/, compiled against libtapsim.a with
//! `-std=c99 -Wall -Wextra -Wpedantic -Werror`, run on small beds, and their output checked.
//!
//! libtapsim.a is built here by `cargo build -p tapsim-capi` with this test's own profile and
//! target directory (a dependency of the root package would build only the rlib).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use tapsim_kernel::mc::{McConfig, Tap};

const C_FLAGS: &[&str] = &[
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Werror",
    "-O2",
    "-g",
];
const LINK_FLAGS: &[&str] = &["-lpthread", "-ldl", "-lm"];
const WRAP_HEAP: &str = "-Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free,\
                         --wrap=posix_memalign,--wrap=aligned_alloc";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The profile directory this test binary was built in (`<target>/<profile>/deps/<test>`).
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("current_exe");
    exe.parent()
        .and_then(Path::parent)
        .expect("test binary lives in <target>/<profile>/deps")
        .to_path_buf()
}

/// Builds libtapsim.a and libtapsim.so once, with this test's profile; returns their directory.
fn library_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = profile_dir();
        let target = dir.parent().expect("target dir");
        let profile = match dir.file_name().and_then(|n| n.to_str()) {
            Some("debug") => "dev".to_string(),
            Some(other) => other.to_string(),
            None => panic!("no profile directory name in {}", dir.display()),
        };
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .args([
                "build",
                "--quiet",
                "-p",
                "tapsim-capi",
                "--profile",
                &profile,
            ])
            .arg("--target-dir")
            .arg(target)
            .current_dir(root())
            .status()
            .expect("run cargo build -p tapsim-capi");
        assert!(status.success(), "cargo build -p tapsim-capi failed");
        assert!(
            dir.join("libtapsim.a").exists(),
            "no libtapsim.a in {}",
            dir.display()
        );
        dir
    })
}

/// Compiles examples_c/`name`.c (statically, or against the shared library) into the target dir.
fn compile(name: &str, shared: bool, extra: &[&str]) -> PathBuf {
    let exe = examples_dir().join(if shared {
        format!("{name}-shared")
    } else {
        name.to_string()
    });
    let src = root().join("examples_c").join(format!("{name}.c"));
    build("gcc", C_FLAGS, &src, shared, extra, &exe);
    exe
}

/// The directory the examples are built in (created).
fn examples_dir() -> PathBuf {
    let dir = profile_dir().join("c-examples");
    std::fs::create_dir_all(&dir).expect("create c-examples dir");
    dir
}

/// Builds `src` into `exe` with `compiler` and `flags` against the library (`shared`: the
/// shared one, found through an rpath; else the static archive), `extra` link arguments after
/// it; the test fails if the compiler refuses.
fn build(compiler: &str, flags: &[&str], src: &Path, shared: bool, extra: &[&str], exe: &Path) {
    let lib = library_dir();
    let mut cc = Command::new(compiler);
    cc.args(flags)
        .arg(format!("-I{}", root().join("include").display()))
        .arg(src);
    if shared {
        cc.arg(format!("-L{}", lib.display()))
            .arg("-ltapsim")
            .arg(format!("-Wl,-rpath,{}", lib.display()));
    } else {
        cc.arg(lib.join("libtapsim.a"));
    }
    let out = cc
        .args(extra)
        .args(LINK_FLAGS)
        .arg("-o")
        .arg(exe)
        .output()
        .unwrap_or_else(|e| panic!("run {compiler}: {e}"));
    assert!(
        out.status.success(),
        "{compiler} rejects {}:\n{}",
        src.display(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs `exe` with `args`; returns stdout, failing on a non-zero exit.
fn run(exe: &Path, args: &[&str]) -> String {
    let out = Command::new(exe).args(args).output().expect("run example");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{} {args:?} exited with {}:\nstdout:\n{stdout}\nstderr:\n{}",
        exe.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The value after `key` in a line of `key value` pairs.
fn field<'a>(line: &'a str, key: &str) -> &'a str {
    let words: Vec<&str> = line.split_whitespace().collect();
    words
        .iter()
        .position(|w| *w == key)
        .and_then(|i| words.get(i + 1))
        .unwrap_or_else(|| panic!("no {key} in {line:?}"))
}

fn lines_starting<'a>(out: &'a str, word: &str) -> Vec<&'a str> {
    out.lines()
        .filter(|l| l.split_whitespace().next() == Some(word))
        .collect()
}

/// The same pour and taps through the Rust kernel, for comparison with the C run.
fn rust_run(particles: u32, taps: u32) -> Vec<(u64, String)> {
    let side = 12.0 * (f64::from(particles) / 3456.0).sqrt();
    let config = McConfig {
        particles,
        box_x: side,
        box_z: side,
        ..McConfig::default()
    };
    let mut mc = tapsim_suite::new_mc(&config).expect("new_mc");
    let mut rows = Vec::new();
    let p = mc.pour().expect("pour");
    rows.push((
        p.trials,
        format!("{:.4}", mc.measure().unwrap().bed.bulk_fraction),
    ));
    for _ in 0..taps {
        let p = mc.tap(Tap::Lift { gamma: 0.25 }).expect("tap");
        rows.push((
            p.trials,
            format!("{:.4}", mc.measure().unwrap().bed.bulk_fraction),
        ));
    }
    rows
}

fn check_pour_and_tap(out: &str, particles: u32, taps: u32) {
    let version = lines_starting(out, "tapsim");
    assert_eq!(version, [format!("tapsim {}", env!("CARGO_PKG_VERSION"))]);
    let pour = lines_starting(out, "pour");
    assert_eq!(pour.len(), 1, "{out}");
    let tap_lines = lines_starting(out, "tap");
    assert_eq!(tap_lines.len(), taps as usize, "{out}");
    let mut c_rows = vec![(
        field(pour[0], "trials").parse::<u64>().unwrap(),
        field(pour[0], "v").to_string(),
    )];
    for (k, line) in tap_lines.iter().enumerate() {
        assert_eq!(field(line, "tap"), (k + 1).to_string(), "{line}");
        assert_eq!(field(line, "outcome"), "converged", "{line}");
        let v: f64 = field(line, "v").parse().unwrap();
        // A random loose packing: between random loose (≈0.55) and close (≈0.64) packing.
        assert!((0.53..0.65).contains(&v), "v = {v} in {line}");
        c_rows.push((
            field(line, "trials").parse().unwrap(),
            field(line, "v").to_string(),
        ));
    }
    assert_eq!(field(pour[0], "outcome"), "converged", "{out}");
    assert!(out.contains(&format!("done taps {taps} ")), "{out}");
    // Determinism through C: the same run through the Rust API takes the same trials and v.
    assert_eq!(c_rows, rust_run(particles, taps));
}

#[test]
fn pour_and_tap_small_bed() {
    let exe = compile("pour_and_tap", false, &[]);
    let out = run(&exe, &["400", "3"]);
    check_pour_and_tap(&out, 400, 3);
}

#[test]
fn pour_and_tap_links_against_the_shared_library() {
    let exe = compile("pour_and_tap", true, &[]);
    let out = run(&exe, &["300", "1"]);
    check_pour_and_tap(&out, 300, 1);
}

#[test]
fn static_storage_never_touches_the_heap() {
    let exe = compile("static_storage", false, &[WRAP_HEAP]);
    let out = run(&exe, &[]);
    assert!(out.contains("heap allocations 0 frees 0"), "{out}");
    let need: usize = field(lines_starting(&out, "storage")[0], "need")
        .parse()
        .unwrap();
    assert!(need > 0, "{out}");
    assert_eq!(lines_starting(&out, "tap").len(), 2, "{out}");
    let sum: f64 = field(lines_starting(&out, "profile")[0], "sum")
        .parse()
        .unwrap();
    assert!((sum - 1.0).abs() < 1e-6, "profile sums to {sum}");
    assert!(out.contains("positions written 900"), "{out}");
    assert!(
        out.contains("snapshot bytes 7404 max 7404 restored_hash_equal 1"),
        "{out}"
    );
}

#[test]
fn stepping_equals_blocking() {
    let exe = compile("stepping", false, &[]);
    for budget in ["1", "997"] {
        // Budget 1 only on a tiny bed: each slice is one call.
        let particles = if budget == "1" { "40" } else { "300" };
        let out = run(&exe, &[particles, budget]);
        assert!(
            out.contains("identical positions 1 measures 1 progress 1"),
            "{out}"
        );
        let slices: u64 = field(lines_starting(&out, "tap")[0], "slices")
            .parse()
            .unwrap();
        let trials: u64 = field(lines_starting(&out, "tap")[0], "trials")
            .parse()
            .unwrap();
        let budget: u64 = budget.parse().unwrap();
        assert!(slices >= trials / budget, "{out}");
    }
}

#[test]
fn bad_input_is_refused_and_changes_nothing() {
    let exe = compile("bad_input", false, &[]);
    let out = run(&exe, &[]);
    let line = lines_starting(&out, "bad_input");
    assert_eq!(line.len(), 1, "{out}");
    assert_eq!(field(line[0], "failures"), "0", "{out}");
    let checks: u32 = field(line[0], "checks").parse().unwrap();
    assert!(checks > 300, "only {checks} checks ran");
}

#[test]
fn readme_minimal_program_works() {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README.md");
    let start = readme.find("```c\n").expect("a ```c block in README.md") + 5;
    let len = readme[start..].find("```").expect("end of the ```c block");
    let dir = examples_dir();
    let src = dir.join("readme.c");
    std::fs::write(&src, &readme[start..start + len]).expect("write readme.c");
    let exe = dir.join("readme");
    build("gcc", C_FLAGS, &src, false, &[], &exe);
    let out = run(&exe, &[]);
    let taps = lines_starting(&out, "tap");
    assert_eq!(taps.len(), 5, "{out}");
    for (k, line) in taps.iter().enumerate() {
        assert_eq!(field(line, "tap"), (k + 1).to_string());
        let v: f64 = field(line, "v").parse().unwrap();
        assert!((0.53..0.65).contains(&v), "{line}");
    }
}

#[test]
fn cpp_program_links_and_runs() {
    // The header's extern "C" block must give C linkage, or this does not link.
    let dir = examples_dir();
    let src = dir.join("host.cpp");
    std::fs::write(
        &src,
        r#"#include <cstdio>
#include "tapsim.h"
int main()
{
    tapsim_mc_config config = tapsim_mc_config_default();
    config.particles = 100;
    config.box_x = config.box_z = 4.0;
    tapsim_mc *sim = nullptr;
    std::size_t size = 0;
    if (tapsim_version_number() != TAPSIM_VERSION_NUMBER ||
        tapsim_mc_storage_size(&config, &size) != TAPSIM_OK ||
        tapsim_mc_create(&config, &sim) != TAPSIM_OK ||
        tapsim_mc_pour(sim, nullptr) != TAPSIM_OK || tapsim_mc_destroy(sim) != TAPSIM_OK) {
        return 1;
    }
    std::printf("cpp ok size %zu status %s\n", size, tapsim_status_str(TAPSIM_ERR_BUSY));
    return 0;
}
"#,
    )
    .expect("write host.cpp");
    let exe = dir.join("host-cpp");
    let flags = ["-std=c++11", "-Wall", "-Wextra", "-Wpedantic", "-Werror"];
    build("g++", &flags, &src, false, &[], &exe);
    let out = run(&exe, &[]);
    assert!(
        out.starts_with("cpp ok size ") && out.contains("an operation is in progress"),
        "{out}"
    );
}

/// examples_c/replay.c, compiled once: two tests use it and must not race on the executable.
fn replay_exe() -> &'static Path {
    static EXE: OnceLock<PathBuf> = OnceLock::new();
    EXE.get_or_init(|| compile("replay", false, &[]))
}

/// A `0x`-prefixed hexadecimal `u64`.
fn hex(text: &str) -> u64 {
    let digits = text
        .strip_prefix("0x")
        .unwrap_or_else(|| panic!("{text:?} is not 0x-prefixed"));
    u64::from_str_radix(digits, 16).unwrap_or_else(|e| panic!("{text:?}: {e}"))
}

/// The one line of `out` that starts with `word`.
fn only_line<'a>(out: &'a str, word: &str) -> &'a str {
    let lines = lines_starting(out, word);
    assert_eq!(lines.len(), 1, "want one {word} line in:\n{out}");
    lines[0]
}

#[test]
fn replay_resumes_in_a_fresh_process_bit_for_bit() {
    let exe = replay_exe();
    let dir = examples_dir();
    let file = dir.join(format!("replay-{}.snap", std::process::id()));
    let path = file.to_str().expect("UTF-8 path");
    let (n, taps, k) = ("300", "3", "2");
    let saved = run(exe, &["save", path, n, taps, k]);
    // A second process: nothing but the file carries the state across.
    let resumed = run(exe, &["resume", path, n, taps, k]);
    let save = only_line(&saved, "save");
    let restore = only_line(&resumed, "restore");
    assert_eq!(field(save, "busy"), "1", "not taken mid-settle: {save}");
    for key in ["tap", "busy", "trials", "hash", "bytes"] {
        assert_eq!(
            field(save, key),
            field(restore, key),
            "{key}: {save} / {restore}"
        );
    }
    let bytes: u64 = field(save, "bytes").parse().unwrap();
    assert_eq!(std::fs::metadata(&file).unwrap().len(), bytes);
    assert_eq!(bytes, 204 + 24 * 300, "{save}");
    let a = only_line(&resumed, "resumed");
    let b = only_line(&resumed, "uninterrupted");
    for key in ["taps", "hash", "v", "trials"] {
        assert_eq!(field(a, key), field(b, key), "{key}: {a} / {b}");
    }
    assert_eq!(only_line(&resumed, "match"), "match 1");
    // The uninterrupted C run is the Rust API's run, hash for hash.
    let side = 12.0 * (300.0f64 / 3456.0).sqrt();
    let mut mc = tapsim_suite::new_mc(&tapsim_suite::small_config(300, side, 7)).unwrap();
    mc.pour().unwrap();
    for _ in 0..3 {
        mc.tap(Tap::Lift { gamma: 0.25 }).unwrap();
    }
    assert_eq!(hex(field(b, "hash")), mc.state_hash(), "{b}");

    // A damaged file is refused by the resuming process, which exits non-zero.
    let mut damaged = std::fs::read(&file).unwrap();
    damaged[bytes as usize / 2] ^= 0x10;
    std::fs::write(&file, &damaged).unwrap();
    let out = Command::new(exe)
        .args(["resume", path, n, taps, k])
        .output()
        .expect("run replay");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("snapshot corrupt"),
        "damaged snapshot: {}\n{stderr}",
        out.status
    );
    std::fs::remove_file(&file).ok();
}

#[test]
fn replay_golden_through_c_equals_rust() {
    use tapsim_suite::golden;
    let exe = replay_exe();
    let out = run(exe, &["golden"]);
    let line = only_line(&out, "golden");
    println!("{line}");
    // The same constants tests/replay.rs pins for the Rust API.
    assert_eq!(hex(field(line, "hash")), golden::HASH, "{line}");
    assert_eq!(hex(field(line, "v_bits")), golden::FRACTION_BITS, "{line}");
    assert_eq!(
        field(line, "trials").parse::<u64>().unwrap(),
        golden::TRIALS,
        "{line}"
    );
    let snapshot = (
        field(line, "snapshot_bytes").parse::<usize>().unwrap(),
        hex(field(line, "snapshot_fnv")),
    );
    assert_eq!(snapshot, golden::SNAPSHOT, "{line}");
}

/// examples_c/dmd_tap.c: a small DMD bed poured and tapped through C prints the same steps, v and
/// state hash as the same run through the Rust API.
#[test]
fn dmd_tap_equals_the_rust_run() {
    use tapsim_kernel::dmd::{Dmd, DmdConfig, Outcome};
    let exe = compile("dmd_tap", false, &[]);
    let out = run(&exe, &["120", "2", "4"]);
    let version = lines_starting(&out, "tapsim");
    assert_eq!(version, [format!("tapsim {}", env!("CARGO_PKG_VERSION"))]);
    let pour = lines_starting(&out, "pour");
    assert_eq!(pour.len(), 1, "{out}");
    assert_eq!(field(pour[0], "outcome"), "settled", "{out}");
    let taps = lines_starting(&out, "tap");
    assert_eq!(taps.len(), 2, "{out}");

    let config = DmdConfig {
        particles: 120,
        box_x: 4.0,
        box_z: 4.0,
        ..DmdConfig::default()
    };
    let size = Dmd::storage_size(&config).unwrap();
    let floats = Box::leak(vec![0.0f64; size.floats].into_boxed_slice());
    let words = Box::leak(vec![0u32; size.words].into_boxed_slice());
    let mut sim = Dmd::new(&config, tapsim_kernel::Storage { floats, words }).unwrap();
    let p = sim.pour().unwrap();
    assert_eq!(p.outcome, Outcome::Settled);
    assert_eq!(field(pour[0], "steps"), p.steps.to_string());
    let v = format!("{:.4}", sim.measure().unwrap().bed.bulk_fraction);
    assert_eq!(field(pour[0], "v"), v);
    for (k, line) in taps.iter().enumerate() {
        let p = sim.tap().unwrap();
        let m = sim.measure().unwrap();
        assert_eq!(field(line, "tap"), (k + 1).to_string(), "{line}");
        assert_eq!(field(line, "steps"), p.steps.to_string(), "{line}");
        assert_eq!(
            field(line, "v"),
            format!("{:.4}", m.bed.bulk_fraction),
            "{line}"
        );
        let v: f64 = field(line, "v").parse().unwrap();
        assert!((0.5..0.7).contains(&v), "v = {v} in {line}");
        assert_eq!(hex(field(line, "hash")), sim.state_hash(), "{line}");
    }
    assert!(
        out.contains(&format!("done taps 2 hash 0x{:016x}", sim.state_hash())),
        "{out}"
    );
}

#[test]
fn dmd_bad_input_is_refused_and_changes_nothing() {
    let exe = compile("dmd_bad_input", false, &[]);
    let out = run(&exe, &[]);
    let line = lines_starting(&out, "dmd_bad_input");
    assert_eq!(line.len(), 1, "{out}");
    assert_eq!(field(line[0], "failures"), "0", "{out}");
    let checks: u32 = field(line[0], "checks").parse().unwrap();
    assert!(checks > 150, "only {checks} checks ran");
}

/// examples_c/dmd_path.c: one half-sine tap driven by the host through a table and through a
/// callback reproduces the built-in tap's bed (snapshots equal but for the tap count and the
/// operation, which a path does not share with a tap), and the hashes the C run prints are the
/// Rust API's for the same runs. No hash is pinned: the runs are compared with each other.
#[test]
fn dmd_path_table_and_callback_equal_the_builtin_tap() {
    use tapsim_kernel::dmd::{Dmd, DmdConfig, FloorTable, HalfSine};
    let exe = compile("dmd_path", false, &[]);
    let out = run(&exe, &["120", "4", "0.05"]);
    println!("{out}");
    let with = only_line(&out, "tap_with");
    assert_eq!(field(with, "same_hash"), "1", "{with}");
    let table = only_line(&out, "table_tapsim");
    assert_eq!(field(table, "differing_elsewhere"), "0", "{table}");
    // The tap count (one byte: 1 against 0), the operation code (one byte) and the checksum.
    let differing: u32 = field(table, "differing_bytes").parse().unwrap();
    assert!((2..=10).contains(&differing), "{table}");
    let callback = only_line(&out, "callback_tapsim");
    assert_eq!(field(callback, "same_hash_as_table"), "1", "{callback}");
    let table_c = only_line(&out, "table_c");
    if field(table_c, "rows_differing") == "0" {
        assert_eq!(field(table_c, "same_hash_as_tapsim"), "1", "{table_c}");
    }
    let callback_c = only_line(&out, "callback_c");
    assert_eq!(field(callback_c, "same_hash_as_table"), "1", "{callback_c}");
    assert_eq!(only_line(&out, "dmd_path"), "dmd_path match 1");

    // The same runs through the Rust API: the built-in tap, and a path over a table of the floor
    // the kernel's tap sets (the half sine at step times, the last step at rest).
    let config = DmdConfig {
        particles: 120,
        box_x: 4.0,
        box_z: 4.0,
        tap: HalfSine {
            rest: 0.05,
            ..HalfSine::PAPER
        },
        ..DmdConfig::default()
    };
    let new_sim = || {
        let size = Dmd::storage_size(&config).unwrap();
        let floats = Box::leak(vec![0.0f64; size.floats].into_boxed_slice());
        let words = Box::leak(vec![0u32; size.words].into_boxed_slice());
        let mut sim = Dmd::new(&config, tapsim_kernel::Storage { floats, words }).unwrap();
        sim.pour().unwrap();
        sim
    };
    let mut tapped = new_sim();
    let p = tapped.tap().unwrap();
    let builtin = only_line(&out, "builtin");
    assert_eq!(field(builtin, "steps"), p.steps.to_string(), "{builtin}");
    assert_eq!(
        hex(field(builtin, "hash")),
        tapped.state_hash(),
        "{builtin}"
    );
    let mut path = new_sim();
    let dt = path.time_step();
    let rows: Vec<[f64; 2]> = (1..=p.steps)
        .map(|k| {
            let (y, v) = if k == p.steps {
                (0.0, 0.0)
            } else {
                config.tap.floor(k as f64 * dt)
            };
            [y, v]
        })
        .collect();
    path.begin_path(p.steps).unwrap();
    let q = path.advance_path(u64::MAX, &mut FloorTable(&rows)).unwrap();
    assert!(q.done() && q.steps == p.steps, "{q:?}");
    assert_eq!(hex(field(table, "hash")), path.state_hash(), "{table}");
    assert_eq!(tapped.positions(), path.positions());
    assert_eq!(tapped.velocities(), path.velocities());
    assert_ne!(
        tapped.state_hash(),
        path.state_hash(),
        "a path is not a tap"
    );
}

/// examples_c/dmd_threads.c: one DMD bed whose steps run on a pthreads task system handed over
/// with `tapsim_dmd_set_tasks` gives the serial run's state hash on 1, 2, 3 and 4 workers, after
/// a pour with contacts and part of a tap; every step's three tasks reached the host.
#[test]
fn dmd_threads_give_the_serial_hash_on_one_to_four_workers() {
    let exe = compile("dmd_threads", false, &[]);
    let out = run(&exe, &["200", "20000", "1500"]);
    let serial = only_line(&out, "serial");
    let hash = field(serial, "hash");
    assert!(
        field(serial, "contacts").parse::<u32>().unwrap() > 0,
        "{out}"
    );
    let workers = lines_starting(&out, "workers");
    assert_eq!(workers.len(), 4, "{out}");
    for (k, line) in workers.iter().enumerate() {
        assert_eq!(field(line, "workers"), (k + 1).to_string(), "{out}");
        assert_eq!(field(line, "hash"), hash, "{out}");
        assert_eq!(
            field(line, "enqueued"),
            field(workers[0], "enqueued"),
            "{out}"
        );
        assert!(
            field(line, "enqueued").parse::<u64>().unwrap() >= 3 * 1500,
            "{out}"
        );
    }
    assert_eq!(only_line(&out, "done"), "done same 1");
}
