//! The classical fourth-order Runge–Kutta step, as a pure function.

use nalgebra::SVector;

/// One RK4 step of ẋ = f(t, x) from (t, x) over dt.
///
/// x(t + dt) ≈ x + dt/6·(k1 + 2k2 + 2k3 + k4), with k1 = f(t, x), k2 = f(t + dt/2, x + dt/2·k1),
/// k3 = f(t + dt/2, x + dt/2·k2), k4 = f(t + dt, x + dt·k3). Exact for polynomials of degree
/// ≤ 4 in t; local error O(dt⁵), global O(dt⁴). Allocates nothing.
#[inline]
pub fn rk4_step<const N: usize, F>(
    f: &mut F,
    t: f64,
    x: &SVector<f64, N>,
    dt: f64,
) -> SVector<f64, N>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let h = 0.5 * dt;
    let k1 = f(t, x);
    let k2 = f(t + h, &(x + k1 * h));
    let k3 = f(t + h, &(x + k2 * h));
    let k4 = f(t + dt, &(x + k3 * dt));
    x + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector1;

    #[test]
    fn integrates_4t3_exactly() {
        // x' = 4t³, x(0.5) = 0.5⁴: one step to 1.25 lands on 1.25⁴.
        let mut f = |t: f64, _x: &Vector1<f64>| Vector1::new(4.0 * t * t * t);
        let x = rk4_step(&mut f, 0.5, &Vector1::new(0.0625), 0.75);
        assert!((x[0] - 1.25f64.powi(4)).abs() < 1e-14, "{}", x[0]);
    }
}
