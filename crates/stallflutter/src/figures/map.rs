//! The two-parameter map: its CSV/JSON files and the plot of the Hopf, fold and
//! divergence curves in (key, U) with the coexistence region shaded.

use std::path::Path;

use super::{ensure_dir, figure, FigureError};
use crate::analysis::map::{self, MapResult};
use crate::output::{Color, Series, Style};

/// The coexistence region of stable rest and LCO (between the fold curve and the subcritical
/// part of the Hopf curve) as a polygon in (key, U): the fold curve, then back along the
/// subcritical Hopf points over the fold curve's key range, up to the Hopf curve's first
/// turning point in the key (beyond it the curve is the restabilisation boundary).
pub fn coexistence_polygon(r: &MapResult) -> Vec<(f64, f64)> {
    let Some((lo, hi)) = r
        .fold_curve
        .iter()
        .fold(None, |acc: Option<(f64, f64)>, p| match acc {
            None => Some((p.param, p.param)),
            Some((a, b)) => Some((a.min(p.param), b.max(p.param))),
        })
    else {
        return Vec::new();
    };
    // The lower branch: the Hopf points of the flutter mode's curve (curve 0) before the key
    // first turns back.
    let mut lower = Vec::new();
    for (i, p) in r.hopf_curve.iter().enumerate() {
        if p.curve != 0 || (i > 0 && p.param < r.hopf_curve[i - 1].param) {
            break;
        }
        if p.criticality == "subcritical" && p.param >= lo && p.param <= hi {
            lower.push((p.param, p.speed_m_s));
        }
    }
    if lower.is_empty() {
        return Vec::new();
    }
    let mut poly: Vec<(f64, f64)> = r
        .fold_curve
        .iter()
        .map(|p| (p.param, p.speed_m_s))
        .collect();
    poly.extend(lower.into_iter().rev());
    poly
}

/// `map.json`, `map_hopf.csv`, `map_fold.csv` ([`map::write`]) and `map.png`/`map.svg` into
/// `dir`.
pub fn write_map(dir: &Path, r: &MapResult) -> Result<(), FigureError> {
    ensure_dir(dir)?;
    map::write(dir, r)?;
    let mut series = Vec::new();
    let region = coexistence_polygon(r);
    if !region.is_empty() {
        series.push(
            Series::new("rest and LCO coexist", region, Style::Area).with_color(Color::Index(2)),
        );
    }
    // One line per criticality, broken (NaN) where the other criticality holds and between
    // the map's curves (one per mode).
    let line = |want_sub: bool| -> Vec<(f64, f64)> {
        let mut pts = Vec::new();
        for (i, p) in r.hopf_curve.iter().enumerate() {
            if i > 0 && p.curve != r.hopf_curve[i - 1].curve {
                pts.push((f64::NAN, f64::NAN));
            }
            if (p.criticality == "subcritical") == want_sub {
                pts.push((p.param, p.speed_m_s));
            } else {
                pts.push((f64::NAN, f64::NAN));
            }
        }
        pts
    };
    let (sub, sup) = (line(true), line(false));
    series.push(Series::line("Hopf (flutter), subcritical", sub).with_color(Color::Index(0)));
    series.push(Series::dashed("Hopf (flutter), supercritical", sup).with_color(Color::Index(0)));
    if !r.fold_curve.is_empty() {
        let pts = r
            .fold_curve
            .iter()
            .map(|p| (p.param, p.speed_m_s))
            .collect();
        series.push(Series::line("fold of the LCO branch", pts).with_color(Color::Index(1)));
    }
    if !r.divergence_curve.is_empty() {
        let pts = r
            .divergence_curve
            .iter()
            .map(|p| (p.param, p.speed_m_s))
            .collect();
        series.push(Series::dashed("divergence (static fold)", pts).with_color(Color::Index(3)));
    }
    let special: Vec<(f64, f64)> = r
        .special_points
        .iter()
        .filter(|s| {
            matches!(
                s.kind.as_str(),
                "generalized-hopf"
                    | "l1-sign-jump"
                    | "cusp"
                    | "zero-hopf"
                    | "turning-point-param"
                    | "mode-crossing"
            )
        })
        .map(|s| (s.param, s.speed_m_s))
        .collect();
    if !special.is_empty() {
        series.push(
            Series::markers("special points", special, crate::output::Marker::Circle)
                .with_color(Color::Rgb(0, 0, 0)),
        );
    }
    let f = figure(
        "Flutter map: Hopf, fold and divergence curves",
        &r.key,
        "airspeed U (m/s)",
        series,
    );
    f.write_both(dir.join("map"))?;
    Ok(())
}
