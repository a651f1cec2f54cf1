//! The fold of a piecewise-smooth branch as the extremum of p₂ along it
//! (`fold_by_extremum`, `fold_curve_by_extremum`) against closed forms, on a Bautin normal
//! form with a kinked term in the radial growth rate, balanced by AFT with one harmonic
//! (exact: the cycles are circles, so every time sample crosses the kink at once and the
//! balance's Jacobian jumps there):
//!
//!   ż = (g(|z|²) + iω) z,   g(ρ) = β₁ + β₂ ρ − ρ² − c (√ρ − r_c)⁺.
//!
//! A cycle of radius r exists where g(r²) = 0: β₁(r) = −β₂ r² + r⁴ + c (r − r_c)⁺, and the
//! fold of the branch in β₁ at fixed β₂ is the minimum of β₁(r). With r_c = 1/2, c = 1:
//! - β₂ ≤ 2r_c² = 1/2: a smooth fold, r² = β₂/2, β₁ = −β₂²/4;
//! - 1/2 ≤ β₂ ≤ (c + 4r_c³)/(2r_c) = 3/2: the fold sits on the kink, r = r_c,
//!   β₁ = −β₂ r_c² + r_c⁴, where dβ₁/dr jumps from negative to positive and the fold system
//!   R_x φ = 0 has no solution.

use faer::MatMut;
use stallflutter_nl::{
    fold_at, fold_by_extremum, fold_curve_by_extremum, AutonomousHb, ContinuationSettings,
    CurveSettings, Extremum, ExtremumCurveSettings, ExtremumCurveStop, ExtremumError,
    ExtremumSettings, HbSettings, HbSystem, NewtonSettings, Problem, SecondParameter, Window,
};

const OMEGA: f64 = 2.0;
const RC: f64 = 0.5;
const C: f64 = 1.0;

/// ż = (g(r; β₁, β₂) + iω) z, r = |z|, in Cartesian coordinates: the cycles are circles of
/// radius r with g(r) = 0. p (of HbSystem) = β₂, the second parameter β₁; `rate` gives
/// (g, ∂g/∂r) at (r, β₁, β₂).
#[derive(Debug, Clone)]
struct Radial {
    beta1: f64,
    rate: fn(f64, f64, f64) -> (f64, f64),
}

impl SecondParameter for Radial {
    fn second_parameter(&self) -> f64 {
        self.beta1
    }
    fn set_second_parameter(&mut self, p2: f64) {
        self.beta1 = p2;
    }
}

impl HbSystem for Radial {
    fn dim(&self) -> usize {
        2
    }
    fn mass(&mut self, _p: f64, mut out: MatMut<'_, f64>) {
        out.fill(0.0);
        out[(0, 0)] = 1.0;
        out[(1, 1)] = 1.0;
    }
    fn rhs(&mut self, y: &[f64], p: f64, out: &mut [f64]) {
        let (g, _) = (self.rate)(y[0].hypot(y[1]), self.beta1, p);
        out[0] = g * y[0] - OMEGA * y[1];
        out[1] = OMEGA * y[0] + g * y[1];
    }
    fn jacobian(&mut self, y: &[f64], p: f64, mut out: MatMut<'_, f64>) {
        let r = y[0].hypot(y[1]);
        let (g, dg) = (self.rate)(r, self.beta1, p);
        // ∂g/∂y_c = g′(r) y_c / r.
        for i in 0..2 {
            for j in 0..2 {
                out[(i, j)] = dg / r * y[j] * y[i] + if i == j { g } else { 0.0 };
            }
        }
        out[(0, 1)] -= OMEGA;
        out[(1, 0)] += OMEGA;
    }
}

/// The kinked Bautin rate g = β₁ + β₂ r² − r⁴ − c (r − r_c)⁺ (module docs).
fn kinked(r: f64, beta1: f64, beta2: f64) -> (f64, f64) {
    let stalled = r > RC;
    let kink = if stalled { C * (r - RC) } else { 0.0 };
    let slope = if stalled { C } else { 0.0 };
    (
        beta1 + beta2 * r * r - r.powi(4) - kink,
        2.0 * beta2 * r - 4.0 * r.powi(3) - slope,
    )
}

/// The cusp rate g = β₁ + (r − 1)³ − β₂ (r − 1) ([`extremum_fold_curve_ends_at_the_cusp`]).
fn cusp(r: f64, beta1: f64, beta2: f64) -> (f64, f64) {
    (
        beta1 + (r - 1.0).powi(3) - beta2 * (r - 1.0),
        3.0 * (r - 1.0).powi(2) - beta2,
    )
}

/// The balance (one harmonic; the cycles are circles) of the radial system with `rate` and
/// its exact cycle of radius `r`: y = r (sin θ, −cos θ), which meets the phase condition
/// a₁ = 0 of the first state.
fn circle_of(rate: fn(f64, f64, f64) -> (f64, f64), r: f64) -> (AutonomousHb<Radial>, Vec<f64>) {
    let hb = AutonomousHb::new(Radial { beta1: 0.0, rate }, HbSettings::default()).unwrap();
    let l = hb.layout();
    let mut x = vec![0.0; hb.dim()];
    x[l.sin_index(1, 0)] = r;
    x[l.cos_index(1, 1)] = -r;
    x[l.coeff_len()] = OMEGA;
    (hb, x)
}

fn tight() -> NewtonSettings {
    NewtonSettings {
        abs_tol: 1e-13,
        step_tol: 1e-13,
        max_iterations: 30,
        ..NewtonSettings::default()
    }
}

fn extremum_settings() -> ExtremumSettings {
    ExtremumSettings {
        corrector: tight(),
        ..ExtremumSettings::default()
    }
}

/// The closed-form fold (β₁, r) at β₂ ≤ 3/2.
fn closed_form(beta2: f64) -> (f64, f64) {
    if beta2 <= 2.0 * RC * RC {
        (-beta2 * beta2 / 4.0, (beta2 / 2.0).sqrt())
    } else {
        (-beta2 * RC * RC + RC.powi(4), RC)
    }
}

/// β₁ of the cycle of radius r at β₂ (g(r²) = 0).
fn beta1_of(r: f64, beta2: f64) -> f64 {
    -beta2 * r * r + r.powi(4) + C * (r - RC).max(0.0)
}

/// The kinked system's cycle of radius `r` at β₂ and its β₁.
fn circle(r: f64, beta2: f64) -> (AutonomousHb<Radial>, Vec<f64>, f64) {
    let (hb, x) = circle_of(kinked, r);
    (hb, x, beta1_of(r, beta2))
}

/// The kinked system's minimum fold at β₂, searched from its cycle of radius `r0` with a
/// first bracket of ± 0.05, and the balance.
fn search_from(r0: f64, beta2: f64) -> (AutonomousHb<Radial>, stallflutter_nl::ExtremumFold) {
    let (mut hb, x, b0) = circle(r0, beta2);
    let f = fold_by_extremum(
        &mut hb,
        &x,
        beta2,
        b0,
        r0,
        0.05,
        Extremum::Minimum,
        &extremum_settings(),
    )
    .unwrap();
    (hb, f)
}

/// At a smooth fold (β₂ = 0.3) and on the kink (β₂ = 1): β₁ to 1e-10 and r to the
/// closed form; the reported spread bounds the error; the fold system of `cycle_fold` has
/// no solution on the kink.
#[test]
fn extremum_fold_matches_closed_form_smooth_and_on_the_kink() {
    // From the cycle at 70 % of the fold's radius.
    let (_, f) = search_from(0.7 * closed_form(0.3).1, 0.3);
    let (b1, r) = closed_form(0.3);
    assert!((f.p2 - b1).abs() < 1e-10, "β₁ {} closed form {b1}", f.p2);
    assert!(
        (f.amplitude - r).abs() < 1e-5,
        "r {} closed form {r}",
        f.amplitude
    );
    assert!((f.p2 - b1).abs() <= f.p2_spread + 1e-13);
    assert!(f.bracket.0 <= r && r <= f.bracket.1 || (f.amplitude - r).abs() < 1e-5);

    // On the kink, from a point of the branch at β₂ = 1.
    let (mut hb, f) = search_from(0.8 * RC, 1.0);
    let (b1, r) = closed_form(1.0);
    assert!((f.p2 - b1).abs() < 1e-10, "β₁ {} closed form {b1}", f.p2);
    assert!(
        (f.amplitude - r).abs() < 1e-9,
        "r {} closed form {r}",
        f.amplitude
    );
    assert!(f.bracket.0 <= r && r <= f.bracket.1);
    // The fold system R = 0, R_x φ = 0 cannot be solved there.
    let settings = CurveSettings {
        continuation: ContinuationSettings {
            corrector: tight(),
            ..Default::default()
        },
        window: Window {
            p1_min: 0.0,
            p1_max: 2.0,
            p2_min: -2.0,
            p2_max: 1.0,
        },
        ..Default::default()
    };
    let by_fold_system = fold_at(&mut hb, &f.x, None, 1.0, f.p2, &settings);
    assert!(
        by_fold_system.is_err(),
        "the fold system converged on the kink: {by_fold_system:?}"
    );
}

/// The curve from the smooth fold at β₂ = 0.2 (searched from the cycle at 1.2 times its radius) to β₂ = 1.2, through the switch to the kink
/// at β₂ = 1/2: every point on the closed form to 1e-10, the stations landed on, the end
/// reached; a maximum is found as well (β₁ → −β₁).
#[test]
fn extremum_fold_curve_follows_the_closed_form_through_the_kink() {
    let r0 = 1.2 * closed_form(0.2).1;
    let (mut hb, x, b0) = circle(r0, 0.2);
    let start = fold_by_extremum(
        &mut hb,
        &x,
        0.2,
        b0,
        r0,
        0.02,
        Extremum::Minimum,
        &extremum_settings(),
    )
    .unwrap();
    let stations = vec![0.3, 0.5, 0.7, 1.0];
    let settings = ExtremumCurveSettings {
        point: extremum_settings(),
        p1_end: 1.2,
        p2_window: (-2.0, 1.0),
        step: 0.05,
        min_step: 1e-4,
        max_step: 0.2,
        max_p2_change: 0.1,
        min_amplitude: 1e-3,
        stations: stations.clone(),
        max_points: 100,
    };
    let curve = fold_curve_by_extremum(&mut hb, &start, Extremum::Minimum, &settings).unwrap();
    assert_eq!(curve.stop, ExtremumCurveStop::Reached);
    assert!((curve.points.last().unwrap().p1 - 1.2).abs() < 1e-15);
    for s in stations {
        assert!(curve.points.iter().any(|p| p.p1 == s), "station {s} missed");
    }
    let mut on_kink = 0;
    for p in &curve.points {
        let (b1, r) = closed_form(p.p1);
        assert!(
            (p.p2 - b1).abs() < 1e-10,
            "β₂ {}: β₁ {} closed form {b1}",
            p.p1,
            p.p2
        );
        assert!(
            (p.amplitude - r).abs() < 1e-5,
            "β₂ {}: r {}",
            p.p1,
            p.amplitude
        );
        if p.p1 > 0.5 {
            assert!((p.amplitude - r).abs() < 1e-9);
            on_kink += 1;
        }
    }
    assert!(on_kink >= 3);

    // The same fold as a maximum of −β₁: the system with β₁ replaced by its negative.
    struct Negated(AutonomousHb<Radial>);
    impl SecondParameter for Negated {
        fn second_parameter(&self) -> f64 {
            -self.0.second_parameter()
        }
        fn set_second_parameter(&mut self, p2: f64) {
            self.0.set_second_parameter(-p2)
        }
    }
    impl Problem for Negated {
        fn dim(&self) -> usize {
            self.0.dim()
        }
        fn residual(&mut self, x: &[f64], p: f64, r: &mut [f64]) {
            self.0.residual(x, p, r)
        }
        fn jacobian(&mut self, x: &[f64], p: f64, jx: MatMut<'_, f64>, jp: &mut [f64]) {
            self.0.jacobian(x, p, jx, jp)
        }
        fn amplitude(&self, x: &[f64]) -> f64 {
            self.0.amplitude(x)
        }
    }
    let mut neg = Negated(hb);
    let f = fold_by_extremum(
        &mut neg,
        &start.x,
        0.2,
        -start.p2,
        start.amplitude,
        0.02,
        Extremum::Maximum,
        &extremum_settings(),
    )
    .unwrap();
    assert!((f.p2 + closed_form(0.2).0).abs() < 1e-10);
}

/// Where p₂ has no extremum along the branch (β₂ < 0: the branch is supercritical,
/// β₁(r) = |β₂| r² + r⁴ rises from the Hopf point) the search ends with `NoExtremum`
/// within its budget, not a hang.
#[test]
fn no_extremum_is_reported_within_the_budget() {
    let r = 0.3;
    let (mut hb, x, beta1) = circle(r, -0.5);
    let settings = ExtremumSettings {
        max_solves: 40,
        ..extremum_settings()
    };
    let got = fold_by_extremum(
        &mut hb,
        &x,
        -0.5,
        beta1,
        r,
        0.05,
        Extremum::Minimum,
        &settings,
    );
    assert!(
        matches!(
            got,
            Err(ExtremumError::NoExtremum {
                trend: "falling",
                ..
            })
        ),
        "{got:?}"
    );
}

/// The radial system with the cusp rate g = β₁ + (r − 1)³ − β₂ (r − 1): cycles of radius r
/// where β₁(r) = −(r − 1)³ + β₂ (r − 1). For β₂ > 0 the branch has a minimum of β₁ at
/// r = 1 − s and a maximum at 1 + s, s = √(β₂/3), β₁* = ∓2s³; they merge at the cusp
/// (β₂, β₁) = (0, 0), r = 1, and for β₂ < 0 the branch has no fold.
///
/// The minimum-fold curve from β₂ = 0.3 towards −0.1: every point on
/// β₁ = −2s³, r = 1 − s to 1e-9, and the curve ends where the fold vanishes
/// (`Vanished`), at the cusp β₂ = 0 to within the smallest step.
#[test]
fn extremum_fold_curve_ends_at_the_cusp() {
    let beta2 = 0.3;
    let s = (beta2 / 3.0f64).sqrt();
    let r0 = 0.9 * (1.0 - s);
    let (mut hb, x) = circle_of(cusp, r0);
    let b0 = -(r0 - 1.0).powi(3) + beta2 * (r0 - 1.0);
    let start = fold_by_extremum(
        &mut hb,
        &x,
        beta2,
        b0,
        r0,
        0.02,
        Extremum::Minimum,
        &extremum_settings(),
    )
    .unwrap();
    let min_step = 1e-5;
    let settings = ExtremumCurveSettings {
        point: extremum_settings(),
        p1_end: -0.1,
        p2_window: (-1.0, 1.0),
        step: 0.02,
        min_step,
        max_step: 0.05,
        max_p2_change: 0.05,
        min_amplitude: 1e-3,
        stations: Vec::new(),
        max_points: 400,
    };
    let curve = fold_curve_by_extremum(&mut hb, &start, Extremum::Minimum, &settings).unwrap();
    for p in &curve.points {
        let s = (p.p1 / 3.0).sqrt();
        assert!(
            (p.p2 + 2.0 * s.powi(3)).abs() < 1e-9,
            "β₂ {}: β₁ {} closed form {}",
            p.p1,
            p.p2,
            -2.0 * s.powi(3)
        );
        assert!(
            (p.amplitude - (1.0 - s)).abs() < 1e-4,
            "β₂ {}: r {}",
            p.p1,
            p.amplitude
        );
    }
    match curve.stop {
        ExtremumCurveStop::Vanished { p1, .. } => {
            eprintln!("{} points, vanished at β₂ = {p1:.3e}", curve.points.len());
            assert!(p1 > 0.0 && p1 < 2.0 * min_step, "cusp at β₂ = {p1}");
        }
        other => panic!("the curve did not end at the cusp: {other:?}"),
    }
}
