//! The crate's layering, checked from its source: each group (a folder of `src/`) may import
//! only the groups before it in [`ORDER`], and every `crate::` path names a group (or the
//! crate's error type), so no import slips past the rule through a short re-export.

use std::path::{Path, PathBuf};

/// The layers, lowest first: general linear-system tools, the plant, the controller side, the
/// simulator, reading and writing results, and the studies built on all of them.
const ORDER: [&str; 6] = ["lti", "plant", "control", "sim", "io", "study"];

/// Modules every layer may use.
const SHARED: [&str; 2] = ["error", "names"];

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("src/ is readable") {
        let path = e.expect("entry").path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|x| x == "rs") {
            out.push(path);
        }
    }
}

/// The first path segment after every `crate::` in the text.
fn crate_paths(text: &str) -> Vec<String> {
    text.match_indices("crate::")
        .map(|(i, m)| {
            text[i + m.len()..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect()
        })
        .collect()
}

/// (file, group, imported group) for every import that breaks the order.
fn violations(src: &Path) -> Vec<(PathBuf, String, String)> {
    let mut files = Vec::new();
    sources(src, &mut files);
    let mut bad = Vec::new();
    for f in files {
        let rel = f.strip_prefix(src).expect("under src");
        let Some(group) = rel
            .components()
            .next()
            .and_then(|c| c.as_os_str().to_str())
            .filter(|g| ORDER.contains(g))
        else {
            continue; // lib.rs, main.rs, error.rs
        };
        let rank = ORDER.iter().position(|g| *g == group).expect("a group");
        let text = std::fs::read_to_string(&f).expect("source");
        for used in crate_paths(&text) {
            // `crate::Error` / `crate::Result` in doc links are the shared error module.
            if SHARED.contains(&used.as_str()) || used == "Error" || used == "Result" {
                continue;
            }
            match ORDER.iter().position(|g| *g == used) {
                Some(r) if r <= rank => {}
                _ => bad.push((rel.to_path_buf(), group.to_string(), used)),
            }
        }
    }
    bad
}

#[test]
fn each_layer_imports_only_the_layers_before_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let bad = violations(&src);
    println!("layers, lowest first: {}", ORDER.join(" → "));
    assert!(
        bad.is_empty(),
        "imports against the layer order {ORDER:?}:\n{}",
        bad.iter()
            .map(|(f, g, u)| format!("  {} ({g}) uses crate::{u}", f.display()))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn the_check_sees_a_backward_import() {
    // A planted file in a throwaway tree: plant/ importing sim/ must be caught, and a short
    // path (`crate::model`) that hides its layer too.
    let dir = crate::common::temp_dir("layers", "planted");
    std::fs::create_dir_all(dir.join("plant")).expect("dir");
    std::fs::create_dir_all(dir.join("sim")).expect("dir");
    std::fs::write(
        dir.join("plant/bad.rs"),
        "use crate::sim::run::Run;\nuse crate::lti::eigenvalues;\nuse crate::error::Result;\n",
    )
    .expect("write");
    std::fs::write(dir.join("sim/short.rs"), "use crate::model::State;\n").expect("write");
    let bad = violations(&dir);
    let found: Vec<(String, String)> = bad.into_iter().map(|(_, g, u)| (g, u)).collect();
    assert_eq!(found.len(), 2, "{found:?}");
    assert!(found.contains(&("plant".into(), "sim".into())), "{found:?}");
    assert!(found.contains(&("sim".into(), "model".into())), "{found:?}");
}

/// A file's lines before its `#[cfg(test)]` module (the tests aside).
fn code_lines(text: &str) -> usize {
    text.lines()
        .take_while(|l| l.trim() != "#[cfg(test)]")
        .count()
}

/// (file, lines) for every `.rs` file under the folders whose code runs over `cap` lines.
fn oversized(dirs: &[&str], cap: usize) -> Vec<(PathBuf, usize)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for d in dirs {
        sources(&root.join(d), &mut files);
    }
    assert!(files.len() > 10, "too few sources found: {files:?}");
    files
        .into_iter()
        .filter_map(|f| {
            let n = code_lines(&std::fs::read_to_string(&f).expect("source is readable"));
            (n > cap).then(|| (f.strip_prefix(root).unwrap_or(&f).to_path_buf(), n))
        })
        .collect()
}

#[test]
fn no_source_file_is_over_550_lines_and_the_thin_layers_stay_thin() {
    let big = oversized(&["src", "firmware/src", "python/src", "benches"], 550);
    assert!(big.is_empty(), "over 550 lines outside tests: {big:?}");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let main = std::fs::read_to_string(root.join("src/bin/twip/main.rs")).expect("main.rs");
    assert!(main.lines().count() <= 200, "main.rs dispatches only");
    let mut binding = Vec::new();
    sources(&root.join("python/src"), &mut binding);
    let lines: usize = binding
        .iter()
        .map(|f| {
            std::fs::read_to_string(f)
                .expect("binding source")
                .lines()
                .count()
        })
        .sum();
    // 1,000 lines until issue 51's Ctrl-C watcher (its loop is the library's,
    // `study::interrupt::watched`; the binding's glue is 12 lines); issue 55 replaces this
    // budget with rules on what the binding may import. 1,040 since issue 53: the env's
    // command limit, unit and action bound for DC-motor and speed-loop robots (13 lines of
    // getters; the logic is `Fleet` and `BalanceTask`'s). 1,080 since issue 54: identify's
    // columns, noise, bounds, horizons and lists of logs (argument glue; the parsing is
    // `ColumnMap::parse` and `FreeKey::parse_bounds`). 1,100 since issue 55's stop reasons
    // (tune's `stop` and `infeasible`), identify's `hold_out` and `max_evaluations`, and the
    // sweep's columns typed by `SweepColumn::kind` rather than by name (argument glue).
    assert!(lines <= 1_100, "python/src holds {lines} lines of Rust");
}

#[test]
fn the_size_check_stops_at_the_tests() {
    let body = "fn a() {}\n".repeat(3);
    assert_eq!(
        code_lines(&format!("{body}#[cfg(test)]\nmod tests {{}}\n")),
        3
    );
    assert_eq!(code_lines(&body), 3);
}

/// The module path of a source file under `src/` (`study/sweep/spec.rs` → `study::sweep::spec`,
/// a `mod.rs` its folder's).
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap_or(file).with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts.join("::")
}

/// The leading path of `text` (`a::b::` of `a::b::{c, d}`).
fn path_prefix(text: &str) -> &str {
    let end = text
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == ':'))
        .unwrap_or(text.len());
    &text[..end]
}

/// The modules a file's text names, of those in `modules`: every `crate::…` and `super::…`
/// path resolved to the longest module it starts with (ancestors and the file itself left out).
fn imported_modules(module: &str, text: &str, modules: &[String]) -> Vec<String> {
    let parent: Vec<&str> = module.split("::").collect();
    let mut found = Vec::new();
    for (prefix, base) in [
        ("crate::", Vec::new()),
        ("super::", parent[..parent.len().saturating_sub(1)].to_vec()),
    ] {
        for (i, m) in text.match_indices(prefix) {
            if prefix == "super::" && i > 0 && text[..i].ends_with("::") {
                continue;
            }
            let rest = &text[i + m.len()..];
            let tail = path_prefix(rest);
            let mut paths = vec![tail.to_string()];
            // `use super::{a, b::C}`: each item of one group.
            if let Some(group) = rest[tail.len()..].strip_prefix('{') {
                let inner = &group[..group.find('}').unwrap_or(group.len())];
                paths = inner
                    .split(',')
                    .map(|item| format!("{tail}{}", path_prefix(item.trim())))
                    .collect();
            }
            for p in paths {
                let mut path: Vec<String> = base.iter().map(|s| s.to_string()).collect();
                path.extend(p.split("::").filter(|s| !s.is_empty()).map(String::from));
                let best = (1..=path.len())
                    .rev()
                    .map(|n| path[..n].join("::"))
                    .find(|p| modules.contains(p));
                if let Some(b) = best
                    && b != module
                    && !module.starts_with(&format!("{b}::"))
                    && !found.contains(&b)
                {
                    found.push(b);
                }
            }
        }
    }
    found
}

/// Pairs of modules that import each other (issue 34 removed two: sweep `spec` ↔ `runner`,
/// `sim::kernel` ↔ `closed_loop`).
fn import_circles(src: &Path) -> Vec<(String, String)> {
    let mut files = Vec::new();
    sources(src, &mut files);
    let modules: Vec<String> = files.iter().map(|f| module_of(src, f)).collect();
    let edges: Vec<(String, Vec<String>)> = files
        .iter()
        .zip(&modules)
        .map(|(f, m)| {
            let text = std::fs::read_to_string(f).expect("source is readable");
            // The code before the tests, without comments (a doc link is not an import).
            let code: String = text[..text.find("#[cfg(test)]").unwrap_or(text.len())]
                .lines()
                .filter(|l| !l.trim_start().starts_with("//"))
                .collect::<Vec<_>>()
                .join("\n");
            (m.clone(), imported_modules(m, &code, &modules))
        })
        .collect();
    let mut circles = Vec::new();
    for (a, uses) in &edges {
        for b in uses {
            let back = edges.iter().any(|(m, u)| m == b && u.contains(a));
            if back && a < b {
                circles.push((a.clone(), b.clone()));
            }
        }
    }
    circles
}

#[test]
fn no_two_modules_import_each_other() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let circles = import_circles(&src);
    assert!(
        circles.is_empty(),
        "modules that import each other: {circles:?}"
    );
}

#[test]
fn the_circle_check_sees_a_planted_circle() {
    let dir = crate::common::temp_dir("layers", "circle");
    std::fs::create_dir_all(dir.join("sim")).expect("dir");
    std::fs::write(dir.join("sim/mod.rs"), "pub mod a;\npub mod b;\n").expect("write");
    std::fs::write(dir.join("sim/a.rs"), "use super::b::Thing;\n").expect("write");
    std::fs::write(dir.join("sim/b.rs"), "use crate::sim::a::Other;\n").expect("write");
    // A grouped import is one; a doc link back is not.
    let planted = [
        ("c", "//! [`crate::sim::d`]\nuse super::{b, a::X};\n"),
        ("d", "use crate::sim::{c::Y, b};\n"),
        ("h", "use super::{g::V, x};\n"),
        ("x", "use super::h::U;\n"),
    ];
    for (name, text) in planted {
        std::fs::write(dir.join(format!("sim/{name}.rs")), text).expect("write");
    }
    assert_eq!(
        import_circles(&dir),
        vec![
            ("sim::a".to_string(), "sim::b".to_string()),
            ("sim::h".to_string(), "sim::x".to_string())
        ]
    );
}

#[test]
fn no_sweep_spec_is_built_field_by_field_outside_its_module() {
    // A SweepSpec is made by its constructors (`default`, `grid`, `monte_carlo`, `with_…`):
    // a field added to it then reaches every caller through one place.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for d in ["src", "tests", "benches", "python/src", "examples"] {
        sources(&root.join(d), &mut files);
    }
    let own = root.join("src/study/sweep");
    let mut literals = Vec::new();
    for f in files.iter().filter(|f| !f.starts_with(&own)) {
        let text = std::fs::read_to_string(f).expect("source");
        for (n, line) in text.lines().enumerate() {
            if line.contains("SweepSpec {") && !line.contains("-> ") && !line.contains("impl ") {
                literals.push(format!("{}:{}", f.display(), n + 1));
            }
        }
    }
    assert!(files.len() > 50, "too few sources: {}", files.len());
    assert!(
        literals.is_empty(),
        "SweepSpec literals outside src/study/sweep: {literals:?}"
    );
}
