//! README.md shows the tables that `twip paper` and `twip margins` print today, not typed ones.
//!
//! Regenerate the blocks with `TWIP_UPDATE_README=1 cargo test --test it readme::`.

use std::path::Path;

use twip::batch::OutputOptions;
use twip::paper::{PaperDesign, run_paper};

fn block(readme: &str, name: &str) -> Option<(usize, usize)> {
    let start_tag = format!("<!-- twip paper --design {name}: start -->\n");
    let end_tag = format!("<!-- twip paper --design {name}: end -->");
    let start = readme.find(&start_tag)? + start_tag.len();
    let end = start + readme[start..].find(&end_tag)?;
    Some((start, end))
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
        let expected = report.to_markdown();
        let (start, end) =
            block(&readme, name).unwrap_or_else(|| panic!("README has no block for {name}"));
        if update {
            readme.replace_range(start..end, &expected);
        } else {
            assert_eq!(
                &readme[start..end],
                expected,
                "README's {name} tables are stale: TWIP_UPDATE_README=1 cargo test --test it readme::"
            );
        }
    }
    // The margins of configs/hardware.toml, as `twip margins` prints them.
    let (start_tag, end_tag) = (
        "<!-- twip margins configs/hardware.toml: start -->\n",
        "<!-- twip margins configs/hardware.toml: end -->",
    );
    let start = readme
        .find(start_tag)
        .expect("README has the margins block")
        + start_tag.len();
    let end = start + readme[start..].find(end_tag).expect("the block's end");
    let scenario = twip::scenario::Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/hardware.toml"),
    )
    .expect("hardware.toml");
    let text = twip::study::margins::margins(&scenario)
        .expect("margins")
        .to_text();
    let expected = format!("```text\n$ twip margins configs/hardware.toml\n{text}```\n");
    if update {
        readme.replace_range(start..end, &expected);
    } else {
        assert_eq!(
            &readme[start..end],
            expected,
            "README's margins block is stale: TWIP_UPDATE_README=1 cargo test --test it readme::"
        );
    }
    if update {
        std::fs::write(&path, readme).expect("write README.md");
    }
}
