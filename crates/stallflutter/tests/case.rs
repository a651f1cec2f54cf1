//! Case files: round trip, defaults, overrides, and one test per class of bad input
//! (each checks that the message names the key).

use stallflutter::case::{self, Case, CaseError, Nonlinearity, StallModel};

fn err(text: &str) -> CaseError {
    case::resolve_str(text).expect_err("must be rejected")
}

fn err_set(sets: &[&str]) -> CaseError {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    case::load(None, &sets).expect_err("must be rejected")
}

#[test]
fn builtin_case_has_the_spec_section_2_values() {
    let c = Case::tang_dowell();
    // Spec §2, values from Ref. 5.
    assert_eq!(c.wing.span, 0.4508);
    assert_eq!(c.wing.chord, Some(0.0508));
    assert_eq!(c.wing.mass_per_length, Some(0.2351));
    assert_eq!(c.wing.gj, Some(0.9539));
    let t = c.tip_body.as_ref().unwrap();
    assert_eq!(t.mass, 0.0417);
    assert_eq!((c.modes.chord, c.modes.flap, c.modes.torsion), (1, 4, 1));
    assert_eq!(c.aero.strips, 10);
    assert_eq!(c.environment.root_angle_deg, 1.0);
    // Table 1: s_L printed as 0.09 × 180/π.
    assert!((c.aero.lift.s - 0.09 * 180.0 / std::f64::consts::PI).abs() < 1e-12);
    assert_eq!(c.structure.nonlinearity, Nonlinearity::Quadratic);
}

#[test]
fn resolved_case_round_trips_through_toml() {
    for (name, _) in case::builtin_cases() {
        let c = case::load(Some(name), &["aero.stall.angle_deg=7.25".into()]).unwrap();
        let text = c.to_toml();
        let back = case::resolve_str(&text).unwrap();
        assert_eq!(c, back, "{name}:\n{text}");
        assert_eq!(back.aero.stall.angle_deg, 7.25);
    }
}

#[test]
fn an_extending_file_takes_builtin_values_including_the_tip_body() {
    let c =
        case::resolve_str("extends = \"tang-dowell\"\nname = \"x\"\n[wing]\nspan = 1\n").unwrap();
    assert_eq!(c.wing.span, 1.0); // an integer where a number is expected is accepted
    assert_eq!(c.wing.chord, Case::tang_dowell().wing.chord);
    assert_eq!(c.tip_body, Case::tang_dowell().tip_body);
    let c = case::resolve_str("extends = \"tang-dowell\"\n[tip_body]\nmass = 0.1\n").unwrap();
    let t = c.tip_body.unwrap();
    assert_eq!(t.mass, 0.1);
    assert_eq!(t.pitch_inertia, 9.753e-5);
}

#[test]
fn overrides_parse_numbers_words_and_arrays() {
    let sets: Vec<String> = [
        "aero.stall.model=none",
        "environment.root_angle_deg=2.5",
        "aero.stall.e=[0.0, -0.5]",
        "aero.stall.symmetric=false",
        "modes.flap=6",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let c = case::load(None, &sets).unwrap();
    assert_eq!(c.aero.stall.model, StallModel::None);
    assert_eq!(c.environment.root_angle_deg, 2.5);
    assert_eq!(c.aero.stall.e, [0.0, -0.5]);
    assert!(!c.aero.stall.symmetric);
    assert_eq!(c.modes.flap, 6);
}

#[test]
fn unknown_key_in_a_file_is_named_with_its_section() {
    let e = err("[wing]\nspam = 1.0\n");
    assert_eq!(e.key(), Some("wing.spam"), "{e}");
    let e = err("[aero.stall]\nangle = 9.0\n");
    assert_eq!(e.key(), Some("aero.stall.angle"), "{e}");
    assert!(
        e.to_string().contains("angle_deg"),
        "lists the known keys: {e}"
    );
    let e = err("colour = \"red\"\n");
    assert_eq!(e.key(), Some("colour"));
}

#[test]
fn unknown_key_in_an_override_is_named() {
    let e = err_set(&["wing.spn=1"]);
    assert_eq!(e.key(), Some("wing.spn"), "{e}");
    let e = err_set(&["wings.span=1"]);
    assert_eq!(e.key(), Some("wings"), "{e}");
}

#[test]
fn wrong_type_is_named() {
    let e = err("[wing]\nspan = \"long\"\n");
    assert!(matches!(e, CaseError::WrongType { .. }), "{e}");
    assert_eq!(e.key(), Some("wing.span"));
    let e = err("[modes]\nflap = 4.5\n");
    assert_eq!(e.key(), Some("modes.flap"), "{e}");
    let e = err_set(&["aero.stall.symmetric=3"]);
    assert_eq!(e.key(), Some("aero.stall.symmetric"), "{e}");
    let e = err_set(&["aero.stall.a=[1.0]"]);
    assert_eq!(e.key(), Some("aero.stall.a"), "{e}");
}

#[test]
fn unknown_choice_is_named_with_the_allowed_words() {
    let e = err_set(&["structure.nonlinearity=quartic"]);
    assert_eq!(e.key(), Some("structure.nonlinearity"));
    assert!(e.to_string().contains("quadratic"), "{e}");
}

#[test]
fn non_physical_values_are_named_with_the_reason() {
    let cases: &[(&str, &str)] = &[
        ("wing.span=0", "wing.span"),
        ("wing.chord=-0.05", "wing.chord"),
        ("wing.ei_flap=0", "wing.ei_flap"),
        ("wing.gj=-1", "wing.gj"),
        ("wing.mass_per_length=0", "wing.mass_per_length"),
        ("wing.elastic_axis=1.2", "wing.elastic_axis"),
        ("damping.torsion=-0.01", "damping.torsion"),
        ("tip_body.roll_inertia=-1e-6", "tip_body.roll_inertia"),
        ("tip_body.mass=0", "tip_body.mass"),
        ("modes.flap=0", "modes.flap"),
        ("modes.torsion=99", "modes.torsion"),
        ("aero.strips=0", "aero.strips"),
        (
            "aero.stall.filter_time_scale=0",
            "aero.stall.filter_time_scale",
        ),
        ("environment.air_density=-1", "environment.air_density"),
        ("aero.lift.lambda=0", "aero.lift.alpha"),
        ("aero.lift.lambda=-0.1", "aero.lift.lambda"),
        ("wing.span=nan", "wing.span"),
        ("structure.coupling_scale=40", "structure.coupling_scale"),
    ];
    for (set, key) in cases {
        let e = err_set(&[set]);
        assert_eq!(e.key(), Some(*key), "{set}: {e}");
        let msg = e.to_string();
        assert!(msg.contains(key), "{set}: {msg}");
    }
}

#[test]
fn malformed_override_and_toml_are_reported() {
    assert!(matches!(
        err_set(&["wing.span"]),
        CaseError::BadOverride { .. }
    ));
    assert!(matches!(err("[wing\nspan = 1"), CaseError::Syntax { .. }));
    let e = case::load(Some("no-such-wing"), &[]).unwrap_err();
    assert!(e.to_string().contains("tang-dowell"), "{e}");
    let e = case::load(Some("/nonexistent/dir/case.toml"), &[]).unwrap_err();
    assert!(matches!(e, CaseError::Io { .. }), "{e}");
}

#[test]
fn goland_example_file_loads_as_shipped() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/goland.toml");
    let c = case::load(Some(path), &[]).unwrap();
    assert!(c.tip_body.is_none());
    assert_eq!(c.environment.gravity, 0.0);
    assert_eq!(c.aero.stall.model, StallModel::None);
    assert_eq!(c.modes.torsion, 3);
}

// ------------------------------------ regressions of the reliability probe's defects (dNN)

fn write_case(dir: &tempfile::TempDir, file: &str, text: &str) -> String {
    let path = dir.path().join(file);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

/// Issue 11 #5: a file that sets only [damping] silently dropped the tip body and kept the
/// name `tang-dowell`.
#[test]
fn defect5_partial_file_without_extends_is_refused_naming_the_missing_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_case(
        &dir,
        "damped.toml",
        "[damping]\nbending = 0.03\ntorsion = 0.005\n",
    );
    let e = case::load(Some(&path), &[]).unwrap_err();
    assert!(matches!(e, CaseError::MissingKey { .. }), "{e}");
    assert!(e.to_string().contains("extends"), "{e}");
}

#[test]
fn defect5_extending_file_has_the_physics_of_the_same_set_and_its_own_name() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_case(
        &dir,
        "damped.toml",
        "extends = \"tang-dowell\"\n[damping]\nbending = 0.03\n",
    );
    let from_file = case::load(Some(&path), &[]).unwrap();
    let from_set = case::load(None, &["damping.bending=0.03".into()]).unwrap();
    assert_eq!(from_file.name, "damped");
    assert_eq!(
        Case {
            name: "damped".into(),
            ..from_set
        },
        from_file
    );
    // A named file keeps its name; the built-in's name is never inherited.
    let path = write_case(&dir, "b.toml", "extends = \"goland\"\nname = \"wing-b\"\n");
    assert_eq!(case::load(Some(&path), &[]).unwrap().name, "wing-b");
    let e = case::resolve_str("extends = \"no-such\"\n").unwrap_err();
    assert_eq!(e.key(), Some("extends"));
}

#[test]
fn defect5_paper_curves_belong_to_the_tang_dowell_wing_only() {
    assert!(Case::tang_dowell().is_tang_dowell_wing());
    assert!(Case::tang_dowell_reference().is_tang_dowell_wing());
    assert!(case::load(None, &["damping.bending=0.03".into()])
        .unwrap()
        .is_tang_dowell_wing());
    assert!(!case::load(Some("goland"), &[])
        .unwrap()
        .is_tang_dowell_wing());
    assert!(!case::load(None, &["wing.span=0.5".into()])
        .unwrap()
        .is_tang_dowell_wing());
    assert!(!case::load(None, &["tip_body.mass=0.05".into()])
        .unwrap()
        .is_tang_dowell_wing());
}

/// Issue 11 #6: the lines after a break were silently dropped (an unknown key among them).
#[test]
fn defect6_override_with_a_line_break_is_refused_naming_the_key() {
    for text in [
        "damping.bending=0.02\nwing.spam=3",
        "damping.bending=0.02\r\n",
    ] {
        let e = err_set(&[text]);
        assert!(matches!(e, CaseError::BadOverride { .. }), "{e}");
        assert_eq!(e.key(), Some("damping.bending"));
        assert!(e.to_string().contains("line break"), "{e}");
    }
}

/// Issue 11 #18: `modes.flap = -1` was reported as "not valid TOML".
#[test]
fn defect18_negative_count_is_a_bad_value_not_bad_toml() {
    let e = err_set(&["modes.flap=-1"]);
    assert!(matches!(e, CaseError::Invalid { .. }), "{e}");
    assert_eq!(e.key(), Some("modes.flap"));
    let e = err("extends = \"tang-dowell\"\n[modes]\nflap = -1\n");
    assert_eq!(e.key(), Some("modes.flap"), "{e}");
    assert!(!e.to_string().contains("TOML"), "{e}");
}

/// Issue 11 #19: `wing.span=1e400` was explained as "a string"; 1e308 passed validation.
#[test]
fn defect19_overflowing_number_is_out_of_range_not_a_string() {
    let e = err_set(&["wing.span=1e400"]);
    assert_eq!(e.key(), Some("wing.span"));
    assert!(!e.to_string().contains("string"), "{e}");
    let e = err_set(&["modes.flap=99999999999999999999"]);
    assert_eq!(e.key(), Some("modes.flap"), "{e}");
}

/// An overflowing number inside an array key (`e=[1e400, -0.6]`) was still "a string": it is
/// out of range, named as the element `key[i]` (as the ranges name array elements).
#[test]
fn defect19_overflowing_number_in_an_array_is_out_of_range_naming_the_element() {
    for (set, key) in [
        (
            "aero.stall.moment.e=[1e400, -0.6]",
            "aero.stall.moment.e[0]",
        ),
        ("aero.stall.e=[0.0, -1e400]", "aero.stall.e[1]"),
        (
            "aero.stall.a=[0.25,99999999999999999999]",
            "aero.stall.a[1]",
        ),
        (
            "aero.stall.polar=[[0, 0, 0], [8, 0.82, 0], [20, 1e999, 0]]",
            "aero.stall.polar[2][1]",
        ),
    ] {
        let e = err_set(&[set]);
        assert!(matches!(e, CaseError::Invalid { .. }), "{set}: {e}");
        assert_eq!(e.key(), Some(key), "{set}: {e}");
        let text = e.to_string();
        assert!(!text.contains("string"), "{set}: {text}");
        assert!(text.contains("64-bit"), "{set}: {text}");
    }
    // A word in an array is still a type error, not a range error.
    let e = err_set(&["aero.stall.e=[abc, -0.6]"]);
    assert!(!e.to_string().contains("64-bit"), "{e}");
}

#[test]
fn defect19_every_number_key_has_a_documented_range_and_extremes_are_refused() {
    // The float keys of the schema (the built-in file), array elements as key[i].
    fn walk(t: &toml::Table, prefix: &str, out: &mut Vec<String>) {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Float(_) => out.push(key),
                toml::Value::Array(a) => out.extend((0..a.len()).map(|i| format!("{key}[{i}]"))),
                toml::Value::Table(t) => walk(t, &key, out),
                _ => {}
            }
        }
    }
    let mut keys = Vec::new();
    let mut schema: toml::Table = case::TANG_DOWELL_TOML.parse().unwrap();
    // The speed ranges of `[analysis]` are checked as ranges (finite, 0 < start ≤ end, step
    // > 0, bounded count: `analysis_ranges_follow_the_case`), not per number.
    schema.remove("analysis");
    walk(&schema, "", &mut keys);
    // The optional moment stall laws (absent from the built-in case: the lift's by default).
    for law in ["a", "sqrt_r", "e"] {
        keys.extend((0..2).map(|i| format!("aero.stall.moment.{law}[{i}]")));
    }
    let mut ranged: Vec<String> = case::RANGES.iter().map(|r| r.key.to_string()).collect();
    keys.sort();
    ranged.sort();
    assert_eq!(keys, ranged);
    let docs = include_str!("../../../docs/reliability.md");
    for r in case::RANGES {
        assert!(
            docs.contains(&format!("`{}`", r.key)),
            "{} not in docs/reliability.md",
            r.key
        );
        for v in [1e308, -1e308, r.max * 2.0 + 1.0, r.min - 1.0 - r.min.abs()] {
            let set = match r.key.split_once('[') {
                Some((base, i)) => {
                    let i: usize = i.trim_end_matches(']').parse().unwrap();
                    let mut pair = [0.5, 0.5];
                    pair[i] = v;
                    format!("{base}=[{:e}, {:e}]", pair[0], pair[1])
                }
                None => format!("{}={v:e}", r.key),
            };
            let e = err_set(&[&set]);
            assert_eq!(e.key(), Some(r.key), "{set}: {e}");
        }
    }
}

/// Issue 11 #20: `--case /dev/zero` read until memory ran out; a FIFO blocked.
#[test]
fn defect20_case_files_must_be_regular_and_small() {
    let dir = tempfile::tempdir().unwrap();
    for path in [
        "/dev/zero".to_string(),
        dir.path().to_str().unwrap().to_string(),
    ] {
        let e = case::load(Some(&path), &[]).unwrap_err();
        assert!(e.to_string().contains("regular file"), "{e}");
    }
    let fifo = dir.path().join("fifo.toml");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if made.map(|s| s.success()).unwrap_or(false) {
        let e = case::load(Some(fifo.to_str().unwrap()), &[]).unwrap_err();
        assert!(e.to_string().contains("regular file"), "{e}");
    }
    let big = "# padding\n".repeat((case::MAX_CASE_FILE_BYTES / 10 + 1) as usize);
    let path = write_case(
        &dir,
        "big.toml",
        &format!("{}{big}", case::TANG_DOWELL_TOML),
    );
    let e = case::load(Some(&path), &[]).unwrap_err();
    assert!(e.to_string().contains("KiB"), "{e}");
}

/// Speed ranges follow the case: a complete file without `[analysis]` has none; a file that
/// extends a built-in has the built-in's; one `--set analysis.*` on a case without ranges
/// creates only that range; a bad range names its key.
#[test]
fn analysis_ranges_follow_the_case() {
    let td = Case::tang_dowell();
    assert!(td.analysis.as_ref().unwrap().flutter_speeds.is_some());
    let mut doc: toml::Table = td.to_toml().parse().unwrap();
    doc.remove("analysis");
    let complete = toml::to_string(&doc).unwrap();
    let c = case::resolve(Some(("x.toml", &complete)), &[]).unwrap();
    assert!(c.analysis.is_none());
    let c = case::resolve(
        Some(("x.toml", &complete)),
        &["analysis.flutter_speeds=[10, 50, 2]".into()],
    )
    .unwrap();
    let a = c.analysis.unwrap();
    assert_eq!(a.flutter_speeds, Some([10.0, 50.0, 2.0]));
    assert!(a.static_speeds.is_none() && a.march_speeds.is_none() && a.hb_speeds.is_none());
    let c = case::resolve(Some(("y.toml", "extends = \"tang-dowell\"\n")), &[]).unwrap();
    assert_eq!(c.analysis, td.analysis);
    for (set, key) in [
        (
            "analysis.flutter_speeds=[10, 5, 1]",
            "analysis.flutter_speeds",
        ),
        ("analysis.static_speeds=[0, 5, 1]", "analysis.static_speeds"),
        ("analysis.march_speeds=[1, 5, 0]", "analysis.march_speeds"),
        ("analysis.hb_speeds=[30, 20]", "analysis.hb_speeds"),
    ] {
        let e = err_set(&[set]);
        assert_eq!(e.key(), Some(key), "{set}: {e}");
    }
}

/// Found by the fuzz suite: a partial [tip_body] over a built-in without one (Goland) was an
/// internal deserialisation error ("missing field `cg_offset`") instead of a named key.
#[test]
fn fuzz_finding_a_section_the_base_lacks_must_be_complete() {
    let e = err("extends = \"goland\"\n[tip_body]\nmass = 1.0\n");
    assert!(matches!(e, CaseError::MissingKey { .. }), "{e}");
    assert!(e.key().unwrap().starts_with("tip_body."), "{e}");
}

/// `Case::set` writes a number key into the case in place (no TOML round trip); `--set` goes
/// through the text. Both must give the same case, for every number key of every built-in
/// case that has it, at a value inside its range; and an out-of-range value is refused by both,
/// leaving the case unchanged.
#[test]
fn typed_key_set_in_place_equals_the_text_override_for_every_number_key() {
    use stallflutter::case::{self, Key, KeyKind, RANGES};
    for (name, _) in case::builtin_cases() {
        let base = Case::builtin(name).unwrap();
        for r in RANGES {
            let key = Key::parse(r.key).unwrap();
            assert_eq!(key.kind(), KeyKind::Number, "{}", r.key);
            let Some(now) = key.get(&base) else { continue };
            // A value a little off the present one, inside the range (the relations between
            // keys, e.g. the elastic axis and the chord, may still refuse it: then both must).
            let v = if now != 0.0 {
                now * 1.01
            } else {
                0.01 * r.max.min(1.0)
            };
            let v = v.clamp(r.min, r.max);
            let typed = base.with(&key, &toml::Value::Float(v));
            let text = case::resolve(
                Some(("case", &base.to_toml())),
                &[format!(
                    "{}={v:?}",
                    r.key.replace("[0]", "").replace("[1]", "")
                )],
            );
            if r.key.ends_with(']') {
                // Array elements have no `--set` form of their own: compare with the array.
                let (arr, i) = r.key.split_at(r.key.len() - 3);
                let i: usize = i[1..2].parse().unwrap();
                let whole = toml::Value::try_from(&base).unwrap();
                let mut pair = arr
                    .split('.')
                    .fold(&whole, |node, part| &node[part])
                    .clone();
                pair.as_array_mut().unwrap()[i] = toml::Value::Float(v);
                let text =
                    case::resolve(Some(("case", &base.to_toml())), &[format!("{arr}={pair}")]);
                assert_eq!(typed.ok(), text.ok(), "{name}: {}", r.key);
                continue;
            }
            match (typed, text) {
                (Ok(a), Ok(b)) => assert_eq!(a, b, "{name}: {}", r.key),
                (Err(_), Err(_)) => {}
                (a, b) => panic!("{name}: {}: typed {a:?}, text {b:?}", r.key),
            }
            // Beyond the range: refused, naming the key.
            let mut c = base.clone();
            let e = c
                .set(&key, &toml::Value::Float(r.max * 10.0 + 1.0))
                .unwrap_err();
            assert!(e.to_string().contains(r.key), "{e}");
            assert_eq!(c, base, "a refused set leaves the case unchanged");
        }
    }
}

/// A key nothing in the case reads is named as such (map, calibration and study grids refuse
/// it): the breakpoint's stall data with a polar table, the polar tolerance without one, any
/// stall key with the stall model off, a tip-body key without a tip body.
#[test]
fn inert_keys_are_named_with_the_reason() {
    use stallflutter::case::Key;
    let td = Case::builtin("tang-dowell").unwrap();
    let inert = |c: &Case, k: &str| Key::parse(k).unwrap().inert_in(c);
    assert_eq!(inert(&td, "aero.stall.angle_deg"), None);
    assert!(inert(&td, "aero.stall.polar_tolerance")
        .unwrap()
        .contains("no polar"));
    let polar = case::resolve(
        Some(("case", &td.to_toml())),
        &["aero.stall.polar=[[0, 0, 0], [10, 1.0297, 0], [20, 1.5, -0.05]]".to_string()],
    )
    .unwrap();
    for k in [
        "aero.stall.angle_deg",
        "aero.stall.lift_slope",
        "aero.stall.moment_slope",
    ] {
        assert!(inert(&polar, k).unwrap().contains("polar"), "{k}");
    }
    assert_eq!(inert(&polar, "aero.stall.polar_tolerance"), None);
    let goland = Case::builtin("goland").unwrap();
    assert!(inert(&goland, "tip_body.mass")
        .unwrap()
        .contains("no tip body"));
    let off = td
        .with(&Key::parse("aero.stall.model").unwrap(), &"none".into())
        .unwrap();
    assert!(inert(&off, "aero.stall.e")
        .unwrap()
        .contains("stall model is off"));
    // Unknown keys and sections are errors naming the key.
    assert!(Key::parse("wing.spam")
        .unwrap_err()
        .to_string()
        .contains("wing.spam"));
    assert!(Key::parse("wing").is_err());
}
