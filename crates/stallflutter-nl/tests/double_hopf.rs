//! Double-Hopf (Hopf–Hopf) points and branch switching against closed forms: two van der Pol
//! oscillators ẍᵢ − (μᵢ − ξᵢ²)ẋᵢ + ωᵢ² ξᵢ = 0 (ξᵢ = xᵢ − cᵢ, equilibrium moved with the
//! parameters), coupled by cubic terms that leave the linearisation alone, plus an undamped
//! oscillator that sits on the imaginary axis at every parameter (a neutral mode that never
//! crosses), all behind a constant non-diagonal mass matrix. With μ₁ = p₂ − a p₁ − d₁ and
//! μ₂ = p₂ − b p₁ − d₂ the eigenvalues of oscillator i are μᵢ/2 ± i√(ωᵢ² − μᵢ²/4): the Hopf
//! curves are the lines p₂ = a p₁ + d₁ (ω = ω₁) and p₂ = b p₁ + d₂ (ω = ω₂), crossing at
//! p₁* = (d₂ − d₁)/(a − b), p₂* = a p₁* + d₁.

use faer::MatMut;
use stallflutter_nl::{
    hopf_curve_near, hopf_curve_switch, ContinuationSettings, CurveSettings, CurveStart, CurveStop,
    Edge, HbSystem, NewtonSettings, SecondParameter, SpecialPoint, StartDirection, Window,
};

const A: f64 = 0.5;
const D1: f64 = 0.1;
const B: f64 = -1.2;
const D2: f64 = 0.37;
const W1: f64 = 1.0;
const W2: f64 = 1.732_050_807_568_877_2; // √3: no 1:1, 1:2 or 1:3 resonance with ω₁
const W3: f64 = 2.9;
const KAPPA: f64 = 0.3;

/// Mass matrix rows (constant, invertible, not diagonal).
const MASS: [[f64; 6]; 6] = [
    [2.0, 0.3, 0.0, 0.0, 0.0, 0.0],
    [0.1, 1.0, 0.0, 0.0, 0.0, 0.2],
    [0.0, 0.0, 1.0, 0.2, 0.0, 0.0],
    [0.0, 0.0, 0.0, 1.5, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    [0.0, 0.4, 0.0, 0.0, 0.0, 1.0],
];

struct TwoVanDerPol {
    p2: f64,
}

impl TwoVanDerPol {
    /// Equilibrium positions c₁, c₂ at (p₁, p₂).
    fn centres(p1: f64, p2: f64) -> (f64, f64) {
        (0.3 * p1 - 0.1, 0.2 * p2 + 0.05)
    }

    /// g of ẏ = g(y) and its Jacobian, y = [x₁, v₁, x₂, v₂, x₃, v₃].
    fn field(&self, y: &[f64], p1: f64) -> ([f64; 6], [[f64; 6]; 6]) {
        let (c1, c2) = Self::centres(p1, self.p2);
        let (mu1, mu2) = (self.p2 - A * p1 - D1, self.p2 - B * p1 - D2);
        let (e1, e2) = (y[0] - c1, y[2] - c2);
        let (v1, v2) = (y[1], y[3]);
        let g = [
            v1,
            (mu1 - e1 * e1) * v1 - W1 * W1 * e1 + KAPPA * e2 * e2 * v1,
            v2,
            (mu2 - e2 * e2) * v2 - W2 * W2 * e2 + KAPPA * e1 * e1 * v2,
            y[5],
            -W3 * W3 * y[4],
        ];
        let mut j = [[0.0; 6]; 6];
        j[0][1] = 1.0;
        j[1][0] = -2.0 * e1 * v1 - W1 * W1;
        j[1][1] = mu1 - e1 * e1 + KAPPA * e2 * e2;
        j[1][2] = 2.0 * KAPPA * e2 * v1;
        j[2][3] = 1.0;
        j[3][2] = -2.0 * e2 * v2 - W2 * W2;
        j[3][3] = mu2 - e2 * e2 + KAPPA * e1 * e1;
        j[3][0] = 2.0 * KAPPA * e1 * v2;
        j[4][5] = 1.0;
        j[5][4] = -W3 * W3;
        (g, j)
    }
}

impl SecondParameter for TwoVanDerPol {
    fn second_parameter(&self) -> f64 {
        self.p2
    }
    fn set_second_parameter(&mut self, p2: f64) {
        self.p2 = p2;
    }
}

/// A ẏ = f = A g.
impl HbSystem for TwoVanDerPol {
    fn dim(&self) -> usize {
        6
    }
    fn mass(&mut self, _p: f64, mut out: MatMut<'_, f64>) {
        for r in 0..6 {
            for c in 0..6 {
                out[(r, c)] = MASS[r][c];
            }
        }
    }
    fn rhs(&mut self, y: &[f64], p: f64, out: &mut [f64]) {
        let (g, _) = self.field(y, p);
        for r in 0..6 {
            out[r] = (0..6).map(|k| MASS[r][k] * g[k]).sum();
        }
    }
    fn jacobian(&mut self, y: &[f64], p: f64, mut out: MatMut<'_, f64>) {
        let (_, j) = self.field(y, p);
        for r in 0..6 {
            for c in 0..6 {
                out[(r, c)] = (0..6).map(|k| MASS[r][k] * j[k][c]).sum();
            }
        }
    }
}

fn settings() -> CurveSettings {
    CurveSettings {
        continuation: ContinuationSettings {
            ds: 0.02,
            ds_max: 0.05,
            max_points: 2000,
            corrector: NewtonSettings {
                abs_tol: 1e-13,
                step_tol: 1e-12,
                max_iterations: 20,
                ..NewtonSettings::default()
            },
            ..Default::default()
        },
        window: Window {
            p1_min: -1.0,
            p1_max: 1.0,
            p2_min: -1.0,
            p2_max: 1.0,
        },
        ..Default::default()
    }
}

fn equilibrium(p1: f64, p2: f64) -> Vec<f64> {
    let (c1, c2) = TwoVanDerPol::centres(p1, p2);
    vec![c1, 0.0, c2, 0.0, 0.0, 0.0]
}

#[test]
fn double_hopf_point_located_and_the_second_curve_switched_onto() {
    let p1_star = (D2 - D1) / (A - B);
    let p2_star = A * p1_star + D1;
    let mut sys = TwoVanDerPol { p2: 0.0 };
    // Off the curve (p₂ = a p₁ + d₁ = −0.3 at p₁ = −0.8): the corrector moves p₂ onto it.
    let start = CurveStart {
        y: equilibrium(-0.8, -0.25),
        p1: -0.8,
        p2: -0.25,
        direction: StartDirection::IncreasingP,
    };
    // Seeded near ω₁: the neutral oscillator (Re λ = 0 at every p) is closer to the axis.
    let curve = hopf_curve_near(&mut sys, &start, W1, &settings()).unwrap();
    assert_eq!(curve.stop, CurveStop::LeftWindow { edge: Edge::P1Max });
    assert!(curve.points.len() > 10);
    for pt in &curve.points {
        assert!(
            (pt.p2 - (A * pt.p1 + D1)).abs() < 1e-10,
            "{} {}",
            pt.p1,
            pt.p2
        );
        assert!((pt.omega - W1).abs() < 1e-10);
        // Before the crossing every other mode is stable (the neutral one is no sign);
        // after it the second pair is unstable.
        let want = if pt.p1 < p1_star { 0 } else { 2 };
        if (pt.p1 - p1_star).abs() > 1e-6 {
            assert_eq!(pt.unstable_eigenvalues, Some(want), "at p₁ = {}", pt.p1);
        }
    }
    // Exactly one double-Hopf point, at the crossing of the two lines; the neutral mode
    // gives none.
    let dh: Vec<_> = curve
        .special
        .iter()
        .filter_map(|s| match s {
            SpecialPoint::DoubleHopf {
                p1,
                p2,
                omega1,
                omega2,
                refined,
            } => Some((*p1, *p2, *omega1, *omega2, *refined)),
            _ => None,
        })
        .collect();
    assert_eq!(dh.len(), 1, "{:?}", curve.special);
    let (p1, p2, w1, w2, refined) = dh[0];
    assert!(refined);
    assert!(
        (p1 - p1_star).abs() < 1e-8 && (p2 - p2_star).abs() < 1e-8,
        "double Hopf at ({p1}, {p2}), want ({p1_star}, {p2_star})"
    );
    assert!(
        (w1 - W1).abs() < 1e-8 && (w2 - W2).abs() < 1e-8,
        "ω {w1} {w2}"
    );
    assert_eq!(curve.double_hopf.len(), 1);
    let at = &curve.double_hopf[0];
    assert_eq!((at.p1, at.p2), (p1, p2));
    // μ₂ = (a − b) (p₁ − p₁*) along the first curve: growing with p₁.
    assert!(at.destabilising);
    assert!(at.lambda2.re.abs() < 1e-8);
    let want_y = equilibrium(p1_star, p2_star);
    for (a, b) in at.y.iter().zip(&want_y) {
        assert!((a - b).abs() < 1e-8);
    }

    // Switching: the second line, both ways from the crossing, with its closed-form exits:
    // towards increasing p₁ through p₁ = 1 at p₂ = b + d₂, towards decreasing p₁ through
    // p₂ = 1 at p₁ = (1 − d₂)/b.
    for (direction, edge, exit) in [
        (StartDirection::IncreasingP, Edge::P1Max, (1.0, B + D2)),
        (
            StartDirection::DecreasingP,
            Edge::P2Max,
            ((1.0 - D2) / B, 1.0),
        ),
    ] {
        let second = hopf_curve_switch(&mut sys, at, direction.clone(), &settings()).unwrap();
        assert_eq!(second.stop, CurveStop::LeftWindow { edge }, "{direction:?}");
        assert!(second.points.len() > 10);
        for pt in &second.points {
            assert!(
                (pt.p2 - (B * pt.p1 + D2)).abs() < 1e-10,
                "second curve ({}, {})",
                pt.p1,
                pt.p2
            );
            assert!((pt.omega - W2).abs() < 1e-10);
        }
        let first = &second.points[0];
        assert!((first.p1 - p1_star).abs() < 1e-8 && (first.p2 - p2_star).abs() < 1e-8);
        let last = second.points.last().unwrap();
        assert!(
            (last.p1 - exit.0).abs() < 1e-10 && (last.p2 - exit.1).abs() < 1e-10,
            "exit ({}, {}), want {exit:?}",
            last.p1,
            last.p2
        );
        // Along the second line μ₁ = (b − a)(p₁ − p₁*): the first pair is unstable for
        // p₁ < p₁*, i.e. on the decreasing side.
        let want = if direction == StartDirection::DecreasingP {
            2
        } else {
            0
        };
        for pt in second.points.iter().skip(1) {
            assert_eq!(pt.unstable_eigenvalues, Some(want));
        }
        // Any double-Hopf point it reports is the one it started from.
        for s in &second.special {
            if let SpecialPoint::DoubleHopf { p1, p2, .. } = s {
                assert!((p1 - p1_star).abs() < 1e-8 && (p2 - p2_star).abs() < 1e-8);
            }
        }
    }
}

/// A double-Hopf point with a malformed eigenvector is refused with an error, not a panic.
#[test]
fn switching_from_a_malformed_point_is_refused() {
    let mut sys = TwoVanDerPol { p2: 0.0 };
    let start = CurveStart {
        y: equilibrium(-0.8, -0.3),
        p1: -0.8,
        p2: -0.3,
        direction: StartDirection::IncreasingP,
    };
    let curve = hopf_curve_near(&mut sys, &start, W1, &settings()).unwrap();
    let mut at = curve.double_hopf[0].clone();
    at.eigenvector2.pop();
    assert!(hopf_curve_switch(&mut sys, &at, StartDirection::IncreasingP, &settings()).is_err());
    let mut at = curve.double_hopf[0].clone();
    at.lambda2.im = f64::NAN;
    assert!(hopf_curve_switch(&mut sys, &at, StartDirection::IncreasingP, &settings()).is_err());
}
