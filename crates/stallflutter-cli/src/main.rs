//! `stallflutter`: the command-line interface. It parses, calls the library and writes; the
//! physics and the analyses live in the `stallflutter` crate.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use stallflutter::analysis::{
    aft, calibrate, flutter, harmonic_balance, map, modes, reproduce, speeds, statics, sweep,
    time_march,
};
use stallflutter::case::{self, Case, CaseError};
use stallflutter::figures;
use stallflutter::model::{Model, ModelError, Wing};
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
    /// Built-in case name (tang-dowell, tang-dowell-reference, goland, hale) or path to a case file (TOML).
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
    },
    /// Fit the unknown data (damping, stall angle and slopes, stall-model variants) to the
    /// paper's stated results (spec §9); writes calibration.json into DIR.
    Calibrate {
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// A small search (seconds; for a quick look and tests).
        #[arg(long)]
        quick: bool,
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
    /// and the fold curve of the classical LCO branch: turning points, zero-Hopf points,
    /// cusps, where the curves leave the window (issue 14).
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

/// A speed's range given on the command line, else the case's default (or the search's).
fn speeds_or_default(
    given: Option<&str>,
    default: impl FnOnce(&speeds::DefaultRanges) -> Vec<f64>,
    base: &Arc<Wing>,
) -> Result<Vec<f64>> {
    match given {
        Some(text) => parse_range("--speeds", text),
        None => Ok(default(&default_ranges(base)?)),
    }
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
            let result = modes::run(&Wing::new(&case)?, &settings)?;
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
            let claimed = claim(out.as_deref())?;
            let base = nominal()?;
            let speeds = speeds_or_default(speeds.as_deref(), |d| d.static_speeds.clone(), &base)?;
            let result = statics::sweep(&base, &speeds, &statics::StaticSettings::default())?;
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
            let claimed = claim(out.as_deref())?;
            let base = nominal()?;
            let settings = flutter::FlutterSettings::default();
            // A large model's dense eigen solves take seconds each (cost ∝ n³): show where the
            // sweep is and, after the first speed, what one speed costs.
            let bar = ProgressBar::new(0);
            bar.set_style(
                ProgressStyle::with_template(
                    "flutter [{bar:30}] {pos}/{len} speeds  {msg}  ({elapsed}, ETA {eta})",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            let progress = |p: flutter::SweepProgress| {
                if p.done == 1 {
                    bar.set_length(p.total as u64);
                    if p.last_step_s > 1.0 {
                        bar.println(format!(
                            "{} states: one speed takes {:.1} s (dense eigen solve, cost ∝ n³); {} speeds",
                            p.states, p.last_step_s, p.total
                        ));
                    }
                }
                bar.set_position(p.done as u64);
                bar.set_message(format!("U = {:.3} m/s", p.speed));
            };
            let (result, search) = match speeds {
                Some(text) => (
                    flutter::sweep_with_progress(
                        &base,
                        &parse_range("--speeds", &text)?,
                        &settings,
                        &progress,
                    )?,
                    None,
                ),
                None => speeds::default_flutter(&base, &settings)?,
            };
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
            let claimed = claim(out.as_deref())?;
            let result = map::map(&case, &map::MapSettings::new(&param, range, speeds))?;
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
        Command::Calibrate { out, quick } => {
            let settings = if quick {
                calibrate::CalibrationSettings::quick()
            } else {
                calibrate::CalibrationSettings::default()
            };
            let claimed = claim(Some(&out))?;
            let r = calibrate::calibrate(&Wing::new(&case)?, &settings)?;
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
        Command::Reproduce { out, quick } => {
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
            let r = reproduce::reproduce(&wing, &settings, &|m| {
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
        } => {
            let speeds = match speeds {
                Some(text) => text,
                None => {
                    let (lo, hi) = default_ranges(&nominal()?)?.hb_speeds;
                    format!("{lo}:{hi}")
                }
            };
            let range: Vec<f64> = speeds
                .split(':')
                .filter_map(|v| v.trim().parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .collect();
            usage_ensure!(
                range.len() == 2
                    && speeds.split(':').count() == 2
                    && range[0] > 0.0
                    && range[1] > range[0],
                "--speeds `{speeds}`: expected A:B with 0 < A < B"
            );
            if let (HbMethod::Classical, Some(h)) = (method, harmonics) {
                return Err(Usage(format!(
                    "--harmonics {h} applies to --method aft only (the classical HB has one harmonic)"
                ))
                .into());
            }
            let claimed = claim(out.as_deref())?;
            let branch = match method {
                HbMethod::Classical => {
                    // The Hopf search follows the requested range (`lco::hopf_search_speeds`).
                    let settings = harmonic_balance::ClassicalSettings {
                        speed_range: (range[0], range[1]),
                        ..Default::default()
                    };
                    harmonic_balance::classical_branch(&Wing::new(&case)?, &settings)?
                }
                HbMethod::Aft => {
                    let harmonics = harmonics.unwrap_or(3);
                    usage_ensure!(
                        (1..=32).contains(&harmonics),
                        "--harmonics {harmonics}: must lie in 1..=32"
                    );
                    let settings = aft::AftSettings {
                        harmonics,
                        speed_range: (range[0], range[1]),
                        ..Default::default()
                    };
                    aft::aft_branch(&Wing::new(&case)?, &settings)?
                }
            };
            if json {
                print_json(so, &branch)?;
            } else {
                write!(so, "{}", figures::hb_table(&branch))?;
            }
            if let Some(dir) = out {
                figures::write_hb(&dir, &branch, None)?;
            }
            finish(claimed)?;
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

fn march(case: &Case, args: MarchArgs, so: &mut String) -> Result<Outcome> {
    let mut settings = march_settings(&args)?;
    if args.speed.is_some() {
        settings.settle = 0.0;
        settings.sample = args.duration;
    }
    // A long window is kept in memory (the statistics and the spectrum need it): say so
    // before a large run; the library refuses one beyond `max_samples`.
    let bytes = time_march::signal_bytes(settings.samples());
    if bytes > 64 << 20 && settings.samples() <= settings.max_samples {
        eprintln!(
            "note: the {} s sampling window keeps {} samples ({:.0} MiB) in memory",
            settings.sample,
            settings.samples(),
            bytes as f64 / (1u64 << 20) as f64
        );
    }
    let wing = Wing::new(case)?;
    if let Some(u) = args.speed {
        // One time history from the static state plus the perturbation.
        usage_ensure!(
            u.is_finite() && u > 0.0,
            "--speed {u}: must be a positive airspeed"
        );
        usage_ensure!(
            args.duration > 0.0 && args.duration.is_finite(),
            "--duration {}: must be a finite time > 0",
            args.duration
        );
        let sweep::History { run, record: rec } = sweep::history(
            &Model::new(&wing, u)?,
            args.duration,
            &settings,
            &statics::StaticSettings::default(),
        )?;
        if args.json {
            print_json(so, &rec)?;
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
            figures::write_history(dir, u, &run.signals)?;
        }
        return Ok(march_outcome([&rec]));
    }
    let speeds = speeds_or_default(args.speeds.as_deref(), |d| d.march_speeds.clone(), &wing)?;
    let sweep_settings = sweep::SweepSettings {
        march: settings,
        statics: statics::StaticSettings::default(),
        speeds: speeds.clone(),
        direction: match args.direction {
            DirectionArg::Up => sweep::Direction::Up,
            DirectionArg::Down => sweep::Direction::Down,
            DirectionArg::Both => sweep::Direction::Both,
        },
    };
    let quiet = args.json;
    let multi = MultiProgress::new();
    if quiet {
        multi.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let total = match sweep_settings.direction {
        sweep::Direction::Both => 2 * speeds.len() - 1,
        _ => speeds.len(),
    } as u64;
    if args.ablation {
        let bars: Vec<ProgressBar> = sweep::Ablation::ALL
            .iter()
            .map(|a| {
                let b = multi.add(ProgressBar::new(total));
                b.set_style(bar_style());
                b.set_prefix(a.slug());
                b
            })
            .collect();
        let rows = sweep::ablation(
            &wing,
            &sweep_settings,
            args.out.as_deref(),
            args.resume,
            &|a, p| {
                let b = &bars[sweep::Ablation::ALL.iter().position(|x| *x == a).unwrap()];
                b.set_position(p.done as u64);
                b.set_message(progress_message(&p));
            },
        )?;
        for b in &bars {
            b.finish();
        }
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
            figures::write_ablation(dir, &rows, figure_flutter_speed(&wing))?;
        }
        return Ok(march_outcome(
            rows.iter()
                .flat_map(|r| r.result.up.iter().chain(&r.result.down)),
        ));
    }
    let bar = multi.add(ProgressBar::new(total));
    bar.set_style(bar_style());
    bar.set_prefix("march");
    let result = sweep::run(
        &wing,
        &sweep_settings,
        args.out.as_deref(),
        args.resume,
        &|p| {
            bar.set_position(p.done as u64);
            bar.set_message(progress_message(&p));
        },
    )?;
    bar.finish();
    if args.json {
        print_json(so, &result.without_states())?;
    } else {
        write!(so, "{}", figures::march_table(&result))?;
    }
    if let Some(dir) = &args.out {
        figures::write_march(dir, &result, figure_flutter_speed(&wing))?;
    }
    Ok(march_outcome(result.up.iter().chain(&result.down)))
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
    let summary = stallflutter::study::run(&study, out, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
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
        /// steps of STEP, never more than 10⁶ + 1 (fuzz suite, issue 11).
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
