//! Starting an LCO branch at a Hopf point (spec §6.4).
//!
//! At a Hopf point (y*, p_H) the linearisation A⁻¹∂f/∂y has eigenvalues ±iω_H with
//! eigenvector φ. Cycles born there are, to first order in their amplitude ε,
//! y = y* + ε Re(φ e^{iωt}) = y* + ε (Re φ cos ωt − Im φ sin ωt), with ω = ω_H and
//! p − p_H = O(ε²). So the branch's tangent at ε = 0 is pure first harmonic with dp = dω = 0;
//! starting the continuation from ε > 0 with that tangent leaves the equilibria (a = b = 0,
//! where ω is undetermined) and works equally when the branch is vertical (dp/ds ≡ 0 on the
//! linear part of the wing's branch).

use faer::Mat;
use num_complex::Complex64;

use crate::continuation::{Start, StartDirection};
use crate::hb::{factor_mass, AutonomousHb, HbSystem, PhaseCondition};

/// A Hopf point: the equilibrium, the parameter, the frequency and the critical eigenvector
/// where a pair of eigenvalues crosses the imaginary axis.
#[derive(Debug, Clone, PartialEq)]
pub struct HopfPoint {
    /// Equilibrium y* at the Hopf point.
    pub y: Vec<f64>,
    /// Parameter at the Hopf point.
    pub p: f64,
    /// ω_H > 0.
    pub omega: f64,
    /// Eigenvector of A⁻¹∂f/∂y for the eigenvalue iω_H (any scaling and phase).
    pub phi: Vec<Complex64>,
}

/// Why the critical eigenpair or the Hopf start could not be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HopfError {
    /// The Hopf data do not match the system's number of states.
    #[error("dimension mismatch: system has {system} states, Hopf data has y: {y}, φ: {phi}")]
    Dimension {
        /// States of the system.
        system: usize,
        /// Length of y.
        y: usize,
        /// Length of φ.
        phi: usize,
    },
    /// The mass matrix A(p) cannot be factored.
    #[error("the mass matrix A(p) is singular at p = {p:.6e}")]
    SingularMass {
        /// The parameter.
        p: f64,
    },
    /// The eigenvalue solver did not converge.
    #[error("eigen-decomposition failed")]
    Eigen,
    /// Every eigenvalue is real: there is no oscillatory mode to start from.
    #[error("no eigenvalue with positive imaginary part at p = {p:.6e}")]
    NoOscillatoryMode {
        /// The parameter.
        p: f64,
    },
    /// The given (iω, φ) is not an eigenpair of A⁻¹∂f/∂y.
    #[error("not an eigenpair: ‖(A⁻¹J − iω)φ‖ / (‖A⁻¹J‖ ‖φ‖) = {relative_residual:.3e}")]
    NotEigenpair {
        /// ‖(A⁻¹J − iω)φ‖ / (‖A⁻¹J‖ ‖φ‖).
        relative_residual: f64,
    },
    /// Invalid start data (the text says which).
    #[error("invalid Hopf start: {0}")]
    Invalid(&'static str),
    /// The phase condition pins a component that the critical mode does not move.
    #[error("the phase condition's component {component} does not move in the critical mode (|φ_i| / ‖φ‖ = {ratio:.3e}); choose another component")]
    PhaseComponentInactive {
        /// The pinned component i.
        component: usize,
        /// |φ_i| / ‖φ‖.
        ratio: f64,
    },
}

/// B = A(p)⁻¹ ∂f/∂y(y, p).
fn linearisation<S: HbSystem>(system: &mut S, y: &[f64], p: f64) -> Result<Mat<f64>, HopfError> {
    let n = system.dim();
    let mut a = Mat::zeros(n, n);
    system.mass(p, a.as_mut());
    let mut b = Mat::zeros(n, n);
    system.jacobian(y, p, b.as_mut());
    let mut lu = factor_mass(a.as_ref()).ok_or(HopfError::SingularMass { p })?;
    lu.solve_in_place(b.as_mut())
        .map_err(|_| HopfError::SingularMass { p })?;
    Ok(b)
}

/// The eigenvalue of A⁻¹∂f/∂y with Im λ > 0 closest to the imaginary axis, and its
/// eigenvector: the critical mode when (y, p) is (near) a Hopf point.
pub fn critical_eigenpair<S: HbSystem>(
    system: &mut S,
    y: &[f64],
    p: f64,
) -> Result<(Complex64, Vec<Complex64>), HopfError> {
    oscillatory_pair_minimising(system, y, p, |l| l.re.abs())
}

/// The eigenvalue of A⁻¹∂f/∂y with Im λ > 0 nearest the point iω of the imaginary axis,
/// and its eigenvector: the mode a caller has already identified by its frequency ω (rad/s),
/// e.g. the flutter mode of a sweep. Unlike [`critical_eigenpair`] it is not misled by an
/// undamped, uncoupled mode that sits on the imaginary axis at every p (such a mode has
/// Re λ = 0 but never crosses: it is no Hopf point).
pub fn eigenpair_near<S: HbSystem>(
    system: &mut S,
    y: &[f64],
    p: f64,
    omega: f64,
) -> Result<(Complex64, Vec<Complex64>), HopfError> {
    if !omega.is_finite() {
        return Err(HopfError::Invalid("target frequency must be finite"));
    }
    let target = Complex64::new(0.0, omega);
    oscillatory_pair_minimising(system, y, p, |l| (l - target).norm())
}

/// The eigenpair of A⁻¹∂f/∂y with Im λ > 0 (beyond round-off of the spectrum's size) that
/// minimises `score(λ)`; the first such on ties.
fn oscillatory_pair_minimising<S: HbSystem>(
    system: &mut S,
    y: &[f64],
    p: f64,
    score: impl Fn(Complex64) -> f64,
) -> Result<(Complex64, Vec<Complex64>), HopfError> {
    let n = system.dim();
    if y.len() != n {
        return Err(HopfError::Dimension {
            system: n,
            y: y.len(),
            phi: 0,
        });
    }
    let b = linearisation(system, y, p)?;
    let eig = b.eigen().map_err(|_| HopfError::Eigen)?;
    let s = eig.S();
    let scale = (0..n).fold(0.0_f64, |m, i| m.max(s[i].norm()));
    let i = (0..n)
        .filter(|&i| s[i].im > 1e-12 * scale.max(f64::MIN_POSITIVE))
        .min_by(|&i, &j| score(s[i]).total_cmp(&score(s[j])))
        .ok_or(HopfError::NoOscillatoryMode { p })?;
    let u = eig.U();
    Ok((s[i], (0..n).map(|r| u[(r, i)]).collect()))
}

/// Initial HB point (coefficients and ω) at amplitude `eps` and the continuation start
/// that leaves the Hopf point along the LCO branch.
///
/// φ is scaled to unit Euclidean norm, so `eps` is the amplitude of the state vector
/// (RMS about the mean ε/√2), and rotated so that the HB phase condition holds exactly.
/// The tangent is the first-harmonic direction with dω = dp = 0 (exact at ε = 0).
pub fn hopf_start<S: HbSystem>(
    hb: &mut AutonomousHb<S>,
    hopf: &HopfPoint,
    eps: f64,
) -> Result<Start, HopfError> {
    let l = hb.layout();
    let n = l.n;
    if hopf.y.len() != n || hopf.phi.len() != n {
        return Err(HopfError::Dimension {
            system: n,
            y: hopf.y.len(),
            phi: hopf.phi.len(),
        });
    }
    if !(eps > 0.0 && eps.is_finite()) {
        return Err(HopfError::Invalid("eps must be positive and finite"));
    }
    if !(hopf.omega > 0.0 && hopf.omega.is_finite()) {
        return Err(HopfError::Invalid("omega must be positive and finite"));
    }
    // Check (A⁻¹J − iω)φ = 0 so that a wrong vector fails loudly, not as a stuck corrector.
    let b = linearisation(hb.system_mut(), &hopf.y, hopf.p)?;
    let norm_phi = hopf.phi.iter().map(|c| c.norm_sqr()).sum::<f64>().sqrt();
    if !(norm_phi > 0.0 && norm_phi.is_finite()) {
        return Err(HopfError::Invalid(
            "eigenvector must be finite and non-zero",
        ));
    }
    let norm_b = (0..n)
        .flat_map(|r| (0..n).map(move |c| (r, c)))
        .map(|(r, c)| b[(r, c)] * b[(r, c)])
        .sum::<f64>()
        .sqrt()
        .max(hopf.omega);
    let mut res = 0.0;
    for r in 0..n {
        let mut v = -Complex64::new(0.0, hopf.omega) * hopf.phi[r];
        for c in 0..n {
            v += b[(r, c)] * hopf.phi[c];
        }
        res += v.norm_sqr();
    }
    let relative_residual = res.sqrt() / (norm_b * norm_phi);
    if relative_residual > 1e-6 {
        return Err(HopfError::NotEigenpair { relative_residual });
    }

    // Unit norm, then the rotation e^{iα} that satisfies the phase condition.
    let mut phi: Vec<Complex64> = hopf.phi.iter().map(|c| c / norm_phi).collect();
    let rot = match hb.settings().phase {
        PhaseCondition::Cosine { component } | PhaseCondition::Sine { component } => {
            let pc = phi[component];
            let ratio = pc.norm();
            if ratio < 1e-8 {
                return Err(HopfError::PhaseComponentInactive { component, ratio });
            }
            let to_real = pc.conj() / ratio;
            if matches!(hb.settings().phase, PhaseCondition::Cosine { .. }) {
                // a₁ = ε Re(φ_i) = 0: make φ_i purely imaginary.
                Complex64::new(0.0, 1.0) * to_real
            } else {
                // b₁ = −ε Im(φ_i) = 0: make φ_i real.
                to_real
            }
        }
        PhaseCondition::Integral => Complex64::new(1.0, 0.0),
    };
    phi.iter_mut().for_each(|c| *c *= rot);

    let len = l.coeff_len();
    let mut x = vec![0.0; len + 1];
    let mut tangent = vec![0.0; len + 2];
    for i in 0..n {
        x[l.mean_index(i)] = hopf.y[i];
        x[l.cos_index(1, i)] = eps * phi[i].re;
        x[l.sin_index(1, i)] = -eps * phi[i].im;
        tangent[l.cos_index(1, i)] = phi[i].re;
        tangent[l.sin_index(1, i)] = -phi[i].im;
    }
    x[len] = hopf.omega;
    hb.set_phase_reference(&x);
    Ok(Start {
        x,
        p: hopf.p,
        direction: StartDirection::Tangent(tangent),
    })
}
