//! The flutter (Hopf) curve of the wing in the plane of a case key and the airspeed
//! (issue 14): the linear flutter condition of spec §6.2 continued in two parameters with the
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
//! Not here yet (see the issue): the fold curve of the LCO branch, the describing-function
//! criticality and the CLI command. The first Lyapunov coefficient of the smooth model is
//! reported, but at attached flow it carries only the structural nonlinearity: the stall's
//! kink is not differentiable at A → 0.

use faer::MatMut;
use serde::Serialize;

use crate::analysis::aft::WingHb;
use crate::analysis::calibrate::apply;
use crate::analysis::flutter::{self, FlutterSettings};
use crate::analysis::statics;
use crate::case::Case;
use crate::model::{Model, Wing};
use crate::nl::{
    hopf_curve, ContinuationSettings, CurveSettings, CurveStart, CurveStop, Edge, HbSystem,
    NewtonSettings, Parameter, SecondParameter, SpecialPoint, StartDirection, Window,
};

/// Settings of the flutter map ([`flutter_map`]): the case key, its range, the speed window
/// and the continuation.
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
    /// The flutter sweep that finds the start.
    pub flutter: FlutterSettings,
    /// Arclength step bounds (weighted metric: key and U scaled by their window sizes).
    pub ds: f64,
    /// Largest arclength step (same metric).
    pub ds_max: f64,
    /// Bound on the points of the curve.
    pub max_points: usize,
}

impl MapSettings {
    /// The defaults for `key` over `range` and the speed window `speeds` (m/s).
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
        }
    }
}

/// One point of the flutter (Hopf) curve in the plane (key, U).
#[derive(Debug, Clone, Serialize)]
pub struct MapHopfPoint {
    /// Value of the case key (case units).
    pub param: f64,
    /// Airspeed U (m/s).
    pub speed_m_s: f64,
    /// Frequency (Hz).
    pub frequency_hz: f64,
    /// The flutter mode the curve follows (named by the sweep at its start, e.g. "torsion-1";
    /// the curve is continued in that eigenpair, so the name holds along it).
    pub mode: String,
    /// First Lyapunov coefficient of the smooth model (module docs), if it could be formed.
    pub l1: Option<f64>,
    /// The equilibrium (full state of spec §5) at this point.
    #[serde(skip)]
    pub state: Vec<f64>,
}

/// A special point of the flutter curve.
#[derive(Debug, Clone, Serialize)]
pub struct MapSpecialPoint {
    /// "generalized-hopf", "l1-sign-jump" (l₁ changes sign by a jump, not through zero),
    /// "turning-point-param" (the curve turns back in the key: beyond it this mode does not
    /// flutter), "turning-point-speed", "zero-hopf" (the static equilibrium folds: beyond it
    /// the curve is the flutter condition of the other, unphysical sheet of equilibria),
    /// "window-exit".
    pub kind: String,
    /// Value of the case key (case units).
    pub param: f64,
    /// Airspeed U (m/s).
    pub speed_m_s: f64,
    /// Window exits: the edge ("param-min", "param-max", "speed-min", "speed-max") and the
    /// unit direction (d param, dU) in which the curve leaves (plain units).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge: Option<String>,
    /// Window exits: the unit direction (d param, dU) of the exit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub direction: Option<[f64; 2]>,
}

/// The flutter map: the Hopf curve in the plane (key, U) and its special points.
#[derive(Debug, Clone, Serialize)]
pub struct MapResult {
    /// The case key of the first parameter.
    pub key: String,
    /// The points of the curve, in order along it.
    pub hopf_curve: Vec<MapHopfPoint>,
    /// Its special points.
    pub special_points: Vec<MapSpecialPoint>,
    /// Why the curve ended.
    pub stop: String,
}

/// Why the flutter map could not be made.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// A setting out of its range (the text says which).
    #[error("map settings: {0}")]
    Settings(String),
    /// The key cannot be set to a value of its range.
    #[error("case key {key}: {reason}")]
    Case {
        /// The dotted case key.
        key: String,
        /// Why.
        reason: String,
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
}

/// Models for the last few key values.
const CACHE: usize = 4;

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
    apply(case, &[(key.to_string(), format!("{value:?}"))]).map_err(|e| MapError::Case {
        key: key.to_string(),
        reason: e.to_string(),
    })
}

/// The Hopf (flutter) curve of `case` in (key, U), started from the flutter point found by
/// the one-parameter flutter sweep at the low end of the key's range.
pub fn flutter_map(case: &Case, settings: &MapSettings) -> Result<MapResult, MapError> {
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
    let cs = CurveSettings {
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
    };
    let start = CurveStart {
        y,
        p1: k0,
        p2: uf,
        direction: StartDirection::IncreasingP,
    };
    let curve = hopf_curve(&mut family, &start, &cs)?;
    let two_pi = 2.0 * std::f64::consts::PI;
    let hopf_curve = curve
        .points
        .iter()
        .map(|p| MapHopfPoint {
            param: p.p1,
            speed_m_s: p.p2,
            frequency_hz: p.omega / two_pi,
            mode: mode.clone(),
            l1: p.l1.clone().ok(),
            state: p.y.clone(),
        })
        .collect();
    let edge_name = |e: Edge| match e {
        Edge::P1Min => "param-min",
        Edge::P1Max => "param-max",
        Edge::P2Min => "speed-min",
        Edge::P2Max => "speed-max",
    };
    let special_points = curve
        .special
        .iter()
        .map(|s| {
            let (param, speed_m_s) = s.parameters();
            let (kind, edge, direction) = match s {
                SpecialPoint::GeneralizedHopf { refined: true, .. } => {
                    ("generalized-hopf", None, None)
                }
                // l₁ of the smooth model jumps across a stall breakpoint: not a zero.
                SpecialPoint::GeneralizedHopf { .. } => ("l1-sign-jump", None, None),
                SpecialPoint::ZeroHopf { .. } => ("zero-hopf", None, None),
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
        })
        .collect();
    let stop = match &curve.stop {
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
    };
    Ok(MapResult {
        key: settings.key.clone(),
        hopf_curve,
        special_points,
        stop,
    })
}

/// The map for a person: the curve's points, its special points and why it ended.
pub fn table(r: &MapResult) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "Hopf (flutter) curve in ({}, U):", r.key);
    let _ = writeln!(s, "{:>14} {:>12} {:>12}", "param", "U (m/s)", "f (Hz)");
    for p in &r.hopf_curve {
        let _ = writeln!(
            s,
            "{:>14.6} {:>12.6} {:>12.5}",
            p.param, p.speed_m_s, p.frequency_hz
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
    s
}

/// `map.json` (the whole result) and `map_hopf.csv` (param, speed_m_s, frequency_hz, l1)
/// into `dir`.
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
    )
}
