//! Issue 20 from the command line: bad station tables each give a clear error naming the
//! file, the row (line) and the column, with exit 2; `case show` prints the resolved table.

use assert_cmd::Command;
use std::path::Path;

const HEADER: &str =
    "y,chord,elastic_axis,cg_offset,mass_per_length,torsional_inertia,ei_flap,ei_chord,gj";

fn row(y: &str) -> String {
    format!("{y},0.1,0.4,0.05,0.5,3.2e-4,6,2600,8")
}

/// A case beside `csv` (as wing.csv) extending the stepped-spar wing; returns the case path.
fn case_with(dir: &Path, csv: &str) -> String {
    std::fs::write(dir.join("wing.csv"), csv).unwrap();
    let file = dir.join("wing.toml");
    std::fs::write(
        &file,
        "extends = \"stepped-spar\"\n[wing]\nstations_file = \"wing.csv\"\n",
    )
    .unwrap();
    file.to_str().unwrap().to_string()
}

fn show(case: &str) -> std::process::Output {
    Command::cargo_bin("stallflutter")
        .unwrap()
        .args(["case", "show", "--case", case])
        .output()
        .unwrap()
}

#[test]
fn bad_station_tables_exit_2_naming_file_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let table = |rows: &[String]| format!("{HEADER}\n{}\n", rows.join("\n"));
    let many: Vec<String> = (0..100_000)
        .map(|i| row(&format!("{}", 0.6 * i as f64 / 99_999.0)))
        .collect();
    let cases: Vec<(&str, String, &[&str])> = vec![
        (
            "unsorted",
            table(&[row("0"), row("0.4"), row("0.3"), row("0.6")]),
            &["line 4 (row 3)", "column 1 `y`", "non-decreasing"],
        ),
        (
            "three rows at one y",
            table(&[row("0"), row("0.3"), row("0.3"), row("0.3"), row("0.6")]),
            &["line 5 (row 4)", "third row at y = 0.3"],
        ),
        (
            "NaN",
            table(&[row("0"), "0.6,0.1,0.4,0.05,0.5,3.2e-4,NaN,2600,8".into()]),
            &["line 3 (row 2)", "column 7 `ei_flap`", "finite"],
        ),
        (
            "a missing column",
            "y,chord,elastic_axis,cg_offset,mass_per_length,torsional_inertia,ei_flap,ei_chord\n\
             0,0.1,0.4,0.05,0.5,3.2e-4,6,2600\n0.6,0.1,0.4,0.05,0.5,3.2e-4,6,2600\n"
                .into(),
            &["no column `gj`"],
        ),
        (
            "short of the span",
            table(&[row("0"), row("0.5")]),
            &["line 3 (row 2)", "does not reach the span", "0.6"],
        ),
        ("100 000 rows", table(&many), &["wing.csv", "larger than"]),
        (
            "an unknown column",
            format!("{HEADER},ei_flp\n{},1\n{},1\n", row("0"), row("0.6")),
            &["unknown column `ei_flp`"],
        ),
    ];
    for (what, csv, needles) in cases {
        let case = case_with(dir.path(), &csv);
        let out = show(&case);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{what}: {err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
        assert!(err.contains("wing.stations_file"), "{what}: {err}");
        assert!(err.contains("wing.csv"), "{what}: {err}");
        for n in needles {
            assert!(err.contains(n), "{what}: `{n}` not in: {err}");
        }
    }
}

/// `case show` prints the rows a station file gave, inline, and the file's case reads back
/// to the same rows; the uniform keys and a table together are refused naming both.
#[test]
fn case_show_prints_the_resolved_table_inline() {
    let dir = tempfile::tempdir().unwrap();
    let csv = format!("{HEADER}\n{}\n{}\n{}\n", row("0"), row("0.25"), row("0.6"));
    let case = case_with(dir.path(), &csv);
    let out = show(&case);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let doc: toml::Table = text.parse().unwrap();
    let rows = doc["wing"]["stations"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[1]["y"].as_float(), Some(0.25));
    assert_eq!(rows[1]["gj"].as_float(), Some(8.0));
    assert!(doc["wing"].get("stations_file").is_none());
    assert!(doc["wing"].get("chord").is_none());

    let both = dir.path().join("both.toml");
    std::fs::write(
        &both,
        "extends = \"stepped-spar\"\n[wing]\nstations_file = \"wing.csv\"\nchord = 0.2\n",
    )
    .unwrap();
    let out = show(both.to_str().unwrap());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("wing.chord") && err.contains("station table"),
        "{err}"
    );
}
