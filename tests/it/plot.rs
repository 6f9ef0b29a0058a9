//! Figures checked as a reader would see them: each SVG rendered to pixels (resvg), not
//! blank, every series drawn and every series pixel inside its panel's plotting area.

use std::path::Path;

use twip::batch::OutputOptions;
use twip::io::figure::Layout;
use twip::study::figures::plot_dir;

fn temp_dir(name: &str) -> crate::common::Scratch {
    crate::common::temp_dir("plot", name)
}

/// Renders an SVG file to an RGBA pixmap at its own size.
fn render(path: &Path) -> resvg::tiny_skia::Pixmap {
    let data = std::fs::read(path).expect("svg");
    let mut opt = resvg::usvg::Options::default();
    opt.fontdb_mut().load_system_fonts();
    // The SVG asks for the generic "sans-serif"; map it to a font this machine has, if any.
    opt.fontdb_mut().set_sans_serif_family("DejaVu Sans");
    let tree = resvg::usvg::Tree::from_data(&data, &opt).expect("valid SVG");
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).expect("pixmap");
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    if let Some(dir) = std::env::var_os("TWIP_KEEP_PNG") {
        let name = path
            .file_stem()
            .expect("name")
            .to_string_lossy()
            .into_owned();
        let parent = path
            .parent()
            .and_then(|p| p.file_name())
            .map(|p| p.to_string_lossy().into_owned())
            .unwrap_or_default();
        pixmap
            .save_png(Path::new(&dir).join(format!("{parent}_{name}.png")))
            .expect("png");
    }
    pixmap
}

/// Checks a rendered figure against its layout: not blank, each series colour present, and
/// no pixel of a series colour outside the plotting areas (legend swatches aside, which sit
/// inside the areas too).
fn check(path: &Path, layout: &Layout) {
    let pix = render(path);
    assert_eq!(
        (pix.width(), pix.height()),
        layout.size,
        "{}",
        path.display()
    );
    let (w, h) = (pix.width() as i32, pix.height() as i32);
    let data = pix.data();
    let at = |x: i32, y: i32| {
        let i = 4 * (y * w + x) as usize;
        (data[i], data[i + 1], data[i + 2], data[i + 3])
    };
    let inside = |x: i32, y: i32| {
        layout
            .areas
            .iter()
            .any(|&(x0, y0, x1, y1)| x >= x0 - 2 && x <= x1 + 2 && y >= y0 - 2 && y <= y1 + 2)
    };
    let mut non_white = 0usize;
    let mut colors: Vec<(u8, u8, u8)> = layout
        .colors
        .iter()
        .flatten()
        .map(|c| (c.0, c.1, c.2))
        .collect();
    colors.sort_by_key(|c| (c.0, c.1, c.2));
    colors.dedup();
    let mut seen = vec![0usize; colors.len()];
    for y in 0..h {
        for x in 0..w {
            let (r, g, b, a) = at(x, y);
            if a > 0 && (r, g, b) != (255, 255, 255) {
                non_white += 1;
            }
            // Exact series colours (anti-aliased edges blend and are not counted).
            if let Some(k) = colors.iter().position(|c| *c == (r, g, b)) {
                seen[k] += 1;
                assert!(
                    inside(x, y),
                    "{}: series pixel ({x}, {y}) outside every plotting area",
                    path.display()
                );
            }
        }
    }
    let share = non_white as f64 / (w * h) as f64;
    println!(
        "{}: {w}×{h}, {:.1} % ink, series pixels {seen:?}",
        path.display(),
        100.0 * share
    );
    assert!(share > 0.02, "{} looks blank", path.display());
    for (k, n) in seen.iter().enumerate() {
        assert!(
            *n > 50,
            "{}: series colour {:?} barely drawn ({n} px)",
            path.display(),
            colors[k]
        );
    }
}

#[test]
fn paper_figures_render_with_every_series_inside_its_panel() {
    let dir = temp_dir("paper");
    let scenarios = twip::paper::PaperDesign::Decoupled
        .scenarios()
        .expect("configs");
    let out = OutputOptions {
        dir: Some(dir.to_path_buf()),
        every: 1,
    };
    let report = twip::paper::run_paper(&scenarios, &out, "test").expect("runs");
    let drawn = plot_dir(&dir).expect("plots");
    let names: Vec<String> = drawn
        .iter()
        .map(|d| {
            d.path
                .file_name()
                .expect("name")
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    for f in [
        "fig5_estimation_errors.svg",
        "fig6a_regulation_outputs.svg",
        "fig6b_regulation_torques.svg",
        "fig7_continuous.svg",
        "fig8_constant.svg",
        "fig9_parameter.svg",
    ] {
        assert!(names.iter().any(|n| n == f), "{f} missing from {names:?}");
    }
    assert_eq!(drawn.len(), 6 + 4 * 4);
    for d in &drawn {
        check(&d.path, &d.layout);
    }
    // Fig. 9's state-feedback run fell: its legend says so and the trace stops at the fall.
    let fig9 = std::fs::read_to_string(dir.join("fig9_parameter.svg")).expect("svg");
    assert!(
        fig9.contains("fell at t = 4.46 s"),
        "the fall is marked in the legend"
    );
    let report_md = report.write_report(&dir).expect("report");
    let text = std::fs::read_to_string(report_md).expect("report");
    for f in [
        "fig7_continuous.svg",
        "fig8_constant.svg",
        "fig9_parameter.svg",
        "fig5_estimation_errors.svg",
    ] {
        assert!(text.contains(&format!("]({f})")), "report lacks {f}");
    }
    let t2 = text.find("### Table 2").expect("table 2");
    let f7 = text.find("fig7_continuous.svg").expect("fig 7");
    let t3 = text.find("### Table 3").expect("table 3");
    assert!(t2 < f7 && f7 < t3, "Fig. 7 sits under Table 2");
}

#[test]
fn plotting_an_empty_folder_is_a_clear_error() {
    let dir = temp_dir("empty");
    let err = plot_dir(&dir).unwrap_err().to_string();
    assert!(
        err.contains("no <scenario>/trace_<controller>.csv"),
        "{err}"
    );
}
