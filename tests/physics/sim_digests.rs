//! `walkgen sim`'s outputs stay bit-identical: the real binary runs every shipped scenario
//! (`scenarios/*.toml`, named relative to the repository as a user would type them) into a
//! scratch folder, and `trajectory.csv`, `footsteps.csv` and `summary.json` are digested
//! (FNV-1a, 64 bits) without their wall-clock timing: the `solve_us` column of
//! `trajectory.csv` (found by its header name) and the `solve_us` object of `summary.json`
//! (parsed, removed, written again with `serde_json::to_string`). The digests must equal the
//! ones stored in `tests/physics/sim_digests.txt` (one line `scenario file digest`); the
//! failure names every scenario and file that differs.
//!
//! - `WALKGEN_SIM_BIN=/path/to/walkgen` runs that binary instead of this profile's
//!   `walkgen` (e.g. one built from an older commit).
//! - `WALKGEN_BLESS=1` writes the digests of the run into the file instead of comparing, and
//!   prints what changed: `WALKGEN_BLESS=1 cargo test --profile test-opt --test physics
//!   sim_digests`. A digest change changes what the simulator computes: the commit that blesses
//!   it must say why (which scenario, which file, and what changed in the physics or the
//!   output format). A refactoring must not need a bless.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

use crate::common::root;

/// The stored digests, relative to the repository.
const DIGESTS: &str = "tests/physics/sim_digests.txt";
/// The outputs digested, per scenario.
const FILES: [&str; 3] = ["trajectory.csv", "footsteps.csv", "summary.json"];
/// The wall-clock timing in them: a column of `trajectory.csv`, a key of `summary.json`.
const TIMING: &str = "solve_us";

/// (scenario, file) -> digest.
type Digests = BTreeMap<(String, String), u64>;

/// FNV-1a, 64 bits.
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The binary under test: `WALKGEN_SIM_BIN` if set (and not empty), else this profile's
/// `walkgen`.
fn sim_bin() -> PathBuf {
    match std::env::var_os("WALKGEN_SIM_BIN") {
        Some(p) if !p.is_empty() => std::fs::canonicalize(&p)
            .unwrap_or_else(|e| panic!("WALKGEN_SIM_BIN={}: {e}", Path::new(&p).display())),
        _ => PathBuf::from(env!("CARGO_BIN_EXE_walkgen")),
    }
}

/// `trajectory.csv` without its `solve_us` column.
fn csv_without_timing(text: &str, what: &str) -> String {
    let header = text.lines().next().unwrap_or("");
    let columns = header.split(',').count();
    let Some(drop) = header.split(',').position(|c| c == TIMING) else {
        panic!("{what}: no {TIMING} column in the header {header:?}");
    };
    let mut out = String::with_capacity(text.len());
    for (i, line) in text.split_inclusive('\n').enumerate() {
        let (fields, end) = line.strip_suffix('\n').map_or((line, ""), |l| (l, "\n"));
        let fields: Vec<&str> = fields.split(',').collect();
        assert_eq!(
            fields.len(),
            columns,
            "{what}: line {} has {} fields, the header {columns}",
            i + 1,
            fields.len()
        );
        let kept: Vec<&str> = (0..columns)
            .filter(|&k| k != drop)
            .map(|k| fields[k])
            .collect();
        out.push_str(&kept.join(","));
        out.push_str(end);
    }
    out
}

/// The numbers of a JSON text (tokens outside strings), read by Rust's exact `f64` parser, as
/// sorted bit patterns.
fn json_numbers(text: &str) -> Vec<u64> {
    let in_number = |c: char| c.is_ascii_digit() || "+-.eE".contains(c);
    let (mut numbers, mut in_string, mut escaped, mut start) = (Vec::new(), false, false, None);
    for (i, c) in text.char_indices() {
        if in_string {
            (in_string, escaped) = (escaped || c != '"', !escaped && c == '\\');
        } else if c.is_ascii_digit() || c == '-' || (start.is_some() && in_number(c)) {
            start.get_or_insert(i);
        } else {
            numbers.extend(start.take().map(|s| &text[s..i]));
            in_string = c == '"';
        }
    }
    numbers.extend(start.map(|s| &text[s..]));
    let mut bits: Vec<u64> = numbers
        .iter()
        .map(|n| {
            n.parse::<f64>()
                .map_or_else(|e| panic!("{n:?}: {e}"), f64::to_bits)
        })
        .collect();
    bits.sort_unstable();
    bits
}

/// `summary.json` without its `solve_us` object, as `serde_json::to_string` writes it.
fn json_without_timing(text: &str, what: &str) -> String {
    let mut value: Value =
        serde_json::from_str(text).unwrap_or_else(|e| panic!("{what}: not JSON: {e}"));
    // The parse must be exact (serde_json's `float_roundtrip`, which clarabel turns on), or
    // a last digit changed by the simulator could vanish in it: every number read back from
    // the re-serialized value must be the one Rust's exact parser reads in the file.
    let again = serde_json::to_string(&value).unwrap();
    assert!(
        json_numbers(text) == json_numbers(&again),
        "{what}: serde_json does not read its numbers exactly (is its float_roundtrip feature \
         still on?)"
    );
    value
        .as_object_mut()
        .unwrap_or_else(|| panic!("{what}: not a JSON object"))
        .remove(TIMING);
    serde_json::to_string(&value).unwrap()
}

/// Runs every scenario through `bin` into `out`, and digests its outputs.
fn digests_of(bin: &Path, out: &Path) -> Digests {
    let mut digests = Digests::new();
    for scenario in crate::common::shipped_scenarios() {
        let dir = out.join(scenario.trim_end_matches(".toml"));
        let _ = std::fs::remove_dir_all(&dir);
        let run = Command::new(bin)
            .current_dir(root())
            .arg("sim")
            .arg("--scenario")
            .arg(Path::new("scenarios").join(&scenario))
            .arg("--out")
            .arg(&dir)
            .output()
            .unwrap_or_else(|e| panic!("{}: {e}", bin.display()));
        assert!(
            run.status.success(),
            "{} sim --scenario scenarios/{scenario}: {}\n{}",
            bin.display(),
            run.status,
            String::from_utf8_lossy(&run.stderr)
        );
        for file in FILES {
            let what = format!("{scenario}: {file}");
            let text = std::fs::read_to_string(dir.join(file)).unwrap_or_else(|e| {
                panic!(
                    "{what}: not written by {} ({e}), in {}",
                    bin.display(),
                    dir.display()
                )
            });
            let kept = match file {
                "trajectory.csv" => csv_without_timing(&text, &what),
                "summary.json" => json_without_timing(&text, &what),
                _ => text,
            };
            digests.insert(
                (scenario.clone(), file.to_owned()),
                fnv1a64(kept.as_bytes()),
            );
        }
    }
    digests
}

fn parse(text: &str) -> Digests {
    let mut digests = Digests::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        let [scenario, file, digest] = fields[..] else {
            panic!("{DIGESTS}:{}: not `scenario file digest`: {line:?}", i + 1);
        };
        let digest = u64::from_str_radix(digest, 16)
            .unwrap_or_else(|e| panic!("{DIGESTS}:{}: {digest:?}: {e}", i + 1));
        digests.insert((scenario.to_owned(), file.to_owned()), digest);
    }
    digests
}

fn render(digests: &Digests) -> String {
    let mut text = String::from(
        "# Digests (FNV-1a 64, hex) of `walkgen sim` on every shipped scenario, wall-clock\n\
         # timing (solve_us) removed: see tests/physics/sim_digests.rs. Written by\n\
         # `WALKGEN_BLESS=1 cargo test --profile test-opt --test physics sim_digests`; the commit\n\
         # that changes a line says why.\n",
    );
    for ((scenario, file), digest) in digests {
        text.push_str(&format!("{scenario} {file} {digest:016x}\n"));
    }
    text
}

/// One line per scenario and file whose digest differs, is new, or is gone.
fn differences(stored: &Digests, now: &Digests) -> Vec<String> {
    let mut keys: Vec<&(String, String)> = stored.keys().chain(now.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .filter_map(
            |key @ (scenario, file)| match (stored.get(key), now.get(key)) {
                (Some(a), Some(b)) if a == b => None,
                (Some(a), Some(b)) => Some(format!("{scenario} {file}: {a:016x} -> {b:016x}")),
                (None, Some(b)) => Some(format!("{scenario} {file}: new, {b:016x}")),
                (Some(a), None) => Some(format!("{scenario} {file}: {a:016x}, no longer produced")),
                (None, None) => unreachable!(),
            },
        )
        .collect()
}

#[test]
fn sim_outputs_match_the_stored_digests() {
    let bin = sim_bin();
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("sim-digests");
    let now = digests_of(&bin, &out);
    let path = root().join(DIGESTS);
    let stored = std::fs::read_to_string(&path).map(|t| parse(&t));
    if std::env::var_os("WALKGEN_BLESS").is_some_and(|v| v == "1") {
        let changed = differences(stored.as_ref().unwrap_or(&Digests::new()), &now);
        std::fs::write(&path, render(&now)).unwrap();
        eprintln!(
            "WALKGEN_BLESS=1: wrote {} from {} ({} changed)",
            path.display(),
            bin.display(),
            changed.len()
        );
        for line in changed {
            eprintln!("  {line}");
        }
        return;
    }
    let stored = stored.unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let changed = differences(&stored, &now);
    assert!(
        changed.is_empty(),
        "the outputs of {} differ from {DIGESTS} (outputs in {}):\n  {}\n\
         A refactoring must keep them bit-identical. If the change is intended, bless it with \
         `WALKGEN_BLESS=1 cargo test --profile test-opt --test physics sim_digests` and say \
         why in the commit message.",
        bin.display(),
        out.display(),
        changed.join("\n  ")
    );
}

#[test]
fn the_digest_and_the_timing_removal() {
    // FNV-1a 64 test vectors.
    assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    let csv = "t_s,solve_us,x\n0,71.3,1\n0.005,8.2,2\n";
    assert_eq!(csv_without_timing(csv, "csv"), "t_s,x\n0,1\n0.005,2\n");
    let json = "{\n  \"a\": 0.1,\n  \"solve_us\": {\n    \"p50\": 8.266\n  },\n  \"b\": [\n    -1e-6\n  ]\n}\n";
    assert_eq!(
        json_without_timing(json, "json"),
        r#"{"a":0.1,"b":[-1e-6]}"#
    );
    let mut bits = [1.5_f64, -2e-3, 10.0].map(f64::to_bits);
    bits.sort_unstable();
    assert_eq!(
        json_numbers(r#"{"k2": "x1\"2", "v": [1.5, -2e-3], "w": 1e1}"#),
        bits
    );
}
