use twip::model::*; use twip::params::Params; use twip::rk4::rk4_step;
fn integrate(plant: &Twip, x0: State, u: Input, dt: f64, t_end: f64) -> State {
    let steps = (t_end / dt).round() as usize;
    let mut f = |_t: f64, x: &State| plant.deriv(x, &u);
    let mut x = x0;
    for k in 0..steps { x = rk4_step(&mut f, k as f64 * dt, &x, dt); }
    x
}
fn main() {
    let p = Twip::new(Params::default(), B4Sign::Physical).unwrap();
    let x0 = State::new(0.0, 0.3, 0.2, 0.2, -0.1, 1.0);
    let e0 = p.energy(&x0);
    let te: f64 = std::env::args().nth(1).unwrap().parse().unwrap(); let u = Input::new(std::env::args().nth(2).unwrap().parse().unwrap(), 0.0); let r = integrate(&p, x0, u, 1e-4, te);
    println!("final {}", r.transpose());
    let mut prev = (0.0, 0.0);
    for k in 0..7 { let dt = 0.08 / 2f64.powi(k); let x = integrate(&p, x0, u, dt, te);
      let ee = (p.energy(&x)-e0).abs(); let se = (x - r).norm();
      println!("dt {dt} dE {ee:e} ratio {:.2}  state err {se:e} ratio {:.2}", prev.0/ee, prev.1/se); prev=(ee,se); }
    let mut f = |_t: f64, x: &nalgebra::Vector1<f64>| -x;
    for dt in [0.1, 0.05] { let mut x = nalgebra::Vector1::new(1.0); for k in 0..(1.0f64/dt).round() as usize { x = rk4_step(&mut f, k as f64*dt, &x, dt);} println!("lin {dt} {:e}", (x[0]- (-1f64).exp()).abs()); }
}
