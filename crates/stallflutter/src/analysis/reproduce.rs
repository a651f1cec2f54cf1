//! The paper end to end: static response (Fig. 2), the flutter point, the classical HB branch
//! (Fig. 3), time-marching sweeps against it (Fig. 4), the ablation of §6.6, the paper's
//! literal stall model beside the configured one, and a root-angle study (the hysteresis map
//! the paper only mentions). Independent parts run in parallel.
//!
//! On any case, only the analyses that apply to it run ([`Applies`]): an LCO branch and a
//! root-angle study need a nonlinearity, the ablation needs both, the literal stall model needs
//! stall; the speeds come from the case's `[analysis]` section or the flutter search
//! ([`ReproduceSettings::for_case`]).

use crate::analysis::flutter::{self, FlutterResult, FlutterSettings};
use crate::analysis::harmonic_balance::{classical_branch, ClassicalSettings, HbError};
use crate::analysis::lco::LcoBranch;
use crate::analysis::speeds::{self, SpeedsError};
use crate::analysis::statics::{self, StaticResult, StaticSettings};
use crate::analysis::sweep::{
    self, AblationRow, Direction, SweepError, SweepResult, SweepSettings,
};
use crate::analysis::time_march::MarchSettings;
use crate::case::{Case, DeficitMomentReference, Nonlinearity, StallModel};
use crate::model::Wing;
use serde::Serialize;
use std::sync::Arc;

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ReproduceSettings {
    pub static_speeds: Vec<f64>,
    pub flutter_speeds: Vec<f64>,
    pub hb_range: (f64, f64),
    pub hb: ClassicalSettings,
    /// The paper's time-marching protocol (Fig. 4).
    pub march: SweepSettings,
    /// The ablation of §6.6 (a coarser grid).
    pub ablation: SweepSettings,
    /// The literal stall model's time marching.
    pub literal_march: SweepSettings,
    /// Root angles (degrees) of the hysteresis map.
    pub root_angles: Vec<f64>,
}

use speeds::grid;

fn sweep_settings(
    speeds: Vec<f64>,
    settle: f64,
    sample: f64,
    direction: Direction,
) -> SweepSettings {
    SweepSettings {
        march: MarchSettings {
            settle,
            sample,
            ..MarchSettings::default()
        },
        statics: StaticSettings::default(),
        speeds,
        direction,
    }
}

impl Default for ReproduceSettings {
    /// The paper's resolution: 50 s + 50 s per speed, 0.25 m/s steps.
    fn default() -> Self {
        ReproduceSettings {
            static_speeds: grid(1.0, 38.0, 0.5),
            flutter_speeds: grid(1.0, 45.0, 0.5),
            hb_range: (30.0, 38.0),
            hb: ClassicalSettings::default(),
            march: sweep_settings(grid(32.0, 38.0, 0.25), 50.0, 50.0, Direction::Both),
            ablation: sweep_settings(grid(32.0, 38.0, 0.5), 50.0, 20.0, Direction::Both),
            literal_march: sweep_settings(vec![34.0, 35.0], 30.0, 10.0, Direction::Up),
            root_angles: grid(0.0, 3.0, 0.5),
        }
    }
}

impl ReproduceSettings {
    /// The settings for `case`: the paper's resolution ([`Default`], [`ReproduceSettings::quick`])
    /// for the paper's wing, else its own default ranges (the `[analysis]` section or the
    /// flutter search), the time marching at the paper's protocol (or `quick`'s).
    pub fn for_case(case: &Case, quick: bool) -> Result<Self, ReproduceError> {
        if crate::reference::has_paper_values(case) {
            return Ok(if quick {
                Self::quick()
            } else {
                Self::default()
            });
        }
        let base = Wing::new(case)?;
        let d = speeds::defaults(&base, &FlutterSettings::default())?;
        let thin = |v: &[f64], n: usize| -> Vec<f64> {
            let every = v.len().div_ceil(n).max(1);
            v.iter().copied().step_by(every).collect()
        };
        let (settle, sample): (f64, f64) = if quick { (35.0, 5.0) } else { (50.0, 50.0) };
        let march_speeds = if quick {
            thin(&d.march_speeds, 3)
        } else {
            d.march_speeds.clone()
        };
        let theta = case.environment.root_angle_deg;
        Ok(ReproduceSettings {
            static_speeds: if quick {
                thin(&d.static_speeds, 10)
            } else {
                d.static_speeds.clone()
            },
            flutter_speeds: d.flutter_speeds.clone(),
            hb_range: d.hb_speeds,
            hb: if quick {
                Self::quick().hb
            } else {
                ClassicalSettings::default()
            },
            ablation: sweep_settings(
                thin(&march_speeds, 5),
                settle,
                sample.min(20.0),
                Direction::Both,
            ),
            march: sweep_settings(march_speeds.clone(), settle, sample, Direction::Both),
            literal_march: sweep_settings(
                thin(&march_speeds, 2),
                settle,
                sample.min(10.0),
                Direction::Up,
            ),
            root_angles: if quick {
                vec![theta, theta + 1.0]
            } else {
                grid(theta, theta + 3.0, 0.5)
            },
        })
    }

    /// Reduced resolution for tests (seconds, not minutes).
    pub fn quick() -> Self {
        ReproduceSettings {
            static_speeds: grid(2.0, 36.0, 4.0),
            flutter_speeds: grid(1.0, 45.0, 1.0),
            hb_range: (32.0, 36.0),
            hb: ClassicalSettings {
                floquet_steps: 80,
                ..ClassicalSettings::default()
            },
            march: sweep_settings(vec![34.0, 35.0], 35.0, 5.0, Direction::Both),
            ablation: sweep_settings(vec![34.0, 35.0], 35.0, 5.0, Direction::Both),
            literal_march: sweep_settings(vec![35.0], 20.0, 5.0, Direction::Up),
            root_angles: vec![0.5, 1.5],
        }
    }
}

/// Flutter speed, fold and hysteresis band at one root angle.
#[derive(Debug, Clone, Serialize)]
pub struct RootAnglePoint {
    pub root_angle_deg: f64,
    pub flutter_speed_m_s: Option<f64>,
    pub flutter_frequency_hz: Option<f64>,
    pub fold_speed_m_s: Option<f64>,
    pub coexistence_m_s: Option<[f64; 2]>,
    /// Why no band could be computed, if none.
    pub note: Option<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct LiteralModel {
    pub hb: Option<LcoBranch>,
    pub hb_error: Option<String>,
    pub march: SweepResult,
}

/// Which analyses apply to a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Applies {
    /// An LCO branch (and the root-angle study of its band): some nonlinearity is switched on.
    pub lco: bool,
    /// The ablation of §6.6: both nonlinearities are switched on.
    pub ablation: bool,
    /// The paper's literal stall model: stall is switched on.
    pub literal: bool,
}

impl Applies {
    pub fn to(case: &Case) -> Applies {
        let structural = case.structure.nonlinearity != Nonlinearity::Linear;
        let stall = case.aero.stall.model != StallModel::None;
        Applies {
            lco: structural || stall,
            ablation: structural && stall,
            literal: stall,
        }
    }
}

/// Why an analysis that does not apply was left out.
pub const LINEAR_SYSTEM: &str =
    "no LCO: the system is linear (structure.nonlinearity = \"linear\", aero.stall.model = \"none\")";

#[derive(Debug, Clone, Serialize)]
pub struct Reproduction {
    pub case_name: String,
    pub case_toml: String,
    pub applies: Applies,
    pub statics: StaticResult,
    pub flutter: FlutterResult,
    pub hb: Option<LcoBranch>,
    /// Why there is no HB branch, if none.
    pub hb_error: Option<String>,
    pub march: SweepResult,
    pub ablation: Vec<AblationRow>,
    pub literal: Option<LiteralModel>,
    pub root_angle: Vec<RootAnglePoint>,
}

#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    #[error("static response: {0}")]
    Static(#[from] statics::StaticError),
    #[error("flutter: {0}")]
    Flutter(#[from] flutter::FlutterError),
    #[error("harmonic balance: {0}")]
    Hb(#[from] HbError),
    #[error("time marching: {0}")]
    Sweep(#[from] SweepError),
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    #[error("default speed ranges: {0}")]
    Speeds(#[from] SpeedsError),
    /// The run's records could not be read or written, or belong to another run.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
}

/// Sub-directory of `reproduce --out DIR` that holds the records of its time-marching sweeps
/// (`march/`, `literal-march/` and the ablation's `both/`, `stall-only/`,
/// `structural-only/`, each a resumable sweep log) and the run's fingerprint.
pub const RECORDS_DIR: &str = "records";
const RECORDS_META: &str = "reproduce_meta.json";
const RECORDS_LOCK: &str = ".stallflutter-reproduce.lock";

/// What a reproduction's records depend on; checked before anything is computed on a resume.
#[derive(Debug, Clone, Serialize)]
struct Fingerprint<'a> {
    version: &'a str,
    case_toml: String,
    settings: &'a ReproduceSettings,
}

/// The paper's literal stall model: the deficit moment at the quarter chord (spec §4.4).
pub fn literal(case: &Case) -> Case {
    let mut c = case.clone();
    c.aero.stall.deficit_moment_reference = DeficitMomentReference::QuarterChord;
    c
}

fn root_angle_point(case: &Case, deg: f64, settings: &ReproduceSettings) -> RootAnglePoint {
    let mut c = case.clone();
    c.environment.root_angle_deg = deg;
    let hb = ClassicalSettings {
        speed_range: settings.hb_range,
        flutter_speeds: Some(settings.flutter_speeds.clone()),
        ..settings.hb.clone()
    };
    let branch = Wing::new(&c)
        .map_err(HbError::from)
        .and_then(|w| classical_branch(&w, &hb));
    match branch {
        Ok(b) => RootAnglePoint {
            root_angle_deg: deg,
            flutter_speed_m_s: Some(b.hopf.speed_m_s),
            flutter_frequency_hz: Some(b.hopf.frequency_hz),
            fold_speed_m_s: b.folds.first().map(|f| f.speed_m_s),
            coexistence_m_s: b.coexistence_m_s,
            note: None,
        },
        Err(e) => RootAnglePoint {
            root_angle_deg: deg,
            flutter_speed_m_s: None,
            flutter_frequency_hz: None,
            fold_speed_m_s: None,
            coexistence_m_s: None,
            note: Some(e.to_string()),
        },
    }
}

/// Run everything that applies to `case`. `progress` receives a line per finished part (from
/// any thread).
pub fn reproduce(
    wing: &Arc<Wing>,
    settings: &ReproduceSettings,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Reproduction, ReproduceError> {
    reproduce_recorded(wing, settings, None, false, progress)
}

/// [`reproduce`] with the time-marching sweeps (the long part) recorded speed by speed under
/// `dir/`[`RECORDS_DIR`] as they are done. With `resume`, each sweep goes on after its last
/// recorded speed, and the result is the one an uninterrupted run gives; the
/// frequency-domain analyses (seconds) are computed again. Records of another case, settings
/// or program version are refused before anything is computed
/// ([`crate::output::OutputError::Resume`]).
pub fn reproduce_recorded(
    wing: &Arc<Wing>,
    settings: &ReproduceSettings,
    dir: Option<&std::path::Path>,
    resume: bool,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Reproduction, ReproduceError> {
    let case = wing.case();
    let records = dir.map(|d| d.join(RECORDS_DIR));
    // Held to the end; it also marks the directory as this program's, so that a later run
    // removes the temporary files a killed one left in the sweeps' logs.
    let _lock = match &records {
        Some(r) => {
            let lock = crate::output::DirLock::acquire(r, RECORDS_LOCK, "reproduce")?;
            let fingerprint = Fingerprint {
                version: env!("CARGO_PKG_VERSION"),
                case_toml: case.to_toml(),
                settings,
            };
            let has_records = std::fs::read_dir(r).is_ok_and(|mut e| {
                e.any(|e| e.is_ok_and(|e| e.file_type().is_ok_and(|t| t.is_dir())))
            });
            // The sweeps remove their own old records (each has its own fingerprint).
            crate::output::fingerprint_check(
                &r.join(RECORDS_META),
                &fingerprint,
                "reproduction",
                resume,
                has_records,
                || Ok(()),
            )?;
            Some(lock)
        }
        None => None,
    };
    let log = |name: &str| records.as_ref().map(|r| r.join(name));
    let (march_log, literal_log) = (log("march"), log("literal-march"));
    let applies = Applies::to(case);
    let hb_settings = ClassicalSettings {
        speed_range: settings.hb_range,
        flutter_speeds: Some(settings.flutter_speeds.clone()),
        ..settings.hb.clone()
    };
    let (frequency_domain, time_domain) = rayon::join(
        || -> Result<_, ReproduceError> {
            let st = statics::sweep(wing, &settings.static_speeds, &StaticSettings::default())?;
            progress("static response done");
            let fl = flutter::sweep(wing, &settings.flutter_speeds, &FlutterSettings::default())?;
            progress("flutter sweep done");
            let (hb, hb_err) = if applies.lco {
                let hb = classical_branch(wing, &hb_settings)?;
                progress("classical HB branch done");
                (Some(hb), None)
            } else {
                (None, Some(LINEAR_SYSTEM.to_string()))
            };
            let lit = applies.literal.then(|| {
                let r = match Wing::new(&literal(case))
                    .map_err(HbError::from)
                    .and_then(|w| classical_branch(&w, &hb_settings))
                {
                    Ok(b) => (Some(b), None),
                    Err(e) => (None, Some(e.to_string())),
                };
                progress("literal model HB done");
                r
            });
            use rayon::prelude::*;
            let roots: Vec<RootAnglePoint> = if applies.lco {
                let r = settings
                    .root_angles
                    .par_iter()
                    .map(|&d| root_angle_point(case, d, settings))
                    .collect();
                progress("root-angle study done");
                r
            } else {
                Vec::new()
            };
            Ok((st, fl, hb, hb_err, lit, roots))
        },
        || -> Result<_, ReproduceError> {
            let (march, rest) = rayon::join(
                || sweep::run(wing, &settings.march, march_log.as_deref(), resume, &|_| {}),
                || {
                    rayon::join(
                        || {
                            applies.ablation.then(|| {
                                sweep::ablation(
                                    wing,
                                    &settings.ablation,
                                    records.as_deref(),
                                    resume,
                                    &|_, _| {},
                                )
                            })
                        },
                        || {
                            applies.literal.then(|| {
                                sweep::run(
                                    &Wing::new(&literal(case))?,
                                    &settings.literal_march,
                                    literal_log.as_deref(),
                                    resume,
                                    &|_| {},
                                )
                            })
                        },
                    )
                },
            );
            let march = march?;
            progress("time-marching sweeps done");
            let (abl, lit) = rest;
            let abl = abl.transpose()?.unwrap_or_default();
            if applies.ablation {
                progress("ablation done");
            }
            let lit = lit.transpose()?;
            if applies.literal {
                progress("literal model time marching done");
            }
            Ok((march, abl, lit))
        },
    );
    let (statics, flutter, hb, hb_error, lit_hb, root_angle) = frequency_domain?;
    let (march, ablation, lit_march) = time_domain?;
    let literal = match (lit_hb, lit_march) {
        (Some((hb, hb_error)), Some(march)) => Some(LiteralModel {
            hb,
            hb_error,
            march: march.without_states(),
        }),
        _ => None,
    };
    Ok(Reproduction {
        case_name: case.name.clone(),
        case_toml: case.to_toml(),
        applies,
        statics,
        flutter,
        hb,
        hb_error,
        march: march.without_states(),
        ablation: ablation
            .into_iter()
            .map(|r| AblationRow {
                result: r.result.without_states(),
                ..r
            })
            .collect(),
        literal,
        root_angle,
    })
}
