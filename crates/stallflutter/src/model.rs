//! The assembled aeroelastic model (spec §5): A(U) ẏ = f(y; U, θ0) with
//! y = [X, Ẋ, strip states] and A = blockdiag(I, M − M_a, I).
//!
//! Every analysis (statics, flutter, harmonic balance, time marching) uses this one type; none
//! re-derives the physics. The strip kinematics are those of spec §4.1, the loads §4.6; the
//! per-strip ONERA equations come from [`crate::aero`], the structure from [`crate::structure`].

use crate::aero::{AeroParams, LaneCoeffs, Lanes, StripConstants, StripJacobian, F2, F4};
use crate::aero::{MAX_STRIP_STATES, P_M, X_M};
use crate::case::{Case, StallModel};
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

/// a · b over min(len) entries with two interleaved partial sums (even and odd entries): the
/// plain running sum of `dot` is one chain of dependent adds; pairs map onto SSE2 registers.
/// Rounds differently from `dot`.
#[inline]
fn dot2(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let (ca, cb) = (a.chunks_exact(2), b.chunks_exact(2));
    let tail = match (ca.remainder(), cb.remainder()) {
        ([x], [y]) => x * y,
        _ => 0.0,
    };
    let mut acc = [0.0f64; 2];
    for (x, y) in ca.zip(cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
    }
    (acc[0] + acc[1]) + tail
}

/// One kind of per-strip row (twist t_i, normal n_i, unit lift or moment load) stored by
/// coordinate, keeping only the coordinates with a non-zero entry (Φ for the twist and the
/// moment, V and W for the lift): `values[c · padded + i]` is strip i's entry at coordinate
/// `coords[c]`. The strip count is padded to even with zero entries, so that the loops over
/// strips go in pairs (SSE2 registers) with no remainder; a product with a state vector is a
/// few such loops, independent per strip, and the transposed product a few dot products.
#[derive(Debug, Clone, Default)]
struct StripColumns {
    coords: Vec<usize>,
    values: Vec<f64>,
    padded: usize,
}

/// The strip count rounded up to even.
fn padded_strips(strips: usize) -> usize {
    strips + strips % 2
}

impl StripColumns {
    fn new(strips: &[Strip], n: usize, row: impl Fn(&Strip) -> &[f64]) -> StripColumns {
        let padded = padded_strips(strips.len());
        let mut out = StripColumns {
            padded,
            ..StripColumns::default()
        };
        for k in 0..n {
            if strips.iter().any(|s| row(s)[k] != 0.0) {
                out.coords.push(k);
                out.values.extend(strips.iter().map(|s| row(s)[k]));
                out.values.resize(out.coords.len() * padded, 0.0);
            }
        }
        out
    }

    fn column(&self, c: usize) -> &[f64] {
        &self.values[c * self.padded..(c + 1) * self.padded]
    }

    /// out_i = Σ_k A_ik v_k for every (padded) strip i, summed in the order of `coords`.
    fn mul(&self, v: &[f64], out: &mut [f64]) {
        let out = &mut out[..self.padded];
        let Some((&k0, rest)) = self.coords.split_first() else {
            out.fill(0.0);
            return;
        };
        let vk = v[k0];
        for (o, a) in out.chunks_exact_mut(2).zip(self.column(0).chunks_exact(2)) {
            o[0] = a[0] * vk;
            o[1] = a[1] * vk;
        }
        for (c, &k) in rest.iter().enumerate() {
            let vk = v[k];
            for (o, a) in out
                .chunks_exact_mut(2)
                .zip(self.column(c + 1).chunks_exact(2))
            {
                o[0] += a[0] * vk;
                o[1] += a[1] * vk;
            }
        }
    }

    /// Σ_k A_ik v_k for strip `i` alone, rounded exactly as [`StripColumns::mul`].
    fn entry(&self, i: usize, v: &[f64]) -> f64 {
        let mut terms = self
            .coords
            .iter()
            .enumerate()
            .map(|(c, &k)| self.values[c * self.padded + i] * v[k]);
        let first = terms.next().unwrap_or(0.0);
        terms.fold(first, |s, t| s + t)
    }

    /// out_k += Σ_i A_ik w_i (the transposed product: loads per strip to generalised forces);
    /// `w` has one entry per padded strip.
    fn add_transposed(&self, w: &[f64], out: &mut [f64]) {
        let w = &w[..self.padded];
        for (c, &k) in self.coords.iter().enumerate() {
            out[k] += dot2(self.column(c), w);
        }
    }
}

/// Products of constants in the strip loads, taken once per right-hand side.
#[derive(Debug, Clone, Copy)]
struct LoadConstants {
    tau_s_lift: f64,
    tau_s_moment: f64,
    qc: f64,
    qc_c: f64,
    qc_eq: f64,
    qc_es: f64,
}

impl LoadConstants {
    /// Lift and moment about the EA per unit span from the non-acceleration coefficient
    /// parts (spec §4.6): C_L,rest = τ s_L φ̇ + C_Lγ + C_L2, likewise C_M, and
    /// M_ea = q c (c C_M + e_q C_L1 + e_s C_L2).
    #[inline(always)]
    fn strip<L: Lanes>(&self, phi_dot: L, c: &LaneCoeffs<L>) -> (L, L) {
        let cl1 = L::splat(self.tau_s_lift) * phi_dot + c.cl_gamma;
        let cm = L::splat(self.tau_s_moment) * phi_dot + c.cm_gamma + c.cm2;
        let lift = L::splat(self.qc) * (cl1 + c.cl2);
        let moment =
            L::splat(self.qc_c) * cm + L::splat(self.qc_eq) * cl1 + L::splat(self.qc_es) * c.cl2;
        (lift, moment)
    }
}

/// What the loop over strips in [`Model::forces`] reads and writes.
struct StripBlock<'a> {
    k: &'a StripConstants,
    loads: &'a LoadConstants,
    gates: Option<&'a [bool]>,
    alpha: &'a [f64],
    phi_dot: &'a [f64],
    states: &'a [f64],
    dstates: &'a mut [f64],
    lift: &'a mut [f64],
    moment: &'a mut [f64],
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
    /// The strips' twist rows t_i, normal rows n_i and unit loads (the `Strip` fields of the
    /// same names) batched over strips for the right-hand side.
    twist_cols: StripColumns,
    normal_cols: StripColumns,
    lift_cols: StripColumns,
    moment_cols: StripColumns,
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
    /// Per (padded) strip: α, φ̇, V_n, then lift and moment per unit span.
    alpha: Vec<f64>,
    phi_dot: Vec<f64>,
    v_normal: Vec<f64>,
    lift: Vec<f64>,
    moment: Vec<f64>,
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
        let twist_cols = StripColumns::new(&strips, n, |s| &s.twist);
        let normal_cols = StripColumns::new(&strips, n, |s| &s.normal);
        let lift_cols = StripColumns::new(&strips, n, |s| &s.lift_load);
        let moment_cols = StripColumns::new(&strips, n, |s| &s.moment_load);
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
            twist_cols,
            normal_cols,
            lift_cols,
            moment_cols,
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
        let padded = padded_strips(self.strips.len());
        Workspace {
            force: vec![0.0; self.n()],
            elastic: vec![0.0; self.n()],
            jac: StripJacobian::default(),
            alpha: vec![0.0; padded],
            phi_dot: vec![0.0; padded],
            v_normal: vec![0.0; padded],
            lift: vec![0.0; padded],
            moment: vec![0.0; padded],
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

    /// Kinematics of strip `i` from X and Ẋ (spec §4.1), rounded exactly as in the
    /// right-hand side.
    pub fn kinematics(&self, i: usize, x: &[f64], xd: &[f64]) -> StripKinematics {
        let phi = self.twist_cols.entry(i, x);
        let v_normal = self.normal_cols.entry(i, xd);
        StripKinematics {
            phi,
            phi_dot: self.twist_cols.entry(i, xd),
            v_normal,
            alpha: self.strip_alpha(phi, v_normal, 1.0 / self.speed),
        }
    }

    /// α = θ0 + φ − V_n/U (spec §4.1), with 1/U passed in (taken once per call, not per strip).
    #[inline]
    fn strip_alpha(&self, phi: f64, v_normal: f64, inv_speed: f64) -> f64 {
        self.root_angle + phi - v_normal * inv_speed
    }

    /// α, φ̇ (and V_n as scratch) of every strip, padded to an even count (spec §4.1).
    fn padded_angles(
        &self,
        x: &[f64],
        xd: &[f64],
        alpha: &mut [f64],
        phi_dot: &mut [f64],
        v_normal: &mut [f64],
    ) {
        self.twist_cols.mul(x, alpha);
        self.normal_cols.mul(xd, v_normal);
        let inv_speed = 1.0 / self.speed;
        for (a, vn) in alpha.chunks_exact_mut(2).zip(v_normal.chunks_exact(2)) {
            a[0] = self.strip_alpha(a[0], vn[0], inv_speed);
            a[1] = self.strip_alpha(a[1], vn[1], inv_speed);
        }
        self.twist_cols.mul(xd, phi_dot);
    }

    /// Largest |α| over the strips at X, Ẋ (spec §4.1; the sampled peak angle of §6.5).
    pub fn peak_alpha(&self, x: &[f64], xd: &[f64], ws: &mut Workspace) -> f64 {
        let p = padded_strips(self.strips.len());
        let Workspace {
            alpha,
            phi_dot,
            v_normal,
            ..
        } = ws;
        self.padded_angles(x, xd, &mut alpha[..p], &mut phi_dot[..p], v_normal);
        alpha[..self.strips.len()]
            .iter()
            .fold(0.0, |m, a| m.max(a.abs()))
    }

    /// α and φ̇ of every strip from X and Ẋ (spec §4.1), as [`Model::kinematics`] gives them;
    /// `alpha` and `phi_dot` hold one entry per strip.
    pub fn strip_angles(&self, x: &[f64], xd: &[f64], alpha: &mut [f64], phi_dot: &mut [f64]) {
        let inv_speed = 1.0 / self.speed;
        for (i, (a, pd)) in alpha.iter_mut().zip(phi_dot.iter_mut()).enumerate() {
            let (phi, v_normal) = (self.twist_cols.entry(i, x), self.normal_cols.entry(i, xd));
            *a = self.strip_alpha(phi, v_normal, inv_speed);
            *pd = self.twist_cols.entry(i, xd);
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

    /// f(y) of A ẏ = f(y) (spec §5). `gates[i]` = false holds strip i's stall off (onset delay,
    /// spec §4.7); `None` means every strip follows the static breakpoint.
    pub fn forces(&self, y: &[f64], gates: Option<&[bool]>, ws: &mut Workspace, f: &mut [f64]) {
        let n = self.n();
        let ns = self.ns();
        let (x, rest) = y.split_at(n);
        let (xd, aero_states) = rest.split_at(n);
        let (f_x, f_rest) = f.split_at_mut(n);
        let (f_xd, f_aero) = f_rest.split_at_mut(n);
        f_x.copy_from_slice(xd);
        // Structural part of the Ẋ rows: F_g − C Ẋ − K X − f_nl(X).
        self.structure.elastic_force(x, &mut ws.elastic);
        let st = &self.structure;
        for (r, q) in ws.force.iter_mut().enumerate() {
            let row = &self.damping_rows[r * n..(r + 1) * n];
            *q = st.gravity_force[r] - dot2(row, xd) - ws.elastic[r];
        }
        // Kinematics of all strips (spec §4.1), the ONERA equations per strip (§4.5), then the
        // loads of all strips by the strip rule (§4.6).
        let p = padded_strips(self.strips.len());
        let Workspace {
            force,
            alpha,
            phi_dot,
            v_normal,
            lift,
            moment,
            ..
        } = ws;
        let (alpha, phi_dot) = (&mut alpha[..p], &mut phi_dot[..p]);
        self.padded_angles(x, xd, alpha, phi_dot, v_normal);
        let k = self.aero.strip_constants(self.tau);
        let loads = self.load_constants();
        let nst = self.strips.len();
        let (states, dstates) = (&aero_states[..nst * ns], &mut f_aero[..nst * ns]);
        let (lift, moment) = (&mut lift[..p], &mut moment[..p]);
        let mut block = StripBlock {
            k: &k,
            loads: &loads,
            gates,
            alpha,
            phi_dot,
            states,
            dstates,
            lift,
            moment,
        };
        // Strips in blocks of four (lanes of the same code), then two, then one.
        let mut i0 = 0;
        while i0 + 4 <= nst {
            self.strip_block::<F4>(i0, &mut block);
            i0 += 4;
        }
        if i0 + 2 <= nst {
            self.strip_block::<F2>(i0, &mut block);
            i0 += 2;
        }
        if i0 < nst {
            self.strip_block::<f64>(i0, &mut block);
        }
        let (lift, moment) = (block.lift, block.moment);
        self.lift_cols.add_transposed(lift, force);
        self.moment_cols.add_transposed(moment, force);
        f_xd.copy_from_slice(force);
    }

    /// The ONERA equations (spec §4.5) and the loads (§4.6) of strips i0 .. i0 + L::LANES.
    #[inline(always)]
    fn strip_block<L: Lanes>(&self, i0: usize, b: &mut StripBlock<'_>) {
        let ns = self.ns();
        let lanes = |v: &[f64]| L::from_fn(|l| v[i0 + l]);
        let state_lanes = |m: usize| L::from_fn(|l| b.states[(i0 + l) * ns + m]);
        let mut state = [L::splat(0.0); MAX_STRIP_STATES];
        for (m, s) in state.iter_mut().enumerate().take(P_M + 1) {
            *s = state_lanes(m);
        }
        if ns > X_M {
            state[X_M] = state_lanes(X_M);
        }
        let stall = L::from_fn(|l| {
            if b.gates.is_none_or(|g| g[i0 + l]) {
                1.0
            } else {
                0.0
            }
        });
        let phi_dot = lanes(b.phi_dot);
        let mut dstate = [L::splat(0.0); MAX_STRIP_STATES];
        let coeffs =
            self.aero
                .strip_equations(b.k, lanes(b.alpha), phi_dot, stall, &state, &mut dstate);
        for l in 0..L::LANES {
            let d = &mut b.dstates[(i0 + l) * ns..(i0 + l + 1) * ns];
            for (dm, v) in d.iter_mut().zip(&dstate) {
                *dm = v.lane(l);
            }
        }
        let (lift, moment) = b.loads.strip(phi_dot, &coeffs);
        for l in 0..L::LANES {
            b.lift[i0 + l] = lift.lane(l);
            b.moment[i0 + l] = moment.lane(l);
        }
    }

    fn load_constants(&self) -> LoadConstants {
        let qc = self.q * self.chord;
        LoadConstants {
            tau_s_lift: self.tau * self.aero.lift.s,
            tau_s_moment: self.tau * self.aero.moment.s,
            qc,
            qc_c: qc * self.chord,
            qc_eq: qc * self.aero.e_q,
            qc_es: qc * self.aero.e_s,
        }
    }

    /// ẏ = A⁻¹ f(y): the explicit form the time integrator uses.
    pub fn rhs(&self, y: &[f64], gates: Option<&[bool]>, ws: &mut Workspace, dy: &mut [f64]) {
        self.forces(y, gates, ws, dy);
        let n = self.n();
        // `ws.force` still holds f's Ẋ rows (copied into dy by `forces`).
        for (r, d) in dy[n..2 * n].iter_mut().enumerate() {
            *d = dot2(&self.mass_eff_inv_rows[r * n..(r + 1) * n], &ws.force);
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
