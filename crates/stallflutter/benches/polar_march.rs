//! Cost of the stall kinks in time marching: one run at 35.5 m/s on the built-in
//! wing from a torsion kick that stalls the outer strips twice per cycle, with the single
//! breakpoint and with tabulated polars of 1, 5 and 20 segments past the stall angle.
//!
//! The polars sample one smooth deficit D(x) = a_nL x − c x² (x = α − α_st, a mild lift
//! recovery) at equal angle steps up to α_st + 50°, so they differ only in their number of
//! kinks; the single breakpoint is the built-in case itself. Before the timings the bench
//! prints, per variant, the accepted and rejected steps per simulated second and the error
//! of the end state at the benchmark's tolerance against an rtol 1e-8 run of the same
//! variant ("equal accuracy": the same rtol, errors stated).

use criterion::{criterion_group, criterion_main, Criterion};
use stallflutter::analysis::statics::StaticSettings;
use stallflutter::analysis::sweep::start_state;
use stallflutter::analysis::time_march::{self, MarchSettings};
use stallflutter::case::Case;
use stallflutter::model::{Model, Wing};
use std::hint::black_box;

const SPEED: f64 = 35.5;
/// Simulated time per run (s): about 45 flutter cycles.
const T_END: f64 = 2.0;
/// The sweeps' tolerance.
fn rtol() -> f64 {
    MarchSettings::default().rtol
}

fn polar_case(base: &Case, segments: usize) -> Case {
    let mut c = base.clone();
    let s = &c.aero.stall;
    let (a0, a0m) = (c.aero.lift.a0, c.aero.moment.a0);
    let st = s.angle_deg.to_radians();
    let span = 50f64.to_radians();
    let curv = 0.3 * s.lift_slope / span;
    let ratio = s.moment_slope / s.lift_slope;
    let d = |x: f64| s.lift_slope * x - curv * x * x;
    let mut rows = vec![[0.0, 0.0, 0.0], [s.angle_deg, a0 * st, a0m * st]];
    for k in 1..=segments {
        let x = span * k as f64 / segments as f64;
        let a = st + x;
        rows.push([a.to_degrees(), a0 * a - d(x), a0m * a - ratio * d(x)]);
    }
    c.aero.stall.polar = rows;
    c
}

fn settings(rtol: f64) -> MarchSettings {
    MarchSettings {
        rtol,
        settle: T_END - 0.5,
        sample: 0.5,
        perturbation: 0.15,
        ..MarchSettings::default()
    }
}

fn variants() -> Vec<(String, Model, Vec<f64>)> {
    let base = Case::tang_dowell();
    let cases = [
        ("single breakpoint".to_string(), base.clone()),
        ("polar, 1 segment".to_string(), polar_case(&base, 1)),
        ("polar, 5 segments".to_string(), polar_case(&base, 5)),
        ("polar, 20 segments".to_string(), polar_case(&base, 20)),
    ];
    cases
        .into_iter()
        .map(|(name, c)| {
            let m = Model::new(&Wing::new(&c).unwrap(), SPEED).unwrap();
            let y0 = start_state(&m, &settings(rtol()), &StaticSettings::default()).unwrap();
            (name, m, y0)
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let vs = variants();
    for (name, m, y0) in &vs {
        let run = time_march::run(m, y0, &settings(rtol()), |_| {}).unwrap();
        let reference = time_march::run(m, y0, &settings(1e-8), |_| {}).unwrap();
        let n = m.n_coords();
        let scale = reference.y_end[..n]
            .iter()
            .fold(0.0_f64, |a, v| a.max(v.abs()));
        let err = run.y_end[..n]
            .iter()
            .zip(&reference.y_end[..n])
            .fold(0.0_f64, |a, (x, r)| a.max((x - r).abs()))
            / scale;
        eprintln!(
            "{name}: {:.0} accepted + {:.0} rejected steps per simulated second at rtol {:e}, \
             end-state error {err:.1e} (relative to max |X|) against rtol 1e-8",
            run.steps as f64 / T_END,
            run.rejected as f64 / T_END,
            rtol(),
        );
    }
    let mut g = c.benchmark_group("time marching 35.5 m/s, 2 s");
    g.sample_size(10);
    for (name, m, y0) in &vs {
        g.bench_function(name.as_str(), |b| {
            b.iter(|| time_march::run(black_box(m), y0, &settings(rtol()), |_| {}).unwrap())
        });
    }
    g.finish();
}

criterion_group! {
    name = polar_march;
    config = Criterion::default().without_plots();
    targets = benches
}
criterion_main!(polar_march);
