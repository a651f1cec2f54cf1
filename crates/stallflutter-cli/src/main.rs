//! `stallflutter`: the command-line interface. It parses, calls the library and writes; the
//! physics and the analyses live in the `stallflutter` crate.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use stallflutter::analysis::{
    calibrate, flutter, map, modes, reproduce, speeds, sweep, time_march,
};
use stallflutter::api::{self, Control};
use stallflutter::case::{self, Case, CaseError};
use stallflutter::figures;
use stallflutter::model::{ModelError, Wing};
use stallflutter::output::RunDir;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

/// A usage error: an option's value or a combination of options that the command cannot run
/// with. Exits with code 2, like clap's own usage errors and case errors.
#[derive(Debug)]
struct Usage(String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// Returns early with a [`Usage`] error unless `cond` holds.
macro_rules! usage_ensure {
    ($cond:expr, $($fmt:tt)+) => {
        let holds: bool = $cond;
        if !holds {
            return Err(anyhow::Error::new(Usage(format!($($fmt)+))));
        }
    };
}

#[derive(Parser, Debug)]
#[command(
    name = "stallflutter",
    version,
    about = "Flutter, limit cycles and hysteresis of very flexible wings (Tang & Dowell 2002)"
)]
struct Cli {
    /// Built-in case name (tang-dowell, tang-dowell-reference, tang-dowell-mechanism, goland, hale) or path to a case file (TOML).
    #[arg(long, global = true)]
    case: Option<String>,
    /// Override a case key: section.key=value (repeatable).
    #[arg(long = "set", global = true, value_name = "KEY=VALUE")]
    sets: Vec<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Everything the paper shows, on the chosen case, into DIR (with report.html).
    Reproduce {
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Reduced resolution (seconds instead of minutes; for a quick look and tests).
        #[arg(long)]
        quick: bool,
        /// Continue an interrupted run into the same DIR: the time-marching sweeps go on
        /// after their last recorded speed (docs/reliability.md).
        #[arg(long)]
        resume: bool,
    },
    /// Fit the unknown data (damping, stall angle and slopes, stall-model variants) to the
    /// paper's stated results (spec §9); writes calibration.json into DIR.
    Calibrate {
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// A small search (seconds; for a quick look and tests).
        #[arg(long)]
        quick: bool,
        /// The mechanism calibration: the lead e0 of the e-term fitted with the literal c/4
        /// model held, each candidate judged by a time-marching sweep (minutes; non-physical,
        /// docs/calibration.md).
        #[arg(long, conflicts_with_all = ["quick", "stall_dynamics_candidates"])]
        mechanism: bool,
        /// Add the stall-dynamics candidates (the lead e0 and the moment's e law) as choices
        /// of the fit: six times its combinations (minutes of CPU; docs/calibration.md).
        #[arg(long)]
        stall_dynamics_candidates: bool,
        /// Continue an interrupted run into the same DIR: candidates already on record
        /// (calibration_candidates.jsonl) are not evaluated again (docs/reliability.md).
        #[arg(long)]
        resume: bool,
    },
    /// LCO branches by harmonic balance with continuation and Floquet stability (spec §6.3–§6.4).
    Hb {
        #[arg(long, value_enum, default_value = "classical")]
        method: HbMethod,
        /// Harmonics of the AFT balance (default 3; only with --method aft: the classical HB
        /// has one).
        #[arg(long)]
        harmonics: Option<usize>,
        /// Speed range A:B (m/s) the branch may visit [default: the case's
        /// `analysis.hb_speeds`, else about the flutter speed found by a search].
        #[arg(long, value_name = "A:B")]
        speeds: Option<String>,
        #[arg(long)]
        json: bool,
        #[arg(long)]
        out: Option<PathBuf>,
        /// Accepted for scripts that resume every command: the branch (seconds) is computed
        /// again from the start, which gives the uninterrupted run's files (docs/reliability.md).
        #[arg(long, requires = "out")]
        resume: bool,
    },
    /// Time marching: speed sweeps up and down (LCO hysteresis, spec §6.5), one time history,
    /// or the ablation of spec §6.6.
    March(MarchArgs),
    /// Work with case files.
    Case {
        #[command(subcommand)]
        action: CaseAction,
    },
    /// Gravity equilibrium at U = 0 and natural modes about it (in vacuo).
    Modes {
        #[arg(long)]
        json: bool,
        /// Sweep root angles A:B:STEP (degrees, within ±90); needs --out.
        #[arg(long, value_name = "A:B:STEP", requires = "out")]
        root_angles: Option<String>,
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Static aeroelastic deflection against airspeed (spec §6.1, paper Fig. 2).
    Static {
        /// Speeds (m/s) [default: the case's `analysis.static_speeds`, else up to 1.1 times the
        /// flutter (or divergence) speed found by a search].
        #[arg(long, value_name = "A:B:STEP")]
        speeds: Option<String>,
        #[arg(long)]
        json: bool,
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Flutter (Hopf) curve in the plane of a case key and the airspeed with its criticality,
    /// and the fold curve of the LCO branch (classical or AFT HB): turning points, zero-Hopf
    /// points, cusps, where the curves leave the window.
    Map {
        /// Dotted case key of the second parameter, e.g. environment.root_angle_deg.
        #[arg(long, value_name = "KEY")]
        param: String,
        /// Range A:B of the key's value (case units); the curve starts at A.
        #[arg(long, value_name = "A:B")]
        range: String,
        /// Airspeed window A:B (m/s) [default: the range of the case's
        /// `analysis.flutter_speeds`, else about the flutter speed found by a search].
        #[arg(long, value_name = "A:B")]
        speeds: Option<String>,
        /// The balance of the fold curve.
        #[arg(long, value_enum, default_value = "classical")]
        method: HbMethod,
        /// Harmonics of the AFT balance (default 3; only with --method aft).
        #[arg(long)]
        harmonics: Option<usize>,
        #[arg(long)]
        json: bool,
        /// Write map.json, map_hopf.csv, map_fold.csv and the plot map.png/map.svg into DIR.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// A parameter study: a base case, a grid of case keys, one analysis (see docs/python.md).
    /// Writes DIR/results.csv and DIR/points/; rerunning into DIR computes only missing points.
    Study {
        file: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Linear flutter and divergence from the eigenvalues about the static state (spec §6.2).
    Flutter {
        /// Speeds (m/s) [default: the case's `analysis.flutter_speeds`, else a search that
        /// extends the range until flutter or divergence is found (docs/guide.md)].
        #[arg(long, value_name = "A:B:STEP")]
        speeds: Option<String>,
        #[arg(long)]
        json: bool,
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

#[derive(clap::Args, Debug)]
struct MarchArgs {
    /// Speeds of the sweep A:B:STEP (m/s) [default: the case's `analysis.march_speeds`, else
    /// ±10 % about the flutter speed found by a search].
    #[arg(long, value_name = "A:B:STEP")]
    speeds: Option<String>,
    #[arg(long, value_enum, default_value = "both")]
    direction: DirectionArg,
    /// Settling time per speed of a sweep (s).
    #[arg(long, default_value_t = 50.0)]
    settle: f64,
    /// Sampling window per speed of a sweep (s).
    #[arg(long, default_value_t = 50.0)]
    sample: f64,
    /// Relative tolerance of the integrator.
    #[arg(long, default_value_t = time_march::MarchSettings::default().rtol)]
    rtol: f64,
    /// Multiplies the per-block absolute tolerances.
    #[arg(long, default_value_t = 1.0)]
    atol_scale: f64,
    /// One run at this speed instead of a sweep (with --duration). The sweep's options
    /// (--speeds, --direction, --settle, --sample, --ablation, --resume) do not apply to it.
    #[arg(
        long,
        conflicts_with_all = ["speeds", "direction", "settle", "sample", "ablation", "resume"]
    )]
    speed: Option<f64>,
    /// Duration of the single run (s); only with --speed.
    #[arg(long, default_value_t = 10.0, requires = "speed")]
    duration: f64,
    /// Run the sweep with both nonlinearities, stall only and structural only (spec §6.6).
    #[arg(long)]
    ablation: bool,
    /// Continue an interrupted sweep from the records in --out.
    #[arg(long, requires = "out")]
    resume: bool,
    #[arg(long)]
    json: bool,
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum HbMethod {
    Classical,
    Aft,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum DirectionArg {
    Up,
    Down,
    Both,
}

#[derive(Subcommand, Debug)]
enum CaseAction {
    /// Print the fully resolved case as TOML.
    Show,
}

/// Parse `A:B:STEP` (inclusive of B within round-off) or a single value. Errors are usage
/// errors naming `option`.
fn parse_range(option: &str, text: &str) -> Result<Vec<f64>> {
    let parts: Vec<&str> = text.split(':').collect();
    let num = |s: &str| -> Result<f64> {
        let v: f64 = match s.trim().parse() {
            Ok(v) => v,
            Err(_) => return Err(Usage(format!("{option} `{text}`: `{s}` is not a number")).into()),
        };
        usage_ensure!(v.is_finite(), "{option} `{text}`: `{s}` is not finite");
        Ok(v)
    };
    match parts.as_slice() {
        [a] => Ok(vec![num(a)?]),
        [a, b, step] => {
            let (a, b, step) = (num(a)?, num(b)?, num(step)?);
            usage_ensure!(step > 0.0, "{option} `{text}`: the step must be positive");
            usage_ensure!(
                b >= a,
                "{option} `{text}`: the end of the range must not be below its start"
            );
            let n = ((b - a) / step + 1e-9).floor();
            usage_ensure!(
                n < 1e6,
                "{option} `{text}` has {n:.0} points (at most 1000000)"
            );
            Ok((0..=n as usize).map(|i| a + i as f64 * step).collect())
        }
        _ => Err(Usage(format!(
            "{option} `{text}`: expected A:B:STEP or a single value"
        ))
        .into()),
    }
}

/// A:B with A < B, both finite.
fn parse_pair(flag: &str, text: &str) -> Result<(f64, f64)> {
    let v: Vec<f64> = text
        .split(':')
        .filter_map(|v| v.trim().parse::<f64>().ok())
        .collect();
    usage_ensure!(
        v.len() == 2 && v.iter().all(|x| x.is_finite()) && v[0] < v[1],
        "{flag} `{text}`: expected A:B with A < B"
    );
    Ok((v[0], v[1]))
}

fn print_json<T: serde::Serialize>(so: &mut String, value: &T) -> Result<()> {
    writeln!(so, "{}", serde_json::to_string_pretty(value)?)?;
    Ok(())
}

/// Claims `--out` before any computation: it must be writable and not in use by another run;
/// it is marked incomplete until [`RunDir::finish`] (docs/reliability.md).
fn claim(out: Option<&Path>) -> Result<Option<RunDir>> {
    let what = std::env::args().collect::<Vec<_>>().join(" ");
    Ok(out.map(|d| RunDir::acquire(d, &what)).transpose()?)
}

fn finish(dir: Option<RunDir>) -> Result<()> {
    Ok(dir.map(RunDir::finish).transpose().map(|_| ())?)
}

/// How a command that produced its results ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    Done,
    /// Some reported state lies outside the beam theory's validity (exit status 3).
    OutsideValidity,
}

fn default_ranges(base: &Arc<Wing>) -> Result<speeds::DefaultRanges> {
    speeds::defaults(base, &flutter::FlutterSettings::default())
        .context("default speed range of this case")
}

fn run(cli: Cli, so: &mut String) -> Result<Outcome> {
    let case: Case = case::load(cli.case.as_deref(), &cli.sets)?;
    // Analyses that take a model continue from U = 0 and set each speed themselves; the model
    // is built at a nominal 1 m/s.
    let nominal = || Wing::new(&case);
    match cli.command {
        Command::Case {
            action: CaseAction::Show,
        } => {
            write!(so, "{}", case.to_toml())?;
        }
        Command::Modes {
            json,
            root_angles,
            out,
        } => {
            let settings = modes::ModesSettings::default();
            if let Some(range) = root_angles {
                let angles = parse_range("--root-angles", &range)?;
                let dir = out.context("--root-angles needs --out DIR")?;
                // Every angle is checked before the directory is claimed: bad input writes
                // nothing.
                for &a in &angles {
                    let mut c = case.clone();
                    c.environment.root_angle_deg = a;
                    case::validate(&c)?;
                }
                let claimed = claim(Some(&dir))?;
                let sweep = figures::modes_root_angle_sweep(&case, &angles, &settings).map_err(
                    |e| match e {
                        // A root angle outside the case's range is bad input (exit 2).
                        figures::FigureError::Case(c)
                        | figures::FigureError::Model(ModelError::Case(c)) => anyhow::Error::new(c),
                        e => e.into(),
                    },
                )?;
                figures::write_modes_sweep(&dir, &sweep)?;
                finish(claimed)?;
                if json {
                    print_json(so, &sweep)?;
                } else {
                    eprintln!("wrote {}", dir.display());
                }
                return Ok(Outcome::Done);
            }
            let claimed = claim(out.as_deref())?;
            let result = api::run_modes(&case, &Control::none())?;
            if json {
                print_json(so, &figures::modes_json(&result))?;
            } else {
                write!(so, "{}", figures::modes_table(&case, &result))?;
            }
            if let Some(dir) = out {
                figures::write_modes(&dir, &result)?;
            }
            finish(claimed)?;
        }
        Command::Static { speeds, json, out } => {
            let args = api::StaticArgs { speeds };
            checked(api::Analysis::Static(args.clone()))?;
            let claimed = claim(out.as_deref())?;
            let (control, bar) = terminal_progress("static", "speeds");
            let result = api::run_static(&case, &args, &control).map_err(cli_error)?;
            bar.finish_and_clear();
            if json {
                print_json(so, &result)?;
            } else {
                write!(so, "{}", figures::static_table(&result))?;
            }
            if let Some(dir) = out {
                figures::write_static(&dir, &case, &result)?;
            }
            finish(claimed)?;
            if let Some(u) = result.outside_validity_from_m_s {
                eprintln!("warning: the static branch leaves the beam theory's validity at U = {u} m/s (exit status 3)");
                return Ok(Outcome::OutsideValidity);
            }
        }
        Command::Flutter { speeds, json, out } => {
            let args = api::FlutterArgs { speeds };
            checked(api::Analysis::Flutter(args.clone()))?;
            let claimed = claim(out.as_deref())?;
            // A large model's dense eigen solves take seconds each (cost ∝ n³): show where the
            // sweep is.
            let (control, bar) = terminal_progress("flutter", "speeds");
            let (result, search) =
                api::run_flutter_search(&case, &args, &control).map_err(cli_error)?;
            bar.finish_and_clear();
            if json {
                print_json(so, &result)?;
            } else {
                if let Some(s) = &search {
                    writeln!(
                        so,
                        "case {} has no [analysis] flutter_speeds: searched {:.4}–{:.4} m/s (speed scale ω_θ b = {:.4} m/s, bound {:.1} m/s)",
                        case.name, s.searched_m_s[0], s.searched_m_s[1], s.speed_scale_m_s, s.bound_m_s
                    )?;
                    if let Some(why) = s.nothing_found() {
                        writeln!(so, "{why}")?;
                    }
                }
                write!(so, "{}", figures::flutter_table(&result))?;
            }
            if let Some(dir) = out {
                figures::write_flutter(&dir, &result)?;
            }
            finish(claimed)?;
        }
        Command::March(args) => {
            let claimed = claim(args.out.as_deref())?;
            let outcome = march(&case, args, so)?;
            finish(claimed)?;
            return Ok(outcome);
        }
        Command::Map {
            param,
            range,
            speeds,
            method,
            harmonics,
            json,
            out,
        } => {
            let range = parse_pair("--range", &range)?;
            let speeds = match speeds {
                Some(text) => parse_pair("--speeds", &text)?,
                // The flutter sweep's range: the map's curves (the upper branch of a closed
                // flutter tongue, the divergence curve) lie beyond the LCO window.
                None => {
                    let r = default_ranges(&nominal()?)?;
                    match (r.flutter_speeds.first(), r.flutter_speeds.last()) {
                        (Some(&a), Some(&b)) if a < b => (a, b),
                        _ => r.hb_speeds,
                    }
                }
            };
            let mut settings = map::MapSettings::new(&param, range, speeds);
            settings.method = match method {
                HbMethod::Classical => stallflutter::analysis::lco::Method::Classical,
                HbMethod::Aft => stallflutter::analysis::lco::Method::Aft,
            };
            if let Some(h) = harmonics {
                usage_ensure!(
                    settings.method == stallflutter::analysis::lco::Method::Aft,
                    "--harmonics {h}: only with --method aft (the classical HB has one)"
                );
                usage_ensure!(
                    (1..=stallflutter::analysis::aft::MAX_HARMONICS).contains(&h),
                    "--harmonics {h}: must lie in 1..={}",
                    stallflutter::analysis::aft::MAX_HARMONICS
                );
                settings.harmonics = h;
            }
            // Bad input (a key the case does not have, a value it refuses) writes nothing.
            map::check(&case, &settings)?;
            let claimed = claim(out.as_deref())?;
            let result = map::map(&case, &settings)?;
            if json {
                print_json(so, &result)?;
            } else {
                write!(so, "{}", map::table(&result))?;
            }
            if let Some(dir) = out {
                figures::write_map(&dir, &result)?;
            }
            finish(claimed)?;
        }
        Command::Study { file, out } => {
            let claimed = claim(Some(&out))?;
            study(&file, &out, so)?;
            finish(claimed)?;
        }
        Command::Calibrate {
            out,
            quick,
            mechanism,
            stall_dynamics_candidates,
            resume,
        } => {
            let mut settings = if quick {
                calibrate::CalibrationSettings::quick()
            } else if mechanism {
                calibrate::CalibrationSettings::mechanism()
            } else {
                calibrate::CalibrationSettings::default()
            };
            if stall_dynamics_candidates {
                settings = settings.with_stall_dynamics_candidates();
            }
            // A candidate key the case does not have is refused before --out is claimed.
            settings.check_case(&case)?;
            let claimed = claim(Some(&out))?;
            let r =
                calibrate::calibrate_recorded(&Wing::new(&case)?, &settings, Some(&out), resume)?;
            stallflutter::output::write_json(out.join("calibration.json"), &r)?;
            finish(claimed)?;
            let rows: Vec<Vec<String>> = r
                .verdicts
                .iter()
                .map(|v| {
                    vec![
                        v.target.clone(),
                        if v.met { "met" } else { "NOT met" }.to_string(),
                        v.why.clone(),
                    ]
                })
                .collect();
            writeln!(so, "best candidate (objective {:.3}):", r.best.objective)?;
            for (key, value) in &r.best.settings {
                writeln!(so, "  {key} = {value}")?;
            }
            write!(
                so,
                "{}",
                figures::text_table(&["target", "verdict", "ours against the target"], &rows)
            )?;
            writeln!(
                so,
                "{} evaluations in {:.0} s; wrote {}",
                r.evaluations,
                r.wall_time_s,
                out.join("calibration.json").display()
            )?;
        }
        Command::Reproduce { out, quick, resume } => {
            let settings = reproduce::ReproduceSettings::for_case(&case, quick)?;
            let claimed = claim(Some(&out))?;
            let spinner = ProgressBar::new_spinner();
            spinner.set_style(
                ProgressStyle::with_template("{spinner} {elapsed} {msg}").expect("valid template"),
            );
            spinner.enable_steady_tick(std::time::Duration::from_millis(200));
            spinner.set_message("running static, flutter, HB, time marching, ablation and root-angle study in parallel");
            let started = std::time::Instant::now();
            let wing = Wing::new(&case)?;
            let r = reproduce::reproduce_recorded(&wing, &settings, Some(&out), resume, &|m| {
                spinner.println(format!("  {m} ({:.0} s)", started.elapsed().as_secs_f64()))
            })?;
            spinner.finish_and_clear();
            let table =
                stallflutter::report::write(&out, &r, stallflutter::report::DEVIATIONS_HTML)?;
            finish(claimed)?;
            let rows: Vec<Vec<String>> = table
                .iter()
                .map(|c| {
                    vec![
                        c.quantity.clone(),
                        c.paper.clone(),
                        c.ours.clone(),
                        c.difference.clone(),
                    ]
                })
                .collect();
            write!(
                so,
                "{}",
                figures::text_table(
                    &[
                        "quantity",
                        if stallflutter::report::has_paper_values(&case) {
                            "paper"
                        } else {
                            "reference"
                        },
                        "stallflutter",
                        "difference"
                    ],
                    &rows
                )
            )?;
            writeln!(
                so,
                "\nwrote {} (report.html, figures, CSV/JSON) in {:.0} s",
                out.display(),
                started.elapsed().as_secs_f64()
            )?;
        }
        Command::Hb {
            method,
            harmonics,
            speeds,
            json,
            out,
            resume,
        } => {
            if resume {
                eprintln!(
                    "note: hb is not resumable (one short continuation); computing the branch from the start"
                );
            }
            let args = api::HbArgs {
                method: match method {
                    HbMethod::Classical => api::HbMethod::Classical,
                    HbMethod::Aft => api::HbMethod::Aft,
                },
                harmonics,
                speeds,
            };
            checked(api::Analysis::Hb(args.clone()))?;
            let claimed = claim(out.as_deref())?;
            let (control, bar) = terminal_progress("hb", "points");
            let branch = api::run_hb(&case, &args, &control).map_err(cli_error)?;
            bar.finish_and_clear();
            if json {
                print_json(so, &branch)?;
            } else {
                write!(so, "{}", figures::hb_table(&branch))?;
            }
            if let Some(dir) = out {
                figures::write_hb(&dir, &case, &branch, None)?;
            }
            finish(claimed)?;
            if let Some(u) = branch.outside_validity_from_m_s {
                eprintln!("warning: the LCO branch leaves the beam theory's validity at U = {u} m/s (exit status 3)");
                return Ok(Outcome::OutsideValidity);
            }
        }
    }
    Ok(Outcome::Done)
}

fn march_settings(args: &MarchArgs) -> Result<time_march::MarchSettings> {
    usage_ensure!(
        args.rtol > 0.0 && args.rtol < 1.0,
        "--rtol {}: must lie in (0, 1)",
        args.rtol
    );
    usage_ensure!(
        args.atol_scale > 0.0 && args.atol_scale.is_finite(),
        "--atol-scale {}: must be positive",
        args.atol_scale
    );
    usage_ensure!(
        args.settle >= 0.0 && args.settle.is_finite(),
        "--settle {}: must be a finite time ≥ 0",
        args.settle
    );
    usage_ensure!(
        args.sample > 0.0 && args.sample.is_finite(),
        "--sample {}: must be a finite time > 0",
        args.sample
    );
    Ok(time_march::MarchSettings {
        rtol: args.rtol,
        atol_scale: args.atol_scale,
        settle: args.settle,
        sample: args.sample,
        ..time_march::MarchSettings::default()
    })
}

fn bar_style() -> ProgressStyle {
    ProgressStyle::with_template("{prefix:>16} [{bar:30}] {pos}/{len} speeds  {msg}  ({elapsed})")
        .expect("valid template")
        .progress_chars("=> ")
}

fn progress_message(p: &sweep::Progress) -> String {
    format!(
        "{:?} U = {:.3} m/s, t = {:5.1} s",
        p.direction, p.speed, p.time
    )
    .to_lowercase()
}

/// Exit outcome of time-marching records: a diverged run left the beam theory's validity (or
/// the integration failed to stay finite).
fn march_outcome<'a>(records: impl IntoIterator<Item = &'a time_march::MarchRecord>) -> Outcome {
    if records
        .into_iter()
        .any(|r| r.state == time_march::Response::Diverged)
    {
        Outcome::OutsideValidity
    } else {
        Outcome::Done
    }
}

/// The linear flutter speed at the case's default flutter speeds, for the figures' marker.
fn figure_flutter_speed(base: &Arc<Wing>) -> Option<f64> {
    speeds::default_flutter(base, &flutter::FlutterSettings::default())
        .ok()
        .and_then(|(f, _)| f.flutter_speed_m_s)
}

/// A facade setting error as the CLI's usage error, naming the flag (`--speeds`).
fn usage_of(e: &api::SettingError) -> anyhow::Error {
    let flag = if e.key.contains(' ') {
        e.key.clone()
    } else {
        format!("--{}", e.key.replace('_', "-"))
    };
    Usage(format!("{flag} `{}`: {}", e.value, e.reason)).into()
}

/// The settings of `analysis` checked before anything is claimed or run: bad input writes
/// nothing.
fn checked(analysis: api::Analysis) -> Result<()> {
    analysis.check().map_err(|e| usage_of(&e))
}

/// A facade run's error for the CLI: setting errors are usage errors (exit 2), except a
/// default speed range that the flutter search could not derive (`speeds` = `default`): no
/// flag was given, so the run failed (exit 1), as before the facade.
fn cli_error(e: api::RunError) -> anyhow::Error {
    match e {
        api::RunError::Setting(s) if s.value != "default" => usage_of(&s),
        api::RunError::Setting(s) => {
            anyhow::anyhow!("default speed range of this case: {}", s.reason)
        }
        e => e.into(),
    }
}

/// A progress bar on standard error (drawn only when it is a terminal) fed by a [`Control`]:
/// `what` is counted in `unit`s (speeds, points).
fn terminal_progress(what: &str, unit: &str) -> (Control, ProgressBar) {
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{prefix:>8}} [{{bar:30}}] {{pos}}/{{len}} {unit}  ({{elapsed}}, ETA {{eta}})"
        ))
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix(what.to_string());
    let shown = bar.clone();
    let control = Control::none().with_progress(Arc::new(move |done, total, _: &str| {
        shown.set_length(total as u64);
        shown.set_position(done as u64);
    }));
    (control, bar)
}

fn march(case: &Case, args: MarchArgs, so: &mut String) -> Result<Outcome> {
    let mut settings = march_settings(&args)?;
    if args.speed.is_some() {
        settings.settle = 0.0;
        settings.sample = args.duration;
    }
    // Say what a large run will keep in memory before it starts (a window beyond
    // `max_samples` is streamed).
    if let Some(note) = settings.memory_note() {
        eprintln!("note: {note}");
    }
    if let Some(u) = args.speed {
        usage_ensure!(
            u.is_finite() && u > 0.0,
            "--speed {u}: must be a positive airspeed"
        );
        usage_ensure!(
            args.duration > 0.0 && args.duration.is_finite(),
            "--duration {}: must be a finite time > 0",
            args.duration
        );
    }
    let api_args = api::MarchArgs {
        speeds: args.speeds.clone(),
        direction: match args.direction {
            DirectionArg::Up => sweep::Direction::Up,
            DirectionArg::Down => sweep::Direction::Down,
            DirectionArg::Both => sweep::Direction::Both,
        },
        settle: args.settle,
        sample: args.sample,
        rtol: args.rtol,
        atol_scale: args.atol_scale,
        speed: args.speed,
        duration: args.duration,
        ablation: args.ablation,
    };
    checked(api::Analysis::March(api_args.clone()))?;
    let quiet = args.json;
    let multi = MultiProgress::new();
    if quiet {
        multi.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    // One bar per configuration (the ablation's three sweeps run in parallel), else one; their
    // lengths are set by the first report (the speeds may come from the flutter search).
    let bars: Vec<ProgressBar> = if args.ablation {
        sweep::Ablation::ALL.iter().map(|a| a.slug()).collect()
    } else {
        vec!["march"]
    }
    .into_iter()
    .map(|prefix| {
        let b = multi.add(ProgressBar::new(0));
        b.set_style(bar_style());
        b.set_prefix(prefix);
        b
    })
    .collect();
    let show = |a: Option<sweep::Ablation>, p: sweep::Progress| {
        let i = a
            .and_then(|a| sweep::Ablation::ALL.iter().position(|x| *x == a))
            .unwrap_or(0);
        let b = &bars[i];
        b.set_length(p.total as u64);
        b.set_position(p.done as u64);
        b.set_message(progress_message(&p));
    };
    // A streamed window's history goes to disk as it is computed (only a figure writer
    // knows the file), so a long single run with --out does not pass through the facade.
    if let (Some(u), Some(dir)) = (args.speed, args.out.as_deref()) {
        if settings.streamed() {
            let model = stallflutter::model::Model::new(&Wing::new(case)?, u)?;
            let st = stallflutter::analysis::statics::StaticSettings::default();
            let h = figures::stream_history(dir, &model, args.duration, &settings, &st)?;
            return print_history(so, &args, &settings, &h.record, &h.run);
        }
    }
    let output = api::run_march(
        case,
        &api_args,
        args.out.as_deref(),
        args.resume,
        &show,
        &Control::none(),
    )
    .map_err(cli_error)?;
    for b in &bars {
        b.finish();
    }
    let figure_speed = || -> Result<Option<f64>> { Ok(figure_flutter_speed(&Wing::new(case)?)) };
    match output {
        api::MarchOutput::Single(rec, run) => print_history(so, &args, &settings, &rec, &run),
        api::MarchOutput::Ablation(rows) => {
            if args.json {
                let stripped: Vec<_> = rows
                    .iter()
                    .map(|r| sweep::AblationRow {
                        result: r.result.without_states(),
                        ..r.clone()
                    })
                    .collect();
                print_json(so, &stripped)?;
            } else {
                write!(so, "{}", figures::ablation_table(&rows))?;
            }
            if let Some(dir) = &args.out {
                figures::write_ablation(dir, &rows, figure_speed()?)?;
            }
            Ok(march_outcome(
                rows.iter()
                    .flat_map(|r| r.result.up.iter().chain(&r.result.down)),
            ))
        }
        api::MarchOutput::Sweep(result) => {
            if args.json {
                print_json(so, &result.without_states())?;
            } else {
                write!(so, "{}", figures::march_table(&result))?;
            }
            if let Some(dir) = &args.out {
                figures::write_march(dir, case, &result, figure_speed()?)?;
            }
            Ok(march_outcome(result.up.iter().chain(&result.down)))
        }
    }
}

/// The table (or JSON) of one time history, and its files under `--out`.
fn print_history(
    so: &mut String,
    args: &MarchArgs,
    settings: &time_march::MarchSettings,
    rec: &time_march::MarchRecord,
    run: &time_march::Run,
) -> Result<Outcome> {
    let u = rec.speed_m_s;
    if args.json {
        print_json(so, rec)?;
    } else {
        let state = rec.state.label();
        let frequency = rec
            .frequency_hz
            .map_or("no dominant frequency".to_string(), |f| {
                format!("{f:.3} Hz")
            });
        writeln!(
            so,
            "U = {u} m/s, {} s from the static state perturbed by {:.2}° of torsion: {state}",
            args.duration,
            settings.perturbation.to_degrees()
        )?;
        writeln!(so,
            "mid-span mean {:.3} mm, RMS {:.3} mm; tip twist RMS {:.3}°; {frequency}; peak |α| {:.2}°",
            rec.mean_midspan_mm, rec.rms_midspan_mm, rec.rms_tip_twist_deg, rec.peak_alpha_deg
        )?;
        if let Some(d) = &rec.divergence {
            writeln!(so, "diverged at t = {:.3} s: {}", d.time_s, d.reason)?;
        }
        writeln!(so, "{} steps, {} rejected", run.steps, run.rejected)?;
    }
    if let Some(dir) = &args.out {
        if run.streamed.is_none() {
            figures::write_history(dir, u, &run.signals)?;
        }
    }
    Ok(march_outcome([rec]))
}

/// The error and its causes, each once: a cause whose text the message already holds
/// (an error that prints its source) is not repeated.
fn error_message(e: &anyhow::Error) -> String {
    let mut msg = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if msg.contains(&text) {
            continue;
        }
        if !msg.is_empty() {
            msg.push_str(": ");
        }
        msg.push_str(&text);
    }
    msg
}

/// One rule (docs/reliability.md, "Exit codes"): bad input (usage or case) exits 2, a run
/// that fails (numerics, files) exits 1.
fn exit_code(e: &anyhow::Error) -> u8 {
    use stallflutter::study::StudyError;
    let case_error = |c: &(dyn std::error::Error + 'static)| {
        c.is::<CaseError>()
            || matches!(c.downcast_ref::<ModelError>(), Some(ModelError::Case(_)))
            || matches!(
                c.downcast_ref::<calibrate::CalibrationError>(),
                Some(calibrate::CalibrationError::Case(_))
            )
            || matches!(
                c.downcast_ref::<stallflutter::api::RunError>(),
                Some(
                    stallflutter::api::RunError::Case(_) | stallflutter::api::RunError::Setting(_)
                )
            )
            || matches!(
                c.downcast_ref::<StudyError>(),
                Some(StudyError::Case(_) | StudyError::Point { .. })
            )
    };
    if e.chain().any(|c| case_error(c) || c.is::<Usage>()) {
        2
    } else {
        1
    }
}

fn write_stdout(text: &str) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()
}

/// `stallflutter study FILE --out DIR`: every missing point on this machine (rayon).
fn study(file: &std::path::Path, out: &std::path::Path, so: &mut String) -> Result<()> {
    let study = stallflutter::study::Study::from_file(file)?;
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix:>8} [{bar:30}] {pos}/{len} points  ({elapsed}, eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix("study");
    let shown = bar.clone();
    let control = stallflutter::api::Control::none().with_progress(std::sync::Arc::new(
        move |done: usize, total: usize, _: &str| {
            shown.set_length(total as u64);
            shown.set_position(done as u64);
        },
    ));
    let summary = stallflutter::study::run(&study, out, &control)?;
    bar.finish_and_clear();
    writeln!(
        so,
        "{} points: {} computed, {} already in {}, {} with an error; wrote {}",
        summary.points,
        summary.computed,
        summary.reused,
        out.display(),
        summary.failed,
        out.join("results.csv").display()
    )?;
    Ok(())
}

fn main() -> ExitCode {
    faer::set_global_parallelism(faer::Par::Seq);
    let cli = Cli::parse();
    // Standard output is collected and written once the command's files are written: a
    // closed or full terminal cannot lose them.
    let mut so = String::new();
    let result = run(cli, &mut so);
    match write_stdout(&so) {
        Ok(()) => {}
        // The reader went away (`| head`): a normal end, as for any Unix filter.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        Err(e) => {
            eprintln!("error: cannot write to standard output: {e}");
            if result.is_ok() {
                return ExitCode::from(1);
            }
        }
    }
    match result {
        Ok(Outcome::Done) => ExitCode::SUCCESS,
        Ok(Outcome::OutsideValidity) => ExitCode::from(3),
        Err(e) => {
            eprintln!("error: {}", error_message(&e));
            ExitCode::from(exit_code(&e))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{parse_range, Cli, Usage};
    use clap::Parser;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(proptest::test_runner::Config {
            failure_persistence: None,
            ..Default::default()
        })]

        /// Random `A:B:STEP` texts: a usage error, or finite ascending points from A to B in
        /// steps of STEP, never more than 10⁶ + 1 (fuzz suite).
        #[test]
        fn random_ranges_are_points_or_usage_errors(
            parts in prop::collection::vec(
                prop_oneof![
                    (-1e3..1e3f64).prop_map(|v| v.to_string()),
                    Just("1e400".to_string()), Just("nan".to_string()), Just("inf".to_string()),
                    Just("".to_string()), Just("0".to_string()), Just("1e-300".to_string()),
                    Just("x".to_string()),
                ],
                1..5,
            ),
        ) {
            let text = parts.join(":");
            match parse_range("--speeds", &text) {
                Ok(points) => {
                    prop_assert!(!points.is_empty() && points.len() <= 1_000_001);
                    prop_assert!(points.iter().all(|v| v.is_finite()));
                    prop_assert!(points.windows(2).all(|w| w[1] > w[0]));
                }
                Err(e) => prop_assert!(e.is::<Usage>(), "{e}"),
            }
        }

        /// Random argument lists: clap parses or refuses them, never panics.
        #[test]
        fn random_arguments_never_panic(
            args in prop::collection::vec(
                prop::sample::select(vec![
                    "modes", "static", "flutter", "hb", "march", "case", "show", "reproduce",
                    "calibrate", "--json", "--out", "d", "--speeds", "1:2:1", "--speed", "30",
                    "--resume", "--ablation", "--direction", "up", "--method", "aft",
                    "--harmonics", "99", "--set", "wing.span=1", "--case", "goland",
                    "--root-angles", "-100:100:100", "--duration", "-1", "--", "-x", "",
                ]),
                0..8,
            ),
        ) {
            let _ = Cli::try_parse_from(std::iter::once("stallflutter").chain(args));
        }
    }

    #[test]
    fn ranges_include_the_end_and_reject_nonsense() {
        let r = |t: &str| parse_range("--speeds", t);
        assert_eq!(r("1:3:0.5").unwrap(), vec![1.0, 1.5, 2.0, 2.5, 3.0]);
        assert_eq!(r("32:38:0.25").unwrap().len(), 25);
        assert_eq!(r("34.5").unwrap(), vec![34.5]);
        assert!(r("1:3:0").is_err());
        assert!(r("3:1:1").is_err());
        assert!(r("a:b:c").is_err());
    }
}
