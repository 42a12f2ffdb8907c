//! The checked-in C header: current with capi/ (regenerated in memory and diffed), compilable alone
//! as C89, C99 and C++11 with warnings as errors, its version equal to Cargo's, and every exported
//! function behind the boundary macro.

use std::path::{Path, PathBuf};
use std::process::Command;

const REGENERATE: &str = "TAPSIM_BLESS=1 cargo test --test header";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn header_path() -> PathBuf {
    root().join("include/tapsim.h")
}

/// The header cbindgen makes from capi/ now.
fn generate() -> String {
    let capi = root().join("capi");
    let config = cbindgen::Config::from_file(capi.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(capi.join("src/lib.rs"))
        .generate()
        .expect("cbindgen could not parse capi/");
    let mut out = Vec::new();
    bindings.write(&mut out);
    String::from_utf8(out).expect("header is UTF-8")
}

#[test]
fn header_is_current() {
    let fresh = generate();
    if std::env::var_os("TAPSIM_BLESS").is_some() {
        std::fs::write(header_path(), &fresh).expect("write include/tapsim.h");
        return;
    }
    let checked_in = std::fs::read_to_string(header_path()).unwrap_or_default();
    if checked_in != fresh {
        let first = checked_in
            .lines()
            .zip(fresh.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(checked_in.lines().count().min(fresh.lines().count()));
        panic!(
            "include/tapsim.h is out of date with capi/ (first difference at line {}):\n  \
             checked in: {:?}\n  generated:  {:?}\nregenerate it with: {REGENERATE}",
            first + 1,
            checked_in.lines().nth(first).unwrap_or("<end>"),
            fresh.lines().nth(first).unwrap_or("<end>"),
        );
    }
}

fn compile_alone(compiler: &str, args: &[&str]) {
    let out = Command::new(compiler)
        .args(args)
        .args(["-Wall", "-Wextra", "-Wpedantic", "-Werror", "-fsyntax-only"])
        .arg(header_path())
        .output()
        .unwrap_or_else(|e| panic!("cannot run {compiler}: {e}"));
    assert!(
        out.status.success(),
        "{compiler} {args:?} rejects include/tapsim.h:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn header_compiles_as_c99() {
    compile_alone("gcc", &["-x", "c", "-std=c99"]);
}

/// C89 as well: no `//` comments (cbindgen's `cpp_compat` writes `#endif  // __cplusplus`, which
/// `-pedantic` refuses in C89; the header's C++ guard is written by hand in cbindgen.toml).
#[test]
fn header_compiles_as_c89() {
    compile_alone("gcc", &["-x", "c", "-std=c89"]);
}

#[test]
fn header_compiles_as_cpp11() {
    compile_alone("g++", &["-x", "c++", "-std=c++11"]);
}

/// `#define NAME value` from the header.
fn define(header: &str, name: &str) -> String {
    let prefix = format!("#define {name} ");
    header
        .lines()
        .find_map(|l| l.strip_prefix(&prefix))
        .unwrap_or_else(|| panic!("{name} not defined in the header"))
        .trim()
        .to_string()
}

#[test]
fn header_version_is_cargos() {
    let header = std::fs::read_to_string(header_path()).expect("read header");
    let cargo: Vec<String> = env!("CARGO_PKG_VERSION")
        .split(['.', '-', '+'])
        .take(3)
        .map(str::to_string)
        .collect();
    let header_version = [
        define(&header, "TAPSIM_VERSION_MAJOR"),
        define(&header, "TAPSIM_VERSION_MINOR"),
        define(&header, "TAPSIM_VERSION_PATCH"),
    ];
    assert_eq!(
        header_version.to_vec(),
        cargo,
        "header version differs from Cargo's {}",
        env!("CARGO_PKG_VERSION")
    );
}

/// Every `extern "C" fn` in capi/src, with the text of its body.
fn exported_bodies(dir: &Path) -> Vec<(String, String)> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).expect("capi/src") {
        let path = entry.expect("entry").path();
        if path.extension().is_none_or(|e| e != "rs") {
            continue;
        }
        let text = std::fs::read_to_string(&path).expect("read source");
        let mut rest = text.as_str();
        // Exported: `#[no_mangle]` (a callback tapsim hands to the host, such as the DMD task
        // function, is not exported and is called only through the pointer it was given).
        while let Some(at) = rest
            .find("#[no_mangle]")
            .and_then(|m| rest[m..].find("extern \"C\" fn ").map(|f| m + f))
        {
            let after = &rest[at + "extern \"C\" fn ".len()..];
            let name: String = after
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            let open = after.find('{').expect("function body");
            found.push((
                format!("{}: {name}", path.display()),
                after[open + 1..].trim_start().to_string(),
            ));
            rest = &after[open..];
        }
    }
    found
}

#[test]
fn every_exported_function_goes_through_the_boundary() {
    let bodies = exported_bodies(&root().join("capi/src"));
    assert!(
        bodies.len() >= 20,
        "found only {} exported functions",
        bodies.len()
    );
    let missing: Vec<&str> = bodies
        .iter()
        .filter(|(_, body)| !body.starts_with("ffi_boundary!("))
        .map(|(name, _)| name.as_str())
        .collect();
    assert!(
        missing.is_empty(),
        "exported functions whose body does not start with ffi_boundary!: {missing:?}"
    );
    // Every exported function is named in the header, so none is hidden from C.
    let header = std::fs::read_to_string(header_path()).expect("read header");
    for (name, _) in &bodies {
        let function = name.rsplit(' ').next().unwrap_or_default();
        assert!(
            header.contains(&format!("{function}(")),
            "{function} missing from header"
        );
    }
}

#[test]
fn unsafe_lives_only_in_capi_and_pointer_casts_only_in_ptr() {
    // Casts of raw pointers (`.cast`, `as *`, from_raw_parts) appear only in capi/src/ptr.rs.
    for entry in std::fs::read_dir(root().join("capi/src")).expect("capi/src") {
        let path = entry.expect("entry").path();
        if path.file_name().is_some_and(|n| n == "ptr.rs") {
            continue;
        }
        let text = std::fs::read_to_string(&path).expect("read");
        // Unit tests may cast freely: they play the C host.
        let text = text.split("\nmod tests {").next().unwrap_or_default();
        for pattern in [
            ".cast::<",
            ".cast()",
            "as *const",
            "as *mut",
            "from_raw_parts",
        ] {
            assert!(
                !text.contains(pattern),
                "{} casts a pointer ({pattern}): move it into ptr.rs",
                path.display()
            );
        }
    }
}
