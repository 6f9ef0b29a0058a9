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

/// Checks a rendered figure against its layout: not blank, each series colour present, no
/// pixel of a series colour outside the plotting areas but for the legend's swatches, and the
/// legend's box clear of every plotting area (so no legend can cover a curve: plotters draws
/// a curve's points inside its plotting area only).
fn check(path: &Path, layout: &Layout) {
    let (lx0, ly0, lx1, ly1) = layout.legend;
    assert!(lx1 > lx0 && ly1 > ly0, "{}: no legend box", path.display());
    for &(x0, y0, x1, y1) in &layout.areas {
        let apart = lx1 < x0 || x1 < lx0 || ly1 < y0 || y1 < ly0;
        assert!(
            apart,
            "{}: the legend box {:?} overlaps the plotting area {:?}",
            path.display(),
            layout.legend,
            (x0, y0, x1, y1)
        );
    }
    let in_legend = |x: i32, y: i32| x >= lx0 && x <= lx1 && y >= ly0 && y <= ly1;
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
                    inside(x, y) || in_legend(x, y),
                    "{}: series pixel ({x}, {y}) outside every plotting area and the legend",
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
    // The 50 s scenarios' figures have the first 5 s beside each panel: two areas a panel.
    let outputs = drawn
        .iter()
        .find(|d| d.path.ends_with("parameter/outputs.svg"))
        .expect("outputs");
    assert_eq!(
        outputs.layout.areas.len(),
        2 * 3,
        "{:?}",
        outputs.layout.areas
    );
    let fig6a = drawn
        .iter()
        .find(|d| d.path.ends_with("fig6a_regulation_outputs.svg"))
        .expect("fig 6a");
    assert_eq!(fig6a.layout.areas.len(), 3, "a 10 s figure needs no zoom");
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

#[test]
fn the_six_laws_keep_distinct_colours_and_dashes_and_the_legend_draws_them() {
    use twip::io::figure::controller_style;
    let laws = [
        "ismc",
        "state_feedback",
        "lqr",
        "smc",
        "super_twisting",
        "ismc_antiwindup",
    ];
    let styles: Vec<_> = laws.iter().map(|n| controller_style(n)).collect();
    // Colours apart (Euclidean in RGB, the Okabe–Ito set's closest pair is orange and
    // vermillion at 67) and every law's dashes its own, which is what greyscale print keeps
    // (the earlier figures dashed every law but the ISMC the same way).
    let lum = |c: &plotters::style::RGBColor| {
        0.2126 * f64::from(c.0) + 0.7152 * f64::from(c.1) + 0.0722 * f64::from(c.2)
    };
    for i in 0..laws.len() {
        for j in i + 1..laws.len() {
            let (a, b) = (&styles[i].0, &styles[j].0);
            let d = ((f64::from(a.0) - f64::from(b.0)).powi(2)
                + (f64::from(a.1) - f64::from(b.1)).powi(2)
                + (f64::from(a.2) - f64::from(b.2)).powi(2))
            .sqrt();
            println!(
                "{} vs {}: RGB distance {d:.0}, luminance {:.0} vs {:.0}",
                laws[i],
                laws[j],
                lum(a),
                lum(b)
            );
            assert!(d > 60.0, "{} and {} look alike", laws[i], laws[j]);
            assert_ne!(
                styles[i].1, styles[j].1,
                "{} and {} share dashes",
                laws[i], laws[j]
            );
        }
    }
    // The legend draws each dashed swatch dashed: in a figure of all six, the SVG holds a
    // run of short segments in each dashed colour inside the legend box.
    let dir = temp_dir("family");
    let text = crate::common::edited(
        &crate::common::shipped("continuous.toml"),
        "t_end = 50.0",
        "t_end = 12.0",
    );
    let text = text.replace(
        "controllers = [\"ismc\", \"state_feedback\"]",
        "controllers = [\"ismc\", \"state_feedback\", \"lqr\", \"smc\", \"super_twisting\", \"ismc_antiwindup\"]",
    );
    assert!(
        text.contains("super_twisting"),
        "the controllers line moved"
    );
    std::fs::write(dir.join("f.toml"), text).expect("write");
    let o = crate::common::twip(&["run", "f.toml", "--out", "o"], &dir);
    assert!(o.status.success(), "{}", crate::common::stderr(&o));
    let drawn = plot_dir(&dir.join("o")).expect("plots");
    let outputs = drawn
        .iter()
        .find(|d| d.path.ends_with("outputs.svg"))
        .expect("outputs");
    check(&outputs.path, &outputs.layout);
    let svg = std::fs::read_to_string(&outputs.path).expect("svg");
    let (_, ly0, _, ly1) = outputs.layout.legend;
    for (name, (c, dash)) in laws.iter().zip(&styles) {
        let stroke = format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
        // Legend swatch segments: horizontal polylines in the legend's band.
        let swatches = svg
            .lines()
            .filter(|l| l.contains("<polyline") && l.to_uppercase().contains(&stroke))
            .filter(|l| {
                l.split("points=\"")
                    .nth(1)
                    .and_then(|p| p.split('"').next())
                    .map(|p| {
                        let ys: Vec<i32> = p
                            .split_whitespace()
                            .filter_map(|xy| xy.split(',').nth(1)?.parse().ok())
                            .collect();
                        ys.len() == 2 && ys[0] == ys[1] && ys[0] > ly0 && ys[0] < ly1
                    })
                    .unwrap_or(false)
            })
            .count();
        let want = if dash.is_some() { 2 } else { 1 };
        println!("{name}: {swatches} legend segment(s)");
        assert!(
            swatches >= want,
            "{name}: legend drawn with {swatches} segment(s)"
        );
        if dash.is_none() {
            assert_eq!(swatches, 1, "{name} is solid in the legend");
        }
    }
}
