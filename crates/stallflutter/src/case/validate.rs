//! Physical validation of a resolved case: the documented range of every number key
//! (`RANGES`, docs/reliability.md) and the checks across keys; every error names the key,
//! the value and the reason.

use super::*;

pub(super) fn invalid(key: &str, value: impl std::fmt::Display, reason: &str) -> CaseError {
    CaseError::Invalid {
        key: key.to_string(),
        value: value.to_string(),
        reason: reason.to_string(),
    }
}

pub(super) fn finite(key: &str, v: f64) -> Result<f64, CaseError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(key, v, "must be a finite number"))
    }
}

pub(super) fn within(key: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<(), CaseError> {
    if (lo..=hi).contains(&finite(key, v)?) {
        Ok(())
    } else {
        Err(invalid(key, v, what))
    }
}

pub(super) fn count(key: &str, n: usize, max: usize) -> Result<(), CaseError> {
    if n == 0 {
        Err(invalid(key, n, "must be at least 1"))
    } else if n > max {
        Err(invalid(
            key,
            n,
            &format!("at most {max} are supported by the mode basis and its quadrature"),
        ))
    } else {
        Ok(())
    }
}

/// The documented range of one number key (docs/reliability.md, "Input").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyRange {
    /// The dotted key.
    pub key: &'static str,
    /// The smallest value accepted.
    pub min: f64,
    /// The minimum itself is excluded (a positive quantity).
    pub min_exclusive: bool,
    /// The largest value accepted.
    pub max: f64,
    /// The value's unit, as the docs write it.
    pub unit: &'static str,
}

pub(super) const fn range(key: &'static str, min: f64, max: f64, unit: &'static str) -> KeyRange {
    KeyRange {
        key,
        min,
        min_exclusive: false,
        max,
        unit,
    }
}

pub(super) const fn positive_up_to(key: &'static str, max: f64, unit: &'static str) -> KeyRange {
    KeyRange {
        key,
        min: 0.0,
        min_exclusive: true,
        max,
        unit,
    }
}

/// Every number key's range. The bounds are wide (no wing's sizes are assumed) but keep the
/// numerics finite: fourth powers of the span, products of stiffness and inverse mass and
/// cubes of the aerodynamic coefficients stay far inside the 64-bit range, which a value such
/// as `wing.span = 1e308` would not (its mass matrix overflows).
pub const RANGES: &[KeyRange] = &[
    range("wing.span", 1e-3, 1e4, "m"),
    range("wing.chord", 1e-4, 1e3, "m"),
    range("wing.elastic_axis", 0.0, 1.0, "chord fraction"),
    range("wing.cg_offset", -1.0, 1.0, "chord fraction"),
    range("wing.mass_per_length", 1e-6, 1e6, "kg/m"),
    range("wing.torsional_inertia", 1e-12, 1e6, "kg·m²/m"),
    range("wing.ei_flap", 1e-6, 1e12, "N·m²"),
    range("wing.ei_chord", 1e-6, 1e12, "N·m²"),
    range("wing.gj", 1e-6, 1e12, "N·m²"),
    positive_up_to("tip_body.mass", 1e6, "kg"),
    range("tip_body.cg_offset", -1e3, 1e3, "m"),
    range("tip_body.pitch_inertia", 0.0, 1e6, "kg·m²"),
    range("tip_body.roll_inertia", 0.0, 1e6, "kg·m²"),
    range("tip_body.yaw_inertia", 0.0, 1e6, "kg·m²"),
    range("damping.bending", 0.0, 1.0, "damping ratio"),
    range("damping.torsion", 0.0, 1.0, "damping ratio"),
    range("structure.coupling_scale", -10.0, 10.0, "multiplier"),
    range("environment.air_density", 0.0, 1e4, "kg/m³"),
    range("environment.gravity", 0.0, 1e3, "m/s²"),
    range("environment.root_angle_deg", -90.0, 90.0, "degrees"),
    range("aero.lift.a0", 0.0, 1e6, "1/rad"),
    range("aero.lift.s", -1e6, 1e6, ""),
    range("aero.lift.k", -1e6, 1e6, ""),
    range("aero.lift.lambda", 0.0, 1e6, ""),
    range("aero.lift.alpha", -1e6, 1e6, ""),
    range("aero.lift.sigma", -1e6, 1e6, "1/rad"),
    range("aero.moment.a0", -1e6, 1e6, "1/rad"),
    range("aero.moment.s", -1e6, 1e6, ""),
    range("aero.moment.k", -1e6, 1e6, ""),
    range("aero.moment.lambda", 0.0, 1e6, ""),
    range("aero.moment.alpha", -1e6, 1e6, ""),
    range("aero.moment.sigma", -1e6, 1e6, "1/rad"),
    positive_up_to("aero.stall.angle_deg", 90.0, "degrees"),
    range("aero.stall.lift_slope", 0.0, 1e6, "1/rad"),
    range("aero.stall.moment_slope", -1e6, 1e6, "1/rad"),
    range("aero.stall.onset_delay_semichords", 0.0, 1e6, "semichords"),
    positive_up_to("aero.stall.filter_time_scale", 1e6, "multiplier"),
    positive_up_to("aero.stall.a[0]", 1e6, ""),
    range("aero.stall.a[1]", 0.0, 1e6, ""),
    positive_up_to("aero.stall.sqrt_r[0]", 1e6, ""),
    range("aero.stall.sqrt_r[1]", -1e6, 1e6, ""),
    range("aero.stall.e[0]", -1e6, 1e6, ""),
    range("aero.stall.e[1]", -1e6, 1e6, ""),
    positive_up_to("aero.stall.moment.a[0]", 1e6, ""),
    range("aero.stall.moment.a[1]", 0.0, 1e6, ""),
    positive_up_to("aero.stall.moment.sqrt_r[0]", 1e6, ""),
    range("aero.stall.moment.sqrt_r[1]", -1e6, 1e6, ""),
    range("aero.stall.moment.e[0]", -1e6, 1e6, ""),
    range("aero.stall.moment.e[1]", -1e6, 1e6, ""),
];

/// Every number of the case with its key, in the order of [`RANGES`].
pub fn numbers(c: &Case) -> Vec<(&'static str, f64)> {
    let w = &c.wing;
    let mut v = vec![("wing.span", w.span)];
    // The uniform section keys, where the wing has them (a station table has none).
    v.extend(
        [
            ("wing.chord", w.chord),
            ("wing.elastic_axis", w.elastic_axis),
            ("wing.cg_offset", w.cg_offset),
            ("wing.mass_per_length", w.mass_per_length),
            ("wing.torsional_inertia", w.torsional_inertia),
            ("wing.ei_flap", w.ei_flap),
            ("wing.ei_chord", w.ei_chord),
            ("wing.gj", w.gj),
        ]
        .into_iter()
        .filter_map(|(k, x)| x.map(|x| (k, x))),
    );
    if let Some(t) = &c.tip_body {
        v.extend([
            ("tip_body.mass", t.mass),
            ("tip_body.cg_offset", t.cg_offset),
            ("tip_body.pitch_inertia", t.pitch_inertia),
            ("tip_body.roll_inertia", t.roll_inertia),
            ("tip_body.yaw_inertia", t.yaw_inertia),
        ]);
    }
    let e = &c.environment;
    let (l, m, s) = (&c.aero.lift, &c.aero.moment, &c.aero.stall);
    v.extend([
        ("damping.bending", c.damping.bending),
        ("damping.torsion", c.damping.torsion),
        ("structure.coupling_scale", c.structure.coupling_scale),
        ("environment.air_density", e.air_density),
        ("environment.gravity", e.gravity),
        ("environment.root_angle_deg", e.root_angle_deg),
        ("aero.lift.a0", l.a0),
        ("aero.lift.s", l.s),
        ("aero.lift.k", l.k),
        ("aero.lift.lambda", l.lambda),
        ("aero.lift.alpha", l.alpha),
        ("aero.lift.sigma", l.sigma),
        ("aero.moment.a0", m.a0),
        ("aero.moment.s", m.s),
        ("aero.moment.k", m.k),
        ("aero.moment.lambda", m.lambda),
        ("aero.moment.alpha", m.alpha),
        ("aero.moment.sigma", m.sigma),
        ("aero.stall.angle_deg", s.angle_deg),
        ("aero.stall.lift_slope", s.lift_slope),
        ("aero.stall.moment_slope", s.moment_slope),
        (
            "aero.stall.onset_delay_semichords",
            s.onset_delay_semichords,
        ),
        ("aero.stall.filter_time_scale", s.filter_time_scale),
        ("aero.stall.a[0]", s.a[0]),
        ("aero.stall.a[1]", s.a[1]),
        ("aero.stall.sqrt_r[0]", s.sqrt_r[0]),
        ("aero.stall.sqrt_r[1]", s.sqrt_r[1]),
        ("aero.stall.e[0]", s.e[0]),
        ("aero.stall.e[1]", s.e[1]),
    ]);
    // The moment's laws only where the case gives them (else they are the lift's, checked).
    if let Some([a0, a2]) = s.moment.a {
        v.extend([
            ("aero.stall.moment.a[0]", a0),
            ("aero.stall.moment.a[1]", a2),
        ]);
    }
    if let Some([r0, r2]) = s.moment.sqrt_r {
        v.extend([
            ("aero.stall.moment.sqrt_r[0]", r0),
            ("aero.stall.moment.sqrt_r[1]", r2),
        ]);
    }
    if let Some([e0, e2]) = s.moment.e {
        v.extend([
            ("aero.stall.moment.e[0]", e0),
            ("aero.stall.moment.e[1]", e2),
        ]);
    }
    v
}

/// Very large or small numbers in exponent form (`1e308`, not 309 digits).
pub(super) fn short(v: f64) -> String {
    if v != 0.0 && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

pub(super) fn check_range(r: &KeyRange, v: f64) -> Result<(), CaseError> {
    let low_ok = if r.min_exclusive {
        v > r.min
    } else {
        v >= r.min
    };
    if v.is_finite() && low_ok && v <= r.max {
        return Ok(());
    }
    let unit = if r.unit.is_empty() {
        String::new()
    } else {
        format!(" {}", r.unit)
    };
    let open = if r.min_exclusive { "(" } else { "[" };
    Err(invalid(
        r.key,
        short(v),
        &format!(
            "must lie in {open}{}, {}]{unit}",
            short(r.min),
            short(r.max)
        ),
    ))
}

/// Physical sense of every value (spec §8): each number within its documented range
/// ([`RANGES`]), then the relations between them.
pub fn validate(c: &Case) -> Result<(), CaseError> {
    validate_from(c, None, None)
}

/// [`validate`], with the polar's faults reported against the file its rows came from.
pub(super) fn validate_from(
    c: &Case,
    polar_source: Option<&PolarSource>,
    station_source: Option<&stations::StationSource>,
) -> Result<(), CaseError> {
    if c.name.trim().is_empty() {
        return Err(invalid("name", "\"\"", "must not be empty"));
    }
    for (key, v) in numbers(c) {
        let r = RANGES
            .iter()
            .find(|r| r.key == key)
            .expect("every number key has a documented range");
        check_range(r, v)?;
    }
    let w = &c.wing;
    stations::check_exclusive(w)?;
    if w.stations.is_empty() {
        let (cg, ea) = (w.cg_offset.unwrap_or(0.0), w.elastic_axis.unwrap_or(0.0));
        let (chord, m) = (w.chord.unwrap_or(0.0), w.mass_per_length.unwrap_or(0.0));
        let i_ea = w.torsional_inertia.unwrap_or(0.0);
        within(
            "wing.cg_offset",
            cg,
            -ea,
            1.0 - ea,
            "puts the section c.g. outside the chord (it is x_cg − x_ea as a chord fraction)",
        )?;
        if i_ea <= m * (cg * chord).powi(2) {
            return Err(invalid(
                "wing.torsional_inertia",
                i_ea,
                "must exceed m d² (inertia about the EA includes the c.g. offset); the mass matrix would not be positive definite",
            ));
        }
    } else {
        stations::check_rows(w.span, &w.stations).map_err(|f| {
            match station_source.filter(|src| stations::same_rows(&src.table.rows, &w.stations)) {
                Some(src) => src.error(&f),
                None => stations::inline_error(&w.stations, &f),
            }
        })?;
    }
    validate_point_masses(c)?;
    validate_loads(c)?;
    count("modes.flap", c.modes.flap, MAX_MODES)?;
    count("modes.chord", c.modes.chord, MAX_MODES)?;
    count("modes.torsion", c.modes.torsion, MAX_MODES)?;
    count("aero.strips", c.aero.strips, MAX_STRIPS)?;
    validate_lag(c)?;
    for (name, o) in [("aero.lift", &c.aero.lift), ("aero.moment", &c.aero.moment)] {
        // The lift's (λ, α) define its lag only with the ONERA one pole (spec §4.5a).
        if name == "aero.lift" && c.aero.lag != AttachedLag::Onera {
            continue;
        }
        // Spec §4.5: with λ = 0 the lag part is algebraic and a steady state needs α = 1.
        if o.lambda == 0.0 && o.a0 != 0.0 && (o.alpha - 1.0).abs() > 1e-12 {
            return Err(invalid(
                &format!("{name}.alpha"),
                o.alpha,
                "must be 1 when lambda = 0 and a0 ≠ 0 (otherwise the steady coefficient is α·a0·α, spec §4.5)",
            ));
        }
    }
    validate_polar(c, polar_source)?;
    validate_angle_point(c)?;
    if let Some(a) = &c.analysis {
        validate_analysis(a)?;
    }
    Ok(())
}

/// A tabulated polar: sorted, finite, attached (ΔC = 0 within the tolerance) from α = 0 to
/// its first stall angle, a lift loss beyond ([`polar::attached_band`] says which row).
pub(super) fn validate_polar(c: &Case, source: Option<&PolarSource>) -> Result<(), CaseError> {
    let s = &c.aero.stall;
    if let Some(t) = s.polar_tolerance {
        if !(t.is_finite() && (0.0..=1.0).contains(&t)) {
            return Err(invalid(
                POLAR_TOLERANCE_KEY,
                crate::output::number(t),
                "must lie in [0, 1] (coefficient units)",
            ));
        }
    }
    if s.polar.is_empty() || s.model != StallModel::Onera {
        return Ok(());
    }
    if s.onset_delay_semichords != 0.0 {
        return Err(invalid(
            "aero.stall.onset_delay_semichords",
            s.onset_delay_semichords,
            "must be 0 with a tabulated polar (aero.stall.polar): the onset delay of spec §4.7 \
             is defined for the single breakpoint only",
        ));
    }
    polar::attached_band(
        &s.polar,
        [c.aero.lift.a0, c.aero.moment.a0],
        s.symmetric,
        s.polar_tolerance(),
    )
    .map(|_| ())
    .map_err(|e| {
        if let Some(source) = source.filter(|src| src.table.rows == s.polar) {
            return source.error(&e);
        }
        let n = crate::output::number;
        let value = match e.row.and_then(|r| s.polar.get(r)) {
            Some(r) => format!("[{}, {}, {}]", n(r[0]), n(r[1]), n(r[2])),
            None => format!("{} rows", s.polar.len()),
        };
        invalid(POLAR_KEY, value, &e.to_string())
    })
}

/// Whether the stall deficit's α differs from the α of `aero.angle_reference` by a pitch-rate
/// term (the deficit is evaluated at another chord point).
pub fn stall_angle_moves(c: &Case) -> bool {
    match c.aero.stall.angle_point {
        AnglePoint::AngleReference => false,
        AnglePoint::QuarterChord => c.aero.angle_reference != AngleReference::QuarterChord,
        AnglePoint::ThreeQuarterChord => true,
    }
}

/// The onset gate (spec §4.7) watches the α the model integrates; with the deficit at another
/// chord point its entry time would be the wrong angle's, so the two are not combined.
pub(super) fn validate_angle_point(c: &Case) -> Result<(), CaseError> {
    let s = &c.aero.stall;
    if s.model == StallModel::Onera && s.onset_delay_semichords != 0.0 && stall_angle_moves(c) {
        return Err(invalid(
            "aero.stall.onset_delay_semichords",
            s.onset_delay_semichords,
            "must be 0 when aero.stall.angle_point puts the stall deficit at another chord point \
             than aero.angle_reference: the onset gate of spec §4.7 watches the reference α",
        ));
    }
    Ok(())
}

/// Each range: finite, positive start, end not below the start, positive step, bounded count.
pub(super) fn validate_analysis(a: &Analysis) -> Result<(), CaseError> {
    let grids = [
        ("analysis.static_speeds", a.static_speeds),
        ("analysis.flutter_speeds", a.flutter_speeds),
        ("analysis.march_speeds", a.march_speeds),
    ];
    for (key, range) in grids {
        let Some([start, end, step]) = range else {
            continue;
        };
        let shown = format!("[{start}, {end}, {step}]");
        if ![start, end, step].iter().all(|v| v.is_finite()) {
            return Err(invalid(key, shown, "must be three finite numbers"));
        }
        if start <= 0.0 || end < start || step <= 0.0 {
            return Err(invalid(
                key,
                shown,
                "must be [start, end, step] with 0 < start ≤ end and step > 0 (m/s)",
            ));
        }
        if (end - start) / step > 100_000.0 {
            return Err(invalid(key, shown, "has more than 100000 speeds"));
        }
    }
    if let Some([lo, hi]) = a.hb_speeds {
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo) {
            return Err(invalid(
                "analysis.hb_speeds",
                format!("[{lo}, {hi}]"),
                "must be [low, high] with 0 < low < high (m/s)",
            ));
        }
    }
    Ok(())
}

/// Each point mass on the span, its mass positive, its inertias not negative, all within the
/// tip body's ranges (docs/reliability.md).
pub(super) fn validate_point_masses(c: &Case) -> Result<(), CaseError> {
    let span = c.wing.span;
    for (i, p) in c.point_masses.iter().enumerate() {
        let at = |k: &str| format!("point_masses[{}].{k}", i + 1);
        // A body at the tip may sit a hair beyond it (published tables round y differently
        // from the span): within the station tolerance it is at the tip.
        within(
            &at("y"),
            p.y,
            0.0,
            span * (1.0 + stations::SPAN_TOLERANCE),
            &format!("must lie on the span, in [0, {}] m", short(span)),
        )?;
        for (k, v) in [
            ("mass", p.mass),
            ("cg_offset", p.cg_offset),
            ("pitch_inertia", p.pitch_inertia),
            ("roll_inertia", p.roll_inertia),
            ("yaw_inertia", p.yaw_inertia),
        ] {
            let r = RANGES
                .iter()
                .find(|r| r.key == format!("tip_body.{k}"))
                .expect("the tip body's keys have ranges");
            check_range(r, v).map_err(|e| match e {
                CaseError::Invalid { value, reason, .. } => CaseError::Invalid {
                    key: at(k),
                    value,
                    reason,
                },
                other => other,
            })?;
        }
    }
    Ok(())
}

/// Largest static force (N) and moment (N·m) a load may give: far beyond any wing's, well
/// inside the numerics.
pub const MAX_LOAD: f64 = 1e9;

/// Each load on the span, its components finite and bounded by [`MAX_LOAD`].
pub(super) fn validate_loads(c: &Case) -> Result<(), CaseError> {
    let span = c.wing.span;
    for (i, l) in c.loads.iter().enumerate() {
        let at = |k: &str| format!("loads[{}].{k}", i + 1);
        within(
            &at("y"),
            l.y,
            0.0,
            span,
            &format!("must lie on the span, in [0, {}] m", short(span)),
        )?;
        for (k, v, unit) in [
            ("flap_force", l.flap_force, "N"),
            ("chord_force", l.chord_force, "N"),
            ("twist_moment", l.twist_moment, "N·m"),
            ("flap_moment", l.flap_moment, "N·m"),
            ("chord_moment", l.chord_moment, "N·m"),
        ] {
            within(
                &at(k),
                v,
                -MAX_LOAD,
                MAX_LOAD,
                &format!(
                    "must lie in [-{}, {}] {unit}",
                    short(MAX_LOAD),
                    short(MAX_LOAD)
                ),
            )?;
        }
    }
    Ok(())
}
