//! Issue 20: a uniform wing written as a station table (and its tip body as a point mass)
//! gives the uniform case's numbers in every analysis, to 1e-9 relative; a station file is
//! read as the inline rows are.

use stallflutter::api::{Context, Job, Scalar};
use stallflutter::case::{self, Case, PointMass, Station};

/// The uniform section of `c` as station rows at `ys` (root to tip).
fn as_table(c: &Case, ys: &[f64]) -> Case {
    let w = c.wing.sections().station_at(0.0);
    let mut t = c.clone();
    t.wing.stations = ys.iter().map(|&y| Station { y, ..w.clone() }).collect();
    t.wing.chord = None;
    t.wing.elastic_axis = None;
    t.wing.cg_offset = None;
    t.wing.mass_per_length = None;
    t.wing.torsional_inertia = None;
    t.wing.ei_flap = None;
    t.wing.ei_chord = None;
    t.wing.gj = None;
    case::validate(&t).unwrap();
    t
}

/// The tip body of `c` as a point mass at the tip.
fn tip_as_point_mass(c: &Case) -> Case {
    let mut t = c.clone();
    let b = t.tip_body.take().expect("a case with a tip body");
    t.point_masses.push(PointMass {
        y: c.wing.span,
        mass: b.mass,
        cg_offset: b.cg_offset,
        pitch_inertia: b.pitch_inertia,
        roll_inertia: b.roll_inertia,
        yaw_inertia: b.yaw_inertia,
    });
    case::validate(&t).unwrap();
    t
}

fn job(name: &str, settings: &[(&str, toml::Value)]) -> Job {
    let mut t = toml::Table::new();
    for (k, v) in settings {
        t.insert((*k).into(), v.clone());
    }
    Job::from_parts(name, t).unwrap()
}

/// Every number of the two runs' rows agrees to `rel` (relative, with an absolute floor of
/// `rel` times the row's largest magnitude for entries that are zero in one run).
fn assert_same(job: &Job, a: &Case, b: &Case, rel: f64, what: &str) {
    let ra = job.run(a, &Context::none()).unwrap().scalars();
    let rb = job.run(b, &Context::none()).unwrap().scalars();
    assert_eq!(ra.len(), rb.len(), "{what}");
    let scale = ra
        .iter()
        .filter_map(|(_, v)| match v {
            Scalar::Number(x) => Some(x.abs()),
            _ => None,
        })
        .fold(0.0, f64::max);
    let mut compared = 0;
    for ((ka, va), (kb, vb)) in ra.iter().zip(&rb) {
        assert_eq!(ka, kb, "{what}");
        match (va, vb) {
            (Scalar::Number(x), Scalar::Number(y)) => {
                let tol = rel * x.abs().max(y.abs()).max(1e-3 * scale);
                assert!(
                    (x - y).abs() <= tol,
                    "{what}: {ka} = {x} uniform, {y} as a table"
                );
                compared += 1;
            }
            (x, y) => assert_eq!(x, y, "{what}: {ka}"),
        }
    }
    assert!(compared > 0, "{what}: no numbers to compare");
}

/// Goland (no tip body) and the Tang–Dowell wing (tip body, gravity, stall, quadratic beam):
/// modes, static and flutter agree whether the section is given by the uniform keys, by two
/// rows, or by three rows (a redundant mid-span station, which moves the quadrature panels).
#[test]
fn a_uniform_wing_as_a_table_gives_the_uniform_numbers() {
    let rel = 1e-9;
    for name in ["goland", "tang-dowell"] {
        let c = Case::builtin(name).unwrap();
        let l = c.wing.span;
        for ys in [vec![0.0, l], vec![0.0, 0.37 * l, l]] {
            let t = as_table(&c, &ys);
            let what = |a: &str| format!("{name} {a} with {} rows", ys.len());
            assert_same(&job("modes", &[]), &c, &t, rel, &what("modes"));
            assert_same(&job("static", &[]), &c, &t, rel, &what("static"));
            assert_same(&job("flutter", &[]), &c, &t, rel, &what("flutter"));
        }
    }
}

/// The harmonic balance and one second of time marching on the Tang–Dowell wing agree with
/// the section as a table and the tip body as a point mass.
#[test]
fn hb_and_march_agree_with_the_table_and_the_point_mass() {
    let c = Case::builtin("tang-dowell").unwrap();
    let t = tip_as_point_mass(&as_table(&c, &[0.0, 0.5 * c.wing.span, c.wing.span]));
    assert!(t.tip_body.is_none() && t.point_masses.len() == 1);
    let rel = 1e-9;
    assert_same(&job("modes", &[]), &c, &t, rel, "modes, point mass");
    assert_same(&job("hb", &[("speeds", "30:37".into())]), &c, &t, rel, "hb");
    assert_same(
        &job("march", &[("speed", 36.0.into()), ("duration", 1.0.into())]),
        &c,
        &t,
        // The integrator's step control sees differences at round-off; the history over one
        // second stays within 1e-9 (measured ~1e-12).
        rel,
        "march",
    );
}

/// `stations_file` reads a CSV into the same rows as the inline table (with a column order
/// of its own and an ignored column), relative to the case file's folder.
#[test]
fn a_station_file_reads_as_the_inline_rows() {
    let dir = tempfile::tempdir().unwrap();
    let csv = "# a comment line\n\
               gj,y,chord,elastic_axis,cg_offset,mass_per_length,torsional_inertia,ei_flap,ei_chord,ea,twist_deg\n\
               1e6,0,1.8288,0.33,0.1,35.71,8.64,9.77e6,9.77e8,1e9,0\n\
               1e6,3,1.8288,0.33,0.1,35.71,8.64,9.77e6,9.77e8,1e9,-1.5\n\
               0.8e6,3,1.8288,0.33,0.1,35.71,8.64,9.77e6,9.77e8,1e9,-1.5\n\
               0.8e6,6.096,1.8288,0.33,0.1,35.71,8.64,9.77e6,9.77e8,1e9,-3\n";
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    std::fs::write(dir.path().join("sub/wing.csv"), csv).unwrap();
    let file = dir.path().join("wing.toml");
    std::fs::write(
        &file,
        "extends = \"goland\"\n[wing]\nstations_file = \"sub/wing.csv\"\n",
    )
    .unwrap();
    let c = case::load(Some(file.to_str().unwrap()), &[]).unwrap();
    assert_eq!(c.wing.stations.len(), 4);
    assert!(c.wing.chord.is_none());
    assert_eq!(c.wing.stations[2].gj, 0.8e6);
    assert_eq!(c.wing.stations[3].twist_deg, -3.0);
    assert_eq!(c.wing.stations[1].lift_factor, 1.0);
    // The resolved case holds the rows inline and reads back to itself.
    let back = case::resolve_str(&c.to_toml()).unwrap();
    assert_eq!(back.wing.stations, c.wing.stations);
}

/// The Pazy wing's published beam tables (`../shared/data/pazy/`, read in place when present,
/// never copied): its station table (with the ignored `ea` and `tension_centre_offset_m`
/// columns) and its point masses give the data set's independent finite-element frequencies
/// (flap 1, flap 2, torsion 1: 4.175 / 28.390 / 41.890 Hz) within 2 % — the tolerance covers
/// what this beam leaves out and the FE model has: the spanwise c.g. offsets of the lumps and
/// the torsion–flap coupling K23 of the tip element. Skipped (passes) without the folder.
#[test]
fn the_pazy_tables_give_their_published_frequencies() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/pazy");
    let (stations, masses) = (
        root.join("wing_stations.csv"),
        root.join("point_masses.csv"),
    );
    if !stations.exists() || !masses.exists() {
        eprintln!(
            "the Pazy tables are not present at {}: skipped",
            root.display()
        );
        return;
    }
    let mut text = format!(
        "extends = \"hale\"\nname = \"pazy\"\n[wing]\nspan = 0.549843728\nstations_file = {:?}\n\
         [environment]\ngravity = 0.0\n[modes]\nflap = 8\nchord = 2\ntorsion = 4\n",
        stations.display().to_string()
    );
    let table = std::fs::read_to_string(&masses).unwrap();
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        if f[col("include")] != "yes" {
            continue;
        }
        text.push_str(&format!(
            "[[point_masses]]\ny = {}\nmass = {}\ncg_offset = {}\npitch_inertia = {}\n\
             roll_inertia = {}\nyaw_inertia = {}\n",
            f[col("y_m")],
            f[col("mass_kg")],
            f[col("cg_offset_chord_m")],
            f[col("pitch_inertia")],
            f[col("roll_inertia")],
            f[col("yaw_inertia")],
        ));
    }
    let c = case::resolve_str(&text).unwrap();
    assert_eq!(c.wing.stations.len(), 30);
    assert_eq!(c.point_masses.len(), 4);
    let out = job("modes", &[]).run(&c, &Context::none()).unwrap();
    let json: serde_json::Value = serde_json::from_str(&out.to_json()).unwrap();
    let modes = json["modes"].as_array().unwrap();
    let nth = |kind: &str, n: usize| {
        modes
            .iter()
            .filter(|m| m["kind"] == kind)
            .nth(n)
            .and_then(|m| m["frequency_hz"].as_f64())
            .unwrap()
    };
    for (what, ours, fe) in [
        ("flap 1", nth("flap", 0), 4.175),
        ("flap 2", nth("flap", 1), 28.390),
        ("torsion 1", nth("torsion", 0), 41.890),
    ] {
        eprintln!(
            "Pazy {what}: {ours:.3} Hz, FE {fe} Hz ({:+.2} %)",
            100.0 * (ours / fe - 1.0)
        );
        assert!(
            (ours / fe - 1.0).abs() < 0.02,
            "{what}: {ours} Hz against {fe} Hz"
        );
    }
}

/// `modes` shows the basis' convergence on the user's wing (issue 20, item 4): its Δf column is
/// the change of each frequency when the case itself is run with two more functions per
/// direction (an independent run of the same analysis), it is zero on a uniform wing without
/// bodies or offsets whose basis functions are its modes (hale: the cantilever modes are exact)
/// and it flags the stepped spar's torsion (the 1/N convergence across steps and a tip inertia).
#[test]
fn modes_shows_the_basis_convergence_on_the_users_wing() {
    let freqs = |c: &Case| -> (Vec<f64>, serde_json::Value) {
        let out = job("modes", &[]).run(c, &Context::none()).unwrap();
        let v: serde_json::Value = serde_json::from_str(&out.to_json()).unwrap();
        let f = v["modes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["frequency_hz"].as_f64().unwrap())
            .collect();
        (f, v["basis_check"].clone())
    };
    for name in ["hale", "stepped-spar"] {
        let c = Case::builtin(name).unwrap();
        let (f, check) = freqs(&c);
        let mut big = c.clone();
        big.modes.flap = (c.modes.flap + 2).min(12);
        big.modes.chord = (c.modes.chord + 2).min(12);
        big.modes.torsion = (c.modes.torsion + 2).min(12);
        let (fb, _) = freqs(&big);
        let change: Vec<f64> = check["frequency_change"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(change.len(), f.len(), "{name}");
        for (i, d) in change.iter().enumerate() {
            assert!(
                (d - (fb[i] / f[i] - 1.0)).abs() < 1e-12,
                "{name} mode {}",
                i + 1
            );
        }
        let worst_low = change[..3].iter().fold(0.0f64, |m, d| m.max(d.abs()));
        match name {
            "hale" => assert!(worst_low < 1e-6, "{name}: {change:?}"),
            _ => assert!(change[2] < -1e-2, "{name}: torsion 1 {change:?}"),
        }
    }
}
