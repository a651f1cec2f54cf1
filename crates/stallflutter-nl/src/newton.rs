//! Damped Newton–Raphson with a backtracking line search.
//!
//! The residual may be continuous but not C¹ (stall breakpoints), so full steps that fail the
//! descent tests (see [`newton_solve`]) are halved until they pass, down to `min_damping`.

use crate::lu::DenseLu;
use faer::{Mat, MatMut};

/// Tolerances and work bound of damped Newton ([`newton`], [`newton_solve`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct NewtonSettings {
    /// Converged when ‖r‖∞ ≤ `abs_tol` (in the residual's units)...
    pub abs_tol: f64,
    /// ...and the last step satisfies ‖Δx‖∞ ≤ `step_tol` · (1 + ‖x‖∞).
    pub step_tol: f64,
    /// Bound on the iterations: past it the solve fails with its residual.
    pub max_iterations: usize,
    /// Smallest line-search factor before the solve is declared stuck.
    pub min_damping: f64,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            abs_tol: 1e-10,
            step_tol: 1e-10,
            max_iterations: 50,
            min_damping: 1.0 / 1024.0,
        }
    }
}

/// How a converged Newton solve went.
#[derive(Debug, Clone, PartialEq)]
pub struct NewtonReport {
    /// Iterations used.
    pub iterations: usize,
    /// ‖r‖∞ at the solution.
    pub residual_norm: f64,
}

/// Why a Newton solve stopped without converging; each says where, with its residual.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NewtonError {
    /// The iteration bound was reached.
    #[error(
        "Newton did not converge in {iterations} iterations: residual ‖r‖∞ = {residual_norm:.3e}"
    )]
    MaxIterations {
        /// Iterations made.
        iterations: usize,
        /// ‖r‖∞ at the last iterate.
        residual_norm: f64,
    },
    /// The line search found no decrease down to `min_damping`.
    #[error("Newton line search stalled at iteration {iteration}: residual ‖r‖∞ = {residual_norm:.3e} (no descent along the Newton direction)")]
    Stalled {
        /// Iteration where it stalled.
        iteration: usize,
        /// ‖r‖∞ there.
        residual_norm: f64,
    },
    /// The Jacobian could not be factored (singular or non-finite).
    #[error("Newton hit a singular or non-finite Jacobian at iteration {iteration}: residual ‖r‖∞ = {residual_norm:.3e}")]
    Singular {
        /// Iteration where it happened.
        iteration: usize,
        /// ‖r‖∞ there.
        residual_norm: f64,
    },
    /// The residual came out NaN or infinite.
    #[error("the residual is not finite at iteration {iteration}")]
    NonFinite {
        /// Iteration where it happened.
        iteration: usize,
    },
    /// The system, the unknowns and the workspace disagree in size.
    #[error("dimension mismatch: system has {system} equations, {unknowns} unknowns given, workspace sized for {workspace}")]
    Dimension {
        /// Equations of the system.
        system: usize,
        /// Length of the unknowns.
        unknowns: usize,
        /// Size of the workspace.
        workspace: usize,
    },
}

impl NewtonError {
    /// ‖r‖∞ where the solve stopped (NaN where there is none).
    pub fn residual_norm(&self) -> f64 {
        match self {
            NewtonError::MaxIterations { residual_norm, .. }
            | NewtonError::Stalled { residual_norm, .. }
            | NewtonError::Singular { residual_norm, .. } => *residual_norm,
            NewtonError::NonFinite { .. } | NewtonError::Dimension { .. } => f64::NAN,
        }
    }
}

/// max |vᵢ|, NaN if any entry is NaN (`f64::max` alone would drop NaNs and let a broken
/// residual pass as converged).
pub fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| {
        if x.is_nan() || m.is_nan() {
            f64::NAN
        } else {
            m.max(x.abs())
        }
    })
}

fn norm2_sq(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

/// A square nonlinear system r(x) = 0 for [`newton_solve`].
pub trait NewtonSystem {
    /// Number of equations and unknowns n.
    fn dim(&self) -> usize;
    /// Write r(x). Non-finite entries mark x as outside the model's domain.
    fn residual(&mut self, x: &[f64], r: &mut [f64]);
    /// Write ∂r/∂x (every entry: the matrix is not cleared beforehand).
    fn jacobian(&mut self, x: &[f64], jac: MatMut<'_, f64>);
}

/// Preallocated storage for [`newton_solve`], so repeated solves (continuation correctors)
/// do not allocate.
#[derive(Debug)]
pub struct NewtonWorkspace {
    r: Vec<f64>,
    trial: Vec<f64>,
    r_trial: Vec<f64>,
    dx: Vec<f64>,
    dx_bar: Vec<f64>,
    jac: Mat<f64>,
    lu: DenseLu,
}

impl NewtonWorkspace {
    /// Buffers for systems of `n` equations.
    pub fn new(n: usize) -> Self {
        NewtonWorkspace {
            r: vec![0.0; n],
            trial: vec![0.0; n],
            r_trial: vec![0.0; n],
            dx: vec![0.0; n],
            dx_bar: vec![0.0; n],
            jac: Mat::zeros(n, n),
            lu: DenseLu::new(n),
        }
    }

    /// The size n it was made for.
    pub fn dim(&self) -> usize {
        self.r.len()
    }

    /// The residual at the last iterate of the last solve.
    pub fn residual(&self) -> &[f64] {
        &self.r
    }
}

struct FnSystem<R, J> {
    n: usize,
    residual: R,
    jacobian: J,
}

impl<R, J> NewtonSystem for FnSystem<R, J>
where
    R: FnMut(&[f64], &mut [f64]),
    J: FnMut(&[f64], MatMut<'_, f64>),
{
    fn dim(&self) -> usize {
        self.n
    }
    fn residual(&mut self, x: &[f64], r: &mut [f64]) {
        (self.residual)(x, r)
    }
    fn jacobian(&mut self, x: &[f64], jac: MatMut<'_, f64>) {
        (self.jacobian)(x, jac)
    }
}

/// Solve r(x) = 0 from `x` (updated in place).
///
/// `residual(x, r)` writes r(x); `jacobian(x, J)` writes ∂r/∂x.
pub fn newton(
    x: &mut [f64],
    settings: &NewtonSettings,
    residual: impl FnMut(&[f64], &mut [f64]),
    jacobian: impl FnMut(&[f64], MatMut<'_, f64>),
) -> Result<NewtonReport, NewtonError> {
    let n = x.len();
    let mut system = FnSystem {
        n,
        residual,
        jacobian,
    };
    newton_solve(&mut system, x, settings, &mut NewtonWorkspace::new(n))
}

/// Solve `system` = 0 from `x` (updated in place) without allocating.
///
/// A damping factor λ is accepted when either ‖r‖² decreases (Armijo) or the simplified
/// Newton correction J(x)⁻¹ r(x + λΔx) is shorter than (1 − λ/4)‖Δx‖ (Deuflhard's natural
/// monotonicity test). The second, affine-invariant test lets Newton follow curved valleys in
/// which ‖r‖ must rise before it falls (a pure ‖r‖² merit crawls there with tiny steps).
pub fn newton_solve<S: NewtonSystem + ?Sized>(
    system: &mut S,
    x: &mut [f64],
    settings: &NewtonSettings,
    ws: &mut NewtonWorkspace,
) -> Result<NewtonReport, NewtonError> {
    let n = x.len();
    if system.dim() != n || ws.dim() != n {
        return Err(NewtonError::Dimension {
            system: system.dim(),
            unknowns: n,
            workspace: ws.dim(),
        });
    }
    let NewtonWorkspace {
        r,
        trial,
        r_trial,
        dx,
        dx_bar,
        jac,
        lu,
    } = ws;
    system.residual(x, r);
    let mut rn = norm_inf(r);
    if !rn.is_finite() {
        return Err(NewtonError::NonFinite { iteration: 0 });
    }
    let mut last_step = f64::INFINITY;
    for it in 0..settings.max_iterations {
        if rn <= settings.abs_tol && last_step <= settings.step_tol * (1.0 + norm_inf(x)) {
            return Ok(NewtonReport {
                iterations: it,
                residual_norm: rn,
            });
        }
        system.jacobian(x, jac.as_mut());
        let singular = NewtonError::Singular {
            iteration: it,
            residual_norm: rn,
        };
        if lu.factor(jac.as_ref()).is_err() {
            return Err(singular);
        }
        for i in 0..n {
            dx[i] = -r[i];
        }
        if lu.solve_vec(dx).is_err() || dx.iter().any(|v| !v.is_finite()) {
            return Err(singular);
        }
        let dx_norm = norm2_sq(dx).sqrt();
        let dx_inf = norm_inf(dx);
        let merit = norm2_sq(r);
        let mut lambda = 1.0;
        loop {
            for i in 0..n {
                trial[i] = x[i] + lambda * dx[i];
            }
            system.residual(trial, r_trial);
            let m_trial = norm2_sq(r_trial);
            if m_trial.is_finite() {
                // Armijo-type sufficient decrease on ‖r‖² (slope −2‖r‖² along the Newton step).
                if m_trial <= (1.0 - 1e-4 * lambda) * merit {
                    break;
                }
                for i in 0..n {
                    dx_bar[i] = -r_trial[i];
                }
                if lu.solve_vec(dx_bar).is_ok()
                    && norm2_sq(dx_bar).sqrt() <= (1.0 - 0.25 * lambda) * dx_norm
                {
                    break;
                }
                // A step already below round-off of x cannot reduce r further: accept it.
                if lambda * dx_inf <= 1e-14 * (1.0 + norm_inf(x)) {
                    break;
                }
            }
            lambda *= 0.5;
            if lambda < settings.min_damping {
                return Err(NewtonError::Stalled {
                    iteration: it,
                    residual_norm: rn,
                });
            }
        }
        last_step = lambda * dx_inf;
        x.copy_from_slice(trial);
        r.copy_from_slice(r_trial);
        rn = norm_inf(r);
    }
    if rn <= settings.abs_tol {
        return Ok(NewtonReport {
            iterations: settings.max_iterations,
            residual_norm: rn,
        });
    }
    Err(NewtonError::MaxIterations {
        iterations: settings.max_iterations,
        residual_norm: rn,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock's gradient system has the unique root (1, 1); Newton with line search
    /// reaches it from the classic start (−1.2, 1).
    #[test]
    fn finds_rosenbrock_stationary_point() {
        let mut x = vec![-1.2, 1.0];
        let rep = newton(
            &mut x,
            &NewtonSettings::default(),
            |x, r| {
                r[0] = -2.0 * (1.0 - x[0]) - 400.0 * x[0] * (x[1] - x[0] * x[0]);
                r[1] = 200.0 * (x[1] - x[0] * x[0]);
            },
            |x, mut j| {
                j[(0, 0)] = 2.0 - 400.0 * (x[1] - 3.0 * x[0] * x[0]);
                j[(0, 1)] = -400.0 * x[0];
                j[(1, 0)] = -400.0 * x[0];
                j[(1, 1)] = 200.0;
            },
        )
        .unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-10 && (x[1] - 1.0).abs() < 1e-10,
            "{x:?}"
        );
        assert!(rep.residual_norm < 1e-10);
    }

    /// x² + 1 = 0 has no real root: the error says so with the residual, no panic.
    #[test]
    fn reports_failure_with_residual() {
        let mut x = vec![0.3];
        let err = newton(
            &mut x,
            &NewtonSettings::default(),
            |x, r| r[0] = x[0] * x[0] + 1.0,
            |x, mut j| j[(0, 0)] = 2.0 * x[0],
        )
        .unwrap_err();
        assert!(err.residual_norm() >= 1.0, "{err}");
    }
}
