//! Fold curve of a solution branch of R(x; p₁, p₂) = 0 in two parameters, with cusps.
//!
//! R is any one-parameter [`Problem`] with a settable second parameter — in particular the
//! harmonic balance of an autonomous ([`crate::AutonomousHb`]) or forced ([`crate::ForcedHb`])
//! system, whose folds are folds of periodic orbits. Defining system (unknowns x, φ, p₂):
//!
//!   R(x) = 0,   R_x φ = 0,   φᵀφ = 1.
//!
//! The derivative of R_x along φ comes from 4th-order central differences of R_x. Cusps: at
//! a simple fold the branch is locally p − p_fold ∝ a σ² along the null direction with
//! a = ψᵀR_xx[φ, φ], ψ the unit left null vector, its sign carried from point to point
//! (bordered solve with the previous ψ), so that a keeps one sign convention along the
//! curve; a changes sign where two folds merge, which is the cusp.

use faer::{Mat, MatMut};

use crate::continuation::{Problem, StartDirection};
use crate::hopf_curve::null_vector;
use crate::lu::DenseLu;
use crate::newton::newton;
use crate::two_param::{
    jacobian_along, refine_zero, start_at, trace, turning_points_p1, turning_points_p2,
    CurveSettings, CurveStop, SecondParameter, SpecialPoint, TwoParamError,
};

/// A fold of the one-parameter branch at (p₁, p₂) to continue from, e.g. a refined
/// [`crate::Fold`] of [`crate::continue_branch`] in p₁ at fixed p₂.
#[derive(Debug, Clone, PartialEq)]
pub struct FoldStart {
    /// The branch's unknowns at the fold.
    pub x: Vec<f64>,
    /// First parameter p₁ (the branch's).
    pub p1: f64,
    /// Second parameter p₂ (held along the branch).
    pub p2: f64,
    /// Leave towards increasing or decreasing p₁.
    pub direction: StartDirection,
}

/// One point of a fold curve.
#[derive(Debug, Clone, PartialEq)]
pub struct FoldPoint {
    /// First parameter p₁.
    pub p1: f64,
    /// Second parameter p₂.
    pub p2: f64,
    /// The solution at the fold.
    pub x: Vec<f64>,
    /// Null vector of R_x, unit norm.
    pub null_vector: Vec<f64>,
    /// [`Problem::amplitude`] of x.
    pub amplitude: f64,
    /// Quadratic coefficient a = ψᵀR_xx[φ, φ] (zero at a cusp); `None` when the bordered
    /// system for ψ is singular.
    pub cusp_coefficient: Option<f64>,
    /// Unit (dp₁, dp₂) along the curve.
    pub direction: [f64; 2],
    /// ‖residual‖∞ of the augmented system at the point.
    pub residual_norm: f64,
}

/// A fold curve in the (p₁, p₂) plane with its special points and why it ended.
#[derive(Debug, Clone, PartialEq)]
pub struct FoldCurve {
    /// Points in order along the curve.
    pub points: Vec<FoldPoint>,
    /// Cusps, turning points in p₁ and p₂, the window exit.
    pub special: Vec<SpecialPoint>,
    /// Why the curve ended.
    pub stop: CurveStop,
}

/// Augmented fold system: unknowns [x, φ, p₂].
struct FoldProblem<'a, P> {
    problem: &'a mut P,
    m: usize,
    step: f64,
    rel: f64,
    rx: Mat<f64>,
    mphi: Mat<f64>,
    jp: Vec<f64>,
    /// Skip ∂/∂p₁ in [`Problem::jacobian`] (corrections at fixed p₁, [`fold_at`]).
    fixed_p1: bool,
}

impl<P: Problem + SecondParameter> FoldProblem<'_, P> {
    /// a = ψᵀ R_xx[φ, φ] at the augmented point u and p₁, and the unit left null vector ψ
    /// (sign: bᵀψ > 0 for the previous one, b).
    fn cusp_coefficient(&mut self, u: &[f64], p1: f64, b: &[f64]) -> Option<(f64, Vec<f64>)> {
        let m = self.m;
        let (x, phi) = (&u[..m], &u[m..2 * m]);
        self.problem.set_second_parameter(u[2 * m]);
        self.problem.jacobian(x, p1, self.rx.as_mut(), &mut self.jp);
        // [R_x b; cᵀ 0]ᵀ [ψ; s] = [0; 1].
        let mut lu = DenseLu::new(m + 1);
        {
            let mut k = lu.storage_mut();
            for r in 0..m {
                for c in 0..m {
                    k[(c, r)] = self.rx[(r, c)];
                }
                k[(m, r)] = b[r];
                k[(r, m)] = phi[r];
            }
            k[(m, m)] = 0.0;
        }
        lu.factor_stored().ok()?;
        let mut psi = vec![0.0; m + 1];
        psi[m] = 1.0;
        lu.solve_vec(&mut psi).ok()?;
        psi.truncate(m);
        let norm = psi.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        psi.iter_mut().for_each(|v| *v /= norm);
        let problem = &mut *self.problem;
        let mut jp = vec![0.0; m];
        jacobian_along(
            |x, out| problem.jacobian(x, p1, out, &mut jp),
            x,
            phi,
            self.step,
            self.mphi.as_mut(),
            None,
        );
        let mut a = 0.0;
        for (r, psi_r) in psi.iter().enumerate() {
            let row: f64 = (0..m).map(|c| self.mphi[(r, c)] * phi[c]).sum();
            a += psi_r * row;
        }
        a.is_finite().then_some((a, psi))
    }
}

impl<P: Problem + SecondParameter> Problem for FoldProblem<'_, P> {
    fn dim(&self) -> usize {
        2 * self.m + 1
    }

    fn residual(&mut self, u: &[f64], p1: f64, r: &mut [f64]) {
        let m = self.m;
        let (x, phi) = (&u[..m], &u[m..2 * m]);
        self.problem.set_second_parameter(u[2 * m]);
        self.problem.residual(x, p1, &mut r[..m]);
        self.problem.jacobian(x, p1, self.rx.as_mut(), &mut self.jp);
        for i in 0..m {
            r[m + i] = (0..m).map(|c| self.rx[(i, c)] * phi[c]).sum();
        }
        r[2 * m] = phi.iter().map(|a| a * a).sum::<f64>() - 1.0;
    }

    fn jacobian(&mut self, u: &[f64], p1: f64, mut jx: MatMut<'_, f64>, jp: &mut [f64]) {
        let m = self.m;
        let (x, phi) = (&u[..m], &u[m..2 * m]);
        self.problem.set_second_parameter(u[2 * m]);
        jx.fill(0.0);
        {
            let problem = &mut *self.problem;
            let mut scratch = vec![0.0; m];
            jacobian_along(
                |x, out| problem.jacobian(x, p1, out, &mut scratch),
                x,
                phi,
                self.step,
                self.mphi.as_mut(),
                None,
            );
        }
        self.problem.jacobian(x, p1, self.rx.as_mut(), &mut self.jp);
        for r in 0..m {
            for c in 0..m {
                jx[(r, c)] = self.rx[(r, c)];
                jx[(m + r, c)] = self.mphi[(r, c)];
                jx[(m + r, m + c)] = self.rx[(r, c)];
            }
        }
        for c in 0..m {
            jx[(2 * m, m + c)] = 2.0 * phi[c];
        }
        // ∂/∂p₂ and ∂/∂p₁ of the whole system by central differences.
        let n = self.dim();
        let mut rp = vec![0.0; n];
        let mut rm = vec![0.0; n];
        let mut up = u.to_vec();
        let h2 = self.rel * (1.0 + u[2 * m].abs());
        up[2 * m] = u[2 * m] + h2;
        self.residual(&up, p1, &mut rp);
        up[2 * m] = u[2 * m] - h2;
        self.residual(&up, p1, &mut rm);
        for i in 0..n {
            jx[(i, 2 * m)] = (rp[i] - rm[i]) / (2.0 * h2);
        }
        if self.fixed_p1 {
            jp.fill(0.0);
            self.problem.set_second_parameter(u[2 * m]);
            return;
        }
        let h1 = self.rel * (1.0 + p1.abs());
        self.residual(u, p1 + h1, &mut rp);
        self.residual(u, p1 - h1, &mut rm);
        for i in 0..n {
            jp[i] = (rp[i] - rm[i]) / (2.0 * h1);
        }
        self.problem.set_second_parameter(u[2 * m]);
    }

    fn amplitude(&self, u: &[f64]) -> f64 {
        self.problem.amplitude(&u[..self.m])
    }

    fn accept(&mut self, u: &[f64], p1: f64) {
        self.problem.set_second_parameter(u[2 * self.m]);
        self.problem.accept(&u[..self.m], p1);
    }
}

/// Continue the fold of `problem`'s branch in (p₁, p₂) from `start`, with the quadratic
/// coefficient at every point, cusps (its sign changes, refined), turning points and the
/// window exit. `settings.state_scale` has one entry per unknown of `problem` (or none).
/// The problem is left at the p₂ of the last evaluation.
pub fn fold_curve<P: Problem + SecondParameter>(
    problem: &mut P,
    start: &FoldStart,
    settings: &CurveSettings,
) -> Result<FoldCurve, TwoParamError> {
    let m = problem.dim();
    if start.x.len() != m {
        return Err(TwoParamError::Dimension {
            system: m,
            given: start.x.len(),
        });
    }
    if matches!(start.direction, StartDirection::Tangent(_)) {
        return Err(TwoParamError::InvalidSettings(
            "a curve starts towards increasing or decreasing p1, not along a given tangent",
        ));
    }
    problem.set_second_parameter(start.p2);
    let mut rx = Mat::zeros(m, m);
    let mut jp = vec![0.0; m];
    problem.jacobian(&start.x, start.p1, rx.as_mut(), &mut jp);
    let (phi0, smallest, second) = null_vector(rx.as_ref())?;
    if smallest.partial_cmp(&second) != Some(std::cmp::Ordering::Less) {
        return Err(TwoParamError::NoNullVector { smallest, second });
    }
    let (psi0, _, _) = null_vector(rx.transpose())?;
    let mut u0 = start.x.clone();
    u0.extend_from_slice(&phi0);
    u0.push(start.p2);
    let mut scale = if settings.state_scale.is_empty() {
        vec![1.0; m]
    } else {
        settings.state_scale.clone()
    };
    // The null vector has unit norm.
    scale.extend(std::iter::repeat_n(1.0, m));
    scale.push(settings.scale_p2);
    let mut prob = FoldProblem {
        problem,
        m,
        step: settings.derivative_step,
        rel: settings.parameter_step,
        rx,
        mphi: Mat::zeros(m, m),
        jp,
        fixed_p1: false,
    };
    let traced = trace(
        &mut prob,
        start_at(u0, start.p1, start.direction.clone()),
        settings,
        scale,
        m,
        |_| None,
    )?;
    let n = prob.dim();
    let mut points = Vec::with_capacity(traced.points.len());
    let mut psis = Vec::with_capacity(traced.points.len());
    let mut psi_prev = psi0;
    for pt in &traced.points {
        let a = prob
            .cusp_coefficient(&pt.x, pt.p, &psi_prev)
            .map(|(a, psi)| {
                psi_prev.clone_from(&psi);
                a
            });
        psis.push(psi_prev.clone());
        let (d1, d2) = (pt.tangent[n], pt.tangent[n - 1]);
        let norm = d1.hypot(d2);
        points.push(FoldPoint {
            p1: pt.p,
            p2: pt.x[2 * m],
            x: pt.x[..m].to_vec(),
            null_vector: pt.x[m..2 * m].to_vec(),
            amplitude: pt.amplitude,
            cusp_coefficient: a,
            direction: if norm > 0.0 {
                [d1 / norm, d2 / norm]
            } else {
                [0.0, 0.0]
            },
            residual_norm: pt.residual_norm,
        });
    }
    let mut special = Vec::new();
    for (k, pair) in traced.points.windows(2).enumerate() {
        let (Some(fa), Some(fb)) = (points[k].cusp_coefficient, points[k + 1].cusp_coefficient)
        else {
            continue;
        };
        if fa * fb >= 0.0 {
            continue;
        }
        let zero = refine_zero(
            &mut prob,
            &pair[0],
            &pair[1],
            (fa, fb),
            settings,
            &traced.weights,
            |p, z| p.cusp_coefficient(&z[..n], z[n], &psis[k]).map(|(a, _)| a),
        );
        special.push(SpecialPoint::Cusp {
            p1: zero.z[n],
            p2: zero.z[n - 1],
            amplitude: prob.amplitude(&zero.z[..n]),
            refined: zero.refined,
        });
    }
    special.extend(turning_points_p1(&traced, n));
    special.extend(turning_points_p2(&mut prob, &traced, settings));
    special.extend(traced.exit.clone());
    Ok(FoldCurve {
        points,
        special,
        stop: traced.stop,
    })
}

/// The fold of `problem`'s branch in p₂ at fixed p₁: the fold system R = 0, R_x φ = 0,
/// φᵀφ = 1 solved for (x, φ, p₂) by damped Newton (`settings.continuation.corrector`) from
/// the guess (`x`, `null_vector`, `p2`), e.g. a predictor along a fold curve that is followed
/// by natural continuation in p₁ (where the problem is not smooth enough for pseudo-arclength
/// steps). Without a `null_vector` the guess's is the smallest right singular vector of R_x.
///
/// The returned point's `cusp_coefficient` a = ψᵀR_xx[φ, φ] has the sign convention
/// ψᵀ∂R/∂p₂ > 0 (nonzero at a fold that is crossed transversally by p₂), so that a is
/// comparable between points corrected independently; `direction` is [0, 0] (no tangent is
/// formed). The problem is left at the p₂ of the last evaluation.
pub fn fold_at<P: Problem + SecondParameter>(
    problem: &mut P,
    x: &[f64],
    null_vector: Option<&[f64]>,
    p1: f64,
    p2: f64,
    settings: &CurveSettings,
) -> Result<FoldPoint, TwoParamError> {
    let m = problem.dim();
    if x.len() != m || null_vector.is_some_and(|v| v.len() != m) {
        return Err(TwoParamError::Dimension {
            system: m,
            given: x.len(),
        });
    }
    problem.set_second_parameter(p2);
    let mut rx = Mat::zeros(m, m);
    let mut jp = vec![0.0; m];
    let phi = match null_vector {
        Some(v) => {
            let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            if !(norm > 0.0 && norm.is_finite()) {
                return Err(TwoParamError::InvalidSettings(
                    "the null vector of a fold guess must be finite and nonzero",
                ));
            }
            v.iter().map(|a| a / norm).collect()
        }
        None => {
            problem.jacobian(x, p1, rx.as_mut(), &mut jp);
            crate::hopf_curve::null_vector(rx.as_ref())?.0
        }
    };
    let mut u = x.to_vec();
    u.extend_from_slice(&phi);
    u.push(p2);
    let mut prob = FoldProblem {
        problem,
        m,
        step: settings.derivative_step,
        rel: settings.parameter_step,
        rx,
        mphi: Mat::zeros(m, m),
        jp,
        fixed_p1: true,
    };
    let n = 2 * m + 1;
    // Newton's closures share the fold problem.
    let cell = std::cell::RefCell::new(&mut prob);
    let mut scratch = vec![0.0; n];
    let report = newton(
        &mut u,
        &settings.continuation.corrector,
        |u, r| cell.borrow_mut().residual(u, p1, r),
        |u, j| cell.borrow_mut().jacobian(u, p1, j, &mut scratch),
    )
    .map_err(|source| TwoParamError::Corrector { p1, source })?;
    let prob = cell.into_inner();
    // ∂R/∂p₂ at the fold, the border that fixes the sign of ψ.
    let h2 = prob.rel * (1.0 + u[2 * m].abs());
    let (mut rp, mut rm) = (vec![0.0; m], vec![0.0; m]);
    prob.problem.set_second_parameter(u[2 * m] + h2);
    prob.problem.residual(&u[..m], p1, &mut rp);
    prob.problem.set_second_parameter(u[2 * m] - h2);
    prob.problem.residual(&u[..m], p1, &mut rm);
    let r_p2: Vec<f64> = rp
        .iter()
        .zip(&rm)
        .map(|(a, b)| (a - b) / (2.0 * h2))
        .collect();
    let a = prob.cusp_coefficient(&u, p1, &r_p2).map(|(a, _)| a);
    prob.problem.set_second_parameter(u[2 * m]);
    let amplitude = prob.problem.amplitude(&u[..m]);
    Ok(FoldPoint {
        p1,
        p2: u[2 * m],
        x: u[..m].to_vec(),
        null_vector: u[m..2 * m].to_vec(),
        amplitude,
        cusp_coefficient: a,
        direction: [0.0, 0.0],
        residual_norm: report.residual_norm,
    })
}
