//! The front-end facade: each analysis as the command line, the study runner and the Python
//! package call it. Settings carry the CLI flags' names and defaults (and deserialise from a
//! study's `[settings]` table); each run returns a typed [`Output`] whose JSON
//! ([`Output::to_json`]) is what `--json` prints and what Python's `.to_dict()` reads, so
//! that both front ends produce it through this one function.
//!
//! Every run takes a [`Control`]: its cancel flag stops the run at the analysis' next check
//! (a [`RunError`] for which [`RunError::is_cancelled`] holds) and its callback receives
//! `(done, total, label)` progress.

use crate::analysis::modes::{modes_json, ModesJson};
use crate::analysis::speeds;
use crate::analysis::time_march::{self, MarchRecord, MarchSettings, Run};
use crate::analysis::{aft, flutter, harmonic_balance, modes, statics, sweep};
use crate::case::{Case, CaseError};
use crate::model::{Model, Wing};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

pub use crate::control::{Cancelled, Control};

/// A bad analysis setting (a CLI flag or a study's `[settings]` key): which, its value, why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key} `{value}`: {reason}")]
pub struct SettingError {
    /// The flag or key.
    pub key: String,
    /// The value given.
    pub value: String,
    /// Why it is refused.
    pub reason: String,
}

fn setting_error(key: &str, value: impl std::fmt::Display, reason: &str) -> SettingError {
    SettingError {
        key: key.to_string(),
        value: value.to_string(),
        reason: reason.to_string(),
    }
}

/// Why an analysis did not give a result.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// An invalid case.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// An invalid setting.
    #[error(transparent)]
    Setting(#[from] SettingError),
    /// The model at a speed cannot be built.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// The gravity equilibrium or the modes.
    #[error(transparent)]
    Modes(#[from] modes::ModesError),
    /// The static branch.
    #[error(transparent)]
    Static(#[from] statics::StaticError),
    /// The flutter sweep.
    #[error(transparent)]
    Flutter(#[from] flutter::FlutterError),
    /// The classical HB branch.
    #[error(transparent)]
    Hb(#[from] harmonic_balance::HbError),
    /// The AFT HB branch.
    #[error(transparent)]
    Aft(#[from] aft::AftError),
    /// One time-marching run.
    #[error(transparent)]
    March(#[from] time_march::MarchError),
    /// A time-marching sweep.
    #[error(transparent)]
    Sweep(#[from] sweep::SweepError),
    /// The calibration failed ([`run_calibrate`]).
    #[error(transparent)]
    Calibrate(#[from] crate::analysis::calibrate::CalibrationError),
    /// A part of the reproduction failed ([`run_reproduce`]).
    #[error(transparent)]
    Reproduce(#[from] crate::analysis::reproduce::ReproduceError),
    /// Stopped through its [`Control`]'s cancel flag.
    #[error("{0}")]
    Cancelled(#[from] Cancelled),
}

impl RunError {
    /// The airspeed at which a solver failed, where the error records it (m/s).
    pub fn speed(&self) -> Option<f64> {
        use statics::StaticError as S;
        let from_static = |e: &S| match e {
            S::Newton { speed, .. } | S::Fold { speed, .. } => Some(*speed),
            _ => None,
        };
        match self {
            RunError::Static(e) => from_static(e),
            RunError::Flutter(flutter::FlutterError::Static(e)) => from_static(e),
            RunError::Flutter(flutter::FlutterError::Eigen { speed, .. }) => Some(*speed),
            RunError::Hb(harmonic_balance::HbError::Floquet { speed, .. }) => Some(*speed),
            RunError::Hb(harmonic_balance::HbError::Static(e)) => from_static(e),
            RunError::March(time_march::MarchError::Integration { speed, .. }) => Some(*speed),
            RunError::Sweep(sweep::SweepError::March(time_march::MarchError::Integration {
                speed,
                ..
            })) => Some(*speed),
            RunError::Sweep(sweep::SweepError::Static(e)) => from_static(e),
            _ => None,
        }
    }

    /// The residual norm at which a solver stopped, where the error records it.
    pub fn residual(&self) -> Option<f64> {
        let from_modes = |e: &modes::ModesError| match e {
            modes::ModesError::Equilibrium { residual_norm, .. } => Some(*residual_norm),
            _ => None,
        };
        match self {
            RunError::Modes(e) => from_modes(e),
            RunError::Static(statics::StaticError::Gravity(e)) => from_modes(e),
            RunError::Flutter(flutter::FlutterError::Modes(e)) => from_modes(e),
            _ => None,
        }
    }

    /// Bad input (case or setting) rather than a solver failure.
    pub fn is_input_error(&self) -> bool {
        matches!(self, RunError::Case(_) | RunError::Setting(_))
    }

    /// The run was stopped through its [`Control`] (at any depth of the analysis).
    pub fn is_cancelled(&self) -> bool {
        crate::control::is_cancelled(self)
    }
}

/// Parse `A:B:STEP` (inclusive of B within round-off) or a single value, for `flag`.
pub fn parse_range(flag: &str, text: &str) -> Result<Vec<f64>, SettingError> {
    let parts: Vec<&str> = text.split(':').collect();
    let bad = |reason: &str| setting_error(flag, text, reason);
    let num = |s: &str| -> Result<f64, SettingError> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| bad(&format!("`{s}` is not a number")))?;
        if !v.is_finite() {
            return Err(bad(&format!("`{s}` is not finite")));
        }
        Ok(v)
    };
    match parts.as_slice() {
        [a] => Ok(vec![num(a)?]),
        [a, b, step] => {
            let (a, b, step) = (num(a)?, num(b)?, num(step)?);
            if step <= 0.0 {
                return Err(bad("the step of the range must be positive"));
            }
            if b < a {
                return Err(bad("the end of the range must not be below its start"));
            }
            let n = ((b - a) / step + 1e-9).floor();
            if n >= 1e6 {
                return Err(bad("the range has too many points"));
            }
            Ok((0..=n as usize).map(|i| a + i as f64 * step).collect())
        }
        _ => Err(bad("expected a range A:B:STEP or a single value")),
    }
}

/// Parse `A:B` with 0 < A < B, for `flag`.
pub fn parse_interval(flag: &str, text: &str) -> Result<(f64, f64), SettingError> {
    let bad = || setting_error(flag, text, "expected A:B with 0 < A < B");
    let v: Vec<f64> = text
        .split(':')
        .map(|s| s.trim().parse::<f64>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    match v.as_slice() {
        [a, b] if a.is_finite() && b.is_finite() && *a > 0.0 && b > a => Ok((*a, *b)),
        _ => Err(bad()),
    }
}

// ---------------------------------------------------------------- settings

/// `stallflutter modes` (no settings).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModesArgs {}

/// `stallflutter static`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StaticArgs {
    /// A:B:STEP (m/s); `None`: the case's `analysis.static_speeds`, else from the flutter search.
    pub speeds: Option<String>,
}

/// `stallflutter flutter`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlutterArgs {
    /// A:B:STEP (m/s); `None`: the case's `analysis.flutter_speeds`, else a search that extends
    /// the range until flutter or divergence is found.
    pub speeds: Option<String>,
}

/// The harmonic-balance formulation of `hb --method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HbMethod {
    /// The paper's one-harmonic balance (spec §6.3a).
    Classical,
    /// The multi-harmonic AFT balance of the full model (spec §6.3b).
    Aft,
}

/// `stallflutter hb`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HbArgs {
    /// The formulation.
    pub method: HbMethod,
    /// Harmonics of the AFT balance (default 3; only with the AFT method: the classical HB has
    /// one).
    pub harmonics: Option<usize>,
    /// A:B (m/s), the speeds the branch may visit; `None`: the case's `analysis.hb_speeds`, else
    /// about the flutter speed found by a search.
    pub speeds: Option<String>,
}

impl Default for HbArgs {
    fn default() -> Self {
        HbArgs {
            method: HbMethod::Classical,
            harmonics: None,
            speeds: None,
        }
    }
}

/// `stallflutter march`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MarchArgs {
    /// A:B:STEP (m/s) of the sweep; `None`: the case's `analysis.march_speeds`, else about the
    /// flutter speed found by a search.
    pub speeds: Option<String>,
    /// Up, down or both.
    pub direction: sweep::Direction,
    /// Settling time per speed (s).
    pub settle: f64,
    /// Sampling window per speed (s).
    pub sample: f64,
    /// Relative tolerance of the integration.
    pub rtol: f64,
    /// Multiplies the absolute tolerances ([`time_march::MarchSettings::atol_scale`]).
    pub atol_scale: f64,
    /// One run at this speed instead of a sweep (with `duration`).
    pub speed: Option<f64>,
    /// Duration of the single run (s).
    pub duration: f64,
    /// Both nonlinearities, stall only and structural only (spec §6.6).
    pub ablation: bool,
}

impl Default for MarchArgs {
    fn default() -> Self {
        MarchArgs {
            speeds: None,
            direction: sweep::Direction::Both,
            settle: 50.0,
            sample: 50.0,
            rtol: MarchSettings::default().rtol,
            atol_scale: 1.0,
            speed: None,
            duration: 10.0,
            ablation: false,
        }
    }
}

impl MarchArgs {
    /// The time-marching settings these arguments give, or the first bad one.
    pub fn march_settings(&self) -> Result<MarchSettings, SettingError> {
        if !(self.rtol > 0.0 && self.rtol < 1.0) {
            return Err(setting_error("rtol", self.rtol, "must lie in (0, 1)"));
        }
        if !(self.atol_scale > 0.0 && self.atol_scale.is_finite()) {
            return Err(setting_error(
                "atol_scale",
                self.atol_scale,
                "must be positive",
            ));
        }
        if !(self.settle >= 0.0 && self.settle.is_finite()) {
            return Err(setting_error("settle", self.settle, "must be ≥ 0"));
        }
        if !(self.sample > 0.0 && self.sample.is_finite()) {
            return Err(setting_error("sample", self.sample, "must be > 0"));
        }
        let settings = MarchSettings {
            rtol: self.rtol,
            atol_scale: self.atol_scale,
            settle: self.settle,
            sample: self.sample,
            ..MarchSettings::default()
        };
        // A sweep samples `sample` seconds per speed, the single run its whole `duration`.
        match self.speed {
            None => check_window("sample", &settings)?,
            Some(_) => check_window(
                "duration",
                &MarchSettings {
                    settle: 0.0,
                    sample: self.duration,
                    ..settings.clone()
                },
            )?,
        }
        Ok(settings)
    }
}

/// A sampling window beyond [`time_march::MAX_WINDOW_SAMPLES`] is bad input, named by the
/// setting that sets it (`sample` of a sweep, `duration` of a single run), refused before
/// anything runs (the run itself would refuse it as a failed run).
fn check_window(key: &str, settings: &MarchSettings) -> Result<(), SettingError> {
    if !(settings.sample.is_finite() && settings.sample > 0.0) {
        return Ok(()); // named by the checks of a positive finite time
    }
    let samples = settings.samples();
    if samples > time_march::MAX_WINDOW_SAMPLES {
        return Err(setting_error(
            key,
            settings.sample,
            &format!(
                "a window this long needs more than {} samples at {} s per sample (the work \
                 bound: about {:.3e} s of simulated time); shorten it",
                time_march::MAX_WINDOW_SAMPLES,
                settings.sample_dt,
                time_march::MAX_WINDOW_SAMPLES as f64 * settings.sample_dt
            ),
        ));
    }
    Ok(())
}

/// One analysis with its settings; `analysis = "…"` plus `[settings]` of a study file.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "analysis", content = "settings", rename_all = "lowercase")]
pub enum Analysis {
    /// `modes`.
    Modes(ModesArgs),
    /// `static`.
    Static(StaticArgs),
    /// `flutter`.
    Flutter(FlutterArgs),
    /// `hb`.
    Hb(HbArgs),
    /// `march`.
    March(MarchArgs),
}

impl Analysis {
    /// The analyses' names, as in `analysis = "…"`.
    pub const NAMES: [&'static str; 5] = ["modes", "static", "flutter", "hb", "march"];

    /// The analysis `name` with `settings` (a table of CLI flags; missing ones take the CLI
    /// defaults). Unknown names and keys are refused with the key and the known ones.
    pub fn from_parts(name: &str, settings: toml::Table) -> Result<Analysis, SettingError> {
        fn parse<T: serde::de::DeserializeOwned>(
            name: &str,
            t: toml::Table,
        ) -> Result<T, SettingError> {
            toml::Value::Table(t)
                .try_into()
                .map_err(|e: toml::de::Error| SettingError {
                    key: format!("{name} settings"),
                    value: String::new(),
                    reason: e.message().trim().to_string(),
                })
        }
        Ok(match name {
            "modes" => Analysis::Modes(parse(name, settings)?),
            "static" => Analysis::Static(parse(name, settings)?),
            "flutter" => Analysis::Flutter(parse(name, settings)?),
            "hb" => Analysis::Hb(parse(name, settings)?),
            "march" => Analysis::March(parse(name, settings)?),
            other => {
                return Err(setting_error(
                    "analysis",
                    other,
                    &format!("expected one of {}", Analysis::NAMES.join(", ")),
                ))
            }
        })
    }

    /// The analysis' name ([`Analysis::NAMES`]).
    pub fn name(&self) -> &'static str {
        match self {
            Analysis::Modes(_) => "modes",
            Analysis::Static(_) => "static",
            Analysis::Flutter(_) => "flutter",
            Analysis::Hb(_) => "hb",
            Analysis::March(_) => "march",
        }
    }

    /// Check the settings without running (ranges parse, values in range).
    pub fn check(&self) -> Result<(), SettingError> {
        match self {
            Analysis::Modes(_) => {}
            Analysis::Static(StaticArgs { speeds }) | Analysis::Flutter(FlutterArgs { speeds }) => {
                if let Some(t) = speeds {
                    parse_range("speeds", t)?;
                }
            }
            Analysis::Hb(a) => {
                if let Some(t) = &a.speeds {
                    parse_interval("speeds", t)?;
                }
                check_harmonics(a)?;
            }
            Analysis::March(a) => {
                a.march_settings()?;
                if let Some(t) = &a.speeds {
                    parse_range("speeds", t)?;
                }
                check_single(a)?;
            }
        }
        Ok(())
    }

    /// Run on `case` under `control` (its cancel flag is checked and its progress reported
    /// by every analysis; a cancelled run returns [`RunError::Cancelled`] or an error for
    /// which [`RunError::is_cancelled`] holds).
    pub fn run(&self, case: &Case, control: &Control) -> Result<Output, RunError> {
        Ok(match self {
            Analysis::Modes(_) => Output::Modes(run_modes(case, control)?),
            Analysis::Static(a) => Output::Static(run_static(case, a, control)?),
            Analysis::Flutter(a) => Output::Flutter(run_flutter(case, a, control)?),
            Analysis::Hb(a) => Output::Hb(run_hb(case, a, control)?),
            Analysis::March(a) => {
                Output::March(run_march(case, a, None, false, &|_, _| {}, control)?)
            }
        })
    }
}

fn check_harmonics(a: &HbArgs) -> Result<(), SettingError> {
    match (a.method, a.harmonics) {
        (HbMethod::Aft, Some(h)) if !(1..=aft::MAX_HARMONICS).contains(&h) => {
            return Err(setting_error(
                "harmonics",
                h,
                &format!("must lie in 1..={}", aft::MAX_HARMONICS),
            ));
        }
        (HbMethod::Classical, Some(h)) => {
            return Err(setting_error(
                "harmonics",
                h,
                "applies to the AFT method only (the classical HB has one harmonic)",
            ));
        }
        _ => {}
    }
    Ok(())
}

fn check_single(a: &MarchArgs) -> Result<(), SettingError> {
    if let Some(u) = a.speed {
        if !(u > 0.0 && u.is_finite()) {
            return Err(setting_error("speed", u, "must be a positive speed"));
        }
        if !(a.duration > 0.0 && a.duration.is_finite()) {
            return Err(setting_error("duration", a.duration, "must be positive"));
        }
    }
    Ok(())
}

// ---------------------------------------------------------------- runs

/// What an analysis returns, as its `--json` shows it.
#[derive(Debug, Clone)]
pub enum Output {
    /// Of `modes`.
    Modes(modes::ModesResult),
    /// Of `static`.
    Static(statics::StaticResult),
    /// Of `flutter`.
    Flutter(flutter::FlutterResult),
    /// Of `hb`.
    Hb(crate::analysis::lco::LcoBranch),
    /// Of `march`.
    March(MarchOutput),
}

/// A time-marching result: one run, a sweep, or the ablation's three sweeps.
#[derive(Debug, Clone)]
pub enum MarchOutput {
    /// One run: its record (without the final state) and the run with its signals.
    Single(MarchRecord, Box<Run>),
    /// A sweep.
    Sweep(sweep::SweepResult),
    /// The ablation of spec §6.6.
    Ablation(Vec<sweep::AblationRow>),
}

/// The JSON shapes `--json` prints (typed, in field order).
#[derive(Serialize)]
#[serde(untagged)]
enum JsonView<'a> {
    Modes(ModesJson),
    Static(&'a statics::StaticResult),
    Flutter(&'a flutter::FlutterResult),
    Hb(&'a crate::analysis::lco::LcoBranch),
    Record(&'a MarchRecord),
    Sweep(sweep::SweepResult),
    Ablation(Vec<sweep::AblationRow>),
}

impl Output {
    fn view(&self) -> JsonView<'_> {
        match self {
            Output::Modes(r) => JsonView::Modes(modes_json(r)),
            Output::Static(r) => JsonView::Static(r),
            Output::Flutter(r) => JsonView::Flutter(r),
            Output::Hb(r) => JsonView::Hb(r),
            Output::March(MarchOutput::Single(rec, _)) => JsonView::Record(rec),
            Output::March(MarchOutput::Sweep(r)) => JsonView::Sweep(r.without_states()),
            Output::March(MarchOutput::Ablation(rows)) => JsonView::Ablation(
                rows.iter()
                    .map(|r| sweep::AblationRow {
                        result: r.result.without_states(),
                        ..r.clone()
                    })
                    .collect(),
            ),
        }
    }

    /// The `--json` text (pretty-printed, without a trailing newline).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&self.view()).expect("results always serialise")
    }

    /// The JSON as a value (for embedding in a study's point file).
    pub fn to_json_value(&self) -> serde_json::Value {
        serde_json::to_value(self.view()).expect("results always serialise")
    }

    /// The scalar outputs of a study row, in column order (see [`scalar_names`]).
    pub fn scalars(&self) -> Vec<(String, Scalar)> {
        use Scalar::{Missing, Number, Text};
        let num = |v: Option<f64>| v.map_or(Missing, Number);
        let row = |pairs: Vec<(&str, Scalar)>| {
            pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
        };
        match self {
            Output::Modes(r) => {
                let mut v = vec![
                    ("tip_flap_m".to_string(), Number(r.tip.flap_m)),
                    ("tip_twist_deg".to_string(), Number(r.tip.twist_deg)),
                ];
                for i in 0..MODES_COLUMNS {
                    v.push((
                        format!("mode{}_hz", i + 1),
                        num(r.modes.get(i).map(|m| m.frequency_hz)),
                    ));
                }
                v
            }
            Output::Static(r) => {
                let last = r.points.last();
                row(vec![
                    ("fold_speed_m_s", num(r.fold_speed_m_s)),
                    ("last_speed_m_s", num(last.map(|p| p.speed_m_s))),
                    ("tip_vertical_m", num(last.map(|p| p.tip_vertical_m))),
                    ("tip_twist_deg", num(last.map(|p| p.tip_twist_deg))),
                ])
            }
            Output::Flutter(r) => row(vec![
                ("flutter_speed_m_s", num(r.flutter_speed_m_s)),
                ("flutter_frequency_hz", num(r.flutter_frequency_hz)),
                (
                    "flutter_mode",
                    r.flutter_mode.map_or(Missing, |m| Text(m.to_string())),
                ),
                ("divergence_speed_m_s", num(r.divergence_speed_m_s)),
                ("static_fold_speed_m_s", num(r.static_fold_speed_m_s)),
            ]),
            Output::Hb(b) => {
                let fold = |i: usize| num(b.folds.get(i).map(|f| f.speed_m_s));
                let band = |i: usize| num(b.coexistence_m_s.map(|c| c[i]));
                let max_rms = b
                    .branch
                    .iter()
                    .map(|p| p.rms_midspan_mm)
                    .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
                row(vec![
                    ("hopf_speed_m_s", Number(b.hopf.speed_m_s)),
                    ("hopf_frequency_hz", Number(b.hopf.frequency_hz)),
                    ("fold1_speed_m_s", fold(0)),
                    ("fold2_speed_m_s", fold(1)),
                    ("folds", Number(b.folds.len() as f64)),
                    ("coexistence_low_m_s", band(0)),
                    ("coexistence_high_m_s", band(1)),
                    ("max_rms_midspan_mm", num(max_rms)),
                ])
            }
            Output::March(m) => march_scalars(m),
        }
    }
}

const MODES_COLUMNS: usize = 6;

fn march_scalars(m: &MarchOutput) -> Vec<(String, Scalar)> {
    use Scalar::{Missing, Number, Text};
    let num = |v: Option<f64>| v.map_or(Missing, Number);
    let sweep_row = |r: &sweep::SweepResult| {
        let max_rms =
            r.up.iter()
                .chain(&r.down)
                .filter(|p| p.state == time_march::Response::Lco)
                .map(|p| p.rms_midspan_mm)
                .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
        vec![
            ("jump_up_m_s", num(r.jump_up_m_s)),
            ("jump_down_m_s", num(r.jump_down_m_s)),
            ("max_rms_midspan_mm", num(max_rms)),
        ]
    };
    let named = |v: Vec<(&str, Scalar)>| -> Vec<(String, Scalar)> {
        v.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
    };
    match m {
        MarchOutput::Single(rec, _) => named(vec![
            ("state", Text(format!("{:?}", rec.state).to_lowercase())),
            ("rms_midspan_mm", Number(rec.rms_midspan_mm)),
            ("frequency_hz", num(rec.frequency_hz)),
            ("peak_alpha_deg", Number(rec.peak_alpha_deg)),
        ]),
        MarchOutput::Sweep(r) => named(sweep_row(r)),
        MarchOutput::Ablation(rows) => rows
            .iter()
            .flat_map(|row| {
                sweep_row(&row.result)
                    .into_iter()
                    .map(|(k, v)| (format!("{}_{k}", row.configuration.slug()), v))
                    .collect::<Vec<_>>()
            })
            .collect(),
    }
}

/// The scalar columns `analysis` gives a study row, in order (failed points leave them empty).
pub fn scalar_names(analysis: &Analysis) -> Vec<String> {
    let v: Vec<&str> = match analysis {
        Analysis::Modes(_) => {
            let mut v = vec!["tip_flap_m".to_string(), "tip_twist_deg".to_string()];
            v.extend((1..=MODES_COLUMNS).map(|i| format!("mode{i}_hz")));
            return v;
        }
        Analysis::Static(_) => vec![
            "fold_speed_m_s",
            "last_speed_m_s",
            "tip_vertical_m",
            "tip_twist_deg",
        ],
        Analysis::Flutter(_) => vec![
            "flutter_speed_m_s",
            "flutter_frequency_hz",
            "flutter_mode",
            "divergence_speed_m_s",
            "static_fold_speed_m_s",
        ],
        Analysis::Hb(_) => vec![
            "hopf_speed_m_s",
            "hopf_frequency_hz",
            "fold1_speed_m_s",
            "fold2_speed_m_s",
            "folds",
            "coexistence_low_m_s",
            "coexistence_high_m_s",
            "max_rms_midspan_mm",
        ],
        Analysis::March(a) if a.speed.is_some() => {
            vec!["state", "rms_midspan_mm", "frequency_hz", "peak_alpha_deg"]
        }
        Analysis::March(a) if a.ablation => {
            return sweep::Ablation::ALL
                .iter()
                .flat_map(|c| {
                    ["jump_up_m_s", "jump_down_m_s", "max_rms_midspan_mm"]
                        .iter()
                        .map(move |k| format!("{}_{k}", c.slug()))
                })
                .collect()
        }
        Analysis::March(_) => vec!["jump_up_m_s", "jump_down_m_s", "max_rms_midspan_mm"],
    };
    v.into_iter().map(String::from).collect()
}

/// One cell of a study row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Scalar {
    /// A number.
    Number(f64),
    /// A text (a mode name, a state).
    Text(String),
    /// Not defined for this point (no fold, no flutter in range, …).
    Missing,
}

/// Flutter settings of the facade: the defaults, under `control`.
fn flutter_settings(control: &Control) -> flutter::FlutterSettings {
    flutter::FlutterSettings {
        control: control.clone(),
        ..flutter::FlutterSettings::default()
    }
}

/// The case's default speed ranges (its `[analysis]` section, else the flutter search, which
/// stops with `control` but does not report: its counts are not the analysis').
pub fn default_ranges(
    wing: &Arc<Wing>,
    control: &Control,
) -> Result<speeds::DefaultRanges, RunError> {
    speeds::defaults(wing, &flutter_settings(&control.quiet())).map_err(|e| match e {
        speeds::SpeedsError::Flutter(f) => RunError::Flutter(f),
        e => RunError::Setting(setting_error("speeds", "default", &e.to_string())),
    })
}

/// Natural modes about the gravity equilibrium (fast: `control` is checked before).
pub fn run_modes(case: &Case, control: &Control) -> Result<modes::ModesResult, RunError> {
    control.check()?;
    Ok(modes::run(
        &Wing::new(case)?,
        &modes::ModesSettings::default(),
    )?)
}

/// The static branch over `speeds` (spec §6.1), reported per speed (`"static"`).
pub fn run_static(
    case: &Case,
    args: &StaticArgs,
    control: &Control,
) -> Result<statics::StaticResult, RunError> {
    let wing = Wing::new(case)?;
    let speeds = match &args.speeds {
        Some(text) => parse_range("speeds", text)?,
        None => default_ranges(&wing, control)?.static_speeds,
    };
    Ok(statics::sweep_with(
        &wing,
        &speeds,
        &statics::StaticSettings::default(),
        control,
    )?)
}

/// Linear flutter and divergence over `speeds` (default: the case's, else the search's;
/// spec §6.2), reported per speed (`"flutter"`).
pub fn run_flutter(
    case: &Case,
    args: &FlutterArgs,
    control: &Control,
) -> Result<flutter::FlutterResult, RunError> {
    Ok(run_flutter_search(case, args, control)?.0)
}

/// [`run_flutter`] with the flutter search that chose the speeds, when one did (no `speeds`
/// and no `analysis.flutter_speeds` in the case).
pub fn run_flutter_search(
    case: &Case,
    args: &FlutterArgs,
    control: &Control,
) -> Result<(flutter::FlutterResult, Option<speeds::FlutterSearch>), RunError> {
    let wing = Wing::new(case)?;
    let settings = flutter_settings(control);
    Ok(match &args.speeds {
        Some(text) => (
            flutter::sweep(&wing, &parse_range("speeds", text)?, &settings)?,
            None,
        ),
        None => speeds::default_flutter(&wing, &settings)?,
    })
}

/// The LCO branch by classical or AFT harmonic balance (spec §6.3–§6.4), reported per
/// continuation point (`"hb"`, of at most the point limit).
pub fn run_hb(
    case: &Case,
    args: &HbArgs,
    control: &Control,
) -> Result<crate::analysis::lco::LcoBranch, RunError> {
    let wing = Wing::new(case)?;
    let speed_range = match &args.speeds {
        Some(text) => parse_interval("speeds", text)?,
        None => default_ranges(&wing, control)?.hb_speeds,
    };
    Ok(match args.method {
        HbMethod::Classical => {
            if let Some(h) = args.harmonics {
                return Err(setting_error(
                    "harmonics",
                    h,
                    "applies to the AFT method only (the classical HB has one harmonic)",
                )
                .into());
            }
            harmonic_balance::classical_branch(
                &wing,
                &harmonic_balance::ClassicalSettings {
                    speed_range,
                    control: control.clone(),
                    ..Default::default()
                },
            )?
        }
        HbMethod::Aft => {
            check_harmonics(args)?;
            aft::aft_branch(
                &wing,
                &aft::AftSettings {
                    harmonics: args.harmonics.unwrap_or(3),
                    speed_range,
                    control: control.clone(),
                    ..Default::default()
                },
            )?
        }
    })
}

/// Time marching (spec §6.5, §6.6): one run at `args.speed`, the ablation, or the up/down
/// sweep (records logged in `log_dir`, resumed with `resume`). `progress` gets the sweep's
/// own reports (direction, speed, simulated time; with the configuration in an ablation);
/// `control` is checked at every integrator
/// step and reports per speed (`"march"`; the single run in percent of its duration).
pub fn run_march(
    case: &Case,
    args: &MarchArgs,
    log_dir: Option<&Path>,
    resume: bool,
    progress: &(dyn Fn(Option<sweep::Ablation>, sweep::Progress) + Sync),
    control: &Control,
) -> Result<MarchOutput, RunError> {
    let settings = args.march_settings()?;
    check_single(args)?;
    let wing = Wing::new(case)?;
    if let Some(u) = args.speed {
        // One time history from the static state plus the perturbation.
        let sweep::History { run, record } = sweep::history(
            &Model::new(&wing, u)?,
            args.duration,
            &settings,
            &statics::StaticSettings::default(),
            control,
        )?;
        return Ok(MarchOutput::Single(record, Box::new(run)));
    }
    let speeds = match &args.speeds {
        Some(text) => parse_range("speeds", text)?,
        None => default_ranges(&wing, control)?.march_speeds,
    };
    let sweep_settings = sweep::SweepSettings {
        march: settings,
        statics: statics::StaticSettings::default(),
        speeds,
        direction: args.direction,
    };
    if args.ablation {
        // Three sweeps in parallel: `control` reports the configurations' speeds together.
        let total = sweep_total(&sweep_settings);
        let done = std::sync::Mutex::new([0usize; 3]);
        let rows = sweep::ablation(
            &wing,
            &sweep_settings,
            log_dir,
            resume,
            &|a, p| {
                progress(Some(a), p);
                if let Ok(mut d) = done.lock() {
                    let i = sweep::Ablation::ALL
                        .iter()
                        .position(|x| *x == a)
                        .unwrap_or(0);
                    d[i] = d[i].max(p.done);
                    control.progress(d.iter().sum(), 3 * total, "march");
                }
            },
            control,
        )?;
        return Ok(MarchOutput::Ablation(rows));
    }
    Ok(MarchOutput::Sweep(sweep::run_with(
        &wing,
        &sweep_settings,
        log_dir,
        resume,
        &|p| progress(None, p),
        control,
    )?))
}

/// `stallflutter calibrate` (spec §9): the fit of the unknown data, the full search or
/// `quick`'s, under `control` (checked before every candidate, reported per candidate as
/// `"calibrate"`).
pub fn run_calibrate(
    case: &Case,
    quick: bool,
    control: &Control,
) -> Result<crate::analysis::calibrate::CalibrationResult, RunError> {
    use crate::analysis::calibrate::{calibrate, CalibrationSettings};
    let settings = CalibrationSettings {
        control: control.clone(),
        ..if quick {
            CalibrationSettings::quick()
        } else {
            CalibrationSettings::default()
        }
    };
    Ok(calibrate(&Wing::new(case)?, &settings)?)
}

/// `stallflutter reproduce` without the files: everything that applies to `case` (spec §7),
/// under `control` (its parts check the flag; reported per finished part, labelled with what
/// finished). `note` gets the same line per part (from any thread).
pub fn run_reproduce(
    case: &Case,
    quick: bool,
    note: &(dyn Fn(&str) + Sync),
    control: &Control,
) -> Result<crate::analysis::reproduce::Reproduction, RunError> {
    use crate::analysis::reproduce::{reproduce, ReproduceSettings};
    let settings = ReproduceSettings {
        control: control.clone(),
        ..ReproduceSettings::for_case(case, quick)?
    };
    Ok(reproduce(&Wing::new(case)?, &settings, note)?)
}

/// Runs (speeds) of a sweep: up and down share the top speed.
fn sweep_total(s: &sweep::SweepSettings) -> usize {
    match s.direction {
        sweep::Direction::Both => (2 * s.speeds.len()).saturating_sub(1),
        _ => s.speeds.len(),
    }
}
