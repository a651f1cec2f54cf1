//! Floquet stability of a periodic orbit given by HB coefficients (spec §6.4).
//!
//! The variational equation A ż = ∂f/∂y(y(t)) z is integrated over one period for the n×n
//! fundamental matrix Z(0) = I, in the phase θ = ωt: dZ/dθ = ω⁻¹ A⁻¹ J(y(θ), θ) Z on
//! [0, 2π], classical RK4 with a fixed number of steps. The monodromy matrix M = Z(2π) has
//! the Floquet multipliers as eigenvalues. An autonomous orbit has one trivial multiplier 1
//! (its tangent ẏ is a periodic solution of the variational equation); its distance from 1
//! measures the combined HB and integration error.

use faer::traits::pulp::{Arch, Simd, WithSimd};
use faer::{Mat, MatRef};
use num_complex::Complex64;

use crate::hb::{factor_mass, PeriodicLinearisation};

#[derive(Debug, Clone, PartialEq)]
pub struct FloquetSettings {
    /// RK4 steps per period (global error ∝ steps⁻⁴).
    pub steps: usize,
    /// Stable iff every non-trivial |μ| < 1 + `tolerance`.
    pub tolerance: f64,
}

impl Default for FloquetSettings {
    fn default() -> Self {
        FloquetSettings {
            steps: 1000,
            tolerance: 1e-6,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct FloquetResult {
    pub multipliers: Vec<Complex64>,
    /// Period 2π/ω.
    pub period: f64,
    /// Index in `multipliers` of the trivial multiplier (the one closest to 1), autonomous
    /// orbits only.
    pub trivial: Option<usize>,
    /// |μ_trivial − 1| (accuracy measure), autonomous orbits only.
    pub trivial_error: Option<f64>,
    /// Largest |μ| among the non-trivial multipliers (0 if there are none).
    pub max_nontrivial: f64,
    pub stable: bool,
    pub monodromy: Mat<f64>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FloquetError {
    #[error("coefficient vector has {got} entries, expected at least {expected}")]
    Dimension { expected: usize, got: usize },
    #[error("invalid Floquet settings: {0}")]
    InvalidSettings(&'static str),
    #[error("orbit frequency ω = {omega:.6e} is not positive and finite")]
    BadFrequency { omega: f64 },
    #[error("the mass matrix A(p) is singular at p = {p:.6e}")]
    SingularMass { p: f64 },
    #[error("the fundamental matrix became non-finite at θ = {theta:.4} rad")]
    NonFinite { theta: f64 },
    #[error("eigenvalues of the monodromy matrix failed to converge")]
    Eigen,
}

/// Floquet multipliers of the HB orbit `x` at parameter `p` (for autonomous problems `x`
/// includes ω as its last entry; for forced problems p = ω).
pub fn floquet<O: PeriodicLinearisation + ?Sized>(
    orbit: &mut O,
    x: &[f64],
    p: f64,
    settings: &FloquetSettings,
) -> Result<FloquetResult, FloquetError> {
    let layout = orbit.layout();
    let n = layout.n;
    let len = layout.coeff_len();
    let autonomous = orbit.autonomous();
    let expected = if autonomous { len + 1 } else { len };
    if x.len() < expected {
        return Err(FloquetError::Dimension {
            expected,
            got: x.len(),
        });
    }
    if settings.steps == 0 || settings.tolerance.is_nan() || settings.tolerance < 0.0 {
        return Err(FloquetError::InvalidSettings(
            "need steps ≥ 1 and tolerance ≥ 0",
        ));
    }
    let omega = orbit.omega_of(x, p);
    if !(omega > 0.0 && omega.is_finite()) {
        return Err(FloquetError::BadFrequency { omega });
    }
    let coeffs = &x[..len];
    let mut mass = Mat::zeros(n, n);
    orbit.mass_at(p, mass.as_mut());
    // A diagonal A (the row weights of a scaled explicit system) is inverted row by row: the
    // LU solve with n right-hand sides would cost as much as one RK4 product.
    let diagonal = (0..n).all(|c| (0..n).all(|r| r == c || mass[(r, c)] == 0.0));
    let mut mass_lu = if diagonal {
        None
    } else {
        Some(factor_mass(mass.as_ref()).ok_or(FloquetError::SingularMass { p })?)
    };
    let row_scale: Vec<f64> = (0..n)
        .map(|r| {
            if diagonal {
                1.0 / (omega * mass[(r, r)])
            } else {
                1.0 / omega
            }
        })
        .collect();
    if row_scale.iter().any(|s| !s.is_finite()) {
        return Err(FloquetError::SingularMass { p });
    }

    let h = 2.0 * std::f64::consts::PI / settings.steps as f64;
    let mut y = vec![0.0; n];
    let mut jac = Mat::<f64>::zeros(n, n);
    // B(θ) = ω⁻¹ A⁻¹ J(y(θ), θ) at the start, middle and end of a step, by rows without its
    // exact zeros (the products with Z are the cost of the method).
    let mut b0 = SparseRows::new(n);
    let mut bm = SparseRows::new(n);
    let mut b1 = SparseRows::new(n);
    let mut rk = MonodromyRk4::new(n);
    let mut eval_b =
        |theta: f64, out: &mut SparseRows, y: &mut [f64]| -> Result<(), FloquetError> {
            layout.state_at(coeffs, theta, y);
            orbit.jacobian_at(y, theta, p, jac.as_mut());
            if let Some(lu) = mass_lu.as_mut() {
                lu.solve_in_place(jac.as_mut())
                    .map_err(|_| FloquetError::SingularMass { p })?;
            }
            out.assign_dense(jac.as_ref(), Some(&row_scale));
            Ok(())
        };
    eval_b(0.0, &mut b0, &mut y)?;
    for step in 0..settings.steps {
        let theta = step as f64 * h;
        eval_b(theta + 0.5 * h, &mut bm, &mut y)?;
        eval_b(theta + h, &mut b1, &mut y)?;
        rk.step(h, &b0, &bm, &b1)?;
        if !rk.is_finite() {
            return Err(FloquetError::NonFinite { theta: theta + h });
        }
        std::mem::swap(&mut b0, &mut b1);
    }

    let z = rk.fundamental();
    let multipliers = z.eigenvalues().map_err(|_| FloquetError::Eigen)?;
    let (trivial, trivial_error) = if autonomous {
        let (i, d) = multipliers
            .iter()
            .enumerate()
            .map(|(i, m)| (i, (m - 1.0).norm()))
            .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        (Some(i), Some(d))
    } else {
        (None, None)
    };
    let max_nontrivial = multipliers
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != trivial)
        .map(|(_, m)| m.norm())
        .fold(0.0_f64, f64::max);
    Ok(FloquetResult {
        stable: max_nontrivial < 1.0 + settings.tolerance,
        multipliers,
        period: 2.0 * std::f64::consts::PI / omega,
        trivial,
        trivial_error,
        max_nontrivial,
        monodromy: z,
    })
}

// ------------------------------------------------------------ the monodromy integration

/// Entries per SIMD register block of the row kernels: rows of the fundamental matrix are
/// padded to a multiple of this, so the kernels run without remainder loops.
const ROW_BLOCK: usize = 32;

/// Row length (with padding) of the row-major `dim`-column blocks of [`MonodromyRk4`].
pub fn padded_stride(dim: usize) -> usize {
    dim.div_ceil(ROW_BLOCK).max(1) * ROW_BLOCK
}

/// A matrix stored by rows without its exact zeros (compressed sparse rows), applied to the
/// rows of a row-major block: the coefficient matrix of a variational equation, whose products
/// with the fundamental matrix are the cost of a monodromy integration (spec §6.4). Built row
/// by row ([`push`](Self::push), [`end_row`](Self::end_row)) or from a dense matrix; the
/// storage is kept across refills, so refilling does not allocate once it has grown.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseRows {
    ncols: usize,
    /// Row r holds entries start[r]..start[r + 1].
    start: Vec<usize>,
    index: Vec<usize>,
    value: Vec<f64>,
    /// A column ≥ `ncols` was pushed: products report it instead of reading out of range.
    bad_column: bool,
}

impl SparseRows {
    /// An empty matrix (no rows yet) of `ncols` columns.
    pub fn new(ncols: usize) -> Self {
        SparseRows {
            ncols,
            start: vec![0],
            index: Vec::new(),
            value: Vec::new(),
            bad_column: false,
        }
    }

    /// Remove every row (the storage is kept).
    pub fn clear(&mut self) {
        self.start.truncate(1);
        self.index.clear();
        self.value.clear();
        self.bad_column = false;
    }

    /// Add entry (current row, `col`) = `value` to the row being built; exact zeros are dropped
    /// (a NaN is kept, so that it propagates).
    pub fn push(&mut self, col: usize, value: f64) {
        if value != 0.0 {
            self.bad_column |= col >= self.ncols;
            self.index.push(col);
            self.value.push(value);
        }
    }

    /// Close the row being built.
    pub fn end_row(&mut self) {
        self.start.push(self.index.len());
    }

    pub fn nrows(&self) -> usize {
        self.start.len() - 1
    }

    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Stored (non-zero) entries.
    pub fn nnz(&self) -> usize {
        self.index.len()
    }

    /// The entries (column, value) of row `r` (none past the last row).
    pub fn row(&self, r: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let range = match (self.start.get(r), self.start.get(r + 1)) {
            (Some(&a), Some(&b)) => a..b,
            _ => 0..0,
        };
        self.index[range.clone()]
            .iter()
            .copied()
            .zip(self.value[range].iter().copied())
    }

    /// Refill with diag(`row_scale`)·`a` (`None`: `a`), dropping exact zeros. Rows past the end of
    /// a short `row_scale` are scaled by 1.
    pub fn assign_dense(&mut self, a: MatRef<'_, f64>, row_scale: Option<&[f64]>) {
        self.clear();
        self.ncols = a.ncols();
        for r in 0..a.nrows() {
            let s = row_scale.and_then(|s| s.get(r)).copied().unwrap_or(1.0);
            for c in 0..a.ncols() {
                self.push(c, s * a[(r, c)]);
            }
            self.end_row();
        }
    }

    /// The dense matrix (for checks and small problems).
    pub fn to_dense(&self) -> Mat<f64> {
        let mut a = Mat::zeros(self.nrows(), self.ncols);
        for r in 0..self.nrows() {
            for (c, v) in self.row(r) {
                if c < self.ncols {
                    a[(r, c)] += v;
                }
            }
        }
        a
    }

    /// out = self · z, with z (`ncols` rows) and out (`nrows` rows) row-major blocks of rows of
    /// `stride` entries.
    pub fn mul_rows(&self, z: &[f64], stride: usize, out: &mut [f64]) -> Result<(), FloquetError> {
        self.check(z.len(), out.len(), stride)?;
        Arch::new().dispatch(MulRows {
            a: self,
            z,
            stride,
            out,
        });
        Ok(())
    }

    fn check(&self, z_len: usize, out_len: usize, stride: usize) -> Result<(), FloquetError> {
        if self.bad_column {
            return Err(FloquetError::InvalidSettings(
                "sparse matrix entry beyond its column count",
            ));
        }
        if z_len < self.ncols * stride {
            return Err(FloquetError::Dimension {
                expected: self.ncols * stride,
                got: z_len,
            });
        }
        if out_len < self.nrows() * stride {
            return Err(FloquetError::Dimension {
                expected: self.nrows() * stride,
                got: out_len,
            });
        }
        Ok(())
    }
}

/// The SIMD kernel of [`SparseRows::mul_rows`]: each output row is a linear combination of
/// rows of z, accumulated in registers one block of `ROW_BLOCK` entries at a time (one load
/// per term and entry, one store per entry).
struct MulRows<'a> {
    a: &'a SparseRows,
    z: &'a [f64],
    stride: usize,
    out: &'a mut [f64],
}

impl WithSimd for MulRows<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let MulRows { a, z, stride, out } = self;
        let lanes = S::F64_LANES;
        let zero = simd.splat_f64s(0.0);
        for (r, orow) in out.chunks_exact_mut(stride).take(a.nrows()).enumerate() {
            let terms = a.start[r]..a.start[r + 1];
            let mut c0 = 0;
            // Whole register blocks: 32 entries are 8 AVX2 registers.
            while c0 + ROW_BLOCK <= stride && ROW_BLOCK % lanes == 0 && ROW_BLOCK / lanes <= 8 {
                let nv = ROW_BLOCK / lanes;
                let mut acc = [zero; 8];
                for t in terms.clone() {
                    let cv = simd.splat_f64s(a.value[t]);
                    let src = &z[a.index[t] * stride + c0..][..ROW_BLOCK];
                    let (sv, _) = S::as_simd_f64s(src);
                    for (acc, s) in acc[..nv].iter_mut().zip(sv) {
                        *acc = simd.mul_add_f64s(cv, *s, *acc);
                    }
                }
                let (ov, _) = S::as_mut_simd_f64s(&mut orow[c0..c0 + ROW_BLOCK]);
                ov.copy_from_slice(&acc[..nv]);
                c0 += ROW_BLOCK;
            }
            // Remainder (unpadded strides, or a scalar fallback with odd lane counts).
            for c in c0..stride {
                let mut s = 0.0;
                for t in terms.clone() {
                    s += a.value[t] * z[a.index[t] * stride + c];
                }
                orow[c] = s;
            }
        }
    }
}

/// acc += α k and p = z + β k in one pass (the RK4 stage updates).
struct Stage<'a> {
    acc: &'a mut [f64],
    p: &'a mut [f64],
    z: &'a [f64],
    k: &'a [f64],
    alpha: f64,
    beta: f64,
    /// First stage: acc = α k instead of acc += α k.
    replace: bool,
}

impl WithSimd for Stage<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Stage {
            acc,
            p,
            z,
            k,
            alpha,
            beta,
            replace,
        } = self;
        let (av, at) = S::as_mut_simd_f64s(acc);
        let (pv, pt) = S::as_mut_simd_f64s(p);
        let (zv, zt) = S::as_simd_f64s(z);
        let (kv, kt) = S::as_simd_f64s(k);
        let (al, be) = (simd.splat_f64s(alpha), simd.splat_f64s(beta));
        let zero = simd.splat_f64s(0.0);
        for (((a, p), z), k) in av.iter_mut().zip(pv).zip(zv).zip(kv) {
            let base = if replace { zero } else { *a };
            *a = simd.mul_add_f64s(al, *k, base);
            *p = simd.mul_add_f64s(be, *k, *z);
        }
        for (((a, p), z), k) in at.iter_mut().zip(pt).zip(zt).zip(kt) {
            let base = if replace { 0.0 } else { *a };
            *a = base + alpha * k;
            *p = z + beta * k;
        }
    }
}

/// z += α acc.
struct Axpy<'a> {
    z: &'a mut [f64],
    acc: &'a [f64],
    alpha: f64,
}

impl WithSimd for Axpy<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Axpy { z, acc, alpha } = self;
        let (zv, zt) = S::as_mut_simd_f64s(z);
        let (av, at) = S::as_simd_f64s(acc);
        let al = simd.splat_f64s(alpha);
        for (z, a) in zv.iter_mut().zip(av) {
            *z = simd.mul_add_f64s(al, *a, *z);
        }
        for (z, a) in zt.iter_mut().zip(at) {
            *z += alpha * a;
        }
    }
}

/// The fundamental matrix Z(t) of ż = B(t) z, Z(0) = I, by classical RK4 with B given at the
/// start, middle and end of each step (spec §6.4). Z is kept by rows (row-major, rows padded to
/// [`padded_stride`]) so that each product B·Z is a set of row combinations; a step allocates
/// nothing.
#[derive(Debug, Clone)]
pub struct MonodromyRk4 {
    dim: usize,
    stride: usize,
    z: Vec<f64>,
    /// Stage argument Z + c h k.
    p: Vec<f64>,
    /// Stage slope B·p.
    k: Vec<f64>,
    /// k1 + 2 k2 + 2 k3 + k4.
    acc: Vec<f64>,
}

impl MonodromyRk4 {
    /// Z = I of size `dim`.
    pub fn new(dim: usize) -> Self {
        let stride = padded_stride(dim);
        let mut rk = MonodromyRk4 {
            dim,
            stride,
            z: vec![0.0; dim * stride],
            p: vec![0.0; dim * stride],
            k: vec![0.0; dim * stride],
            acc: vec![0.0; dim * stride],
        };
        rk.reset();
        rk
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Back to Z = I.
    pub fn reset(&mut self) {
        self.z.fill(0.0);
        for r in 0..self.dim {
            self.z[r * self.stride + r] = 1.0;
        }
    }

    /// One RK4 step of length h with B at its start (`b0`), middle (`bm`) and end (`b1`):
    /// k1 = B0 Z, k2 = Bm (Z + h/2 k1), k3 = Bm (Z + h/2 k2), k4 = B1 (Z + h k3),
    /// Z += h/6 (k1 + 2 k2 + 2 k3 + k4).
    pub fn step(
        &mut self,
        h: f64,
        b0: &SparseRows,
        bm: &SparseRows,
        b1: &SparseRows,
    ) -> Result<(), FloquetError> {
        for b in [b0, bm, b1] {
            if b.nrows() != self.dim || b.ncols() != self.dim {
                return Err(FloquetError::Dimension {
                    expected: self.dim,
                    got: if b.nrows() != self.dim {
                        b.nrows()
                    } else {
                        b.ncols()
                    },
                });
            }
            b.check(self.z.len(), self.k.len(), self.stride)?;
        }
        let arch = Arch::new();
        let stride = self.stride;
        let MonodromyRk4 { z, p, k, acc, .. } = self;
        let stages = [
            (b0, 1.0, 0.5 * h),
            (bm, 2.0, 0.5 * h),
            (bm, 2.0, h),
            (b1, 1.0, 0.0),
        ];
        for (i, (b, alpha, beta)) in stages.into_iter().enumerate() {
            let src: &[f64] = if i == 0 { &z[..] } else { &p[..] };
            arch.dispatch(MulRows {
                a: b,
                z: src,
                stride,
                out: k,
            });
            arch.dispatch(Stage {
                acc,
                p,
                z,
                k,
                alpha,
                beta,
                replace: i == 0,
            });
        }
        arch.dispatch(Axpy {
            z,
            acc,
            alpha: h / 6.0,
        });
        Ok(())
    }

    /// Whether every entry of Z is finite.
    pub fn is_finite(&self) -> bool {
        self.z.iter().all(|v| v.is_finite())
    }

    /// Z as a dense matrix.
    pub fn fundamental(&self) -> Mat<f64> {
        Mat::from_fn(self.dim, self.dim, |r, c| self.z[r * self.stride + c])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hb::{ForcedHb, ForcedSystem, HbSettings};
    use faer::MatMut;

    /// A ẏ = J y with A = diag(2, 1): A⁻¹J = [[0, 1], [−1, −2ζ]], a damped oscillator.
    struct Linear {
        zeta: f64,
    }

    impl ForcedSystem for Linear {
        fn dim(&self) -> usize {
            2
        }
        fn mass(&mut self, mut out: MatMut<'_, f64>) {
            out.fill(0.0);
            out[(0, 0)] = 2.0;
            out[(1, 1)] = 1.0;
        }
        fn rhs(&mut self, y: &[f64], _theta: f64, out: &mut [f64]) {
            out[0] = 2.0 * y[1];
            out[1] = -y[0] - 2.0 * self.zeta * y[1];
        }
        fn jacobian(&mut self, _y: &[f64], _theta: f64, mut out: MatMut<'_, f64>) {
            out[(0, 0)] = 0.0;
            out[(0, 1)] = 2.0;
            out[(1, 0)] = -1.0;
            out[(1, 1)] = -2.0 * self.zeta;
        }
    }

    /// Multipliers of a constant linearisation are exp(λT) with λ = −ζ ± i√(1 − ζ²); RK4's
    /// error falls as steps⁻⁴.
    #[test]
    fn constant_linearisation_gives_exp_lambda_t_with_fourth_order_error() {
        let zeta = 0.05;
        let mut hb = ForcedHb::new(Linear { zeta }, HbSettings::default()).unwrap();
        let x = vec![0.0; hb.layout().coeff_len()];
        let omega = 0.8;
        let period = 2.0 * std::f64::consts::PI / omega;
        let lam = Complex64::new(-zeta, (1.0 - zeta * zeta).sqrt());
        let exact = (lam * period).exp();
        let err = |steps: usize, hb: &mut ForcedHb<Linear>| {
            let settings = FloquetSettings {
                steps,
                ..Default::default()
            };
            let r = floquet(hb, &x, omega, &settings).unwrap();
            assert!(r.trivial.is_none());
            r.multipliers
                .iter()
                .map(|m| (m - exact).norm().min((m - exact.conj()).norm()))
                .fold(0.0_f64, f64::max)
        };
        let (e1, e2) = (err(50, &mut hb), err(100, &mut hb));
        let rate = (e1 / e2).log2();
        eprintln!(
            "RK4 monodromy errors: 50 steps {e1:.2e}, 100 steps {e2:.2e}, 1000 steps {:.2e}",
            err(1000, &mut hb)
        );
        assert!(err(2000, &mut hb) < 1e-10);
        assert!((rate - 4.0).abs() < 0.2, "observed order {rate}");
    }
}
