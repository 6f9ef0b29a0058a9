//! The law in the simulator is the firmware crate's: a sampled run's trace records each tick's
//! reading (`y1..y3`) and command (`cmd_l, cmd_r`), and the firmware law, fed those readings
//! alone, sends those commands, bit for bit in f64; in f32 (a Cortex-M4F's FPU), fed the
//! readings rounded to f32, within 1e-3 N·m.

use twip::ismc::ControllerKind;
use twip::scenario::Scenario;

use crate::common::{shipped, stderr, twip};

#[test]
fn replaying_a_traces_readings_reproduces_its_commands() {
    let dir = crate::common::temp_dir("firmware", "replay");
    std::fs::write(dir.join("h.toml"), shipped("hardware.toml")).expect("write");
    let text = shipped("hardware.toml").replace(
        "controllers = [\"ismc\", \"state_feedback\", \"lqr\"]",
        "controllers = [\"ismc\", \"ismc_antiwindup\"]",
    );
    assert!(
        text.contains("ismc_antiwindup"),
        "the controllers line moved"
    );
    std::fs::write(dir.join("h.toml"), &text).expect("write");
    let o = twip(&["run", "h.toml", "--out", "o"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = Scenario::load(&dir.join("h.toml")).expect("scenario");
    for kind in ["ismc", "ismc_antiwindup"] {
        let csv = std::fs::read_to_string(dir.join(format!("o/hardware/trace_{kind}.csv")))
            .expect("trace");
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().expect("header").split(',').collect();
        let col = |n: &str| header.iter().position(|h| *h == n).expect(n);
        let (y, cmd) = (
            [col("y1"), col("y2"), col("y3")],
            [col("cmd_l"), col("cmd_r")],
        );
        let lp = s
            .sampled_loop_of(ControllerKind::from_name(kind).expect("kind"))
            .expect("loop");
        let c = *lp.controller().constants();
        let mut f64_law = twip_firmware::Controller::new(c);
        let mut f32_law = twip_firmware::Controller::<f32>::new(c.to());
        // One tick every period: 4 steps of dt at 250 Hz.
        let every = (c.period / 1e-3).round() as usize;
        let (mut ticks, mut worst, mut limited) = (0, 0.0f64, 0);
        for (j, line) in lines.enumerate() {
            if j % every != 0 {
                continue;
            }
            let cells: Vec<f64> = line
                .split(',')
                .map(|v| v.parse().expect("number"))
                .collect();
            let yk = y.map(|i| cells[i]);
            let want = cmd.map(|i| cells[i]);
            if ticks == 0 {
                f64_law.start(yk);
                f32_law.start(yk.map(|v| v as f32));
            }
            let u = f64_law.update(yk, [0.0; 2]);
            assert_eq!(
                u.map(f64::to_bits),
                want.map(f64::to_bits),
                "{kind}, tick {ticks} (t = {})",
                cells[0]
            );
            let u32 = f32_law.update(yk.map(|v| v as f32), [0.0; 2]);
            for (a, b) in want.iter().zip(u32) {
                worst = worst.max((a - f64::from(b)).abs());
            }
            if want.iter().any(|v| v.abs() >= 10.0) {
                limited += 1;
            }
            ticks += 1;
        }
        println!(
            "{kind}: {ticks} ticks replayed, f64 bit for bit; f32 within {worst:.2e} N·m \
             ({limited} ticks at the 10 N·m limit)"
        );
        assert_eq!(ticks, 12_501, "50 s at 250 Hz");
        assert!(worst < 1e-3, "{kind}: f32 off by {worst}");
        assert!(limited > 0, "the limit acted");
    }
}

#[test]
fn the_sampled_loop_runs_the_law_in_f32_when_asked() {
    let f64_text = shipped("hardware.toml");
    let f32_text = crate::common::edited(
        &f64_text,
        "discretization = \"zoh\"",
        "discretization = \"zoh\"\nprecision = \"f32\"",
    );
    let origin = std::path::Path::new("hardware.toml");
    let a = Scenario::from_toml(&f64_text, origin).expect("f64");
    let b = Scenario::from_toml(&f32_text, origin).expect("f32");
    for kind in [ControllerKind::Ismc, ControllerKind::StateFeedback] {
        let (ra, rb) = (
            a.run(kind, &mut ()).expect("run"),
            b.run(kind, &mut ()).expect("run"),
        );
        assert!(rb.outcome.completed(), "{kind:?} in f32: {}", rb.outcome);
        assert_ne!(ra, rb, "the f32 run computed in f32");
        for (x, y) in ra.outputs.iter().zip(&rb.outputs) {
            let rel = (x.itse - y.itse).abs() / x.itse;
            println!(
                "{}: ITSE f64 {:.6} f32 {:.6} ({rel:.1e})",
                kind.name(),
                x.itse,
                y.itse
            );
            assert!(rel < 1e-2, "{kind:?}: {} vs {}", x.itse, y.itse);
        }
    }
    let bad = crate::common::edited(
        &f64_text,
        "discretization = \"zoh\"",
        "discretization = \"zoh\"\nprecision = \"f16\"",
    );
    let e = Scenario::from_toml(&bad, origin).expect_err("refused");
    assert!(e.to_string().contains("precision"), "{e}");
}
