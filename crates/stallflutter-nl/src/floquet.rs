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

/// Settings of [`floquet`]: the monodromy integration and the stability margin.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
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

/// The Floquet multipliers of a periodic orbit and its stability.
#[derive(Debug, Clone, PartialEq)]
pub struct FloquetResult {
    /// Eigenvalues μ of the monodromy matrix.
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
    /// Every non-trivial |μ| < 1 + `tolerance`.
    pub stable: bool,
    /// The monodromy matrix Φ(T): the fundamental matrix after one period.
    pub monodromy: Mat<f64>,
}

/// Why the multipliers of an orbit could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FloquetError {
    /// The coefficient vector is too short for the layout.
    #[error("coefficient vector has {got} entries, expected at least {expected}")]
    Dimension {
        /// Entries needed.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A setting out of its range (the text says which).
    #[error("invalid Floquet settings: {0}")]
    InvalidSettings(&'static str),
    /// The orbit's frequency is not positive and finite.
    #[error("orbit frequency ω = {omega:.6e} is not positive and finite")]
    BadFrequency {
        /// The frequency ω (rad/s).
        omega: f64,
    },
    /// The mass matrix A(p) cannot be factored.
    #[error("the mass matrix A(p) is singular at p = {p:.6e}")]
    SingularMass {
        /// The parameter.
        p: f64,
    },
    /// The fundamental matrix overflowed during the integration.
    #[error("the fundamental matrix became non-finite at θ = {theta:.4} rad")]
    NonFinite {
        /// Phase ωt where it happened (rad).
        theta: f64,
    },
    /// The eigenvalue solver did not converge on the monodromy matrix.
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
#[derive(Debug, Clone)]
pub struct SparseRows {
    ncols: usize,
    /// Row r holds entries start[r]..start[r + 1].
    start: Vec<usize>,
    /// Entries 0..len are stored; the rest is capacity (written before it is counted, so that
    /// dropping a zero is not a branch).
    index: Vec<usize>,
    value: Vec<f64>,
    len: usize,
    /// Scratch of [`assign_dense`](Self::assign_dense): row scales and per-row fill positions.
    scratch: Vec<f64>,
    cursor: Vec<usize>,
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
            len: 0,
            scratch: Vec::new(),
            cursor: Vec::new(),
            bad_column: false,
        }
    }

    /// Remove every row (the storage is kept).
    #[inline]
    pub fn clear(&mut self) {
        self.start.truncate(1);
        self.len = 0;
        self.bad_column = false;
    }

    /// Add entry (current row, `col`) = `value` to the row being built; exact zeros are dropped
    /// (a NaN is kept, so that it propagates).
    #[inline]
    pub fn push(&mut self, col: usize, value: f64) {
        if self.len == self.index.len() {
            self.index.push(0);
            self.value.push(0.0);
        }
        self.index[self.len] = col;
        self.value[self.len] = value;
        let keep = value != 0.0;
        self.bad_column |= keep & (col >= self.ncols);
        self.len += keep as usize;
    }

    /// Add entries (current row, `first_col` + j) = `values[j]` to the row being built, dropping
    /// exact zeros (the fast way to fill a row from a dense run).
    #[inline]
    pub fn extend_row(&mut self, first_col: usize, values: &[f64]) {
        let end = self.len + values.len();
        if self.index.len() < end {
            self.index.resize(end, 0);
            self.value.resize(end, 0.0);
        }
        let mut w = self.len;
        for (j, &v) in values.iter().enumerate() {
            self.index[w] = first_col + j;
            self.value[w] = v;
            w += (v != 0.0) as usize;
        }
        self.bad_column |= w > self.len && first_col + values.len() > self.ncols;
        self.len = w;
    }

    /// Close the row being built.
    #[inline]
    pub fn end_row(&mut self) {
        self.start.push(self.len);
    }

    /// Rows completed so far.
    #[inline]
    pub fn nrows(&self) -> usize {
        self.start.len() - 1
    }

    /// Number of columns of the matrix.
    #[inline]
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Stored (non-zero) entries.
    pub fn nnz(&self) -> usize {
        self.len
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
        let (nr, nc) = (a.nrows(), a.ncols());
        self.ncols = nc;
        self.bad_column = false;
        let mut scale = std::mem::take(&mut self.scratch);
        scale.clear();
        scale.extend((0..nr).map(|r| row_scale.and_then(|s| s.get(r)).copied().unwrap_or(1.0)));
        // Two passes down the (contiguous) columns: count each row's entries, then place them,
        // rows in column order. A dropped zero is written to a spare slot past the end rather
        // than branched around.
        self.start.clear();
        self.start.resize(nr + 1, 0);
        for c in 0..nc {
            let col = a.col(c);
            for (r, s) in scale.iter().enumerate() {
                self.start[r + 1] += (s * col[r] != 0.0) as usize;
            }
        }
        for r in 0..nr {
            self.start[r + 1] += self.start[r];
        }
        let len = self.start[nr];
        if self.index.len() < len + 1 {
            self.index.resize(len + 1, 0);
            self.value.resize(len + 1, 0.0);
        }
        let mut cursor = std::mem::take(&mut self.cursor);
        cursor.clear();
        cursor.extend_from_slice(&self.start[..nr]);
        for c in 0..nc {
            let col = a.col(c);
            for (r, s) in scale.iter().enumerate() {
                let v = s * col[r];
                let keep = v != 0.0;
                let p = if keep { cursor[r] } else { len };
                self.index[p] = c;
                self.value[p] = v;
                cursor[r] += keep as usize;
            }
        }
        self.len = len;
        self.scratch = scale;
        self.cursor = cursor;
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
        Arch::new().dispatch(RowKernel {
            a: self,
            src: z,
            stride,
            cols: (0, stride),
            epilogue: Epilogue::Store(out),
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

/// What a row kernel does with each block of k = B·src it computes (in registers).
enum Epilogue<'a> {
    /// out = k (a plain product).
    Store(&'a mut [f64]),
    /// An inner RK4 stage: acc = α k (`first`) or acc += α k, and p = z + β k.
    Stage {
        acc: &'a mut [f64],
        z: &'a [f64],
        p: &'a mut [f64],
        alpha: f64,
        beta: f64,
        first: bool,
    },
    /// The last RK4 stage: z += γ (acc + k).
    Finish {
        acc: &'a [f64],
        z: &'a mut [f64],
        gamma: f64,
    },
}

/// The SIMD kernel of the products B·src: each row of k is a linear combination of rows of
/// src, accumulated in registers one block of `ROW_BLOCK` entries at a time (one load per term
/// and entry), then handed to the [`Epilogue`] without being stored.
struct RowKernel<'a> {
    a: &'a SparseRows,
    src: &'a [f64],
    stride: usize,
    /// The columns [start, end) of every row that this call computes.
    cols: (usize, usize),
    epilogue: Epilogue<'a>,
}

impl WithSimd for RowKernel<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let RowKernel {
            a,
            src,
            stride,
            cols,
            mut epilogue,
        } = self;
        let lanes = S::F64_LANES;
        let nv = ROW_BLOCK / lanes;
        let vector_blocks = ROW_BLOCK.is_multiple_of(lanes) && nv <= 8;
        let zero = simd.splat_f64s(0.0);
        for (r, w) in a.start.windows(2).enumerate() {
            let (index, value) = (&a.index[w[0]..w[1]], &a.value[w[0]..w[1]]);
            let row = r * stride;
            let mut c0 = cols.0;
            while vector_blocks && c0 + ROW_BLOCK <= cols.1 {
                let mut k = [zero; 8];
                // Two terms per pass: half the loop overhead per FMA.
                let mut pairs = index.chunks_exact(2).zip(value.chunks_exact(2));
                for (i2, v2) in &mut pairs {
                    let (c1, c2) = (simd.splat_f64s(v2[0]), simd.splat_f64s(v2[1]));
                    let (o1, o2) = (i2[0] * stride + c0, i2[1] * stride + c0);
                    let (s1, _) = S::as_simd_f64s(&src[o1..o1 + ROW_BLOCK]);
                    let (s2, _) = S::as_simd_f64s(&src[o2..o2 + ROW_BLOCK]);
                    for ((k, s1), s2) in k[..nv].iter_mut().zip(s1).zip(s2) {
                        *k = simd.mul_add_f64s(c2, *s2, simd.mul_add_f64s(c1, *s1, *k));
                    }
                }
                if let (&[i1], &[v1]) = (
                    index.chunks_exact(2).remainder(),
                    value.chunks_exact(2).remainder(),
                ) {
                    let c1 = simd.splat_f64s(v1);
                    let o1 = i1 * stride + c0;
                    let (s1, _) = S::as_simd_f64s(&src[o1..o1 + ROW_BLOCK]);
                    for (k, s1) in k[..nv].iter_mut().zip(s1) {
                        *k = simd.mul_add_f64s(c1, *s1, *k);
                    }
                }
                let span = row + c0..row + c0 + ROW_BLOCK;
                let k = &k[..nv];
                match &mut epilogue {
                    Epilogue::Store(out) => {
                        let (ov, _) = S::as_mut_simd_f64s(&mut out[span]);
                        ov.copy_from_slice(k);
                    }
                    Epilogue::Stage {
                        acc,
                        z,
                        p,
                        alpha,
                        beta,
                        first,
                    } => {
                        let (al, be) = (simd.splat_f64s(*alpha), simd.splat_f64s(*beta));
                        let (av, _) = S::as_mut_simd_f64s(&mut acc[span.clone()]);
                        let (pv, _) = S::as_mut_simd_f64s(&mut p[span.clone()]);
                        let (zv, _) = S::as_simd_f64s(&z[span]);
                        for (((a, p), z), k) in av.iter_mut().zip(pv).zip(zv).zip(k) {
                            let base = if *first { zero } else { *a };
                            *a = simd.mul_add_f64s(al, *k, base);
                            *p = simd.mul_add_f64s(be, *k, *z);
                        }
                    }
                    Epilogue::Finish { acc, z, gamma } => {
                        let g = simd.splat_f64s(*gamma);
                        let (av, _) = S::as_simd_f64s(&acc[span.clone()]);
                        let (zv, _) = S::as_mut_simd_f64s(&mut z[span]);
                        for ((z, a), k) in zv.iter_mut().zip(av).zip(k) {
                            *z = simd.mul_add_f64s(g, simd.add_f64s(*a, *k), *z);
                        }
                    }
                }
                c0 += ROW_BLOCK;
            }
            // Remainder (unpadded strides, or lane counts that do not divide the block).
            for c in c0..cols.1 {
                let mut k = 0.0;
                for (&i, &v) in index.iter().zip(value) {
                    k += v * src[i * stride + c];
                }
                let i = row + c;
                match &mut epilogue {
                    Epilogue::Store(out) => out[i] = k,
                    Epilogue::Stage {
                        acc,
                        z,
                        p,
                        alpha,
                        beta,
                        first,
                    } => {
                        let base = if *first { 0.0 } else { acc[i] };
                        acc[i] = base + *alpha * k;
                        p[i] = z[i] + *beta * k;
                    }
                    Epilogue::Finish { acc, z, gamma } => z[i] += *gamma * (acc[i] + k),
                }
            }
        }
    }
}

/// The fundamental matrix Z(t) of ż = B(t) z, Z(0) = I, by classical RK4 with B given at the
/// start, middle and end of each step (spec §6.4). Z is kept by rows (row-major, rows padded to
/// [`padded_stride`]) so that each product B·Z is a set of row combinations, and each stage's
/// update is applied while its product is still in registers; a step allocates nothing.
#[derive(Debug, Clone)]
pub struct MonodromyRk4 {
    dim: usize,
    stride: usize,
    z: Vec<f64>,
    /// Stage arguments Z + c h k (two, so that a stage never overwrites its own input).
    pa: Vec<f64>,
    pb: Vec<f64>,
    /// k1 + 2 k2 + 2 k3.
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
            pa: vec![0.0; dim * stride],
            pb: vec![0.0; dim * stride],
            acc: vec![0.0; dim * stride],
        };
        rk.reset();
        rk
    }

    /// Dimension of the system (Z is dim × dim).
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
            b.check(self.z.len(), self.z.len(), self.stride)?;
        }
        let arch = Arch::new();
        let stride = self.stride;
        let MonodromyRk4 { z, pa, pb, acc, .. } = self;
        // Column block by column block (the columns of Z evolve independently): the four
        // stages of one block keep their rows of Z, the stage arguments and the sum in cache.
        for c0 in (0..stride).step_by(ROW_BLOCK) {
            let cols = (c0, (c0 + ROW_BLOCK).min(stride));
            let stage =
                |a, src: &[f64], z: &[f64], p: &mut [f64], acc: &mut [f64], alpha, beta, first| {
                    arch.dispatch(RowKernel {
                        a,
                        src,
                        stride,
                        cols,
                        epilogue: Epilogue::Stage {
                            acc,
                            z,
                            p,
                            alpha,
                            beta,
                            first,
                        },
                    })
                };
            stage(b0, z, z, pa, acc, 1.0, 0.5 * h, true);
            stage(bm, pa, z, pb, acc, 2.0, 0.5 * h, false);
            stage(bm, pb, z, pa, acc, 2.0, h, false);
            arch.dispatch(RowKernel {
                a: b1,
                src: pa,
                stride,
                cols,
                epilogue: Epilogue::Finish {
                    acc,
                    z,
                    gamma: h / 6.0,
                },
            });
        }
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

    /// The same oscillator written with a full mass matrix, A = [[2, 1], [1, 1]] and
    /// J = A·[[0, 1], [−1, −2ζ]]: the LU path for A⁻¹J must give the multipliers exp(λT).
    struct FullMass {
        zeta: f64,
    }

    impl ForcedSystem for FullMass {
        fn dim(&self) -> usize {
            2
        }
        fn mass(&mut self, mut out: MatMut<'_, f64>) {
            out[(0, 0)] = 2.0;
            out[(0, 1)] = 1.0;
            out[(1, 0)] = 1.0;
            out[(1, 1)] = 1.0;
        }
        fn rhs(&mut self, y: &[f64], _theta: f64, out: &mut [f64]) {
            let (a, b) = (y[1], -y[0] - 2.0 * self.zeta * y[1]);
            out[0] = 2.0 * a + b;
            out[1] = a + b;
        }
        fn jacobian(&mut self, _y: &[f64], _theta: f64, mut out: MatMut<'_, f64>) {
            let z = self.zeta;
            out[(0, 0)] = -1.0;
            out[(0, 1)] = 2.0 - 2.0 * z;
            out[(1, 0)] = -1.0;
            out[(1, 1)] = 1.0 - 2.0 * z;
        }
    }

    #[test]
    fn full_mass_matrix_gives_the_same_multipliers() {
        let zeta = 0.05;
        let mut hb = ForcedHb::new(FullMass { zeta }, HbSettings::default()).unwrap();
        let x = vec![0.0; hb.layout().coeff_len()];
        let omega = 0.8;
        let period = 2.0 * std::f64::consts::PI / omega;
        let exact = (Complex64::new(-zeta, (1.0 - zeta * zeta).sqrt()) * period).exp();
        let settings = FloquetSettings {
            steps: 2000,
            ..Default::default()
        };
        let r = floquet(&mut hb, &x, omega, &settings).unwrap();
        for m in &r.multipliers {
            let e = (m - exact).norm().min((m - exact.conj()).norm());
            assert!(e < 1e-10, "{m} vs {exact}");
        }
    }

    /// Deterministic pseudo-random numbers in (−1, 1).
    fn noise(k: usize) -> f64 {
        ((k as f64 * 12.9898).sin() * 43758.5453).fract()
    }

    /// Row products against the dense product, for an unpadded and a padded stride, with rows
    /// that are empty, dense and sparse.
    #[test]
    fn sparse_row_products_match_dense_products() {
        let (nr, nc) = (7, 37);
        let a = Mat::from_fn(nr, nc, |r, c| {
            let v = noise(r * nc + c);
            if r == 2 || (r % 3 == 1 && c % 4 != 0) {
                0.0
            } else {
                v
            }
        });
        let mut sp = SparseRows::new(nc);
        sp.assign_dense(a.as_ref(), None);
        assert_eq!(sp.to_dense(), a);
        for (m, stride) in [(5, 5), (33, padded_stride(33))] {
            let z = Mat::from_fn(nc, m, |r, c| noise(1000 + r * m + c));
            let mut zr = vec![0.0; nc * stride];
            for r in 0..nc {
                for c in 0..m {
                    zr[r * stride + c] = z[(r, c)];
                }
            }
            let mut out = vec![f64::NAN; nr * stride];
            sp.mul_rows(&zr, stride, &mut out).unwrap();
            let want = &a * &z;
            for r in 0..nr {
                for c in 0..m {
                    let d = (out[r * stride + c] - want[(r, c)]).abs();
                    assert!(
                        d < 1e-13,
                        "({r}, {c}): {} vs {}",
                        out[r * stride + c],
                        want[(r, c)]
                    );
                }
            }
        }
        // Too short a block is an error, not a read out of range.
        let mut out = vec![0.0; nr * 8];
        assert!(sp.mul_rows(&[0.0; 8], 8, &mut out).is_err());
        sp.clear();
        sp.push(nc, 1.0);
        sp.end_row();
        assert!(sp.mul_rows(&vec![0.0; nc * 8], 8, &mut out).is_err());
    }

    /// One RK4 step on the rows against the textbook dense RK4 step with a time-varying B.
    #[test]
    fn row_rk4_step_matches_the_dense_rk4_step() {
        let n = 41;
        let b_at =
            |s: f64| Mat::from_fn(n, n, |r, c| noise(r * n + c) * (1.0 + s * noise(7 * r + c)));
        let (b0, bm, b1) = (b_at(0.0), b_at(0.5), b_at(1.0));
        let sparse = |b: &Mat<f64>| {
            let mut s = SparseRows::new(n);
            s.assign_dense(b.as_ref(), None);
            s
        };
        let mut rk = MonodromyRk4::new(n);
        let h = 0.1;
        rk.step(h, &sparse(&b0), &sparse(&bm), &sparse(&b1))
            .unwrap();
        let z = Mat::<f64>::identity(n, n);
        let k1 = &b0 * &z;
        let k2 = &bm * (&z + &k1 * (0.5 * h));
        let k3 = &bm * (&z + &k2 * (0.5 * h));
        let k4 = &b1 * (&z + &k3 * h);
        let want = &z + (&k1 + &k2 * 2.0 + &k3 * 2.0 + &k4) * (h / 6.0);
        let got = rk.fundamental();
        let worst = (0..n)
            .flat_map(|r| (0..n).map(move |c| (r, c)))
            .map(|(r, c)| (got[(r, c)] - want[(r, c)]).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-13, "{worst:e}");
    }
}
