//! Numerical references the tests compare FMUs against, written apart from every model.

/// One classical Runge-Kutta step of z' = f(t, z) from (t, z) by h.
pub fn rk4_step<const N: usize>(f: impl Fn(f64, &[f64; N]) -> [f64; N], t: f64, z: &[f64; N], h: f64) -> [f64; N] {
    let add = |z: &[f64; N], k: &[f64; N], s: f64| std::array::from_fn::<f64, N, _>(|j| z[j] + s * k[j]);
    let k1 = f(t, z);
    let k2 = f(t + h / 2.0, &add(z, &k1, h / 2.0));
    let k3 = f(t + h / 2.0, &add(z, &k2, h / 2.0));
    let k4 = f(t + h, &add(z, &k3, h));
    std::array::from_fn(|j| z[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]))
}

/// `steps` Runge-Kutta steps of h from (t0, z).
pub fn rk4<const N: usize>(
    f: impl Fn(f64, &[f64; N]) -> [f64; N],
    t0: f64,
    z: [f64; N],
    h: f64,
    steps: usize,
) -> [f64; N] {
    (0..steps).fold(z, |z, i| rk4_step(&f, t0 + i as f64 * h, &z, h))
}

#[cfg(test)]
mod tests {
    /// z' = -z from 1: e^-t to the method's fourth order.
    #[test]
    fn runge_kutta_integrates_an_exponential() {
        let z = super::rk4(|_, z: &[f64; 1]| [-z[0]], 0.0, [1.0], 1e-3, 1000);
        assert!((z[0] - (-1.0f64).exp()).abs() < 1e-13, "{}", z[0]);
        let coarse = super::rk4(|_, z: &[f64; 1]| [-z[0]], 0.0, [1.0], 0.1, 10);
        assert!((coarse[0] - (-1.0f64).exp()).abs() > 1e-7, "a coarse step is not exact");
    }
}
