//! Fuzz/property suite of the case layer: random case documents generated from the
//! schema (right and wrong types, out-of-range numbers, unknown keys, removed keys, nesting,
//! `extends`) and random `--set` strings either load and round-trip through `case show`
//! (show → load → show is a fixed point and the loaded case is equal), or give a `CaseError`
//! that names a key. Never a panic. `PROPTEST_CASES=N` runs more (default 256 per property).

use proptest::prelude::*;
use proptest::test_runner::Config;
use stallflutter::case::{self, Case, CaseError};
use toml::Value;

fn config() -> Config {
    Config {
        failure_persistence: None,
        ..Config::default()
    }
}

fn schema() -> toml::Table {
    case::TANG_DOWELL_TOML.parse().unwrap()
}

/// Every dotted path of the schema: (path, is a section).
fn paths() -> Vec<(Vec<String>, bool)> {
    fn walk(t: &toml::Table, prefix: &[String], out: &mut Vec<(Vec<String>, bool)>) {
        for (k, v) in t {
            let mut p = prefix.to_vec();
            p.push(k.clone());
            out.push((p.clone(), v.is_table()));
            if let Value::Table(t) = v {
                walk(t, &p, out);
            }
        }
    }
    let mut out = Vec::new();
    walk(&schema(), &[], &mut out);
    out
}

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        -2.0..2.0f64,
        -1e3..1e3f64,
        Just(0.0),
        Just(-0.0),
        Just(1e308),
        Just(-1e308),
        Just(1e-320),
        Just(f64::MAX),
        (-300i32..300).prop_map(|e| 10f64.powi(e)),
    ]
}

fn value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        number().prop_map(Value::Float),
        (-3i64..20).prop_map(Value::Integer),
        Just(Value::Integer(i64::MAX)),
        Just(Value::Integer(i64::MIN)),
        any::<bool>().prop_map(Value::Boolean),
        prop::sample::select(vec![
            "linear",
            "quadratic",
            "cubic",
            "onera",
            "none",
            "quarter-chord",
            "elastic-axis",
            "",
            "x",
            "tang-dowell",
            "goland",
        ])
        .prop_map(|s| Value::String(s.to_string())),
        prop::collection::vec(number(), 0..4)
            .prop_map(|v| Value::Array(v.into_iter().map(Value::Float).collect())),
    ];
    leaf.prop_recursive(2, 8, 3, |inner| {
        prop::collection::btree_map("[a-z]{1,3}", inner, 0..3)
            .prop_map(|m| Value::Table(m.into_iter().collect()))
    })
}

#[derive(Debug, Clone)]
enum Edit {
    Set(usize, Value),
    Remove(usize),
    Unknown(usize, String, Value),
}

fn edit() -> impl Strategy<Value = Edit> {
    let n = paths().len();
    prop_oneof![
        4 => (0..n, value()).prop_map(|(i, v)| Edit::Set(i, v)),
        1 => (0..n).prop_map(Edit::Remove),
        1 => (0..n, "[a-z_]{1,8}", value()).prop_map(|(i, k, v)| Edit::Unknown(i, k, v)),
    ]
}

fn table_at<'a>(doc: &'a mut toml::Table, path: &[String]) -> Option<&'a mut toml::Table> {
    let mut t = doc;
    for p in path {
        t = t.get_mut(p)?.as_table_mut()?;
    }
    Some(t)
}

fn apply(doc: &mut toml::Table, e: &Edit) {
    let paths = paths();
    let i = match e {
        Edit::Set(i, _) | Edit::Remove(i) | Edit::Unknown(i, _, _) => *i,
    };
    let (path, section) = &paths[i];
    let (parent, last) = path.split_at(path.len() - 1);
    let Some(t) = table_at(doc, parent) else {
        return;
    };
    match e {
        Edit::Set(_, v) => {
            t.insert(last[0].clone(), v.clone());
        }
        Edit::Remove(_) => {
            t.remove(&last[0]);
        }
        Edit::Unknown(_, k, v) => {
            let target = if *section {
                t.get_mut(&last[0]).and_then(|x| x.as_table_mut())
            } else {
                Some(t)
            };
            if let Some(t) = target {
                t.insert(k.clone(), v.clone());
            }
        }
    }
}

/// The property: a loaded case round-trips; an error names a key (in its key and message).
fn check(result: Result<Case, CaseError>) -> Result<(), TestCaseError> {
    match result {
        Ok(c) => {
            let shown = c.to_toml();
            let back = case::resolve_str(&shown);
            prop_assert!(
                back.is_ok(),
                "shown case does not load: {:?}\n{shown}",
                back
            );
            let back = back.unwrap();
            prop_assert_eq!(&back, &c);
            prop_assert_eq!(back.to_toml(), shown);
        }
        Err(e) => {
            prop_assert!(!matches!(e, CaseError::Internal { .. }), "{e}");
            let key = e.key();
            prop_assert!(key.is_some(), "error names no key: {e}");
            prop_assert!(e.to_string().contains(key.unwrap()), "{e}");
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    /// Random documents from the schema, complete or extending a built-in.
    #[test]
    fn random_case_documents_load_and_round_trip_or_name_a_key(
        edits in prop::collection::vec(edit(), 0..6),
        extends in prop::option::of(prop::sample::select(vec![
            "tang-dowell", "tang-dowell-reference", "goland", "nope",
        ])),
        drop_tip in any::<bool>(),
        name in prop::option::of("[a-z]{0,6}"),
    ) {
        let mut doc = schema();
        if drop_tip {
            doc.remove("tip_body");
        }
        doc.remove("name");
        if let Some(n) = name {
            doc.insert("name".into(), Value::String(n));
        }
        for e in &edits {
            apply(&mut doc, e);
        }
        let mut text = String::new();
        if let Some(x) = extends {
            text.push_str(&format!("extends = \"{x}\"\n"));
        }
        text.push_str(&toml::to_string(&doc).unwrap());
        check(case::resolve_str(&text))?;
    }

    /// Random `--set` strings on the built-in case: a schema key or a near miss, with values
    /// of every kind, including numbers TOML cannot hold and line breaks.
    #[test]
    fn random_overrides_load_and_round_trip_or_name_a_key(
        sets in prop::collection::vec(
            (
                prop_oneof![
                    4 => (0..paths().len()).prop_map(|i| paths()[i].0.join(".")),
                    1 => "[a-z_.]{0,12}",
                ],
                prop_oneof![
                    Just("="), Just("= "), Just(""), Just("=="),
                ],
                prop_oneof![
                    number().prop_map(|v| format!("{v:e}")),
                    number().prop_map(|v| v.to_string()),
                    (-5i64..30).prop_map(|v| v.to_string()),
                    prop::sample::select(vec![
                        "1e400", "-1e400", "99999999999999999999", "nan", "inf", "true",
                        "linear", "\"onera\"", "[1, 2]", "[0.25]", "[1e400, 0]", "{a = 1}",
                        "0.02\nwing.spam=3", "1\r", "", "=", "'x'", "[", "1 # c",
                    ]).prop_map(str::to_string),
                ],
            ).prop_map(|(k, eq, v)| format!("{k}{eq}{v}")),
            1..4,
        ),
        base in prop::sample::select(vec!["tang-dowell", "goland", "tang-dowell-reference"]),
    ) {
        check(case::load(Some(base), &sets))?;
    }

    /// Arbitrary text as a case file: never a panic; an error is a `CaseError` (which may be a
    /// TOML syntax error: such text names no key).
    #[test]
    fn arbitrary_text_never_panics(chars in prop::collection::vec(any::<char>(), 0..200)) {
        let text: String = chars.into_iter().collect();
        if let Ok(c) = case::resolve_str(&text) {
            check(Ok(c))?;
        }
    }
}
