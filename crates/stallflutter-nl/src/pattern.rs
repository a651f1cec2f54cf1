//! Compass (pattern) search for a derivative-free minimum in a box (Kolda, Lewis & Torczon,
//! SIAM Review 45(3), 2003, §3): poll x ± Δᵢeᵢ for every coordinate, move to the best poll
//! point that decreases f, otherwise halve every Δᵢ. The polls of one iteration are handed to
//! the caller as one batch, so that it may evaluate them in parallel; the search itself is
//! sequential and deterministic (polls in a fixed order, ties to the first).

use std::fmt;

/// Settings of [`pattern_search`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PatternSettings {
    /// The search stops when every step is below this fraction of its initial value.
    pub min_step: f64,
    /// Largest number of objective evaluations (the start point excluded).
    pub max_evaluations: usize,
}

impl Default for PatternSettings {
    fn default() -> Self {
        PatternSettings {
            min_step: 1.0 / 16.0,
            max_evaluations: 60,
        }
    }
}

/// Why a pattern search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PatternStop {
    /// Every step fell below `min_step` of its initial value: converged to the step asked for.
    StepBelowMinimum,
    /// The next poll would have passed the evaluation budget `limit`.
    EvaluationLimit {
        /// The budget (objective evaluations).
        limit: usize,
    },
}

impl fmt::Display for PatternStop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PatternStop::StepBelowMinimum => write!(f, "step below the minimum"),
            PatternStop::EvaluationLimit { limit } => {
                write!(f, "evaluation limit ({limit}) reached")
            }
        }
    }
}

impl std::str::FromStr for PatternStop {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "step below the minimum" {
            return Ok(PatternStop::StepBelowMinimum);
        }
        s.strip_prefix("evaluation limit (")
            .and_then(|r| r.strip_suffix(") reached"))
            .and_then(|n| n.parse().ok())
            .map(|limit| PatternStop::EvaluationLimit { limit })
            .ok_or_else(|| format!("not a pattern-search stop reason: `{s}`"))
    }
}

/// Serialised as its text (the calibration's JSON has always carried the text).
#[cfg(feature = "serde")]
impl serde::Serialize for PatternStop {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for PatternStop {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = <String as serde::Deserialize>::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// Result of a pattern search.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PatternResult {
    /// Best point found and its value.
    pub x: Vec<f64>,
    /// f at `x`.
    pub f: f64,
    /// Objective evaluations (the start point excluded).
    pub evaluations: usize,
    /// Poll iterations made.
    pub iterations: usize,
    /// Why the search stopped.
    pub stop: PatternStop,
}

/// Minimise f over the box [lower, upper] from `x0` (with value `f0`) by compass search with
/// initial steps `step0` (a coordinate with step 0 is held). `evaluate` receives the poll
/// points of one iteration and returns their values in the same order; a non-finite value
/// counts as no decrease. The work is bounded by `settings.max_evaluations`.
pub fn pattern_search<F>(
    mut evaluate: F,
    x0: &[f64],
    f0: f64,
    lower: &[f64],
    upper: &[f64],
    step0: &[f64],
    settings: &PatternSettings,
) -> PatternResult
where
    F: FnMut(&[Vec<f64>]) -> Vec<f64>,
{
    let d = x0.len();
    let mut step: Vec<f64> = step0.to_vec();
    let mut x = x0.to_vec();
    let mut fx = f0;
    let mut evaluations = 0;
    let mut iterations = 0;
    let stop = loop {
        if (0..d).all(|i| step0[i] <= 0.0 || step[i] < settings.min_step * step0[i]) {
            break PatternStop::StepBelowMinimum;
        }
        let mut polls: Vec<Vec<f64>> = Vec::with_capacity(2 * d);
        for i in 0..d {
            for sign in [1.0, -1.0] {
                let mut y = x.clone();
                y[i] = (x[i] + sign * step[i]).clamp(lower[i], upper[i]);
                if y[i] != x[i] && !polls.contains(&y) {
                    polls.push(y);
                }
            }
        }
        if evaluations + polls.len() > settings.max_evaluations {
            break PatternStop::EvaluationLimit {
                limit: settings.max_evaluations,
            };
        }
        iterations += 1;
        evaluations += polls.len();
        let values = evaluate(&polls);
        let best = values
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(k, v)| (k, *v));
        match best {
            Some((k, v)) if v < fx => {
                x = polls[k].clone();
                fx = v;
            }
            _ => step.iter_mut().for_each(|s| *s *= 0.5),
        }
    };
    PatternResult {
        x,
        f: fx,
        evaluations,
        iterations,
        stop,
    }
}
