//! The docs show the tables that `twip paper` and `twip margins` print today, not typed ones:
//! README.md the paper's tables with the decoupled gain, docs/paper.md with the recovered one,
//! docs/margins.md the margins of `configs/hardware.toml`.
//!
//! Regenerate the blocks with `TWIP_UPDATE_README=1 cargo test --test it readme::`.

use std::path::Path;

use twip::batch::OutputOptions;
use twip::paper::{PaperDesign, run_paper};

/// Puts `expected` between `file`'s `<!-- TAG: start -->` and `<!-- TAG: end -->` lines
/// (`update`), or checks that it is there.
fn refresh(file: &str, text: &mut String, tag: &str, expected: &str, update: bool) {
    let start_tag = format!("<!-- {tag}: start -->\n");
    let end_tag = format!("<!-- {tag}: end -->");
    let start = text
        .find(&start_tag)
        .unwrap_or_else(|| panic!("{file} has no block for {tag}"))
        + start_tag.len();
    let end = start
        + text[start..]
            .find(&end_tag)
            .unwrap_or_else(|| panic!("{file}'s block for {tag} has no end"));
    if update {
        text.replace_range(start..end, expected);
    } else {
        assert_eq!(
            &text[start..end],
            expected,
            "{file}'s {tag} block is stale: TWIP_UPDATE_README=1 cargo test --test it readme::"
        );
    }
}

/// Checks (or, with `TWIP_UPDATE_README`, rewrites) each `(tag, expected)` block of `file`.
fn check_blocks(file: &str, blocks: &[(String, String)]) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    let mut text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
    let update = std::env::var_os("TWIP_UPDATE_README").is_some();
    for (tag, expected) in blocks {
        refresh(file, &mut text, tag, expected, update);
    }
    if update {
        std::fs::write(&path, text).unwrap_or_else(|e| panic!("write {file}: {e}"));
    }
    println!("{file}: {} block(s) are the tools' output", blocks.len());
}

/// `twip paper --design NAME`'s tables, as it prints them.
fn paper_block(name: &str, design: PaperDesign) -> (String, String) {
    let scenarios = design.scenarios().expect("configs");
    let report = run_paper(
        &scenarios,
        &OutputOptions {
            dir: None,
            every: 1,
        },
        design.label(),
    )
    .expect("runs");
    (format!("twip paper --design {name}"), report.to_markdown())
}

#[test]
fn regression_readme_tables_are_the_tools_output() {
    check_blocks(
        "README.md",
        &[paper_block("decoupled", PaperDesign::Decoupled)],
    );
    check_blocks(
        "docs/paper.md",
        &[paper_block("recovered", PaperDesign::Recovered)],
    );
    // The margins of configs/hardware.toml, as `twip margins` prints them.
    let scenario = twip::scenario::Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/hardware.toml"),
    )
    .expect("hardware.toml");
    let text = twip::study::margins::margins(&scenario)
        .expect("margins")
        .to_text();
    check_blocks(
        "docs/margins.md",
        &[(
            "twip margins configs/hardware.toml".into(),
            format!("```text\n$ twip margins configs/hardware.toml\n{text}```\n"),
        )],
    );
}

#[test]
fn readme_is_a_front_door_and_its_links_resolve() {
    // README stays short (the rest is in docs/), and every relative link in it and in the
    // pages it sends readers to points at a file that exists.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README.md");
    let lines = readme.lines().count();
    assert!(
        lines <= 450,
        "README.md has {lines} lines; move detail to docs/"
    );
    let mut checked = 0;
    for file in [
        "README.md",
        "docs/paper.md",
        "docs/hardware.md",
        "docs/margins.md",
        "docs/tuning.md",
        "docs/identify.md",
        "docs/controllers.md",
        "docs/cli.md",
        "docs/library.md",
        "docs/testing.md",
        "docs/performance.md",
        "docs/view.md",
        "python/README.md",
        "firmware/README.md",
    ] {
        let path = root.join(file);
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        let dir = path.parent().expect("a folder");
        for (i, _) in text.match_indices("](") {
            let rest = &text[i + 2..];
            let Some(end) = rest.find(')') else { continue };
            let target = &rest[..end];
            if target.starts_with("http") || target.starts_with('#') || target.contains(' ') {
                continue;
            }
            let file_part = target.split('#').next().unwrap_or(target);
            assert!(
                dir.join(file_part).exists(),
                "{file}: the link ({target}) names no file"
            );
            checked += 1;
        }
    }
    assert!(checked > 30, "only {checked} links found");
    println!("README.md: {lines} lines; {checked} relative links resolve");
}
