//! Galerkin basis functions (spec §3.2) and Gauss–Legendre quadrature.

use std::f64::consts::PI;

/// β_j l, the j-th (0-based) positive root of 1 + cos βl cosh βl = 0 (spec §3.2).
///
/// Newton's method on the equivalent cos x + 1/cosh x = 0, which stays O(1) where
/// cos x cosh x overflows; beyond j ≈ 20 the root equals (2j + 1)π/2 to round-off.
pub fn beam_root(j: usize) -> f64 {
    let mut x = if j == 0 {
        1.875_104_068_711_961
    } else {
        (2 * j + 1) as f64 * PI / 2.0
    };
    for _ in 0..60 {
        let sech = 1.0 / x.cosh();
        let g = x.cos() + sech;
        let dg = -x.sin() - sech * x.tanh();
        let dx = g / dg;
        x -= dx;
        if dx.abs() <= 1e-16 * x {
            break;
        }
    }
    x
}

/// Coefficients of the overflow-free form of a clamped–free mode (spec §3.2).
///
/// With x = βy and L = βl ≥ x,
/// Ψ = A e^{x−L} + B e^{−x} − cos x + σ sin x,
/// where A = ½(1 − σ)e^{L} and B = ½(1 + σ) are formed without evaluating e^{L}: the naive
/// cosh − σ sinh cancels two numbers of size e^{L}/2 and loses all digits for j ≥ 5 or so.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BeamMode {
    /// β l.
    pub bl: f64,
    pub sigma: f64,
    a: f64,
    b: f64,
}

impl BeamMode {
    pub fn new(j: usize) -> BeamMode {
        let bl = beam_root(j);
        let (s, c) = bl.sin_cos();
        let em = (-bl).exp();
        // 2 e^{−L}(sinh L + sin L) and 2 e^{−L}(cosh L + cos L), both O(1).
        let den = 1.0 - em * em + 2.0 * s * em;
        let num = 1.0 + em * em + 2.0 * c * em;
        let sigma = num / den;
        // ½(1 − σ)e^{L} = (sin L − cos L − e^{−L}) / den.
        let a = (s - c - em) / den;
        let b = 0.5 * (1.0 + sigma);
        BeamMode { bl, sigma, a, b }
    }

    /// Ψ, dΨ/dy, d²Ψ/dy² at y on a beam of span l.
    pub fn eval(&self, y: f64, l: f64) -> [f64; 3] {
        let beta = self.bl / l;
        let x = beta * y;
        let ep = self.a * (x - self.bl).exp();
        let en = self.b * (-x).exp();
        let (s, c) = x.sin_cos();
        [
            ep + en - c + self.sigma * s,
            beta * (ep - en + s + self.sigma * c),
            beta * beta * (ep + en + c - self.sigma * s),
        ]
    }
}

/// Ψ_j, Ψ_j′, Ψ_j″ (d/dy) of the j-th (0-based) clamped–free beam mode (spec §3.2).
pub fn beam_shape(j: usize, y: f64, l: f64) -> [f64; 3] {
    BeamMode::new(j).eval(y, l)
}

/// Θ_j = sin((2j + 1)πy/(2l)) for 0-based j (spec §3.2 numbers from 1), and Θ_j′.
pub fn torsion_shape(j: usize, y: f64, l: f64) -> [f64; 2] {
    let k = (2 * j + 1) as f64 * PI / (2.0 * l);
    let (s, c) = (k * y).sin_cos();
    [s, k * c]
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on the three-term recurrence).
pub(crate) fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (z * p1 - p0) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() <= 1e-16 {
                break;
            }
        }
        x[i] = -z;
        x[n - 1 - i] = z;
        let wi = 2.0 / ((1.0 - z * z) * dp * dp);
        w[i] = wi;
        w[n - 1 - i] = wi;
    }
    (x, w)
}

/// Composite Gauss–Legendre rule on [b₀, b_last] with panel edges on `breaks` (0 = b₀ < b₁
/// < … = l, the stations where a property has a kink or a step): each interval gets
/// ⌈panels · length / l⌉ ≥ 1 equal panels of `order` points, so the integrands are smooth
/// inside every panel. With breaks [0, l] it is `panels` equal panels on [0, l].
pub(crate) fn composite_rule_on(
    breaks: &[f64],
    panels: usize,
    order: usize,
) -> (Vec<f64>, Vec<f64>) {
    let (xi, wi) = gauss_legendre(order);
    let l = breaks[breaks.len() - 1] - breaks[0];
    let (mut y, mut w) = (Vec::new(), Vec::new());
    for ab in breaks.windows(2) {
        let (a0, len) = (ab[0], ab[1] - ab[0]);
        // The small slack keeps a length of exactly k/panels of the span at k panels.
        let n = ((panels as f64 * len / l - 1e-9).ceil() as usize).max(1);
        let h = len / n as f64;
        for p in 0..n {
            let a = a0 + p as f64 * h;
            for (x, wt) in xi.iter().zip(&wi) {
                y.push(a + 0.5 * h * (1.0 + x));
                w.push(0.5 * h * wt);
            }
        }
    }
    (y, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An n-point rule integrates x^k exactly for k ≤ 2n − 1.
    #[test]
    fn gauss_legendre_is_exact_for_polynomials() {
        for n in [1, 2, 5, 20, 32] {
            let (x, w) = gauss_legendre(n);
            for k in 0..2 * n {
                let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(k as i32)).sum();
                let exact = if k % 2 == 0 {
                    2.0 / (k + 1) as f64
                } else {
                    0.0
                };
                assert!((q - exact).abs() < 1e-14, "n {n} k {k}: {q} vs {exact}");
            }
        }
    }
}
