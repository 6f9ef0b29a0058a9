use twip::design::{Design, DesignSpec};
use twip::disturbance::{Disturbance, Term};
use twip::ismc::ControllerKind;
use twip::model::State;
use twip::simulate::{simulate, ObserverInput, SimConfig};
use twip::variation::{PlantSchedule, Variation};
fn main() {
    let d = Design::new(DesignSpec::default()).unwrap();
    println!("K = {}", d.feedback.k);
    println!("A = {}B = {}", d.linear.a, d.linear.b);
    let cfg = SimConfig::new(1e-3, 50.0, State::new(0.1, 0.0, 0.2, 0.0, 0.3, 0.0)).unwrap();
    let scen: Vec<(&str, Disturbance, Variation)> = vec![
        ("reg", Disturbance::none(), Variation::none()),
        ("cont", Disturbance { left: vec![Term::sine(0.3, 1.0, 0.0)], right: vec![Term::cosine(0.3, 1.0, 0.0)] }, Variation::none()),
        ("const", Disturbance { left: vec![Term::constant(0.3, 10.0, 30.0)], right: vec![] }, Variation::none()),
        ("param", Disturbance::none(), Variation::all_but_g(1.45)),
    ];
    for (name, dist, var) in scen {
        for kind in [ControllerKind::Ismc, ControllerKind::StateFeedback] {
            let plant = PlantSchedule::new(d.spec.params, d.spec.b4_sign, var).unwrap();
            let cl = d.closed_loop(kind, plant, dist.clone(), ObserverInput::Applied);
            let t0 = std::time::Instant::now();
            let r = simulate(&cl, &cfg, &mut ()).unwrap();
            let el = t0.elapsed();
            println!("{name} {:?} {} {:?} itse {:.4} {:.4} {:.4} itae {:.3} {:.3} {:.3} settle {:?} est {:?}", kind, r.outcome, el,
              r.outputs[0].itse, r.outputs[1].itse, r.outputs[2].itse, r.outputs[0].itae, r.outputs[1].itae, r.outputs[2].itae,
              r.outputs.map(|o| o.settling_time), r.estimation.map(|o| o.settling_time));
        }
    }
}
