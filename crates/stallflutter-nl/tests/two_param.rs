//! Two-parameter curves against closed forms: Hopf curves (straight, circular), the first
//! Lyapunov coefficient and the generalized Hopf point of the Bautin normal form, l₁ of a
//! planar system with quadratic terms (Guckenheimer–Holmes' formula), a static fold curve
//! (27p₁² = 4p₂³), the fold of cycles of the Bautin normal form (β₁ = β₂²/(4s)) and the
//! fold curve of the forced Duffing oscillator with its cusp.

mod common;

use std::ops::ControlFlow;

use common::Duffing;
use faer::MatMut;
use stallflutter_nl::{
    continue_branch, critical_eigenpair, first_lyapunov, fold_at, fold_curve, hopf_curve,
    hopf_start, static_fold_curve, AutonomousHb, ContinuationSettings, CurveSettings, CurveStart,
    CurveStop, Edge, FoldStart, ForcedHb, HbSettings, HbSystem, HopfPoint, NewtonSettings,
    Parameter, SecondParameter, SpecialPoint, Start, StartDirection, TwoParamError, Window,
};

fn tight() -> NewtonSettings {
    NewtonSettings {
        abs_tol: 1e-13,
        step_tol: 1e-12,
        max_iterations: 20,
        ..NewtonSettings::default()
    }
}

fn settings(window: Window) -> CurveSettings {
    CurveSettings {
        continuation: ContinuationSettings {
            ds: 0.02,
            ds_max: 0.05,
            max_points: 2000,
            corrector: tight(),
            ..Default::default()
        },
        window,
        ..Default::default()
    }
}

/// ż = (μ + iω)z + β₂ z|z|² + s z|z|⁴ in Cartesian coordinates z = y₁ + i y₂.
/// `circle = false`: μ = β₁ (Bautin normal form). `circle = true`: μ = p₁² + p₂² − 1 with a
/// fixed cubic coefficient β₂ = `beta2` (Hopf curve the unit circle).
/// Parameters: p (of HbSystem) and the second parameter, assigned by `p_is_beta2`.
#[derive(Debug, Clone)]
struct Bautin {
    omega: f64,
    s: f64,
    /// The parameter not held by `p`.
    other: f64,
    p_is_beta2: bool,
    circle: bool,
    beta2: f64,
}

impl Bautin {
    /// (μ, β₂) at HbSystem parameter p.
    fn mu_beta2(&self, p: f64) -> (f64, f64) {
        if self.circle {
            return (p * p + self.other * self.other - 1.0, self.beta2);
        }
        if self.p_is_beta2 {
            (self.other, p)
        } else {
            (p, self.other)
        }
    }
}

impl SecondParameter for Bautin {
    fn second_parameter(&self) -> f64 {
        self.other
    }
    fn set_second_parameter(&mut self, p2: f64) {
        self.other = p2;
    }
}

impl HbSystem for Bautin {
    fn dim(&self) -> usize {
        2
    }
    fn mass(&mut self, _p: f64, mut out: MatMut<'_, f64>) {
        out.fill(0.0);
        out[(0, 0)] = 1.0;
        out[(1, 1)] = 1.0;
    }
    fn rhs(&mut self, y: &[f64], p: f64, out: &mut [f64]) {
        let (mu, b2) = self.mu_beta2(p);
        let rho = y[0] * y[0] + y[1] * y[1];
        let g = mu + b2 * rho + self.s * rho * rho;
        out[0] = g * y[0] - self.omega * y[1];
        out[1] = self.omega * y[0] + g * y[1];
    }
    fn jacobian(&mut self, y: &[f64], p: f64, mut out: MatMut<'_, f64>) {
        let (mu, b2) = self.mu_beta2(p);
        let rho = y[0] * y[0] + y[1] * y[1];
        let g = mu + b2 * rho + self.s * rho * rho;
        let dg = b2 + 2.0 * self.s * rho; // ∂g/∂ρ
        for r in 0..2 {
            for c in 0..2 {
                out[(r, c)] = 2.0 * dg * y[c] * y[r] + if r == c { g } else { 0.0 };
            }
        }
        out[(0, 1)] -= self.omega;
        out[(1, 0)] += self.omega;
    }
}

const OMEGA: f64 = 1.3;
const S: f64 = -1.0;

fn kind_count(sp: &[SpecialPoint], f: impl Fn(&SpecialPoint) -> bool) -> usize {
    sp.iter().filter(|p| f(p)).count()
}

/// Bautin normal form, p₁ = β₂ ∈ [−1, 1], p₂ = β₁: the Hopf curve is β₁ = 0 with ω = ω₀,
/// l₁ = 2β₂/ω (Kuznetsov's normalisation, ⟨q, q⟩ = 1, for the Cartesian normal form), and
/// the generalized Hopf point is the origin.
#[test]
fn bautin_hopf_curve_lyapunov_coefficient_and_generalized_hopf_point() {
    let mut sys = Bautin {
        omega: OMEGA,
        s: S,
        other: 0.05,
        p_is_beta2: true,
        circle: false,
        beta2: 0.0,
    };
    let start = CurveStart {
        y: vec![0.0, 0.0],
        p1: -0.8,
        p2: 0.05,
        direction: StartDirection::IncreasingP,
    };
    let win = Window {
        p1_min: -1.0,
        p1_max: 1.0,
        p2_min: -1.0,
        p2_max: 1.0,
    };
    let curve = hopf_curve(&mut sys, &start, &settings(win)).unwrap();
    assert!(curve.points.len() > 10);
    for pt in &curve.points {
        assert!(pt.p2.abs() < 1e-12, "β₁ = {} at β₂ = {}", pt.p2, pt.p1);
        assert!((pt.omega - OMEGA).abs() < 1e-12);
        let l1 = pt.l1.clone().unwrap();
        assert!(
            (l1 - 2.0 * pt.p1 / OMEGA).abs() < 1e-8,
            "l₁ = {l1} at β₂ = {}",
            pt.p1
        );
    }
    assert_eq!(curve.stop, CurveStop::LeftWindow { edge: Edge::P1Max });
    let gh: Vec<_> = curve
        .special
        .iter()
        .filter_map(|s| match s {
            SpecialPoint::GeneralizedHopf {
                p1, p2, omega, l1, ..
            } => Some((*p1, *p2, *omega, *l1)),
            _ => None,
        })
        .collect();
    assert_eq!(gh.len(), 1, "{:?}", curve.special);
    let (b2, b1, w, l1) = gh[0];
    assert!(b2.abs() < 1e-8 && b1.abs() < 1e-12, "GH at ({b2}, {b1})");
    assert!((w - OMEGA).abs() < 1e-12 && l1.abs() < 1e-8);
    let exit = curve
        .special
        .iter()
        .find_map(|s| match s {
            SpecialPoint::WindowExit {
                edge,
                p1,
                p2,
                direction,
                landed,
            } => Some((*edge, *p1, *p2, *direction, *landed)),
            _ => None,
        })
        .unwrap();
    assert_eq!(exit.0, Edge::P1Max);
    assert!(exit.4 && (exit.1 - 1.0).abs() < 1e-14 && exit.2.abs() < 1e-12);
    assert!((exit.3[0] - 1.0).abs() < 1e-10 && exit.3[1].abs() < 1e-10);
}

/// μ = p₁² + p₂² − 1: the Hopf curve is the unit circle, traced through its turning points in
/// p₁ (at (1, 0)) and in p₂ (at (0, 1)), leaving the window through the p₁ = −½ edge at
/// (−½, √3/2) heading (−√3/2, −½); with p₂ ≤ ½ it leaves through the top edge at (√3/2, ½)
/// heading (−½, √3/2). l₁ = 2β₂/ω throughout.
#[test]
fn circular_hopf_curve_passes_turning_points_and_reports_its_exit() {
    let beta2 = -0.7;
    let mut sys = Bautin {
        omega: OMEGA,
        s: S,
        other: -0.9,
        p_is_beta2: false,
        circle: true,
        beta2,
    };
    let start = CurveStart {
        y: vec![0.0, 0.0],
        p1: 0.0,
        p2: -0.9,
        direction: StartDirection::IncreasingP,
    };
    let win = Window {
        p1_min: -0.5,
        p1_max: 2.0,
        p2_min: -2.0,
        p2_max: 2.0,
    };
    let curve = hopf_curve(&mut sys, &start, &settings(win)).unwrap();
    for pt in &curve.points {
        assert!(
            (pt.p1.hypot(pt.p2) - 1.0).abs() < 1e-12,
            "({}, {})",
            pt.p1,
            pt.p2
        );
        assert!((pt.l1.clone().unwrap() - 2.0 * beta2 / OMEGA).abs() < 1e-8);
    }
    assert!((curve.points[0].p2 + 1.0).abs() < 1e-12);
    let turning: Vec<_> = curve
        .special
        .iter()
        .filter_map(|s| match s {
            SpecialPoint::TurningPoint {
                parameter,
                p1,
                p2,
                refined,
            } => Some((*parameter, *p1, *p2, *refined)),
            _ => None,
        })
        .collect();
    assert_eq!(turning.len(), 2, "{turning:?}");
    let t1 = turning.iter().find(|t| t.0 == Parameter::P1).unwrap();
    assert!(
        t1.3 && (t1.1 - 1.0).abs() < 1e-10 && t1.2.abs() < 1e-8,
        "{t1:?}"
    );
    let t2 = turning.iter().find(|t| t.0 == Parameter::P2).unwrap();
    assert!(
        t2.3 && t2.1.abs() < 1e-8 && (t2.2 - 1.0).abs() < 1e-10,
        "{t2:?}"
    );
    let r3 = 3f64.sqrt() / 2.0;
    let exit_of = |sp: &[SpecialPoint]| {
        sp.iter()
            .find_map(|s| match s {
                SpecialPoint::WindowExit {
                    edge,
                    p1,
                    p2,
                    direction,
                    landed,
                } => Some((*edge, *p1, *p2, *direction, *landed)),
                _ => None,
            })
            .unwrap()
    };
    let e = exit_of(&curve.special);
    assert_eq!(curve.stop, CurveStop::LeftWindow { edge: Edge::P1Min });
    assert!(
        e.4 && (e.1 + 0.5).abs() < 1e-14 && (e.2 - r3).abs() < 1e-10,
        "{e:?}"
    );
    assert!(
        (e.3[0] + r3).abs() < 1e-8 && (e.3[1] + 0.5).abs() < 1e-8,
        "{e:?}"
    );

    // The same curve through the p₂ = ½ edge.
    let win2 = Window { p2_max: 0.5, ..win };
    sys.other = -0.9;
    let curve = hopf_curve(&mut sys, &start, &settings(win2)).unwrap();
    let e = exit_of(&curve.special);
    assert_eq!(curve.stop, CurveStop::LeftWindow { edge: Edge::P2Max });
    assert!(
        e.4 && (e.2 - 0.5).abs() < 1e-14 && (e.1 - r3).abs() < 1e-10,
        "{e:?}"
    );
    assert!(
        (e.3[0] + 0.5).abs() < 1e-8 && (e.3[1] - r3).abs() < 1e-8,
        "{e:?}"
    );
    assert!(curve.points.iter().all(|p| p.p2 <= 0.5 && p.p1 >= -0.5));
}

/// Planar system ẋ = −ωy + f, ẏ = ωx + g with quadratic and cubic f, g, written as
/// A ẏ = A F(y) with a non-diagonal mass matrix. Guckenheimer & Holmes (3.4.11):
/// 16a = f_xxx + f_xyy + g_xxy + g_yyy + [f_xy(f_xx + f_yy) − g_xy(g_xx + g_yy) − f_xx g_xx
/// + f_yy g_yy]/ω, and l₁ = 2a/ω in Kuznetsov's normalisation.
#[test]
fn lyapunov_coefficient_with_quadratic_terms_and_mass_matrix_matches_guckenheimer_holmes() {
    #[derive(Clone)]
    struct Planar {
        w: f64,
        k: [f64; 6], // α x², γ xy, δ x³ in f; ε y², ζ x²y, η xy in g
    }
    const A: [[f64; 2]; 2] = [[2.0, 1.0], [-0.5, 1.5]];
    impl Planar {
        fn field(&self, y: &[f64]) -> ([f64; 2], [[f64; 2]; 2]) {
            let (x, v) = (y[0], y[1]);
            let [al, ga, de, ep, ze, et] = self.k;
            let f = [
                -self.w * v + al * x * x + ga * x * v + de * x * x * x,
                self.w * x + ep * v * v + ze * x * x * v + et * x * v,
            ];
            let j = [
                [2.0 * al * x + ga * v + 3.0 * de * x * x, -self.w + ga * x],
                [
                    self.w + 2.0 * ze * x * v + et * v,
                    2.0 * ep * v + ze * x * x + et * x,
                ],
            ];
            (f, j)
        }
    }
    impl HbSystem for Planar {
        fn dim(&self) -> usize {
            2
        }
        fn mass(&mut self, _p: f64, mut out: MatMut<'_, f64>) {
            for r in 0..2 {
                for c in 0..2 {
                    out[(r, c)] = A[r][c];
                }
            }
        }
        fn rhs(&mut self, y: &[f64], _p: f64, out: &mut [f64]) {
            let (f, _) = self.field(y);
            for r in 0..2 {
                out[r] = A[r][0] * f[0] + A[r][1] * f[1];
            }
        }
        fn jacobian(&mut self, y: &[f64], _p: f64, mut out: MatMut<'_, f64>) {
            let (_, j) = self.field(y);
            for r in 0..2 {
                for c in 0..2 {
                    out[(r, c)] = A[r][0] * j[0][c] + A[r][1] * j[1][c];
                }
            }
        }
    }
    for (w, k) in [
        (1.0, [0.3, -0.7, 0.2, 0.5, -0.4, 0.9]),
        (2.5, [-1.1, 0.4, -0.6, 0.8, 0.3, -0.2]),
    ] {
        let mut sys = Planar { w, k };
        let [al, ga, de, ep, ze, et] = k;
        let (fxx, fxy, fyy, fxxx) = (2.0 * al, ga, 0.0, 6.0 * de);
        let (gxx, gxy, gyy, gxxy) = (0.0, et, 2.0 * ep, 2.0 * ze);
        let a16 = fxxx + gxxy + (fxy * (fxx + fyy) - gxy * (gxx + gyy) - fxx * gxx + fyy * gyy) / w;
        let expected = 2.0 * (a16 / 16.0) / w;
        let (lambda, q) = critical_eigenpair(&mut sys, &[0.0, 0.0], 0.0).unwrap();
        assert!((lambda.im - w).abs() < 1e-12 && lambda.re.abs() < 1e-12);
        let l1 = first_lyapunov(&mut sys, &[0.0, 0.0], 0.0, lambda.im, &q, 1e-3).unwrap();
        assert!(
            (l1 - expected).abs() < 1e-9,
            "ω = {w}: l₁ = {l1}, expected {expected}"
        );
    }
}

/// ẏ₁ = p₁ + p₂y₁ − y₁³, ẏ₂ = −(1 + p₂²)y₂ + y₁²: the static fold curve is y₁ = t,
/// p₂ = 3t², p₁ = −2t³ (27p₁² = 4p₂³).
#[test]
fn static_fold_curve_is_the_cusp_catastrophe_boundary() {
    #[derive(Clone)]
    struct Cusp {
        p2: f64,
    }
    impl SecondParameter for Cusp {
        fn second_parameter(&self) -> f64 {
            self.p2
        }
        fn set_second_parameter(&mut self, p2: f64) {
            self.p2 = p2;
        }
    }
    impl HbSystem for Cusp {
        fn dim(&self) -> usize {
            2
        }
        fn mass(&mut self, _p: f64, mut out: MatMut<'_, f64>) {
            out.fill(0.0);
            out[(0, 0)] = 1.0;
            out[(1, 1)] = 1.0;
        }
        fn rhs(&mut self, y: &[f64], p1: f64, out: &mut [f64]) {
            out[0] = p1 + self.p2 * y[0] - y[0].powi(3);
            out[1] = -(1.0 + self.p2 * self.p2) * y[1] + y[0] * y[0];
        }
        fn jacobian(&mut self, y: &[f64], _p1: f64, mut out: MatMut<'_, f64>) {
            out[(0, 0)] = self.p2 - 3.0 * y[0] * y[0];
            out[(0, 1)] = 0.0;
            out[(1, 0)] = 2.0 * y[0];
            out[(1, 1)] = -(1.0 + self.p2 * self.p2);
        }
    }
    let t0 = 0.5;
    let mut sys = Cusp { p2: 0.7 };
    let start = CurveStart {
        y: vec![0.48, 0.2],
        p1: -2.0 * t0 * t0 * t0,
        p2: 0.7,
        direction: StartDirection::DecreasingP,
    };
    let win = Window {
        p1_min: -2.0,
        p1_max: 0.0,
        p2_min: 0.0,
        p2_max: 10.0,
    };
    let curve = static_fold_curve(&mut sys, &start, &settings(win)).unwrap();
    assert!(curve.points.len() > 10);
    for pt in &curve.points {
        let t = pt.y[0];
        assert!((pt.p2 - 3.0 * t * t).abs() < 1e-10, "{pt:?}");
        assert!((pt.p1 + 2.0 * t * t * t).abs() < 1e-10, "{pt:?}");
        assert!((pt.y[1] - t * t / (1.0 + pt.p2 * pt.p2)).abs() < 1e-10);
    }
    assert!((curve.points[0].y[0] - t0).abs() < 1e-10);
    assert_eq!(curve.stop, CurveStop::LeftWindow { edge: Edge::P1Min });
    let last = curve.points.last().unwrap();
    assert!((last.p1 + 2.0).abs() < 1e-14 && (last.p2 - 3.0).abs() < 1e-10);
}

/// The Bautin normal form's one-parameter cycle branch in p₁ = β₁ at β₂ = 1 (HB with one
/// harmonic), continued from its Hopf point at β₁ = 0 with tight corrector tolerances.
fn bautin_branch_in_beta1() -> (AutonomousHb<Bautin>, stallflutter_nl::Branch) {
    let sys = Bautin {
        omega: OMEGA,
        s: S,
        other: 1.0,
        p_is_beta2: false,
        circle: false,
        beta2: 0.0,
    };
    let mut hb = AutonomousHb::new(sys, HbSettings::default()).unwrap();
    let (lambda, phi) = critical_eigenpair(hb.system_mut(), &[0.0, 0.0], 0.0).unwrap();
    let hopf = HopfPoint {
        y: vec![0.0, 0.0],
        p: 0.0,
        omega: lambda.im,
        phi,
    };
    let start = hopf_start(&mut hb, &hopf, 1e-3).unwrap();
    let branch = continue_branch(
        &mut hb,
        start,
        &ContinuationSettings {
            ds: 0.01,
            ds_max: 0.05,
            p_min: -1.0,
            p_max: 0.5,
            corrector: tight(),
            ..Default::default()
        },
        |_| ControlFlow::Continue(()),
    )
    .unwrap();
    (hb, branch)
}

/// Bautin normal form, HB with one harmonic (exact: the cycles are circles). The branch in
/// p₁ = β₁ at β₂ = 1 folds at β₁ = β₂²/(4s), r² = −β₂/(2s); the fold curve continued in
/// (β₁, β₂) must follow these closed forms and leave through the β₂ = 0.3 edge.
#[test]
fn bautin_fold_of_cycles_follows_closed_form() {
    let (mut hb, branch) = bautin_branch_in_beta1();
    let fold = &branch.folds[0];
    assert!(
        (fold.p + 0.25).abs() < 1e-8,
        "one-parameter fold at {}",
        fold.p
    );
    let l = hb.layout();
    let rho = |x: &[f64]| {
        let (a, b) = (l.cos(x, 1), l.sin(x, 1));
        0.5 * (a[0] * a[0] + b[0] * b[0] + a[1] * a[1] + b[1] * b[1])
    };
    let win = Window {
        p1_min: -1.0,
        p1_max: 0.0,
        p2_min: 0.3,
        p2_max: 2.0,
    };
    let fs = FoldStart {
        x: fold.x.clone(),
        p1: fold.p,
        p2: 1.0,
        direction: StartDirection::IncreasingP,
    };
    let curve = fold_curve(&mut hb, &fs, &settings(win)).unwrap();
    assert!(curve.points.len() > 5);
    for pt in &curve.points {
        let b2 = pt.p2;
        assert!(
            (pt.p1 - b2 * b2 / (4.0 * S)).abs() < 1e-8,
            "{} {}",
            pt.p1,
            b2
        );
        assert!((rho(&pt.x) + b2 / (2.0 * S)).abs() < 1e-8);
        assert!((pt.x[l.coeff_len()] - OMEGA).abs() < 1e-8);
        assert!(pt.cusp_coefficient.unwrap() != 0.0);
    }
    assert_eq!(curve.stop, CurveStop::LeftWindow { edge: Edge::P2Min });
    let last = curve.points.last().unwrap();
    assert!((last.p2 - 0.3).abs() < 1e-14 && (last.p1 + 0.0225).abs() < 1e-8);
    assert_eq!(
        kind_count(&curve.special, |s| matches!(s, SpecialPoint::Cusp { .. })),
        0
    );
}

/// The fold of cycles of the Bautin normal form at fixed β₁ (`fold_at`, natural continuation
/// in β₁ from the one-parameter fold): β₂ = √(4sβ₁), r² = −β₂/(2s) at every station, each
/// corrected from the previous station's fold, and the quadratic coefficient keeps one sign
/// (no cusp on this curve).
#[test]
fn bautin_fold_at_fixed_beta1_follows_closed_form() {
    let (mut hb, branch) = bautin_branch_in_beta1();
    let fold = &branch.folds[0];
    let l = hb.layout();
    let rho = |x: &[f64]| {
        let (a, b) = (l.cos(x, 1), l.sin(x, 1));
        0.5 * (a[0] * a[0] + b[0] * b[0] + a[1] * a[1] + b[1] * b[1])
    };
    let st = settings(Window {
        p1_min: -1.0,
        p1_max: 0.0,
        p2_min: 0.0,
        p2_max: 2.0,
    });
    let mut pt = fold_at(&mut hb, &fold.x, None, fold.p, 1.0, &st).unwrap();
    let sign = pt.cusp_coefficient.unwrap().signum();
    for beta1 in [-0.25, -0.2, -0.15, -0.1, -0.05] {
        pt = fold_at(&mut hb, &pt.x, Some(&pt.null_vector), beta1, pt.p2, &st).unwrap();
        let b2 = (4.0 * S * beta1).sqrt();
        assert!(
            (pt.p2 - b2).abs() < 1e-8,
            "β₁ = {beta1}: β₂ = {}, closed form {b2}",
            pt.p2
        );
        assert!((rho(&pt.x) + b2 / (2.0 * S)).abs() < 1e-8);
        assert_eq!(pt.cusp_coefficient.unwrap().signum(), sign);
    }
    // A guess of the wrong length is refused, not a panic.
    assert!(matches!(
        fold_at(&mut hb, &pt.x[1..], None, -0.1, 0.6, &st),
        Err(TwoParamError::Dimension { .. })
    ));
}

impl SecondParameter for Duffing {
    fn second_parameter(&self) -> f64 {
        self.force
    }
    fn set_second_parameter(&mut self, p2: f64) {
        self.force = p2;
    }
}

const C: f64 = 0.05;
const K: f64 = 1.0;
const BETA: f64 = 1.0;

/// Forced Duffing x'' + c x' + kx + βx³ = F cos ωt, HB with one harmonic: the classical
/// relation g(u) = u[(k − ω² + su)² + c²ω²] − F² = 0 (u = A², s = ¾β). Folds: g = g′ = 0,
/// so u solves 3s²u² + 4sdu + d² + c²ω² = 0 (d = k − ω²) and F² = u[(d + su)² + c²ω²].
/// Cusp (g″ = 0 too): d = −√3cω, ω = (√3c + √(3c² + 4k))/2, u = 2cω/(√3 s),
/// F² = 8√3 c³ω³/(9s).
#[test]
fn forced_duffing_fold_curve_and_cusp_match_closed_form() {
    let s = 0.75 * BETA;
    let f0 = 0.1;
    let mut hb = ForcedHb::new(
        Duffing {
            c: C,
            k: K,
            beta: BETA,
            force: f0,
        },
        HbSettings::default(),
    )
    .unwrap();
    let len = hb.layout().coeff_len();
    let branch = continue_branch(
        &mut hb,
        Start {
            x: vec![0.0; len],
            p: 0.5,
            direction: StartDirection::IncreasingP,
        },
        &ContinuationSettings {
            ds: 0.02,
            ds_max: 0.05,
            p_min: 0.5,
            p_max: 2.5,
            max_points: 5000,
            corrector: tight(),
            ..Default::default()
        },
        |_| ControlFlow::Continue(()),
    )
    .unwrap();
    assert_eq!(branch.folds.len(), 2);
    // The lower (jump-up) fold has the smaller ω.
    let lower = branch
        .folds
        .iter()
        .min_by(|a, b| a.p.partial_cmp(&b.p).unwrap())
        .unwrap();
    let upper_w = branch.folds.iter().map(|f| f.p).fold(0.0, f64::max);
    let l = hb.layout();
    let amp2 = |x: &[f64]| {
        let (a, b) = (l.cos(x, 1)[0], l.sin(x, 1)[0]);
        a * a + b * b
    };
    let win = Window {
        p1_min: 0.8,
        p1_max: 2.5,
        p2_min: 0.001,
        p2_max: f0,
    };
    let mut st = settings(win);
    st.continuation.ds = 0.02;
    st.continuation.ds_max = 0.1;
    let fs = FoldStart {
        x: lower.x.clone(),
        p1: lower.p,
        p2: f0,
        direction: StartDirection::DecreasingP,
    };
    let curve = fold_curve(&mut hb, &fs, &st).unwrap();
    assert!(curve.points.len() > 10);
    for pt in &curve.points {
        let (w, f) = (pt.p1, pt.p2);
        let u = amp2(&pt.x);
        let d = K - w * w;
        // g′(u) = 0 and g(u) = 0.
        let gp = 3.0 * s * s * u * u + 4.0 * s * d * u + d * d + C * C * w * w;
        let f2 = u * ((d + s * u).powi(2) + C * C * w * w);
        assert!(gp.abs() < 1e-8, "g′ = {gp} at ω = {w}, F = {f}");
        assert!(
            (f2.sqrt() - f).abs() < 1e-8,
            "F = {f}, closed form {}",
            f2.sqrt()
        );
    }
    let wc = (3f64.sqrt() * C + (3.0 * C * C + 4.0 * K).sqrt()) / 2.0;
    let fc = (8.0 * 3f64.sqrt() * C.powi(3) * wc.powi(3) / (9.0 * s)).sqrt();
    let cusps: Vec<(f64, f64)> = curve
        .special
        .iter()
        .filter_map(|s| match s {
            SpecialPoint::Cusp {
                p1, p2, refined, ..
            } if *refined => Some((*p1, *p2)),
            _ => None,
        })
        .collect();
    assert_eq!(cusps.len(), 1, "{:?}", curve.special);
    let (w, f) = cusps[0];
    assert!((w - wc).abs() < 1e-8, "cusp ω = {w}, closed form {wc}");
    assert!((f - fc).abs() < 1e-8, "cusp F = {f}, closed form {fc}");
    // After the cusp the curve follows the upper fold back to F = 0.1, where the
    // one-parameter branch folded.
    assert_eq!(curve.stop, CurveStop::LeftWindow { edge: Edge::P2Max });
    let last = curve.points.last().unwrap();
    assert!((last.p2 - f0).abs() < 1e-14 && (last.p1 - upper_w).abs() < 1e-7);
}

/// Bad input gets an error naming the problem, not a panic.
#[test]
fn invalid_windows_and_starts_are_rejected() {
    let mut sys = Bautin {
        omega: OMEGA,
        s: S,
        other: 0.0,
        p_is_beta2: true,
        circle: false,
        beta2: 0.0,
    };
    let start = CurveStart {
        y: vec![0.0, 0.0],
        p1: 0.5,
        p2: 0.0,
        direction: StartDirection::IncreasingP,
    };
    let win = Window {
        p1_min: -1.0,
        p1_max: 1.0,
        p2_min: -1.0,
        p2_max: 1.0,
    };
    let inverted = Window {
        p2_min: 1.0,
        p2_max: -1.0,
        ..win
    };
    assert!(matches!(
        hopf_curve(&mut sys, &start, &settings(inverted)),
        Err(TwoParamError::InvalidSettings(_))
    ));
    let outside = CurveStart {
        p2: 3.0,
        ..start.clone()
    };
    assert!(matches!(
        hopf_curve(&mut sys, &outside, &settings(win)),
        Err(TwoParamError::StartOutside { .. })
    ));
    let short = CurveStart {
        y: vec![0.0],
        ..start.clone()
    };
    assert!(matches!(
        hopf_curve(&mut sys, &short, &settings(win)),
        Err(TwoParamError::Dimension { .. })
    ));
}
