//! The flutter (Hopf) curve of the wing in the plane of a case key and the airspeed
//!: the linear flutter condition of spec §6.2 continued in two parameters with the
//! generic two-parameter core of `stallflutter-nl`, so that the map says where the flutter
//! speed goes as the key changes and where and in which direction the curve leaves the
//! searched window (e.g. why no flutter is found above some root angle).
//!
//! The family is A ẏ = f(y; key, U) of spec §5 in the row-scaled form of
//! [`crate::analysis::aft::WingHb`] with p₁ = the key's value (as written in the case, e.g.
//! degrees) and p₂ = U. Every change of the key rebuilds the model from the case with the
//! key overridden, exactly like `--set`; the last few models are cached because the
//! continuation's differences in p₁ come back to the same values.
//!
//! Along the Hopf curve: the criticality from l₁ ([`criticality`]), generalized Hopf points,
//! the divergence (static fold) curve through the zero-Hopf point. [`fold_map`]: the fold
//! curve of the classical LCO branch (spec §6.3a) by the fold system of `cycle_fold`, in
//! segments across the non-smooth points of the stall's describing function.
//!
//! Several modes: [`flutter_map`] traces the Hopf curve of every mode whose branch of the
//! flutter sweep crosses Re λ = 0 at either end of the key's range, reports where two curves
//! cross (`mode-crossing`, a double-Hopf point of the generic core) and switches there onto
//! the other mode's curve when no curve traced so far is it. Not here yet (see the issue):
//! the AFT fold curve.

use std::sync::Arc;

use faer::reborrow::ReborrowMut;
use faer::{Mat, MatMut};
use serde::Serialize;

use crate::analysis::aft::WingHb;
use crate::analysis::calibrate::apply;
use crate::analysis::flutter::{self, FlutterSettings};
use crate::analysis::harmonic_balance::{
    classical_hopf_start, trace_classical, ClassicalHb, ClassicalSettings, HbError,
};
use crate::analysis::lco;
use crate::analysis::statics;
use crate::case::{Case, CaseError};
use crate::model::{Model, Wing};
use crate::nl::continuation::Problem;
use crate::nl::{
    fold_curve, hopf_curve_near, hopf_curve_switch, static_fold_curve, ContinuationSettings,
    CurveSettings, CurveStart, CurveStop, DoubleHopfPoint, Edge, FoldStart, HbSystem, HopfCurve,
    HopfCurvePoint, NewtonSettings, Parameter, SecondParameter, SpecialPoint, StartDirection,
    Window,
};

/// Settings of a map: the key, its range, the speed window and the continuation.
#[derive(Debug, Clone)]
pub struct MapSettings {
    /// Dotted case key of p₁ (e.g. `environment.root_angle_deg`).
    pub key: String,
    /// Range of the key's value (case units).
    pub range: (f64, f64),
    /// Airspeed window (m/s); the flutter speed at `range.0` is searched on this interval.
    pub speeds: (f64, f64),
    /// Speed samples of the flutter sweep that finds the start (ascending inside `speeds`).
    pub sweep_points: usize,
    /// Flutter sweep and static solver of the start.
    pub flutter: FlutterSettings,
    /// Initial arclength step (weighted metric: key and U scaled by their window sizes).
    pub ds: f64,
    /// Largest arclength step.
    pub ds_max: f64,
    /// Point budget of each curve.
    pub max_points: usize,
    /// Step (in the balance's unknowns, ∞-norm) of the differences of the classical HB
    /// Jacobian along the fold's null vector (fold curve only).
    pub fold_derivative_step: f64,
}

impl MapSettings {
    /// Defaults for `key` over `range` (case units) and `speeds` (m/s).
    pub fn new(key: &str, range: (f64, f64), speeds: (f64, f64)) -> Self {
        MapSettings {
            key: key.to_string(),
            range,
            speeds,
            sweep_points: 45,
            flutter: FlutterSettings {
                tol: 1e-6,
                ..FlutterSettings::default()
            },
            ds: 0.02,
            ds_max: 0.05,
            max_points: 400,
            fold_derivative_step: 1e-5,
        }
    }
}

/// One point of the Hopf (flutter) curve.
#[derive(Debug, Clone, Serialize)]
pub struct MapHopfPoint {
    /// The key's value (case units).
    pub param: f64,
    /// Flutter speed (m/s).
    pub speed_m_s: f64,
    /// Flutter frequency (Hz).
    pub frequency_hz: f64,
    /// The flutter mode the curve follows (named by the sweep at its start, e.g. "torsion-1";
    /// the curve is continued in that eigenpair, so the name holds along it). A curve
    /// switched onto at a mode crossing is named by the sweep at the nearer end of the range
    /// (the branch nearest in frequency there).
    pub mode: String,
    /// Which of the map's Hopf curves the point is on (0: the flutter mode's from the low
    /// end of the range; the others in the order they were traced, [`flutter_map`]).
    pub curve: usize,
    /// First Lyapunov coefficient of the smooth model (module docs), if it could be formed.
    pub l1: Option<f64>,
    /// "subcritical" (l₁ > 0: the cycles born here coexist with stable rest, hysteresis),
    /// "supercritical" (l₁ < 0) or "unknown" (l₁ could not be formed); see [`criticality`].
    pub criticality: String,
    /// The equilibrium (full state of spec §5) at this point.
    #[serde(skip)]
    pub state: Vec<f64>,
}

/// One point of the divergence (static fold) curve: a real eigenvalue of the linearisation
/// about the static state is zero, the static branch folds (spec §3.1, §6.2).
#[derive(Debug, Clone, Serialize)]
pub struct MapDivergencePoint {
    /// The key's value (case units).
    pub param: f64,
    /// Divergence speed (m/s).
    pub speed_m_s: f64,
}

/// A special point of one of the map's curves.
#[derive(Debug, Clone, Serialize)]
pub struct MapSpecialPoint {
    /// Of the Hopf curve: "generalized-hopf", "l1-sign-jump" (l₁ changes sign by a jump,
    /// not through zero),
    /// "turning-point-param" (the curve turns back in the key: beyond it this mode does not
    /// flutter), "turning-point-speed", "zero-hopf" (the static equilibrium folds: beyond it
    /// the curve is the flutter condition of the other, unphysical sheet of equilibria),
    /// "window-exit". Of the fold curve ([`map`]): "cusp", "fold-nonsmooth" (the curve was
    /// restarted past a non-smooth point, [`fold_map`]), and the same turning points and
    /// exit prefixed "fold-"; of the divergence curve, prefixed "divergence-".
    pub kind: String,
    /// The key's value (case units).
    pub param: f64,
    /// Airspeed (m/s).
    pub speed_m_s: f64,
    /// Window exits: the edge ("param-min", "param-max", "speed-min", "speed-max") and the
    /// unit direction (d param, dU) in which the curve leaves (plain units).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge: Option<String>,
    /// Window exits: the unit direction (d param, dU) of the exit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub direction: Option<[f64; 2]>,
}

/// The map: the curves in (key, U), their special points and why they ended.
#[derive(Debug, Clone, Serialize)]
pub struct MapResult {
    /// The dotted case key of the first parameter.
    pub key: String,
    /// The Hopf (flutter) curve from the sweep's flutter point at the low end of the range.
    pub hopf_curve: Vec<MapHopfPoint>,
    /// Special points of all curves (the fold and divergence curves' prefixed).
    pub special_points: Vec<MapSpecialPoint>,
    /// Why the curve ended.
    pub stop: String,
    /// The divergence curve through the Hopf curve's zero-Hopf point, both ways from it (empty
    /// when the Hopf curve meets none in the window).
    pub divergence_curve: Vec<MapDivergencePoint>,
    /// The fold curve of the classical LCO branch ([`fold_map`]; empty from [`flutter_map`]).
    pub fold_curve: Vec<MapFoldPoint>,
    /// Why the fold curve ended, or why there is none (`None` from [`flutter_map`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fold_stop: Option<String>,
}

/// Why a map could not be made.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// A setting out of its range (the text says which).
    #[error("map settings: {0}")]
    Settings(String),
    /// The key cannot be set to a value of its range (the case error names the key; it is
    /// added only where it does not).
    #[error("{}", case_message(key, source))]
    Case {
        /// The dotted case key.
        key: String,
        /// Why.
        #[source]
        source: CaseError,
    },
    /// The flutter sweep that finds the start.
    #[error(transparent)]
    Flutter(#[from] flutter::FlutterError),
    /// A static equilibrium on the curve.
    #[error(transparent)]
    Static(#[from] statics::StaticError),
    /// No flutter point at the start of the key's range.
    #[error("no flutter point at {key} = {value} in {lo}–{hi} m/s: the map needs a start on the Hopf curve")]
    NoStart {
        /// The dotted case key.
        key: String,
        /// Its value at the start.
        value: f64,
        /// Lowest speed searched (m/s).
        lo: f64,
        /// Highest speed searched (m/s).
        hi: f64,
    },
    /// The two-parameter continuation failed.
    #[error("Hopf curve: {0}")]
    Curve(#[from] crate::nl::TwoParamError),
    /// The wing's vector field (the AFT system) could not be built.
    #[error("AFT system: {0}")]
    Aft(#[from] crate::analysis::aft::AftError),
    /// The classical LCO branch that starts the fold curve failed.
    #[error("classical LCO branch for the fold curve: {0}")]
    Hb(#[from] HbError),
}

/// A sign change of l₁ whose bisection ends below this fraction of the curve's median |l₁|
/// is reported as a generalized Hopf point (see [`flutter_map`]).
const GH_FRACTION: f64 = 1e-3;

/// Points of one fold-curve segment (see [`fold_map`]).
const SEGMENT_POINTS: usize = 40;
/// Segments of one fold curve.
const MAX_SEGMENTS: usize = 200;
/// The jump in the key past a non-smooth point of the fold curve, as a fraction of the range.
const NONSMOOTH_JUMP: f64 = 2e-3;
/// Restarts from the one-parameter branch past a non-smooth point, each twice as far.
const RESTARTS: usize = 5;

/// Models for the last few key values.
const CACHE: usize = 4;

/// The kind of a special point where two modes' Hopf curves cross (a double-Hopf point).
const MODE_CROSSING: &str = "mode-crossing";

/// The wing family: HbSystem in p = key value, second parameter U.
struct WingFamily {
    base: Case,
    key: String,
    speed: f64,
    scale: Vec<f64>,
    omega_ref: f64,
    /// (key value, system), most recent last; `None`: the case rejected the value.
    cache: Vec<(f64, Option<WingHb>)>,
}

impl WingFamily {
    fn build(&self, value: f64) -> Option<WingHb> {
        let case = apply(&self.base, &[(self.key.clone(), format!("{value:?}"))]).ok()?;
        let model = Model::new(&Wing::new(&case).ok()?, self.speed).ok()?;
        WingHb::new(model, self.scale.clone(), self.omega_ref).ok()
    }

    /// The system at key value `p` (built or taken from the cache).
    fn at(&mut self, p: f64) -> Option<&mut WingHb> {
        let i = match self.cache.iter().position(|(v, _)| *v == p) {
            Some(i) => i,
            None => {
                let hb = self.build(p);
                if self.cache.len() == CACHE {
                    self.cache.remove(0);
                }
                self.cache.push((p, hb));
                self.cache.len() - 1
            }
        };
        self.cache[i].1.as_mut()
    }
}

impl SecondParameter for WingFamily {
    fn second_parameter(&self) -> f64 {
        self.speed
    }
    fn set_second_parameter(&mut self, p2: f64) {
        self.speed = p2;
    }
}

impl HbSystem for WingFamily {
    fn dim(&self) -> usize {
        self.scale.len()
    }
    fn mass(&mut self, p: f64, mut out: MatMut<'_, f64>) {
        let u = self.speed;
        match self.at(p) {
            Some(hb) => hb.mass(u, out),
            None => out.fill(f64::NAN),
        }
    }
    fn rhs(&mut self, y: &[f64], p: f64, out: &mut [f64]) {
        let u = self.speed;
        match self.at(p) {
            Some(hb) => hb.rhs(y, u, out),
            None => out.fill(f64::NAN),
        }
    }
    fn jacobian(&mut self, y: &[f64], p: f64, mut out: MatMut<'_, f64>) {
        let u = self.speed;
        match self.at(p) {
            Some(hb) => hb.jacobian(y, u, out),
            None => out.fill(f64::NAN),
        }
    }
}

fn key_value(case: &Case, key: &str, value: f64) -> Result<Case, MapError> {
    apply(case, &[(key.to_string(), format!("{value:?}"))]).map_err(|source| MapError::Case {
        key: key.to_string(),
        source,
    })
}

/// The message of [`MapError::Case`]: the case error, prefixed by the key when it does not
/// name it.
fn case_message(key: &str, source: &CaseError) -> String {
    let text = source.to_string();
    if text.contains(key) {
        text
    } else {
        format!("case key {key}: {text}")
    }
}

/// The checks of a map that need no computation: the settings and the key at both ends of
/// its range (the CLI runs them before it claims an output directory).
pub fn check(case: &Case, settings: &MapSettings) -> Result<(), MapError> {
    check_settings(settings)?;
    for value in [settings.range.0, settings.range.1] {
        key_value(case, &settings.key, value)?;
    }
    Ok(())
}

/// The range, speed window and sweep size of `settings`, checked.
fn check_settings(settings: &MapSettings) -> Result<(), MapError> {
    let (k0, k1) = settings.range;
    let (u0, u1) = settings.speeds;
    if !(k0.is_finite() && k1.is_finite() && k0 < k1) {
        return Err(MapError::Settings(format!(
            "range {k0}:{k1} must be finite and ascending"
        )));
    }
    if !(u0 > 0.0 && u1.is_finite() && u0 < u1) {
        return Err(MapError::Settings(format!(
            "speeds {u0}:{u1} must be positive and ascending"
        )));
    }
    if settings.sweep_points < 2 {
        return Err(MapError::Settings("sweep_points must be at least 2".into()));
    }
    Ok(())
}

/// The two-parameter continuation settings of a map: window = range × speeds, arclength in
/// units of the window's sides.
fn curve_settings(settings: &MapSettings) -> CurveSettings {
    let (k0, k1) = settings.range;
    let (u0, u1) = settings.speeds;
    CurveSettings {
        continuation: ContinuationSettings {
            ds: settings.ds,
            ds_min: 1e-7,
            ds_max: settings.ds_max,
            max_points: settings.max_points,
            corrector: NewtonSettings {
                abs_tol: 1e-10,
                step_tol: 1e-10,
                max_iterations: 15,
                ..NewtonSettings::default()
            },
            ..Default::default()
        },
        window: Window {
            p1_min: k0,
            p1_max: k1,
            p2_min: u0,
            p2_max: u1,
        },
        state_scale: Vec::new(),
        scale_p1: k1 - k0,
        scale_p2: u1 - u0,
        derivative_step: 1e-4,
        ..CurveSettings::default()
    }
}

/// Where a mode's branch of a flutter sweep crosses Re λ = 0 between two sweep speeds: the
/// start of its Hopf curve (speed and frequency interpolated; the curve's corrector moves
/// the speed onto the curve).
#[derive(Debug, Clone)]
struct ModeStart {
    /// The key's value of the sweep.
    value: f64,
    /// Interpolated crossing speed (m/s).
    speed: f64,
    /// Interpolated frequency (Hz).
    frequency_hz: f64,
    /// The sweep's name of the mode.
    mode: String,
    /// Towards the inside of the key's range.
    direction: StartDirection,
}

/// Every crossing of Re λ = 0 (either way) of every tracked branch of `res`, the sweep at key
/// value `value`; damping ratios within `neutral` of zero count as no sign.
fn mode_starts(
    res: &flutter::FlutterResult,
    value: f64,
    neutral: f64,
    direction: StartDirection,
) -> Vec<ModeStart> {
    let mut out = Vec::new();
    for b in &res.branches {
        for w in b.points.windows(2) {
            let (za, zb) = (w[0].damping_ratio, w[1].damping_ratio);
            if za.abs() <= neutral || zb.abs() <= neutral || za * zb >= 0.0 {
                continue;
            }
            let t = za / (za - zb);
            out.push(ModeStart {
                value,
                speed: w[0].speed_m_s + t * (w[1].speed_m_s - w[0].speed_m_s),
                frequency_hz: w[0].frequency_hz + t * (w[1].frequency_hz - w[0].frequency_hz),
                mode: b.kind.to_string(),
                direction: direction.clone(),
            });
        }
    }
    out
}

/// The sweep's name for the mode with frequency `frequency_hz` near speed `speed`: the branch
/// whose frequency at the sweep speed nearest `speed` is closest.
fn mode_named(res: &flutter::FlutterResult, speed: f64, frequency_hz: f64) -> String {
    res.branches
        .iter()
        .filter_map(|b| {
            let p = b.points.iter().min_by(|x, y| {
                (x.speed_m_s - speed)
                    .abs()
                    .total_cmp(&(y.speed_m_s - speed).abs())
            })?;
            Some(((p.frequency_hz - frequency_hz).abs(), b.kind.to_string()))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map_or_else(|| "unnamed".to_string(), |(_, k)| k)
}

/// The Hopf curve through the sweep's crossing `s`: the equilibrium and the eigenpair nearest
/// its frequency at its key value and interpolated speed seed the corrector.
fn trace_from(
    case: &Case,
    settings: &MapSettings,
    family: &mut WingFamily,
    cs: &CurveSettings,
    s: &ModeStart,
) -> Result<HopfCurve, MapError> {
    let c = key_value(case, &settings.key, s.value)?;
    let wing = Wing::new(&c).map_err(flutter::FlutterError::from)?;
    let x = statics::equilibrium(&wing, s.speed, &settings.flutter.statics)?;
    let model = Model::new(&wing, s.speed).map_err(flutter::FlutterError::from)?;
    let pair = flutter::pair_near(&model, &x, s.frequency_hz)?;
    let start = CurveStart {
        y: model.steady_state(&x),
        p1: s.value,
        p2: s.speed,
        direction: s.direction.clone(),
    };
    Ok(hopf_curve_near(family, &start, pair.value.im.abs(), cs)?)
}

/// A Hopf curve of the map with the name of its mode.
struct Traced {
    mode: String,
    curve: HopfCurve,
}

/// Hopf curves of the map: the flutter mode's and at most this many more.
const MAX_CURVES: usize = 8;

/// A mode-crossing special point (a double-Hopf point: two modes' Hopf curves cross).
fn mode_crossing(param: f64, speed_m_s: f64) -> MapSpecialPoint {
    MapSpecialPoint {
        kind: MODE_CROSSING.to_string(),
        param,
        speed_m_s,
        edge: None,
        direction: None,
    }
}

/// The Hopf (flutter) curves of `case` in (key, U): the flutter mode's, started from the
/// flutter point of the one-parameter flutter sweep at the low end of the key's range, then
/// the curve of every other crossing of Re λ = 0 that the sweeps at both ends of the range
/// find (each mode's branch, either way) and that no curve traced so far passes through, and
/// at every crossing of two curves (a refined double-Hopf point on the stability boundary)
/// the other mode's curve, both ways from the crossing, unless it is traced already. A curve
/// beyond the first that cannot be started or followed leaves the others standing and is
/// named in `stop`.
pub fn flutter_map(case: &Case, settings: &MapSettings) -> Result<MapResult, MapError> {
    check_settings(settings)?;
    let (k0, k1) = settings.range;
    let (u0, u1) = settings.speeds;
    // Start: the flutter point at the low end of the range.
    let start_case = key_value(case, &settings.key, k0)?;
    let base = Wing::new(&start_case).map_err(flutter::FlutterError::from)?;
    let speeds: Vec<f64> = (0..settings.sweep_points)
        .map(|i| u0 + (u1 - u0) * i as f64 / (settings.sweep_points - 1) as f64)
        .collect();
    let res = flutter::sweep(&base, &speeds, &settings.flutter)?;
    let uf = res.flutter_speed_m_s.ok_or_else(|| MapError::NoStart {
        key: settings.key.clone(),
        value: k0,
        lo: u0,
        hi: u1,
    })?;
    let x = statics::equilibrium(&base, uf, &settings.flutter.statics)?;
    let model = Model::new(&base, uf).map_err(flutter::FlutterError::from)?;
    let pair = flutter::pair_near(&model, &x, res.flutter_frequency_hz.unwrap_or(0.0))?;
    // The full state: structure at rest, aerodynamic states at their steady values.
    let y = model.steady_state(&x);
    let mode = res.flutter_mode.map(|m| m.to_string()).unwrap_or_default();
    // Row scales from the critical mode's amplitude (floored), frequency from its eigenvalue.
    let vmax = pair.vector.iter().fold(0.0_f64, |m, v| m.max(v.norm()));
    let scale: Vec<f64> = pair
        .vector
        .iter()
        .map(|v| v.norm().max(1e-3 * vmax).max(f64::MIN_POSITIVE))
        .collect();
    let omega_ref = pair.value.im.abs();
    let mut family = WingFamily {
        base: case.clone(),
        key: settings.key.clone(),
        speed: uf,
        scale,
        omega_ref,
        cache: Vec::new(),
    };
    let cs = curve_settings(settings);
    let start = CurveStart {
        y,
        p1: k0,
        p2: uf,
        direction: StartDirection::IncreasingP,
    };
    // Seeded with the sweep's flutter pair: an undamped mode that no airspeed couples (the
    // chordwise mode of a wing without root angle or gravity) sits on the imaginary axis at
    // every U and would otherwise be taken for the critical one.
    let curve = hopf_curve_near(&mut family, &start, omega_ref, &cs)?;
    let mut curves = vec![Traced {
        mode: mode.clone(),
        curve,
    }];
    // What did not work beyond the first curve, for the stop text.
    let mut notes: Vec<String> = Vec::new();

    // The other modes' crossings at both ends of the range.
    // A sweep that fails at the high end leaves the curves from the low end standing.
    let res_end = key_value(case, &settings.key, k1).and_then(|c| {
        let end = Wing::new(&c).map_err(flutter::FlutterError::from)?;
        Ok(flutter::sweep(&end, &speeds, &settings.flutter)?)
    });
    let res_end = match res_end {
        Ok(r) => Some(r),
        Err(e) => {
            notes.push(format!("no flutter sweep at {} = {k1}: {e}", settings.key));
            None
        }
    };
    let neutral = settings.flutter.neutral;
    let mut starts = mode_starts(&res, k0, neutral, StartDirection::IncreasingP);
    if let Some(r) = &res_end {
        starts.extend(mode_starts(r, k1, neutral, StartDirection::DecreasingP));
    }
    let du = (u1 - u0) / (settings.sweep_points - 1) as f64;
    let two_pi = 2.0 * std::f64::consts::PI;
    // A start lies on a traced curve when a point of it is at the start's key value, within
    // a sweep step of its speed and 5 % of its frequency (the curves land exactly on the
    // range's ends).
    let covered = |curves: &[Traced], s: &ModeStart| {
        curves.iter().any(|t| {
            t.curve.points.iter().any(|p| {
                (p.p1 - s.value).abs() <= 1e-9 * (k1 - k0)
                    && (p.p2 - s.speed).abs() <= 1.5 * du
                    && (p.omega / two_pi - s.frequency_hz).abs() <= 0.05 * s.frequency_hz
            })
        })
    };
    for s in &starts {
        if curves.len() >= MAX_CURVES {
            notes.push(format!("curve budget of {MAX_CURVES} used up"));
            break;
        }
        if covered(&curves, s) {
            continue;
        }
        let traced = trace_from(case, settings, &mut family, &cs, s);
        match traced {
            Ok(curve) => curves.push(Traced {
                mode: s.mode.clone(),
                curve,
            }),
            Err(e) => notes.push(format!(
                "{} from {} = {}, U ≈ {:.3} m/s: {e}",
                s.mode, settings.key, s.value, s.speed
            )),
        }
    }

    // Mode crossings, each once (both curves find it), and switching onto the other mode's
    // curve where it is not traced yet. Only crossings on the stability boundary (every other
    // mode stable on one side) are switched at: elsewhere the crossing curve bounds no region
    // where rest is stable.
    let near = |a: (f64, f64), b: (f64, f64)| {
        ((a.0 - b.0) / (k1 - k0)).abs() <= 1e-4 && ((a.1 - b.1) / (u1 - u0)).abs() <= 1e-4
    };
    let mut crossings: Vec<(f64, f64)> = Vec::new();
    let mut i = 0;
    while i < curves.len() {
        let found: Vec<DoubleHopfPoint> = curves[i]
            .curve
            .double_hopf
            .iter()
            .filter(|d| d.refined)
            .cloned()
            .collect();
        for d in found {
            let at = (d.p1, d.p2);
            if crossings.iter().any(|c| near(*c, at)) {
                continue;
            }
            crossings.push(at);
            let on_boundary = {
                let pts = &curves[i].curve.points;
                let gap = |p: &HopfCurvePoint| {
                    ((p.p1 - d.p1) / (k1 - k0)).hypot((p.p2 - d.p2) / (u1 - u0))
                };
                let mut idx: Vec<usize> = (0..pts.len()).collect();
                idx.sort_by(|a, b| gap(&pts[*a]).total_cmp(&gap(&pts[*b])));
                idx.iter()
                    .take(2)
                    .any(|&j| pts[j].unstable_eigenvalues == Some(0))
            };
            // The other curve is traced when one of the curves has found the same crossing.
            let traced = curves
                .iter()
                .enumerate()
                .any(|(j, t)| j != i && t.curve.double_hopf.iter().any(|e| near((e.p1, e.p2), at)));
            if traced || !on_boundary {
                continue;
            }
            if curves.len() >= MAX_CURVES {
                notes.push(format!("curve budget of {MAX_CURVES} used up"));
                continue;
            }
            let f2 = d.lambda2.im / two_pi;
            let named = match &res_end {
                Some(r) if (k1 - d.p1).abs() < (d.p1 - k0).abs() => mode_named(r, d.p2, f2),
                _ => mode_named(&res, d.p2, f2),
            };
            // Both ways from the crossing, as one curve: the decreasing half reversed, then
            // the increasing half without its repeated start.
            let mut halves = Vec::new();
            for direction in [StartDirection::DecreasingP, StartDirection::IncreasingP] {
                match hopf_curve_switch(&mut family, &d, direction, &cs) {
                    Ok(c) => halves.push(c),
                    Err(e) => notes.push(format!(
                        "{named} from the crossing at {} = {}, U = {:.3} m/s: {e}",
                        settings.key, d.p1, d.p2
                    )),
                }
            }
            let joined = match halves.len() {
                2 => {
                    let up = halves.pop().expect("two halves");
                    let mut down = halves.pop().expect("two halves");
                    down.points.reverse();
                    down.points.extend(up.points.into_iter().skip(1));
                    down.special.extend(up.special);
                    down.double_hopf.extend(up.double_hopf);
                    down.stop = up.stop;
                    Some(down)
                }
                1 => halves.pop(),
                _ => None,
            };
            if let Some(curve) = joined {
                curves.push(Traced { mode: named, curve });
            }
        }
        i += 1;
    }

    let mut hopf_curve = Vec::new();
    let mut special_points: Vec<MapSpecialPoint> = Vec::new();
    for (index, t) in curves.iter().enumerate() {
        hopf_curve.extend(t.curve.points.iter().map(|p| MapHopfPoint {
            param: p.p1,
            speed_m_s: p.p2,
            frequency_hz: p.omega / two_pi,
            mode: t.mode.clone(),
            curve: index,
            l1: p.l1.clone().ok(),
            criticality: criticality(p.l1.clone().ok()).to_string(),
            state: p.y.clone(),
        }));
        special_points.extend(curve_special_points(&t.curve));
    }
    special_points.extend(crossings.iter().map(|&(p, u)| mode_crossing(p, u)));
    let stop = if curves.len() == 1 && notes.is_empty() {
        stop_text(&curves[0].curve.stop, settings)
    } else {
        let mut parts: Vec<String> = curves
            .iter()
            .map(|t| format!("{}: {}", t.mode, stop_text(&t.curve.stop, settings)))
            .collect();
        parts.extend(notes);
        parts.join("; ")
    };
    let curve = &curves[0].curve;
    // The divergence (static fold) curve passes through the zero-Hopf point: started there
    // from the nearest point of the Hopf curve, both ways.
    let mut divergence_curve: Vec<MapDivergencePoint> = Vec::new();
    let zero_hopf = curve.special.iter().find_map(|s| match s {
        SpecialPoint::ZeroHopf { p1, p2, .. } => Some((*p1, *p2)),
        _ => None,
    });
    if let Some((zp, zu)) = zero_hopf {
        let (k0, k1) = settings.range;
        let gap = |p: &crate::nl::HopfCurvePoint| {
            ((p.p1 - zp) / (k1 - k0)).hypot((p.p2 - zu) / (u1 - u0))
        };
        let near = curve
            .points
            .iter()
            .min_by(|a, b| gap(a).total_cmp(&gap(b)))
            .expect("a curve with a zero-Hopf point has points");
        for direction in [StartDirection::DecreasingP, StartDirection::IncreasingP] {
            let decreasing = direction == StartDirection::DecreasingP;
            let start = CurveStart {
                y: near.y.clone(),
                p1: zp,
                p2: zu,
                direction,
            };
            // A divergence curve that cannot be followed leaves the rest of the map standing.
            let Ok(c) = static_fold_curve(&mut family, &start, &cs) else {
                continue;
            };
            let mut pts: Vec<MapDivergencePoint> = c
                .points
                .iter()
                .map(|p| MapDivergencePoint {
                    param: p.p1,
                    speed_m_s: p.p2,
                })
                .collect();
            if decreasing {
                pts.reverse();
                divergence_curve = pts;
            } else {
                // Both halves start at the same corrected point.
                let skip = usize::from(!divergence_curve.is_empty());
                divergence_curve.extend(pts.into_iter().skip(skip));
            }
            special_points.extend(c.special.iter().map(|sp| {
                let mut sp = special_point(sp);
                sp.kind = format!("divergence-{}", sp.kind);
                sp
            }));
        }
    }
    Ok(MapResult {
        key: settings.key.clone(),
        hopf_curve,
        special_points,
        stop,
        divergence_curve,
        fold_curve: Vec::new(),
        fold_stop: None,
    })
}

/// The special points of one Hopf curve as the map reports them, its double-Hopf points
/// left out (the map reports each crossing once, [`flutter_map`]).
fn curve_special_points(curve: &HopfCurve) -> Vec<MapSpecialPoint> {
    // The median |l₁| along the curve: the yardstick of "l₁ is zero here" (module docs).
    let mut sizes: Vec<f64> = curve
        .points
        .iter()
        .filter_map(|p| p.l1.as_ref().ok().map(|v| v.abs()))
        .collect();
    sizes.sort_by(f64::total_cmp);
    let typical = sizes.get(sizes.len() / 2).copied().unwrap_or(0.0);
    curve
        .special
        .iter()
        .filter(|sp| !matches!(sp, SpecialPoint::DoubleHopf { .. }))
        .map(|sp| {
            let mut out = special_point(sp);
            // The generic refinement asks |l₁| ≤ 1e-6 of the bracket's ends; l₁ of the wing
            // comes from third differences of J and its bisection ends in their noise. A zero
            // with |l₁| below GH_FRACTION of the curve's typical |l₁| is a generalized Hopf
            // point; a sign change that stays large (through a pole at a zero-Hopf point, or
            // across a stall breakpoint) is a jump.
            if let SpecialPoint::GeneralizedHopf {
                refined: false, l1, ..
            } = sp
            {
                if l1.abs() <= GH_FRACTION * typical {
                    out.kind = "generalized-hopf".to_string();
                }
            }
            out
        })
        .collect()
}

fn edge_name(e: Edge) -> &'static str {
    match e {
        Edge::P1Min => "param-min",
        Edge::P1Max => "param-max",
        Edge::P2Min => "speed-min",
        Edge::P2Max => "speed-max",
    }
}

/// A special point of the generic core as the map reports it.
fn special_point(s: &SpecialPoint) -> MapSpecialPoint {
    let (param, speed_m_s) = s.parameters();
    let (kind, edge, direction) = match s {
        SpecialPoint::GeneralizedHopf { refined: true, .. } => ("generalized-hopf", None, None),
        // l₁ of the smooth model jumps across a stall breakpoint: not a zero.
        SpecialPoint::GeneralizedHopf { .. } => ("l1-sign-jump", None, None),
        SpecialPoint::ZeroHopf { .. } => ("zero-hopf", None, None),
        SpecialPoint::DoubleHopf { .. } => (MODE_CROSSING, None, None),
        SpecialPoint::Cusp { .. } => ("cusp", None, None),
        SpecialPoint::TurningPoint { parameter, .. } => (
            match parameter {
                Parameter::P1 => "turning-point-param",
                Parameter::P2 => "turning-point-speed",
            },
            None,
            None,
        ),
        SpecialPoint::WindowExit {
            edge, direction, ..
        } => (
            "window-exit",
            Some(edge_name(*edge).to_string()),
            Some(*direction),
        ),
    };
    MapSpecialPoint {
        kind: kind.to_string(),
        param,
        speed_m_s,
        edge,
        direction,
    }
}

/// Why a curve ended, for a person.
fn stop_text(stop: &CurveStop, settings: &MapSettings) -> String {
    match stop {
        CurveStop::MaxPoints => format!("point budget of {} used up", settings.max_points),
        CurveStop::LeftWindow { edge } => format!("left the window through {}", edge_name(*edge)),
        CurveStop::FrequencyVanished { p1, p2, omega } => format!(
            "flutter frequency fell to {omega:.3e} rad/s at {} = {p1}, U = {p2} m/s",
            settings.key
        ),
        CurveStop::StepTooSmall {
            p1,
            p2,
            residual_norm,
            cause,
        } => format!(
            "stuck at {} = {p1}, U = {p2} m/s (residual {residual_norm:.3e}): {cause}",
            settings.key
        ),
    }
}

/// The criticality of a Hopf point from its first Lyapunov coefficient (spec §6.4).
///
/// For the stall nonlinearity it is also the describing-function criticality, the sign of
/// the classical HB branch's dU/dA² at A → 0 taken with the side on which rest is unstable:
/// off the breakpoint (static α of every strip away from the stall angle) the stall's
/// describing function is the linear one for all amplitudes below the margin to the
/// breakpoint, so as A → 0 the branch is that of the smooth model and bends the way l₁ says.
/// Where a strip's static α crosses the stall angle along the Hopf curve, l₁ jumps
/// (`l1-sign-jump` when its sign changes there): the criticality flips without a smooth
/// generalized Hopf point.
pub fn criticality(l1: Option<f64>) -> &'static str {
    match l1 {
        Some(v) if v > 0.0 => "subcritical",
        Some(v) if v < 0.0 => "supercritical",
        _ => "unknown",
    }
}

// ------------------------------------------------------------- fold curve of the LCO branch

/// One point of the fold curve of the classical LCO branch: the speed at which the
/// branch turns back in U at this key value, with the cycle there.
#[derive(Debug, Clone, Serialize)]
pub struct MapFoldPoint {
    /// The key's value (case units).
    pub param: f64,
    /// Fold speed (m/s).
    pub speed_m_s: f64,
    /// Mid-span RMS flapwise displacement of the cycle at the fold (mm).
    pub amplitude_mm: f64,
    /// Frequency of the cycle at the fold (Hz).
    pub frequency_hz: f64,
}

/// The fold curve of the classical LCO branch in (key, U) and how it ended.
#[derive(Debug, Clone, Serialize)]
pub struct MapFoldCurve {
    /// The curve from the branch's first fold at the low end of the key's range.
    pub points: Vec<MapFoldPoint>,
    /// Cusps (two folds merge: the hysteresis is born or dies), turning points, the exit.
    pub special_points: Vec<MapSpecialPoint>,
    /// Why the curve ended (or why there is none).
    pub stop: String,
}

/// The classical HB balance (spec §6.3a) of the wing as a problem in p = the key's value
/// with U as the second parameter; models rebuilt from the case per key value (cached).
struct ClassicalFamily {
    base: Case,
    key: String,
    speed: f64,
    dim: usize,
    cache: Vec<(f64, Option<ClassicalHb>)>,
    /// A balance of the family for the amplitude (which does not depend on the key's value
    /// through anything but the mode shapes at the mid-span, read from the start's model).
    probe: ClassicalHb,
}

impl ClassicalFamily {
    fn at(&mut self, p: f64) -> Option<&mut ClassicalHb> {
        let i = match self.cache.iter().position(|(v, _)| *v == p) {
            Some(i) => i,
            None => {
                let hb = apply(&self.base, &[(self.key.clone(), format!("{p:?}"))])
                    .ok()
                    .and_then(|c| Wing::new(&c).ok())
                    .and_then(|w| Model::new(&w, self.speed).ok())
                    .map(|m| ClassicalHb::new(&m));
                if self.cache.len() == CACHE {
                    self.cache.remove(0);
                }
                self.cache.push((p, hb));
                self.cache.len() - 1
            }
        };
        self.cache[i].1.as_mut()
    }
}

impl SecondParameter for ClassicalFamily {
    fn second_parameter(&self) -> f64 {
        self.speed
    }
    fn set_second_parameter(&mut self, p2: f64) {
        self.speed = p2;
    }
}

impl Problem for ClassicalFamily {
    fn dim(&self) -> usize {
        self.dim
    }
    fn residual(&mut self, x: &[f64], p: f64, r: &mut [f64]) {
        let u = self.speed;
        match self.at(p) {
            Some(hb) => hb.eval(x, u, r),
            None => r.fill(f64::NAN),
        }
    }
    fn jacobian(&mut self, x: &[f64], p: f64, mut jx: MatMut<'_, f64>, jp: &mut [f64]) {
        let u = self.speed;
        let mut ju = vec![0.0; self.dim];
        match self.at(p) {
            Some(hb) => hb.fd_jacobian(x, u, jx.rb_mut(), &mut ju),
            None => {
                jx.fill(f64::NAN);
                jp.fill(f64::NAN);
                return;
            }
        }
        // ∂R/∂p by differences across rebuilt models; one-sided at the edge of the key's
        // domain (e.g. a damping ratio of 0).
        let h = 1e-6 * (1.0 + p.abs());
        let (mut rp, mut rm) = (vec![0.0; self.dim], vec![0.0; self.dim]);
        self.residual(x, p + h, &mut rp);
        self.residual(x, p - h, &mut rm);
        let finite = |r: &[f64]| r.iter().all(|v| v.is_finite());
        if finite(&rp) && finite(&rm) {
            for i in 0..self.dim {
                jp[i] = (rp[i] - rm[i]) / (2.0 * h);
            }
        } else {
            let s = if finite(&rp) { 1.0 } else { -1.0 };
            let r1 = if finite(&rp) { rp.clone() } else { rm };
            let mut r0 = vec![0.0; self.dim];
            self.residual(x, p, &mut r0);
            self.residual(x, p + 2.0 * s * h, &mut rp);
            for i in 0..self.dim {
                jp[i] = s * (-3.0 * r0[i] + 4.0 * r1[i] - rp[i]) / (2.0 * h);
            }
        }
    }
    fn amplitude(&self, x: &[f64]) -> f64 {
        self.probe.rms_midspan(x)
    }
}

/// The first genuine fold of the one-parameter classical branch at key value `value`: the
/// balance (at that value), the Hopf frequency (Hz), the fold's unknowns and its speed;
/// `None` when the branch has no fold in the window.
#[allow(clippy::type_complexity)]
fn branch_fold(
    case: &Case,
    settings: &MapSettings,
    value: f64,
) -> Result<Option<(ClassicalHb, f64, Vec<f64>, f64)>, MapError> {
    let (u0, u1) = settings.speeds;
    let start_case = key_value(case, &settings.key, value)?;
    let wing = Arc::new(Wing::new(&start_case).map_err(flutter::FlutterError::from)?);
    let speeds: Vec<f64> = (0..settings.sweep_points)
        .map(|i| u0 + (u1 - u0) * i as f64 / (settings.sweep_points - 1) as f64)
        .collect();
    let cs = ClassicalSettings {
        speed_range: settings.speeds,
        flutter_speeds: Some(speeds),
        ..ClassicalSettings::default()
    };
    let (mut hb, hopf, start) = classical_hopf_start(&wing, &cs)?;
    let traced = trace_classical(&mut hb, hopf.frequency_hz, start, &cs, false)?;
    let along: Vec<f64> = traced.points.iter().map(|p| p.1).collect();
    let departure = lco::departure_index(&along, lco::VERTICAL_SEGMENT_RELATIVE * hopf.speed_m_s);
    Ok(traced
        .folds
        .iter()
        .find(|(after, _, _)| lco::is_genuine_fold(*after, departure))
        .map(|(_, x, u)| (hb.clone(), hopf.frequency_hz, x.clone(), *u)))
}

/// The fold curve of the classical LCO branch in (key, U) (`cycle_fold` on the
/// balance of spec §6.3a), started from the first genuine fold of the one-parameter branch at
/// the low end of the key's range, with cusps, turning points and the window exit.
pub fn fold_map(case: &Case, settings: &MapSettings) -> Result<MapFoldCurve, MapError> {
    check_settings(settings)?;
    let (k0, _) = settings.range;
    let (u0, u1) = settings.speeds;
    let Some((mut hb, hopf_hz, x, uf)) = branch_fold(case, settings, k0)? else {
        return Ok(MapFoldCurve {
            points: Vec::new(),
            special_points: Vec::new(),
            stop: format!(
                "the classical branch at {} = {k0} has no fold in {u0}–{u1} m/s",
                settings.key
            ),
        });
    };
    let n = hb.model.n_coords();
    let phi0 = hb.model.structure().phi_index(0);
    let mut family = ClassicalFamily {
        base: case.clone(),
        key: settings.key.clone(),
        speed: uf,
        dim: hb.dim(),
        cache: Vec::new(),
        probe: hb.clone(),
    };
    // Unknown scales as the one-parameter branch's: modal displacements ~1 cm, ω ~ ω_F.
    let mut state_scale = vec![1e-2; 3 * n];
    state_scale[2 * n + phi0] = 2.0 * std::f64::consts::PI * hopf_hz;
    let mut curve_settings = CurveSettings {
        state_scale,
        derivative_step: settings.fold_derivative_step,
        ..curve_settings(settings)
    };
    // The fold rows R_x φ carry the round-off of the finite-difference R_x, which no Newton
    // step removes: the corrector's tolerance is set above that floor, estimated as the change
    // of R_x (row sums, φ has unit norm) when the difference step is doubled.
    let dim = hb.dim();
    let (mut j1, mut j2) = (Mat::<f64>::zeros(dim, dim), Mat::<f64>::zeros(dim, dim));
    let mut ju = vec![0.0; dim];
    hb.fd_jacobian(&x, uf, j1.as_mut(), &mut ju);
    let mut coarse = hb.clone();
    coarse.fd_step *= 2.0;
    coarse.fd_jacobian(&x, uf, j2.as_mut(), &mut ju);
    let floor = (0..dim)
        .map(|r| {
            (0..dim)
                .map(|c| (j1[(r, c)] - j2[(r, c)]).abs())
                .sum::<f64>()
        })
        .fold(0.0, f64::max);
    let corrector = &mut curve_settings.continuation.corrector;
    corrector.abs_tol = corrector.abs_tol.max(10.0 * floor);
    let mut start = FoldStart {
        x,
        p1: k0,
        p2: uf,
        direction: StartDirection::IncreasingP,
    };
    // The stall's describing function is not smooth where a strip's peak α reaches the
    // breakpoint, so the fold system's steps collapse there. The curve is traced in segments:
    // a segment that stops making progress in the key is cut where it stalled and the next
    // one starts a small jump further on (corrected onto the fold at that key value), the
    // place reported as "fold-nonsmooth".
    let (k0, k1) = settings.range;
    let jump = NONSMOOTH_JUMP * (k1 - k0);
    let segment_budget = SEGMENT_POINTS.min(settings.max_points);
    let mut segment_settings = curve_settings.clone();
    segment_settings.continuation.max_points = segment_budget;
    let mut raw: Vec<crate::nl::FoldPoint> = Vec::new();
    let mut special_points = Vec::new();
    let mut segments = 0usize;
    let stop = loop {
        let curve = match fold_curve(&mut family, &start, &segment_settings) {
            Ok(c) => c,
            Err(e) if raw.is_empty() => return Err(e.into()),
            // A restart from the last fold did not converge (past a corner of the branch the
            // fold moves by more than the jump): restart from the one-parameter branch's own
            // fold at that key value, further on each time.
            Err(e) => {
                let forward = matches!(start.direction, StartDirection::IncreasingP);
                let last = raw.last().expect("checked non-empty").p1;
                let mut found = None;
                let mut step = jump;
                for _ in 0..RESTARTS {
                    step *= 2.0;
                    let at = if forward { last + step } else { last - step };
                    if at > k1 || at < k0 {
                        break;
                    }
                    if let Ok(Some((_, _, x, u))) = branch_fold(case, settings, at) {
                        found = Some((at, x, u));
                        break;
                    }
                }
                let Some((at, x, u)) = found else {
                    break format!("no restart past {} = {}: {e}", settings.key, start.p1);
                };
                let restart = FoldStart {
                    x,
                    p1: at,
                    p2: u,
                    direction: start.direction.clone(),
                };
                match fold_curve(&mut family, &restart, &segment_settings) {
                    Ok(c) => {
                        start = restart;
                        c
                    }
                    Err(e) => break format!("no restart past {} = {}: {e}", settings.key, at),
                }
            }
        };
        let done = matches!(curve.stop, CurveStop::LeftWindow { .. });
        let mut pts = curve.points;
        // Cut a stalled tail: the points after which the key moved less than a millionth of
        // its range. A segment that ran out of points while progressing is continued from
        // its last point, without a jump.
        let mut stalled = matches!(curve.stop, CurveStop::StepTooSmall { .. });
        if !done {
            let last_p = pts.last().map_or(start.p1, |p| p.p1);
            let keep = pts
                .iter()
                .position(|p| (p.p1 - last_p).abs() < 1e-6 * (k1 - k0))
                .map_or(pts.len(), |i| i + 1)
                .max(1);
            stalled |= keep < pts.len();
            pts.truncate(keep);
        }
        // A continuation from the last point starts with that point again.
        if raw
            .last()
            .zip(pts.first())
            .is_some_and(|(a, b)| a.p1 == b.p1 && a.p2 == b.p2)
        {
            pts.remove(0);
        }
        segments += 1;
        special_points.extend(
            curve
                .special
                .iter()
                .filter(|sp| {
                    let (p, _) = sp.parameters();
                    done || pts
                        .last()
                        .is_none_or(|l| (p - start.p1) * (l.p1 - p) >= 0.0)
                })
                .map(special_point),
        );
        raw.extend(pts);
        if done {
            break stop_text(&curve.stop, settings);
        }
        if raw.len() >= settings.max_points || segments >= MAX_SEGMENTS {
            break format!(
                "point budget of {} used up ({segments} segments)",
                settings.max_points
            );
        }
        let last = raw.last().expect("a segment has its start point");
        // Onward in the direction the segment made progress (at a stall the tangent itself
        // may have flipped, and a restart along it would retrace the curve).
        let forward = if last.p1 != start.p1 {
            last.p1 > start.p1
        } else {
            matches!(start.direction, StartDirection::IncreasingP)
        };
        if !stalled {
            // A hundredth of a jump on: the corrector at fixed key value needs a point that
            // is not already a solution to the working precision.
            let on = 1e-2 * jump;
            start = FoldStart {
                x: last.x.clone(),
                p1: if forward {
                    (last.p1 + on).min(k1)
                } else {
                    (last.p1 - on).max(k0)
                },
                p2: last.p2,
                direction: if forward {
                    StartDirection::IncreasingP
                } else {
                    StartDirection::DecreasingP
                },
            };
            continue;
        }
        let next = if forward {
            last.p1 + jump
        } else {
            last.p1 - jump
        };
        if next > k1 || next < k0 {
            break format!(
                "stalled at {} = {} (non-smooth), within a jump of the window's edge",
                settings.key, last.p1
            );
        }
        special_points.push(MapSpecialPoint {
            kind: "nonsmooth".to_string(),
            param: last.p1,
            speed_m_s: last.p2,
            edge: None,
            direction: None,
        });
        start = FoldStart {
            x: last.x.clone(),
            p1: next,
            p2: last.p2,
            direction: if forward {
                StartDirection::IncreasingP
            } else {
                StartDirection::DecreasingP
            },
        };
    };
    let points = raw
        .iter()
        .map(|p| {
            let hp = hb.unpack(&p.x, p.p2);
            MapFoldPoint {
                param: p.p1,
                speed_m_s: p.p2,
                amplitude_mm: p.amplitude * 1e3,
                frequency_hz: hp.frequency_hz(),
            }
        })
        .collect();
    Ok(MapFoldCurve {
        points,
        special_points,
        stop,
    })
}

/// The whole map: the Hopf curve ([`flutter_map`]) and the fold curve of the classical LCO
/// branch ([`fold_map`]) with the special points of both. A fold curve that cannot be traced
/// (e.g. no LCO branch) leaves the Hopf curve standing and says why in `fold_stop`.
pub fn map(case: &Case, settings: &MapSettings) -> Result<MapResult, MapError> {
    let mut r = flutter_map(case, settings)?;
    match fold_map(case, settings) {
        Ok(f) => {
            r.fold_curve = f.points;
            r.special_points
                .extend(f.special_points.into_iter().map(|mut sp| {
                    // The fold curve's own turning points and exit are told apart from the Hopf
                    // curve's by a prefix.
                    if sp.kind != "cusp" {
                        sp.kind = format!("fold-{}", sp.kind);
                    }
                    sp
                }));
            r.fold_stop = Some(f.stop);
        }
        Err(e) => r.fold_stop = Some(format!("no fold curve: {e}")),
    }
    Ok(r)
}

/// The map for a person: the curve's points, its special points and why it ended.
pub fn table(r: &MapResult) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "Hopf (flutter) curve in ({}, U):", r.key);
    let _ = writeln!(
        s,
        "{:>14} {:>12} {:>12}  criticality",
        "param", "U (m/s)", "f (Hz)"
    );
    // With several curves (one per mode) each starts with a line naming it.
    let several = r.hopf_curve.iter().any(|p| p.curve > 0);
    for (i, p) in r.hopf_curve.iter().enumerate() {
        if several && (i == 0 || r.hopf_curve[i - 1].curve != p.curve) {
            let _ = writeln!(s, "curve {} ({}):", p.curve, p.mode);
        }
        let _ = writeln!(
            s,
            "{:>14.6} {:>12.6} {:>12.5}  {}",
            p.param, p.speed_m_s, p.frequency_hz, p.criticality
        );
    }
    for sp in &r.special_points {
        let _ = write!(
            s,
            "{}: param {:.6}, U {:.6} m/s",
            sp.kind, sp.param, sp.speed_m_s
        );
        if let (Some(edge), Some(d)) = (&sp.edge, sp.direction) {
            let _ = write!(s, " through {edge}, heading ({:.4}, {:.4})", d[0], d[1]);
        }
        s.push('\n');
    }
    let _ = writeln!(s, "stop: {}", r.stop);
    if !r.fold_curve.is_empty() {
        let _ = writeln!(
            s,
            "Fold curve of the classical LCO branch in ({}, U):",
            r.key
        );
        let _ = writeln!(
            s,
            "{:>14} {:>12} {:>12} {:>12}",
            "param", "U (m/s)", "A (mm)", "f (Hz)"
        );
        for p in &r.fold_curve {
            let _ = writeln!(
                s,
                "{:>14.6} {:>12.6} {:>12.4} {:>12.5}",
                p.param, p.speed_m_s, p.amplitude_mm, p.frequency_hz
            );
        }
    }
    if let Some(fs) = &r.fold_stop {
        let _ = writeln!(s, "fold curve stop: {fs}");
    }
    s
}

/// `map.json` (the whole result), `map_hopf.csv` (param, speed_m_s, frequency_hz, l1) and
/// `map_fold.csv` (param, speed_m_s, amplitude_mm, frequency_hz) into `dir`.
pub fn write(dir: &std::path::Path, r: &MapResult) -> Result<(), crate::output::OutputError> {
    use crate::output::{write_csv, write_json};
    write_json(dir.join("map.json"), r)?;
    let rows: Vec<Vec<f64>> = r
        .hopf_curve
        .iter()
        .map(|p| {
            vec![
                p.param,
                p.speed_m_s,
                p.frequency_hz,
                p.l1.unwrap_or(f64::NAN),
            ]
        })
        .collect();
    write_csv(
        dir.join("map_hopf.csv"),
        &["param", "speed_m_s", "frequency_hz", "l1"],
        &rows,
    )?;
    let rows: Vec<Vec<f64>> = r
        .fold_curve
        .iter()
        .map(|p| vec![p.param, p.speed_m_s, p.amplitude_mm, p.frequency_hz])
        .collect();
    write_csv(
        dir.join("map_fold.csv"),
        &["param", "speed_m_s", "amplitude_mm", "frequency_hz"],
        &rows,
    )
}
