//! The crate's layering, checked from its source: each group (a folder of `src/`) may import
//! only the groups before it in [`ORDER`], and every `crate::` path names a group (or the
//! crate's error type), so no import slips past the rule through a short re-export.

use std::path::{Path, PathBuf};

/// The layers, lowest first: general linear-system tools, the plant, the controller side, the
/// simulator, reading and writing results, and the studies built on all of them.
const ORDER: [&str; 6] = ["lti", "plant", "control", "sim", "io", "study"];

/// Modules every layer may use.
const SHARED: [&str; 1] = ["error"];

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
    assert!(lines <= 1_000, "python/src holds {lines} lines of Rust");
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
