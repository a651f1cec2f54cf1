//! The assembled aeroelastic model (spec §5): A(U) ẏ = f(y; U, θ0) with
//! y = [X, Ẋ, strip states] and A = blockdiag(I, M − M_a, I).
//!
//! Every analysis (statics, flutter, harmonic balance, time marching) uses this one type; none
//! re-derives the physics. The strip kinematics are those of spec §4.1, the loads §4.6; the
//! per-strip ONERA equations come from [`crate::aero`], the structure from [`crate::structure`].

use crate::aero::{AeroParams, StripJacobian, JAC_COLS};
use crate::case::{Case, StallModel};
use crate::nl::floquet::SparseRows;
use crate::structure::{Structure, StructureError};
use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, MatMut};

/// One aerodynamic strip: centre, width and the shape functions there.
#[derive(Debug, Clone)]
pub struct Strip {
    pub y: f64,
    pub width: f64,
    /// Ψ_j(y) for j < max(nv, nw).
    pub psi: Vec<f64>,
    /// Θ_j(y) for j < nφ.
    pub theta: Vec<f64>,
    /// Row n_i with V_n = n_i · Ẋ (spec §4.1; e_α per `aero.angle_reference`).
    pub normal: Vec<f64>,
    /// Row t_i with φ = t_i · X.
    pub twist: Vec<f64>,
    /// Generalised force per unit lift per unit span (strip rule, spec §4.6): L sin θ0 Ψ_j Δy on
    /// V, L cos θ0 Ψ_j Δy on W.
    pub lift_load: Vec<f64>,
    /// Generalised force per unit moment about the EA: Θ_j Δy on Φ.
    pub moment_load: Vec<f64>,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Kinematics of one strip (spec §4.1).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StripKinematics {
    /// Elastic twist φ.
    pub phi: f64,
    /// φ̇ = θ̇.
    pub phi_dot: f64,
    /// Normal velocity of the reference point V_n.
    pub v_normal: f64,
    /// Angle of attack α = θ0 + φ − V_n/U.
    pub alpha: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Structure(#[from] StructureError),
    #[error("airspeed U = {0} m/s: the aeroelastic model is defined for U > 0 (use `modes` for the wing in vacuo)")]
    Speed(f64),
    #[error("the effective mass matrix M − M_a is singular at U = {0} m/s")]
    SingularMass(f64),
}

/// The wing at one airspeed.
#[derive(Debug, Clone)]
pub struct Model {
    pub case: Case,
    pub structure: Structure,
    pub aero: AeroParams,
    /// Airspeed U (m/s).
    pub speed: f64,
    pub root_angle: f64,
    pub strips: Vec<Strip>,
    /// Aerodynamic mass M_a (spec §4.5): Q_aero = Q_rest(y) + M_a Ẍ.
    pub aero_mass: Mat<f64>,
    /// (M − M_a)⁻¹.
    mass_eff_inv: Mat<f64>,
    /// Row-major copies of C and (M − M_a)⁻¹ for the right-hand side's matrix–vector products
    /// (plain slices vectorise; indexed `Mat` access is bounds-checked).
    damping_rows: Vec<f64>,
    mass_eff_inv_rows: Vec<f64>,
    /// Dynamic pressure q = ½ρU².
    pub q: f64,
    /// τ_r = b/U.
    pub tau: f64,
    chord: f64,
}

/// Scratch space for the right-hand side (no allocation in the hot loop).
#[derive(Debug, Clone)]
pub struct Workspace {
    force: Vec<f64>,
    elastic: Vec<f64>,
    jac: StripJacobian,
}

/// Scratch space for [`Model::explicit_jacobian_rows`].
#[derive(Debug, Clone)]
pub struct JacobianScratch {
    /// K_t (n × n).
    kt: Mat<f64>,
    /// The Ẋ rows of ∂f/∂y before A⁻¹, row-major n × dim.
    force_rows: Vec<f64>,
    /// One row of J (and a strip's −n/U).
    accel: Vec<f64>,
    /// Per strip: ∂(strip rates, coefficients)/∂[α, φ̇, states].
    strips: Vec<StripJacobian>,
}

impl Model {
    pub fn new(case: &Case, speed: f64) -> Result<Model, ModelError> {
        let structure = Structure::new(case)?;
        Model::with_structure(case, structure, speed)
    }

    /// Build the model re-using an already assembled structure (speed sweeps).
    pub fn with_structure(
        case: &Case,
        structure: Structure,
        speed: f64,
    ) -> Result<Model, ModelError> {
        if !(speed > 0.0 && speed.is_finite()) {
            return Err(ModelError::Speed(speed));
        }
        let aero = AeroParams::new(case);
        let l = case.wing.span;
        let ns = case.aero.strips;
        let width = l / ns as f64;
        let n = structure.n();
        let (sn, cs) = case.root_angle().sin_cos();
        let strips: Vec<Strip> = (0..ns)
            .map(|i| {
                let y = (i as f64 + 0.5) * width;
                let psi = structure.bending_values(y);
                let theta = structure.torsion_values(y);
                let (mut normal, mut twist) = (vec![0.0; n], vec![0.0; n]);
                let (mut lift_load, mut moment_load) = (vec![0.0; n], vec![0.0; n]);
                for j in 0..structure.nv {
                    normal[structure.v_index(j)] = sn * psi[j];
                    lift_load[structure.v_index(j)] = sn * psi[j] * width;
                }
                for j in 0..structure.nw {
                    normal[structure.w_index(j)] = cs * psi[j];
                    lift_load[structure.w_index(j)] = cs * psi[j] * width;
                }
                for j in 0..structure.nphi {
                    let k = structure.phi_index(j);
                    normal[k] = aero.e_alpha * cs * theta[j];
                    twist[k] = theta[j];
                    moment_load[k] = theta[j] * width;
                }
                Strip {
                    y,
                    width,
                    psi,
                    theta,
                    normal,
                    twist,
                    lift_load,
                    moment_load,
                }
            })
            .collect();
        let rho = case.environment.air_density;
        let chord = case.wing.chord;
        let b = 0.5 * chord;
        let mut m = Model {
            case: case.clone(),
            root_angle: case.root_angle(),
            aero,
            speed,
            strips,
            aero_mass: Mat::zeros(structure.n(), structure.n()),
            mass_eff_inv: Mat::zeros(structure.n(), structure.n()),
            damping_rows: Vec::new(),
            mass_eff_inv_rows: Vec::new(),
            q: 0.5 * rho * speed * speed,
            tau: b / speed,
            chord,
            structure,
        };
        m.aero_mass = m.assemble_aero_mass();
        let eff = &m.structure.mass - &m.aero_mass;
        let inv = eff.partial_piv_lu().inverse();
        if (0..inv.nrows()).any(|i| (0..inv.ncols()).any(|j| !inv[(i, j)].is_finite())) {
            return Err(ModelError::SingularMass(speed));
        }
        let rows = |a: &Mat<f64>| {
            (0..a.nrows())
                .flat_map(|r| (0..a.ncols()).map(move |c| a[(r, c)]))
                .collect::<Vec<f64>>()
        };
        m.damping_rows = rows(&m.structure.damping);
        m.mass_eff_inv_rows = rows(&inv);
        m.mass_eff_inv = inv;
        Ok(m)
    }

    /// Change the airspeed in place: only q and τ depend on U (M_a does not, spec §4.5).
    pub fn set_speed(&mut self, speed: f64) -> Result<(), ModelError> {
        if !(speed > 0.0 && speed.is_finite()) {
            return Err(ModelError::Speed(speed));
        }
        let rho = self.case.environment.air_density;
        self.speed = speed;
        self.q = 0.5 * rho * speed * speed;
        self.tau = 0.5 * self.chord / speed;
        Ok(())
    }

    /// The same wing at another airspeed (structure re-used).
    pub fn at_speed(&self, speed: f64) -> Result<Model, ModelError> {
        let mut m = self.clone();
        m.set_speed(speed)?;
        Ok(m)
    }

    /// Structural coordinates n_s.
    pub fn n(&self) -> usize {
        self.structure.n()
    }

    /// Aerodynamic states per strip.
    pub fn ns(&self) -> usize {
        self.aero.states_per_strip()
    }

    /// Size of the state y = [X, Ẋ, strip states].
    pub fn dim(&self) -> usize {
        2 * self.n() + self.ns() * self.strips.len()
    }

    /// Offset of strip `i`'s states in y.
    pub fn strip_offset(&self, i: usize) -> usize {
        2 * self.n() + i * self.ns()
    }

    pub fn workspace(&self) -> Workspace {
        Workspace {
            force: vec![0.0; self.n()],
            elastic: vec![0.0; self.n()],
            jac: StripJacobian::default(),
        }
    }

    pub fn mass_eff_inv(&self) -> &Mat<f64> {
        &self.mass_eff_inv
    }

    /// Row n_i with V_n = n_i · Ẋ (spec §4.1).
    pub fn normal_row(&self, s: &Strip, out: &mut [f64]) {
        out.copy_from_slice(&s.normal);
    }

    /// φ at a strip from X (or φ̇ from Ẋ).
    pub fn twist(&self, s: &Strip, x: &[f64]) -> f64 {
        dot(&s.twist, x)
    }

    /// Kinematics of strip `i` from X and Ẋ (spec §4.1).
    pub fn kinematics(&self, i: usize, x: &[f64], xd: &[f64]) -> StripKinematics {
        let s = &self.strips[i];
        let phi = dot(&s.twist, x);
        let phi_dot = dot(&s.twist, xd);
        let v_normal = dot(&s.normal, xd);
        StripKinematics {
            phi,
            phi_dot,
            v_normal,
            alpha: self.root_angle + phi - v_normal / self.speed,
        }
    }

    /// Add a strip's lift L and moment M_ea (per unit span) to the generalised forces
    /// (strip rule, spec §4.6).
    pub fn scatter_load(&self, s: &Strip, lift: f64, moment: f64, q_out: &mut [f64]) {
        for ((q, gl), gm) in q_out.iter_mut().zip(&s.lift_load).zip(&s.moment_load) {
            *q += lift * gl + moment * gm;
        }
    }

    /// M_a from the τ s α̇ and τ² k θ̈ terms (spec §4.5): with q c τ/U = ½ρcb and
    /// q c τ² = ½ρcb², L_acc = ½ρcb(−s_L V̇_n + b k_L φ̈) and
    /// M_acc = ½ρcb[c(−s_M V̇_n + b k_M φ̈) + e_q(−s_L V̇_n + b k_L φ̈)].
    fn assemble_aero_mass(&self) -> Mat<f64> {
        let n = self.n();
        let st = &self.structure;
        let rho = self.case.environment.air_density;
        let c = self.chord;
        let b = 0.5 * c;
        let e_q = self.aero.e_q;
        let (lift, mom) = (&self.aero.lift, &self.aero.moment);
        let mut ma = Mat::zeros(n, n);
        let mut nrow = vec![0.0; n];
        let mut trow = vec![0.0; n];
        let mut unit = vec![0.0; n];
        for s in &self.strips {
            self.normal_row(s, &mut nrow);
            trow.fill(0.0);
            for j in 0..st.nphi {
                trow[st.phi_index(j)] = s.theta[j];
            }
            for col in 0..n {
                let cl_acc = -lift.s * nrow[col] + b * lift.k * trow[col];
                let cm_acc = -mom.s * nrow[col] + b * mom.k * trow[col];
                let l_acc = 0.5 * rho * c * b * cl_acc;
                let m_acc = 0.5 * rho * c * b * (c * cm_acc + e_q * cl_acc);
                unit.fill(0.0);
                self.scatter_load(s, l_acc, m_acc, &mut unit);
                for row in 0..n {
                    ma[(row, col)] += unit[row];
                }
            }
        }
        ma
    }

    /// Lift and moment about the EA per unit span from the non-acceleration coefficient
    /// parts (spec §4.6): C_L,rest = τ s_L φ̇ + C_Lγ + C_L2, likewise C_M, and
    /// M_ea = q c (c C_M + e_q C_L1 + e_s C_L2).
    fn strip_loads(&self, phi_dot: f64, c: &crate::aero::StripCoeffs) -> (f64, f64) {
        let cl1 = self.tau * self.aero.lift.s * phi_dot + c.cl_gamma;
        let cm = self.tau * self.aero.moment.s * phi_dot + c.cm_gamma + c.cm2;
        let lift = self.q * self.chord * (cl1 + c.cl2);
        let moment =
            self.q * self.chord * (self.chord * cm + self.aero.e_q * cl1 + self.aero.e_s * c.cl2);
        (lift, moment)
    }

    /// f(y) of A ẏ = f(y) (spec §5). `gates[i]` = false holds strip i's stall off (onset delay,
    /// spec §4.7); `None` means every strip follows the static breakpoint.
    pub fn forces(&self, y: &[f64], gates: Option<&[bool]>, ws: &mut Workspace, f: &mut [f64]) {
        let n = self.n();
        let ns = self.ns();
        let (x, rest) = y.split_at(n);
        let (xd, aero_states) = rest.split_at(n);
        f[..n].copy_from_slice(xd);
        // Structural part of the Ẋ rows: F_g − C Ẋ − K X − f_nl(X).
        self.structure.elastic_force(x, &mut ws.elastic);
        let st = &self.structure;
        for (r, row) in self.damping_rows.chunks_exact(n).enumerate() {
            let cx: f64 = row.iter().zip(xd).map(|(a, b)| a * b).sum();
            ws.force[r] = st.gravity_force[r] - cx - ws.elastic[r];
        }
        for (i, s) in self.strips.iter().enumerate() {
            let k = self.kinematics(i, x, xd);
            let gate = gates.is_none_or(|g| g[i]);
            let off = i * ns;
            let coeffs = self.aero.strip_rhs(
                self.tau,
                k.alpha,
                k.phi_dot,
                gate,
                &aero_states[off..off + ns],
                &mut f[2 * n + off..2 * n + off + ns],
            );
            let (lift, moment) = self.strip_loads(k.phi_dot, &coeffs);
            self.scatter_load(s, lift, moment, &mut ws.force);
        }
        f[n..2 * n].copy_from_slice(&ws.force);
    }

    /// ẏ = A⁻¹ f(y): the explicit form the time integrator uses.
    pub fn rhs(&self, y: &[f64], gates: Option<&[bool]>, ws: &mut Workspace, dy: &mut [f64]) {
        self.forces(y, gates, ws, dy);
        let n = self.n();
        ws.force.copy_from_slice(&dy[n..2 * n]);
        for (r, row) in self.mass_eff_inv_rows.chunks_exact(n).enumerate() {
            dy[n + r] = row.iter().zip(&ws.force).map(|(a, b)| a * b).sum();
        }
    }

    /// ∂f/∂y (analytic) of A ẏ = f(y), written into `out` (dim × dim).
    pub fn jacobian(
        &self,
        y: &[f64],
        gates: Option<&[bool]>,
        ws: &mut Workspace,
        mut out: MatMut<'_, f64>,
    ) {
        let n = self.n();
        let ns = self.ns();
        let dim = self.dim();
        out.fill(0.0);
        let (x, rest) = y.split_at(n);
        let (xd, aero_states) = rest.split_at(n);
        for r in 0..n {
            out[(r, n + r)] = 1.0;
        }
        // −K_t and −C in the Ẋ rows.
        self.structure
            .tangent_stiffness(x, out.as_mut().submatrix_mut(n, 0, n, n));
        for r in 0..n {
            for c in 0..n {
                out[(n + r, c)] = -out[(n + r, c)];
                out[(n + r, n + c)] = -self.structure.damping[(r, c)];
            }
        }
        let st = &self.structure;
        // Scratch from the workspace: the Jacobian runs at every HB sample and Floquet step.
        let Workspace {
            force: dq,
            jac: strip_jac,
            ..
        } = ws;
        let mut dload = [[0.0f64; 2]; 14];
        for (i, s) in self.strips.iter().enumerate() {
            let k = self.kinematics(i, x, xd);
            let gate = gates.is_none_or(|g| g[i]);
            let off = i * ns;
            let states = &aero_states[off..off + ns];
            self.aero
                .strip_jacobian(self.tau, k.alpha, k.phi_dot, gate, states, strip_jac);
            let nrow = &s.normal;
            let jac = &*strip_jac;
            // Derivatives of (L, M_ea) w.r.t. [α, φ̇, states...] (spec §4.6).
            let qc = self.q * self.chord;
            let (e_q, e_s, c) = (self.aero.e_q, self.aero.e_s, self.chord);
            for v in 0..2 + ns {
                let dcl1 = jac.d_coeffs[0][v]
                    + if v == 1 {
                        self.tau * self.aero.lift.s
                    } else {
                        0.0
                    };
                let dcm = jac.d_coeffs[1][v]
                    + jac.d_coeffs[3][v]
                    + if v == 1 {
                        self.tau * self.aero.moment.s
                    } else {
                        0.0
                    };
                let dcl2 = jac.d_coeffs[2][v];
                dload[v] = [qc * (dcl1 + dcl2), qc * (c * dcm + e_q * dcl1 + e_s * dcl2)];
            }
            // Chain rule: α depends on Φ (via φ) and on Ẋ (via V_n); φ̇ on Φ̇.
            // Columns in X: dα/dΦ_j = Θ_j.
            for j in 0..st.nphi {
                let col = st.phi_index(j);
                let th = s.theta[j];
                dq.fill(0.0);
                self.scatter_load(s, dload[0][0] * th, dload[0][1] * th, dq);
                for r in 0..n {
                    out[(n + r, col)] += dq[r];
                }
                for a in 0..ns {
                    out[(2 * n + off + a, col)] += jac.d_state[a][0] * th;
                }
            }
            // Columns in Ẋ: dα/dẊ = −n_i/U, dφ̇/dΦ̇_j = Θ_j.
            for col in 0..n {
                let da = -nrow[col] / self.speed;
                let dpd = if col >= st.phi_index(0) {
                    s.theta[col - st.phi_index(0)]
                } else {
                    0.0
                };
                if da == 0.0 && dpd == 0.0 {
                    continue;
                }
                dq.fill(0.0);
                let dl = dload[0][0] * da + dload[1][0] * dpd;
                let dm = dload[0][1] * da + dload[1][1] * dpd;
                self.scatter_load(s, dl, dm, dq);
                for r in 0..n {
                    out[(n + r, n + col)] += dq[r];
                }
                for a in 0..ns {
                    out[(2 * n + off + a, n + col)] +=
                        jac.d_state[a][0] * da + jac.d_state[a][1] * dpd;
                }
            }
            // Columns in the strip's own states.
            for b in 0..ns {
                let col = 2 * n + off + b;
                dq.fill(0.0);
                self.scatter_load(s, dload[2 + b][0], dload[2 + b][1], dq);
                for r in 0..n {
                    out[(n + r, col)] += dq[r];
                }
                for a in 0..ns {
                    out[(2 * n + off + a, col)] = jac.d_state[a][2 + b];
                }
            }
        }
        debug_assert_eq!(out.nrows(), dim);
    }

    /// J = A⁻¹ ∂f/∂y: the linearised explicit system whose eigenvalues give flutter (§6.2).
    pub fn explicit_jacobian(&self, y: &[f64], gates: Option<&[bool]>) -> Mat<f64> {
        let dim = self.dim();
        let n = self.n();
        let mut ws = self.workspace();
        let mut jf = Mat::zeros(dim, dim);
        self.jacobian(y, gates, &mut ws, jf.as_mut());
        let rows = jf.as_ref().submatrix(n, 0, n, dim).to_owned();
        let scaled = &self.mass_eff_inv * &rows;
        jf.as_mut().submatrix_mut(n, 0, n, dim).copy_from(&scaled);
        jf
    }

    /// Scratch space for [`Model::explicit_jacobian_rows`].
    pub fn jacobian_scratch(&self) -> JacobianScratch {
        JacobianScratch {
            kt: Mat::zeros(self.n(), self.n()),
            force_rows: vec![0.0; self.n() * self.dim()],
            accel: vec![0.0; self.dim()],
            strips: vec![StripJacobian::default(); self.strips.len()],
        }
    }

    /// J = A⁻¹ ∂f/∂y (the matrix of [`Model::explicit_jacobian`]) by rows without its exact
    /// zeros, for repeated products with it (the monodromy integration, spec §6.4); allocates
    /// nothing once `scratch` and `out` have their sizes.
    ///
    /// The rows of X are [0 I 0]; the rows of Ẋ are dense (A⁻¹ mixes the generalised forces);
    /// a strip's rows touch X and Ẋ only through its α = θ0 + t·X − n·Ẋ/U and φ̇ = t·Ẋ
    /// (spec §4.1) and otherwise only its own states (spec §4.5): ≈ 400–500 of the 3844 entries
    /// of the built-in wing.
    pub fn explicit_jacobian_rows(
        &self,
        y: &[f64],
        gates: Option<&[bool]>,
        scratch: &mut JacobianScratch,
        out: &mut SparseRows,
    ) {
        let n = self.n();
        let ns = self.ns();
        let dim = self.dim();
        if out.ncols() != dim {
            *out = SparseRows::new(dim);
        }
        out.clear();
        if scratch.kt.nrows() != n
            || scratch.force_rows.len() != n * dim
            || scratch.accel.len() != dim
        {
            *scratch = self.jacobian_scratch();
        }
        scratch
            .strips
            .resize(self.strips.len(), StripJacobian::default());
        let JacobianScratch {
            kt,
            force_rows: fr,
            accel,
            strips: strip_jac,
        } = scratch;
        let (x, rest) = y.split_at(n);
        let (xd, aero_states) = rest.split_at(n);
        let u = self.speed;

        // Rows of X: Ẋ.
        for r in 0..n {
            out.push(n + r, 1.0);
            out.end_row();
        }

        // ∂f/∂y of the Ẋ rows (spec §5): −K_t, −C and the strip loads (spec §4.6).
        self.structure.tangent_stiffness(x, kt.as_mut());
        for (r, row) in fr.chunks_exact_mut(dim).enumerate() {
            row.fill(0.0);
            for c in 0..n {
                row[c] = -kt[(r, c)];
                row[n + c] = -self.damping_rows[r * n + c];
            }
        }
        let qc = self.q * self.chord;
        let (e_q, e_s, c) = (self.aero.e_q, self.aero.e_s, self.chord);
        for (i, s) in self.strips.iter().enumerate() {
            let k = self.kinematics(i, x, xd);
            let gate = gates.is_none_or(|g| g[i]);
            let off = i * ns;
            let jac = &mut strip_jac[i];
            self.aero.strip_jacobian(
                self.tau,
                k.alpha,
                k.phi_dot,
                gate,
                &aero_states[off..off + ns],
                jac,
            );
            // ∂(L, M_ea)/∂[α, φ̇, states] (spec §4.6), as in `jacobian`.
            let mut dload = [[0.0f64; 2]; JAC_COLS];
            for (v, d) in dload.iter_mut().enumerate().take(2 + ns) {
                let dcl1 = jac.d_coeffs[0][v]
                    + if v == 1 {
                        self.tau * self.aero.lift.s
                    } else {
                        0.0
                    };
                let dcm = jac.d_coeffs[1][v]
                    + jac.d_coeffs[3][v]
                    + if v == 1 {
                        self.tau * self.aero.moment.s
                    } else {
                        0.0
                    };
                let dcl2 = jac.d_coeffs[2][v];
                *d = [qc * (dcl1 + dcl2), qc * (c * dcm + e_q * dcl1 + e_s * dcl2)];
            }
            // Chain rule through α (t on X, −n/U on Ẋ) and φ̇ (t on Ẋ), spec §4.1.
            for (d, nc) in accel[..n].iter_mut().zip(&s.normal) {
                *d = -nc / u;
            }
            for (r, row) in fr.chunks_exact_mut(dim).enumerate() {
                let (gl, gm) = (s.lift_load[r], s.moment_load[r]);
                if gl == 0.0 && gm == 0.0 {
                    continue;
                }
                let g_alpha = gl * dload[0][0] + gm * dload[0][1];
                let g_rate = gl * dload[1][0] + gm * dload[1][1];
                for col in 0..n {
                    row[col] += g_alpha * s.twist[col];
                    row[n + col] += g_alpha * accel[col] + g_rate * s.twist[col];
                }
                for b in 0..ns {
                    row[2 * n + off + b] += gl * dload[2 + b][0] + gm * dload[2 + b][1];
                }
            }
        }

        // Rows of Ẋ: (M − M_a)⁻¹ ∂f/∂y (spec §4.5).
        for inv_row in self.mass_eff_inv_rows.chunks_exact(n) {
            accel.fill(0.0);
            for (a, row) in inv_row.iter().zip(fr.chunks_exact(dim)) {
                for (o, v) in accel.iter_mut().zip(row) {
                    *o += a * v;
                }
            }
            out.extend_row(0, accel);
            out.end_row();
        }

        // Strip rows (spec §4.5 through §4.1).
        for (i, s) in self.strips.iter().enumerate() {
            let jac = &strip_jac[i];
            let off = i * ns;
            for (d, nc) in accel[..n].iter_mut().zip(&s.normal) {
                *d = -nc / u;
            }
            let (da, part) = accel.split_at_mut(n);
            for a in 0..ns {
                let (d_alpha, d_rate) = (jac.d_state[a][0], jac.d_state[a][1]);
                for (p, t) in part[..n].iter_mut().zip(&s.twist) {
                    *p = d_alpha * t;
                }
                out.extend_row(0, &part[..n]);
                for ((p, d), t) in part[..n].iter_mut().zip(&*da).zip(&s.twist) {
                    *p = d_alpha * d + d_rate * t;
                }
                out.extend_row(n, &part[..n]);
                out.extend_row(2 * n + off, &jac.d_state[a][2..2 + ns]);
                out.end_row();
            }
        }
    }

    /// Full state at rest at structural position `x`: Ẋ = 0, strip states steady (§4.5).
    pub fn steady_state(&self, x: &[f64]) -> Vec<f64> {
        let n = self.n();
        let ns = self.ns();
        let mut y = vec![0.0; self.dim()];
        y[..n].copy_from_slice(x);
        let zeros = vec![0.0; n];
        for i in 0..self.strips.len() {
            let k = self.kinematics(i, x, &zeros);
            let off = self.strip_offset(i);
            self.aero.steady_states(k.alpha, &mut y[off..off + ns]);
        }
        y
    }

    /// Steady aerodynamic lift and moment at angle α (the static polar, spec §4.4/§4.6):
    /// C_L = a0 α − ΔC_L, M_ea = q c (−c ΔC_M + e_q a0 α − e_s ΔC_L) (+ c a0_M α if any).
    fn static_loads(&self, alpha: f64) -> ((f64, f64), (f64, f64)) {
        let (dcl, dcl_da) = self.aero.delta_cl(alpha);
        let (dcm, dcm_da) = self.aero.delta_cm(alpha);
        let a0 = self.aero.lift.a0;
        let a0m = self.aero.moment.a0;
        let qc = self.q * self.chord;
        let (e_q, e_s, c) = (self.aero.e_q, self.aero.e_s, self.chord);
        let lift = qc * (a0 * alpha - dcl);
        let dlift = qc * (a0 - dcl_da);
        let moment = qc * (c * (a0m * alpha - dcm) + e_q * a0 * alpha - e_s * dcl);
        let dmoment = qc * (c * (a0m - dcm_da) + e_q * a0 - e_s * dcl_da);
        ((lift, dlift), (moment, dmoment))
    }

    /// Static residual (spec §5): K X + f_nl(X) − F_g − Q_static(X).
    pub fn static_residual(&self, x: &[f64], out: &mut [f64]) {
        self.structure.static_residual(x, out);
        let mut q = vec![0.0; self.n()];
        for s in &self.strips {
            let alpha = self.root_angle + self.twist(s, x);
            let ((l, _), (m, _)) = self.static_loads(alpha);
            self.scatter_load(s, l, m, &mut q);
        }
        for (o, qi) in out.iter_mut().zip(&q) {
            *o -= qi;
        }
    }

    /// Jacobian of [`Model::static_residual`] (ΔC slopes included where a strip is stalled).
    pub fn static_jacobian(&self, x: &[f64], mut out: MatMut<'_, f64>) {
        let st = &self.structure;
        st.tangent_stiffness(x, out.as_mut());
        let n = self.n();
        let mut dq = vec![0.0; n];
        for s in &self.strips {
            let alpha = self.root_angle + self.twist(s, x);
            let ((_, dl), (_, dm)) = self.static_loads(alpha);
            for j in 0..st.nphi {
                let col = st.phi_index(j);
                dq.fill(0.0);
                self.scatter_load(s, dl * s.theta[j], dm * s.theta[j], &mut dq);
                for r in 0..n {
                    out[(r, col)] -= dq[r];
                }
            }
        }
    }

    /// Whether strip i is statically stalled at structural position x.
    pub fn stalled_strips(&self, x: &[f64]) -> usize {
        if self.case.aero.stall.model == StallModel::None {
            return 0;
        }
        self.strips
            .iter()
            .filter(|s| {
                let a = self.root_angle + self.twist(s, x);
                a > self.aero.alpha_st || (self.aero.symmetric && a < -self.aero.alpha_st)
            })
            .count()
    }

    /// Static angle of attack at each strip.
    pub fn static_alpha(&self, x: &[f64]) -> Vec<f64> {
        self.strips
            .iter()
            .map(|s| self.root_angle + self.twist(s, x))
            .collect()
    }

    /// Flapwise displacement w at span station y.
    pub fn flap_at(&self, x: &[f64], y: f64) -> f64 {
        self.structure.deflection_at(x, y).w
    }
}
