//! README.md shows the tables that `twip paper` and `twip margins` print today, not typed ones.
//!
//! Regenerate the blocks with `TWIP_UPDATE_README=1 cargo test --test it readme::`.

use std::path::Path;

use twip::batch::OutputOptions;
use twip::paper::{PaperDesign, run_paper};

/// Puts `expected` between README's `<!-- TAG: start -->` and `<!-- TAG: end -->` lines
/// (`update`), or checks that it is there.
fn refresh(readme: &mut String, tag: &str, expected: &str, update: bool) {
    let start_tag = format!("<!-- {tag}: start -->\n");
    let end_tag = format!("<!-- {tag}: end -->");
    let start = readme
        .find(&start_tag)
        .unwrap_or_else(|| panic!("README has no block for {tag}"))
        + start_tag.len();
    let end = start
        + readme[start..]
            .find(&end_tag)
            .unwrap_or_else(|| panic!("README's block for {tag} has no end"));
    if update {
        readme.replace_range(start..end, expected);
    } else {
        assert_eq!(
            &readme[start..end],
            expected,
            "README's {tag} block is stale: TWIP_UPDATE_README=1 cargo test --test it readme::"
        );
    }
}

#[test]
fn regression_readme_tables_are_the_tools_output() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md");
    let mut readme = std::fs::read_to_string(&path).expect("README.md");
    let update = std::env::var_os("TWIP_UPDATE_README").is_some();
    for (name, design) in [
        ("decoupled", PaperDesign::Decoupled),
        ("recovered", PaperDesign::Recovered),
    ] {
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
        refresh(
            &mut readme,
            &format!("twip paper --design {name}"),
            &report.to_markdown(),
            update,
        );
    }
    // The margins of configs/hardware.toml, as `twip margins` prints them.
    let scenario = twip::scenario::Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/hardware.toml"),
    )
    .expect("hardware.toml");
    let text = twip::study::margins::margins(&scenario)
        .expect("margins")
        .to_text();
    let expected = format!("```text\n$ twip margins configs/hardware.toml\n{text}```\n");
    refresh(
        &mut readme,
        "twip margins configs/hardware.toml",
        &expected,
        update,
    );
    if update {
        std::fs::write(&path, readme).expect("write README.md");
    }
}
