//! `include/walkgen.h` cannot drift from the Rust types: it is the generator's output
//! (`WALKGEN_BLESS=1` rewrites it), `gcc` compiles a program that prints every struct's
//! `sizeof`/`alignof`, every field's `offsetof`/`sizeof`, every constant and result code from
//! the header, and its output must equal the same lines from `size_of`/`offset_of!` and the
//! Rust constants; `g++` compiles the header and `walkgen.hpp` as C++17; and every constant
//! docs/messages.md lists is in the header. Without `gcc`/`g++` the tests fail (`.ci/run`
//! installs them).

use std::path::{Path, PathBuf};
use std::process::Command;

use walkgen_client::header;

fn include_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("include")
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs a compiler; panics with its output when it fails or is missing.
fn compile(compiler: &str, args: &[&str], dir: &Path) {
    let out = Command::new(compiler)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run {compiler} ({e}); install it: apt-get install gcc g++")
        });
    assert!(
        out.status.success(),
        "{compiler} {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_header_is_the_generators_output() {
    let path = include_dir().join("walkgen.h");
    let text = header::render();
    if std::env::var_os("WALKGEN_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&path, &text).unwrap();
        eprintln!("WALKGEN_BLESS=1: wrote {}", path.display());
        return;
    }
    let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        on_disk == text,
        "{} is not the generator's output; regenerate it: \
         WALKGEN_BLESS=1 cargo test -p walkgen-client --test header",
        path.display()
    );
}

#[test]
fn gcc_sees_the_rust_layout_of_every_struct_field_and_constant() {
    let dir = scratch("header_probe");
    std::fs::write(dir.join("probe.c"), header::probe_program()).unwrap();
    let include = format!("-I{}", include_dir().display());
    compile(
        "gcc",
        &[
            "-std=c11",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            &include,
            "probe.c",
            "-o",
            "probe",
        ],
        &dir,
    );
    let out = Command::new(dir.join("probe")).output().unwrap();
    assert!(out.status.success());
    let printed = String::from_utf8(out.stdout).unwrap();
    let expected = header::probe_expected();
    for (c, rust) in printed.lines().zip(expected.lines()) {
        assert_eq!(c, rust, "C (left) and Rust (right) disagree");
    }
    assert_eq!(printed.lines().count(), expected.lines().count());
}

#[test]
fn the_headers_compile_as_cpp17() {
    let dir = scratch("header_cpp");
    std::fs::write(
        dir.join("use.cpp"),
        "#include \"walkgen.hpp\"\nint main() { return walkgen::Client::open({}).ok() ? 0 : 1; }\n",
    )
    .unwrap();
    let include = format!("-I{}", include_dir().display());
    compile(
        "g++",
        &[
            "-std=c++17",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            &include,
            "-fsyntax-only",
            "use.cpp",
        ],
        &dir,
    );
}

#[test]
fn every_documented_constant_is_in_the_header() {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/messages.md");
    let text = std::fs::read_to_string(&docs).unwrap();
    let section = text
        .split("\n## Constants")
        .nth(1)
        .expect("docs/messages.md has a Constants section");
    let constants = header::constants();
    let mut documented = 0;
    for line in section.lines().filter(|l| l.starts_with("| `")) {
        let mut cells = line.split('|').map(str::trim);
        let name = cells.nth(1).unwrap().trim_matches('`');
        let value: u64 = cells.next().unwrap().parse().unwrap();
        let c = constants
            .iter()
            .find(|c| c.rust_path == name)
            .unwrap_or_else(|| panic!("{name} (docs/messages.md) is not in the header's table"));
        assert_eq!(c.value, value, "{name}");
        documented += 1;
    }
    assert_eq!(
        documented,
        constants.len(),
        "the header has constants the docs lack"
    );
}
