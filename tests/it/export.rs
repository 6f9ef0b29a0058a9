//! `twip export`: the constants a firmware needs, written as Rust, C and JSON, with every
//! number the simulator's bit for bit; and the C header checked with gcc: a C program that
//! links the firmware crate's static library (feature `capi`) runs 1000 ticks and sends the
//! commands the simulator's law sends, bit for bit.

use std::path::Path;
use std::process::Command;

use twip::ismc::ControllerKind;
use twip::scenario::Scenario;

use crate::common::{shipped, stderr, twip};

fn temp_dir(name: &str) -> crate::common::Scratch {
    crate::common::temp_dir("export", name)
}

/// `twip export h.toml --controller KIND --format FORMAT --out OUT` in `dir`.
fn export(dir: &Path, kind: &str, format: &str, out: &str) -> std::process::Output {
    twip(
        &[
            "export",
            "h.toml",
            "--controller",
            kind,
            "--format",
            format,
            "--out",
            out,
        ],
        dir,
    )
}

/// The readings of tick k: made of + − × only, so C and Rust compute the same bits.
fn reading(k: usize) -> [f64; 3] {
    let a = 1.0 - k as f64 / 1000.0;
    [0.1 * a, 0.2 * a * a - 0.05, 0.3 * a * a * a]
}

#[test]
fn json_export_holds_the_simulators_constants_bit_for_bit() {
    let dir = temp_dir("json");
    std::fs::write(dir.join("h.toml"), shipped("hardware.toml")).expect("write");
    for kind in ControllerKind::ALL.map(ControllerKind::name) {
        let o = export(&dir, kind, "json", "c.json");
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("c.json")).expect("json"))
                .expect("valid JSON");
        let s = Scenario::load(&dir.join("h.toml")).expect("scenario");
        let k = ControllerKind::from_name(kind).expect("kind");
        let lp = s.sampled_loop_of(k).expect("loop");
        let c = lp.controller().constants();
        let bits = |x: &serde_json::Value| x.as_f64().expect("number").to_bits();
        for (i, row) in c.phi.iter().enumerate() {
            for (j, &x) in row.iter().enumerate() {
                assert_eq!(bits(&v["phi"][i][j]), x.to_bits(), "{kind} phi[{i}][{j}]");
            }
        }
        for (i, row) in c.gamma.iter().enumerate() {
            for (j, &x) in row.iter().enumerate() {
                assert_eq!(
                    bits(&v["gamma"][i][j]),
                    x.to_bits(),
                    "{kind} gamma[{i}][{j}]"
                );
            }
        }
        for (i, row) in c.k.iter().enumerate() {
            for (j, &x) in row.iter().enumerate() {
                assert_eq!(bits(&v["k"][i][j]), x.to_bits(), "{kind} k[{i}][{j}]");
            }
        }
        assert_eq!(v["torque_limit"].as_f64(), Some(10.0));
        assert_eq!(v["period"].as_f64(), Some(0.004));
        println!("{kind}: law {} — Φ, Γ, K equal bit for bit", v["law"]);
    }
    // clap refuses a format that is not one of the library's, listing them (a usage error).
    let o = export(&dir, "ismc", "yaml", "c.y");
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("--format") && e.contains("[possible values: rust, c, json]"),
        "{e}"
    );
    assert!(!dir.join("c.y").exists());
}

/// Builds the firmware crate's host static library with the C API, in a target folder of
/// its own (the test's cargo holds the main one).
fn static_library() -> std::path::PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let target = root.join("target").join("capi-test");
    let o = Command::new(env!("CARGO"))
        .args([
            "rustc",
            "--quiet",
            "-p",
            "twip-firmware",
            "--release",
            "--features",
            "capi",
            "--crate-type",
            "staticlib",
        ])
        .env("CARGO_TARGET_DIR", &target)
        .current_dir(root)
        .output()
        .expect("cargo runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    target.join("release").join("libtwip_firmware.a")
}

/// `program` as `dir/main.c`, compiled with gcc (warnings as errors, C11, `dir` on the
/// include path) and linked against the static library `lib`, to `dir/NAME`.
fn compile(dir: &Path, program: &str, lib: &Path, name: &str) -> std::path::PathBuf {
    std::fs::write(dir.join("main.c"), program).expect("write");
    gcc(dir, &dir.join("main.c"), &["-O2"], lib, name)
}

/// The C file `source` compiled with gcc and `flags` (warnings as errors, C11, `dir` on the
/// include path) and linked against the static library `lib`, to `dir/NAME`.
fn gcc(dir: &Path, source: &Path, flags: &[&str], lib: &Path, name: &str) -> std::path::PathBuf {
    let exe = dir.join(name);
    let gcc = Command::new("gcc")
        .args(flags)
        .args(["-Wall", "-Werror", "-std=c11", "-I"])
        .arg(dir)
        .arg(source)
        .arg(lib)
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&exe)
        .output()
        .expect("gcc runs");
    assert!(
        gcc.status.success(),
        "{}",
        String::from_utf8_lossy(&gcc.stderr)
    );
    exe
}

/// The C program of the bit-for-bit test: `twip_controller_init` (its status checked), then
/// 1000 updates of the f64 and the f32 controller on `reading(k)`, with no call to start (the
/// first update starts the law), each command's bits printed.
const TICKS_PROGRAM: &str = r#"#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include "twip_constants.h"
static uint64_t bits(double v) { uint64_t b; memcpy(&b, &v, 8); return b; }
static uint32_t bits32(float v) { uint32_t b; memcpy(&b, &v, 4); return b; }
int main(void) {
    twip_controller ctl;
    twip_controller_f32 ctl32;
    if (twip_controller_init(&ctl, &TWIP_CONSTANTS, TWIP_ABI) != TWIP_OK) return 2;
    if (twip_controller_f32_init(&ctl32, &TWIP_CONSTANTS_F32, TWIP_ABI) != TWIP_OK) return 3;
    for (int k = 0; k < 1000; k++) {
        double a = 1.0 - (double)k / 1000.0;
        double y[3] = {0.1 * a, 0.2 * a * a - 0.05, 0.3 * a * a * a};
        float y32[3] = {(float)y[0], (float)y[1], (float)y[2]};
        double seen[2] = {0.0, 0.0}, u[2];
        float seen32[2] = {0.0f, 0.0f}, u32[2];
        if (twip_controller_update(&ctl, y, seen, u) != TWIP_OK) return 4;
        if (twip_controller_f32_update(&ctl32, y32, seen32, u32) != TWIP_OK) return 5;
        printf("%016llx %016llx %08lx %08lx\n", (unsigned long long)bits(u[0]),
               (unsigned long long)bits(u[1]), (unsigned long)bits32(u32[0]),
               (unsigned long)bits32(u32[1]));
    }
    return 0;
}
"#;

#[test]
fn the_c_header_and_the_static_library_give_the_simulators_commands() {
    use twip::ismc::Switching;
    let dir = temp_dir("c");
    let lib = static_library();
    // Every law with the boundary layer, and every switching function with the two laws
    // whose φ differs (the ISMC on s, the SMC on σ).
    let mut cases: Vec<(ControllerKind, Switching)> = ControllerKind::ALL
        .into_iter()
        .map(|k| (k, Switching::BoundaryLayer))
        .collect();
    for sw in [Switching::Sign, Switching::Tanh] {
        cases.push((ControllerKind::Ismc, sw));
        cases.push((ControllerKind::Smc, sw));
    }
    let mut laws = std::collections::BTreeSet::new();
    let mut switchings = std::collections::BTreeSet::new();
    for (kind, switching) in cases {
        let mut text = shipped("hardware.toml");
        text = crate::common::edited(&text, "torque_limit = 10.0", "torque_limit = 5.0");
        text.push_str(&format!(
            "\n[design]\nswitching = \"{}\"\n",
            switching.name()
        ));
        std::fs::write(dir.join("h.toml"), &text).expect("write");
        let o = export(&dir, kind.name(), "c", "twip_constants.h");
        assert!(o.status.success(), "{}", stderr(&o));
        let exe = compile(&dir, TICKS_PROGRAM, &lib, "ticks");
        let run = Command::new(&exe).output().expect("runs");
        assert!(
            run.status.success(),
            "{kind:?}: init refused: {:?}",
            run.status
        );
        let c_lines: Vec<String> = String::from_utf8_lossy(&run.stdout)
            .lines()
            .map(String::from)
            .collect();
        // The simulator's law on the same readings, started explicitly on the first.
        let s = Scenario::load(&dir.join("h.toml")).expect("scenario");
        let lp = s.sampled_loop_of(kind).expect("loop");
        let mut law = *lp.controller();
        let c = *law.constants();
        laws.insert(c.law.name());
        switchings.insert(c.switching.name());
        assert_eq!(c.switching, switching);
        let mut single = twip_firmware::Controller::<f32>::new(c.to());
        let mut clipped = 0;
        for (k, line) in c_lines.iter().enumerate() {
            let y = reading(k);
            if k == 0 {
                law.start(&twip::model::Output::from(y));
                single.start(y.map(|v| v as f32));
            }
            let t = law.tick(&twip::model::Output::from(y), &twip::model::Input::zeros());
            if t.u != t.u_unclipped {
                clipped += 1;
            }
            let v = single.tick(y.map(|v| v as f32), [0.0; 2]).u;
            let want = format!(
                "{:016x} {:016x} {:08x} {:08x}",
                t.u[0].to_bits(),
                t.u[1].to_bits(),
                v[0].to_bits(),
                v[1].to_bits()
            );
            assert_eq!(line, &want, "{kind:?}, {switching:?}, tick {k}");
        }
        assert_eq!(c_lines.len(), 1000);
        println!(
            "{} ({}): 1000 ticks from C, f64 and f32, equal the laws' bit for bit ({clipped} clipped at 5 N·m)",
            kind.name(),
            switching.name()
        );
    }
    // Every firmware law and switching function reached C.
    assert_eq!(laws.len(), twip_firmware::Law::ALL.len(), "{laws:?}");
    assert_eq!(switchings.len(), Switching::ALL.len(), "{switchings:?}");
}

#[test]
fn every_entry_point_of_the_c_api_refuses_bad_calls_with_a_status_under_asan_and_ubsan() {
    // firmware/c/api_test.c: every prototype of the header with NULL, NaN, infinite and
    // out-of-range arguments, use before init and another build's TWIP_ABI, each status and
    // output checked, compiled with AddressSanitizer and UndefinedBehaviorSanitizer.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = temp_dir("c-api");
    std::fs::write(dir.join("h.toml"), shipped("hardware.toml")).expect("write");
    let lib = static_library();
    let o = export(&dir, "ismc", "c", "twip_constants.h");
    assert!(o.status.success(), "{}", stderr(&o));
    let test = std::fs::read_to_string(root.join("firmware/c/api_test.c")).expect("api_test.c");
    // A prototype without its case fails here, before anything is compiled.
    let header = twip::io::c_header::api_header();
    let prototypes: Vec<&str> = header
        .lines()
        .filter_map(|l| l.strip_prefix("int32_t "))
        .filter_map(|l| l.split('(').next())
        .collect();
    assert_eq!(prototypes.len(), twip_firmware::capi::FUNCTIONS.len());
    let missing: Vec<&&str> = prototypes
        .iter()
        .filter(|p| !test.contains(&format!("CASE({p})")))
        .collect();
    assert!(missing.is_empty(), "api_test.c has no CASE for {missing:?}");
    let sanitized = [
        "-O1",
        "-g",
        "-fsanitize=address,undefined",
        "-fno-sanitize-recover=all",
    ];
    let source = root.join("firmware/c/api_test.c");
    let exe = gcc(&dir, &source, &sanitized, &lib, "api_test");
    let run = Command::new(&exe).output().expect("runs");
    let out = String::from_utf8_lossy(&run.stdout);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success() && err.is_empty(), "{out}\n{err}");
    for p in &prototypes {
        assert!(
            out.contains(&format!("case {p}\n")),
            "{p} not reached:\n{out}"
        );
    }
    assert!(out.ends_with("passed: 0 failures\n"), "{out}");
}

#[test]
fn the_c_headers_excitation_is_the_firmware_crates_sequence_in_f64_and_f32() {
    // The header's excitation types and entry points, linked against the static library: the
    // PRBS a C firmware adds to its commands is the one the simulator added to the log's.
    let dir = temp_dir("excitation");
    std::fs::write(dir.join("h.toml"), shipped("hardware.toml")).expect("write");
    let lib = static_library();
    let o = export(&dir, "ismc", "c", "twip_constants.h");
    assert!(o.status.success(), "{}", stderr(&o));
    let program = r#"#include <stdio.h>
#include "twip_constants.h"
int main(void) {
    twip_excitation_spec spec = {1.0, 0.5, 25, 5};
    twip_excitation_spec_f32 spec32 = {1.0f, 0.5f, 25, 5};
    twip_excitation ex;
    twip_excitation_f32 ex32;
    if (twip_excitation_init(&ex, &spec, TWIP_ABI) != TWIP_OK) return 2;
    if (twip_excitation_f32_init(&ex32, &spec32, TWIP_ABI) != TWIP_OK) return 3;
    for (int k = 0; k < 500; k++) {
        double u[2];
        float v[2];
        if (twip_excitation_next(&ex, u) != TWIP_OK) return 4;
        if (twip_excitation_f32_next(&ex32, v) != TWIP_OK) return 5;
        printf("%g %g %g %g\n", u[0], u[1], (double)v[0], (double)v[1]);
    }
    return 0;
}
"#;
    let exe = compile(&dir, program, &lib, "prbs");
    let run = Command::new(&exe).output().expect("runs");
    let lines: Vec<String> = String::from_utf8_lossy(&run.stdout)
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(lines.len(), 500);
    let spec = twip_firmware::ExcitationSpec {
        sum: 1.0,
        difference: 0.5,
        hold_ticks: 25,
        seed: 5,
    };
    let mut ex = twip_firmware::Excitation::new(spec);
    let mut ex32 = twip_firmware::Excitation::new(spec.to::<f32>());
    let mut signs = std::collections::BTreeSet::new();
    for (k, line) in lines.iter().enumerate() {
        let u = ex.tick();
        let v = ex32.tick();
        signs.insert(format!("{} {}", u[0], u[1]));
        let want = format!("{} {} {} {}", u[0], u[1], v[0], v[1]);
        assert_eq!(line, &want, "tick {k}");
    }
    // All four sign pairs occur: 1.5 0.5, 0.5 1.5 and their negatives.
    assert_eq!(signs.len(), 4, "{signs:?}");
}

#[test]
fn the_firmware_examples_constants_are_a_fresh_export() {
    // firmware/examples/balance/main.rs flies the constants of hardware_constants.rs: they must be
    // what `twip export` writes for configs/hardware.toml today, or the example would fly an
    // old design.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = temp_dir("example");
    let out = dir.join("c.rs");
    let o = twip(
        &[
            "export",
            "configs/hardware.toml",
            "--controller",
            "ismc_antiwindup",
            "--format",
            "rust",
            "--out",
            out.to_str().expect("utf-8"),
        ],
        root,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let fresh = std::fs::read_to_string(&out).expect("export");
    let kept =
        std::fs::read_to_string(root.join("firmware/examples/balance/hardware_constants.rs"))
            .expect("example constants");
    assert!(
        fresh == kept,
        "firmware/examples/balance/hardware_constants.rs is stale: rerun `twip export configs/hardware.toml \
         --controller ismc_antiwindup --format rust --out firmware/examples/balance/hardware_constants.rs`"
    );
}

/// The committed C header is the one the firmware crate's tables give (`twip_firmware::capi`):
/// a prototype, a struct or a field added in Rust and not regenerated fails here. Regenerate
/// with `cargo test --test it export::write_the_c_header -- --ignored`.
#[test]
fn the_committed_c_header_is_the_generated_one() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let committed = std::fs::read_to_string(root.join(twip::io::c_header::COMMITTED))
        .expect("the committed header");
    assert!(
        committed == twip::io::c_header::api_header(),
        "{} differs from the generated header: run \
         `cargo test --test it export::write_the_c_header -- --ignored`",
        twip::io::c_header::COMMITTED
    );
}

/// Writes the committed C header from the tables (run by hand after a change of the C API).
#[test]
#[ignore = "writes firmware/include/twip_firmware.h"]
fn write_the_c_header() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::write(
        root.join(twip::io::c_header::COMMITTED),
        twip::io::c_header::api_header(),
    )
    .expect("written");
}

/// The C program of the experiment: the f64 law with the excitation fed through it
/// (`update_with`), on readings from stdin (`y1 y2 y3` a line), each command's bits printed.
const EXPERIMENT_PROGRAM: &str = r#"#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include "twip_constants.h"
int main(void) {
    static twip_controller ctl;
    static twip_excitation ex;
    twip_excitation_spec spec = {1.0, 0.5, 25, 5};
    if (twip_controller_init(&ctl, &TWIP_CONSTANTS, TWIP_ABI) != TWIP_OK) return 2;
    if (twip_excitation_init(&ex, &spec, TWIP_ABI) != TWIP_OK) return 3;
    double y[3], seen[2] = {0.0, 0.0}, e[2], u[2];
    while (scanf("%lf %lf %lf", &y[0], &y[1], &y[2]) == 3) {
        if (twip_excitation_next(&ex, e) != TWIP_OK) return 4;
        if (twip_controller_update_with(&ctl, y, seen, e, u) != TWIP_OK) return 5;
        uint64_t a, b;
        memcpy(&a, &u[0], 8);
        memcpy(&b, &u[1], 8);
        printf("%016llx %016llx\n", (unsigned long long)a, (unsigned long long)b);
    }
    return 0;
}
"#;

#[test]
fn the_c_api_runs_the_simulated_experiment_tick_for_tick() {
    // Issue 51: through C, the excitation could only be added after the limit, with the
    // integral never told of it, and the experiment matched at 1 of 15,001 ticks. With
    // `update_with`, every tick of the docs' experiment (examples/identify/robot.toml, its
    // PRBS of ±1 and ±0.5 N·m held 0.1 s, seed 5) is the simulator's command, bit for bit.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = temp_dir("experiment");
    let robot = std::fs::read_to_string(root.join("examples/identify/robot.toml")).unwrap();
    let text = crate::common::edited(&robot, "t_end = 60.0", "t_end = 10.0");
    std::fs::write(dir.join("h.toml"), text).expect("write");
    let o = twip(&["run", "h.toml", "--out", "o"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = export(&dir, "ismc", "c", "twip_constants.h");
    assert!(o.status.success(), "{}", stderr(&o));
    let trace = twip::io::read::Trace::read(&dir.join("o/robot/trace_ismc.csv")).expect("trace");
    let col = |n: &str| trace.column(n).expect("column").to_vec();
    let (y1, y2, y3, cl, cr) = (col("y1"), col("y2"), col("y3"), col("cmd_l"), col("cmd_r"));
    // A tick every 4 steps (period 4 ms, dt 1 ms), from the first row.
    let ticks: Vec<usize> = (0..y1.len()).step_by(4).collect();
    let input: String = ticks
        .iter()
        .map(|&k| format!("{:?} {:?} {:?}\n", y1[k], y2[k], y3[k]))
        .collect();
    let exe = compile(&dir, EXPERIMENT_PROGRAM, &static_library(), "experiment");
    let mut child = Command::new(&exe)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    {
        use std::io::Write as _;
        child
            .stdin
            .take()
            .expect("stdin")
            .write_all(input.as_bytes())
            .expect("fed");
    }
    let out = child.wait_with_output().expect("ran");
    assert!(out.status.success(), "{out:?}");
    let lines: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(lines.len(), ticks.len());
    let same = ticks
        .iter()
        .zip(&lines)
        .filter(|(k, line)| {
            **line == format!("{:016x} {:016x}", cl[**k].to_bits(), cr[**k].to_bits())
        })
        .count();
    assert_eq!(
        same,
        ticks.len(),
        "C matched the experiment at {same} of {} ticks",
        ticks.len()
    );
    assert_eq!(ticks.len(), 2501);
}
