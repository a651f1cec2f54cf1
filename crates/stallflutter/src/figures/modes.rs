//! `modes`: the gravity equilibrium and natural modes, and the root-angle sweep.

use super::{ensure_dir, figure, series, FigureError};
use crate::analysis::equilibrium::modes::{ModesResult, ModesSweepPoint, BASIS_CHECK_TOLERANCE};
use crate::case::Case;
use crate::output::{self, Marker, Style};
use std::fmt::Write as _;
use std::path::Path;

pub use crate::analysis::equilibrium::modes::{modes_json, ModeJson, ModesJson};

/// The `modes` table for a person: the gravity equilibrium (root angle θ0 in degrees, U = 0, in
/// vacuo, the case's structural nonlinearity), its tip flap, chord and vertical displacement (m)
/// and twist (°), then each mode's kind, frequency (Hz) and damping ratio (spec §3).
pub fn modes_table(case: &Case, r: &ModesResult) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "case {}: gravity equilibrium at θ0 = {:.2}° (U = 0, in vacuo, {} nonlinearity)",
        case.name,
        r.root_angle_deg,
        format!("{:?}", case.structure.nonlinearity).to_lowercase()
    );
    let _ = writeln!(
        s,
        "tip: flap {:+.5} m, chord {:+.5} m, vertical {:+.5} m, twist {:+.4}°\n",
        r.tip.flap_m, r.tip.chord_m, r.tip.vertical_m, r.tip.twist_deg
    );
    let check = r.basis_check.as_ref();
    let grown = check.map_or(String::new(), |c| {
        format!(
            "  {:>14}",
            format!("Δf {}/{}/{}", c.modes[0], c.modes[1], c.modes[2])
        )
    });
    let _ = writeln!(
        s,
        "{:>4}  {:>8}  {:>12}  {:>8}{grown}",
        "mode", "kind", "frequency Hz", "ζ"
    );
    let change = |i: usize| check.and_then(|c| c.frequency_change.get(i).copied());
    for (i, m) in r.modes.iter().enumerate() {
        let cell = change(i).map_or(String::new(), |d| format!("  {:>13.3}%", 100.0 * d));
        let _ = writeln!(
            s,
            "{:>4}  {:>8}  {:>12.4}  {:>8.4}{cell}",
            i + 1,
            format!("{:?}", m.kind).to_lowercase(),
            m.frequency_hz,
            m.damping_ratio
        );
    }
    if let Some(c) = check {
        let moved: Vec<String> = (0..r.modes.len())
            .filter_map(|i| change(i).map(|d| (i, d)))
            .filter(|(_, d)| d.abs() > BASIS_CHECK_TOLERANCE)
            .map(|(i, d)| format!("{} ({:+.2} %)", i + 1, 100.0 * d))
            .collect();
        let _ = writeln!(
            s,
            "\nΔf: the change of the k-th frequency with {} flap, {} chord, {} torsion functions \
             (the basis converges fast on a smooth wing, as 1/N across a stiffness step or a point \
             inertia, spec §3.5; a large change can also be a mode the smaller basis lacks)",
            c.modes[0], c.modes[1], c.modes[2]
        );
        if !moved.is_empty() {
            let _ = writeln!(
                s,
                "warning: frequenc{} {} move{} more than {} % with the larger basis: not \
                 converged there (raise the counts of [modes])",
                if moved.len() == 1 { "y" } else { "ies" },
                moved.join(", "),
                if moved.len() == 1 { "s" } else { "" },
                100.0 * BASIS_CHECK_TOLERANCE
            );
        }
    }
    s
}

/// Writes `modes.json` ([`modes_json`]) into `dir`.
///
/// # Errors
/// [`FigureError::Dir`] if `dir` cannot be created, [`FigureError::Output`] if the file cannot be
/// written.
pub fn write_modes(dir: &Path, r: &ModesResult) -> Result<(), FigureError> {
    ensure_dir(dir)?;
    output::write_json(dir.join("modes.json"), &modes_json(r))?;
    Ok(())
}

/// Writes the root-angle sweep into `dir`: `modes_root_angle.csv` and `.json` and the plots
/// `modes_tip_deflection`, `modes_tip_twist` and `modes_frequencies` against θ0 (degrees).
///
/// # Errors
/// [`FigureError::Dir`] if `dir` cannot be created, [`FigureError::Output`] if a file cannot be
/// written.
pub fn write_modes_sweep(dir: &Path, sweep: &[ModesSweepPoint]) -> Result<(), FigureError> {
    ensure_dir(dir)?;
    let nm = sweep
        .iter()
        .map(|p| p.frequencies_hz.len())
        .min()
        .unwrap_or(0);
    let mut header = vec![
        "root_angle_deg".to_string(),
        "tip_flap_m".into(),
        "tip_chord_m".into(),
        "tip_vertical_m".into(),
        "tip_twist_deg".into(),
    ];
    header.extend((0..nm).map(|i| format!("mode{}_hz", i + 1)));
    let rows: Vec<Vec<f64>> = sweep
        .iter()
        .map(|p| {
            let mut r = vec![
                p.root_angle_deg,
                p.tip.flap_m,
                p.tip.chord_m,
                p.tip.vertical_m,
                p.tip.twist_deg,
            ];
            r.extend(&p.frequencies_hz[..nm]);
            r
        })
        .collect();
    let h: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    output::write_csv(dir.join("modes_root_angle.csv"), &h, &rows)?;
    output::write_json(dir.join("modes_root_angle.json"), &sweep)?;
    let pts = |f: &dyn Fn(&ModesSweepPoint) -> f64| {
        sweep
            .iter()
            .map(|p| (p.root_angle_deg, f(p)))
            .collect::<Vec<_>>()
    };
    figure(
        "Tip deflection under gravity against root angle",
        "root angle θ0 (deg)",
        "tip deflection (m)",
        vec![
            series(
                "flapwise w",
                pts(&|p| p.tip.flap_m),
                Style::LineMarkers(Marker::Circle),
            ),
            series(
                "chordwise v",
                pts(&|p| p.tip.chord_m),
                Style::LineMarkers(Marker::Square),
            ),
            series(
                "vertical",
                pts(&|p| p.tip.vertical_m),
                Style::LineMarkers(Marker::Triangle),
            ),
        ],
    )
    .write_both(dir.join("modes_tip_deflection"))?;
    figure(
        "Tip twist under gravity against root angle",
        "root angle θ0 (deg)",
        "tip twist (deg)",
        vec![series(
            "tip twist",
            pts(&|p| p.tip.twist_deg),
            Style::LineMarkers(Marker::Circle),
        )],
    )
    .write_both(dir.join("modes_tip_twist"))?;
    let freq_series = (0..nm)
        .map(|i| {
            let kind = format!("{:?}", sweep[0].kinds[i]).to_lowercase();
            series(
                &format!("mode {} ({kind})", i + 1),
                pts(&|p| p.frequencies_hz[i]),
                Style::LineMarkers(Marker::Circle),
            )
        })
        .collect();
    let mut f = figure(
        "Natural frequencies about the gravity-deformed state",
        "root angle θ0 (deg)",
        "frequency (Hz)",
        freq_series,
    );
    f.log_y = true;
    f.write_both(dir.join("modes_frequencies"))?;
    Ok(())
}
