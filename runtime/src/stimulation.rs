//! Muscle stimulation profiles of the walking simulation (thesis 6.2.1): each muscle's
//! `STIM(t)` is given by three numbers, onset time, offset time and amplitude, repeated every
//! cycle (a stride). The left side repeats the right side half a cycle later ("identical to,
//! but 50 % out of phase with"): [`StimulationProfile::mirrored`].
//!
//! Times are in seconds within the cycle, `0 ≤ t < period`. The stimulation is on from onset
//! to offset; when the offset is earlier than the onset the pulse wraps around the end of the
//! cycle. `onset == offset` is never on; `offset − onset ≥ period` is always on.
//!
//! The thesis's profiles are rectangular. For integrators that prefer smooth inputs, a
//! profile may have `ramp > 0`: the stimulation then rises from 0 to the amplitude over
//! `[onset, onset + ramp]` and falls back over `[offset, offset + ramp]` along the smoothstep
//! `3s² − 2s³`, so the pulse is C¹ and, when its duration is at least the ramp, keeps its area
//! (`amplitude · duration`).
//!
//! [`parse_csv`] reads a table of named profiles (`muscle,onset_s,offset_s,amplitude`).
//! [`PiecewiseLinearProfile`] is the richer form (K nodes per cycle, linear between), read by
//! [`parse_piecewise_linear`]; [`parse_table`] reads a file in either form, telling them apart
//! by the header.

use thiserror::Error;

/// The thesis's stride (cycle) period (s): one step is 1.30 m / 1.17 m/s / 2 = 0.56 s, and a
/// stride two steps (6.2.1). The simulation covers 1.68 s, three steps, from right toe-off.
pub const THESIS_STRIDE: f64 = 1.12;

/// One muscle's periodic stimulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StimulationProfile {
    /// Onset within the cycle (s).
    pub onset: f64,
    /// Offset within the cycle (s).
    pub offset: f64,
    /// Amplitude, in `[0, 1]` (values outside are clamped when evaluated).
    pub amplitude: f64,
    /// Cycle period (s), > 0.
    pub period: f64,
    /// Width of the smooth edges (s); 0 for the thesis's rectangular pulse.
    pub ramp: f64,
}

/// `x.rem_euclid(p)` for `p > 0`, bit for bit, without the libm `fmod` call when
/// `|x| < 2p` (a walking simulation's times against its stride: 90 muscles ask at every
/// derivative, and `fmod` was 2 % of a walk's CPU time, the profile's arithmetic around it 5 %).
///
/// `f64::rem_euclid` is `r = x % p; if r < 0 { r + p } else { r }`. The remainder `x % p` is
/// exact; for `|x| < p` it is `x` itself, and for `p ≤ |x| < 2p` it is `±(|x| − p)`, which is
/// exact by Sterbenz's lemma (`p/2 ≤ |x| ≤ 2p`); anything else (and NaN, ±∞) goes to `%`. The
/// correction is the same expression, so every result has the bits of `rem_euclid`'s
/// (tested over random and edge values).
#[inline]
pub fn periodic_remainder(x: f64, p: f64) -> f64 {
    let a = x.abs();
    let r = if a < p {
        x
    } else if a < 2.0 * p {
        (a - p).copysign(x)
    } else {
        x % p
    };
    if r < 0.0 {
        r + p
    } else {
        r
    }
}

impl StimulationProfile {
    /// A rectangular profile (no ramp).
    pub fn new(onset: f64, offset: f64, amplitude: f64, period: f64) -> Self {
        StimulationProfile {
            onset,
            offset,
            amplitude,
            period,
            ramp: 0.0,
        }
    }

    /// Time the stimulation is on per cycle (s), in `[0, period]`.
    pub fn duration(&self) -> f64 {
        let d = self.offset - self.onset;
        if d >= self.period {
            self.period
        } else if d < 0.0 {
            periodic_remainder(d, self.period)
        } else {
            d
        }
    }

    /// The same profile half a cycle later: the left side's profile for a right-side one.
    pub fn mirrored(&self) -> Self {
        let half = 0.5 * self.period;
        StimulationProfile {
            onset: (self.onset + half).rem_euclid(self.period),
            offset: (self.offset + half).rem_euclid(self.period),
            ..*self
        }
    }

    /// The profile with its per-profile work done once ([`PreparedProfile`]): the period
    /// check, the amplitude clamp and the choice of constant, ramped or rectangular pulse,
    /// none of which depends on `t`.
    pub fn prepared(&self) -> PreparedProfile {
        if !self.period.is_finite() || self.period <= 0.0 {
            return PreparedProfile::Off;
        }
        let amplitude = if self.amplitude.is_nan() {
            0.0
        } else {
            self.amplitude.clamp(0.0, 1.0)
        };
        let duration = self.duration();
        if duration >= self.period {
            return PreparedProfile::Constant(amplitude);
        }
        if self.ramp > 0.0 {
            return PreparedProfile::Ramped {
                onset: self.onset,
                period: self.period,
                duration,
                amplitude,
                ramp: self.ramp.min(0.5 * self.period),
            };
        }
        PreparedProfile::Pulse {
            onset: self.onset,
            period: self.period,
            duration,
            amplitude,
        }
    }

    /// `STIM(t)` in `[0, 1]` at time `t` (s; any real `t`, the profile repeats). Zero for a
    /// non-positive or non-finite period, and at a non-finite `t`. A simulation evaluates
    /// the [`PreparedProfile`] instead, which skips the per-profile part of this.
    pub fn stim(&self, t: f64) -> f64 {
        if !t.is_finite() {
            return 0.0;
        }
        self.prepared().stim(t)
    }
}

/// A [`StimulationProfile`] with what its evaluation derives from the profile alone (the
/// clamped amplitude, the time on per cycle, which branch applies) worked out once:
/// [`PreparedProfile::stim`] returns [`StimulationProfile::stim`]'s values bit for bit at
/// every finite `t`. A walking simulation asks all 90 muscles at every derivative
/// evaluation; the profile-by-profile checks were 7 % of its instructions (BENCHMARKS.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PreparedProfile {
    /// No stimulation (a non-positive or non-finite period).
    Off,
    /// On for the whole cycle at this amplitude.
    Constant(f64),
    /// The thesis's rectangular pulse (no ramp).
    Pulse {
        onset: f64,
        period: f64,
        /// Time on per cycle, in `[0, period)`.
        duration: f64,
        amplitude: f64,
    },
    /// With smoothstep edges of width `ramp` (in `(0, period / 2]`).
    Ramped {
        onset: f64,
        period: f64,
        duration: f64,
        amplitude: f64,
        ramp: f64,
    },
}

impl PreparedProfile {
    /// `STIM(t)` for a finite `t` (the caller handles non-finite times, where every profile
    /// gives 0).
    #[inline]
    pub fn stim(&self, t: f64) -> f64 {
        match *self {
            PreparedProfile::Off => 0.0,
            PreparedProfile::Constant(a) => a,
            PreparedProfile::Pulse {
                onset,
                period,
                duration,
                amplitude,
            } => {
                if periodic_remainder(t - onset, period) < duration {
                    amplitude
                } else {
                    0.0
                }
            }
            PreparedProfile::Ramped {
                onset,
                period,
                duration,
                amplitude,
                ramp,
            } => {
                // Time since the onset of this cycle's pulse, in [0, period); this cycle's
                // pulse and the tail of the previous one.
                let tau = periodic_remainder(t - onset, period);
                let shape = pulse(tau, duration, ramp).max(pulse(tau + period, duration, ramp));
                amplitude * shape
            }
        }
    }

    /// Append to `out` the times in `(t0, t1)` where this profile jumps: the onsets
    /// `onset + k·period` and offsets `onset + duration + k·period` of a rectangular pulse of
    /// non-zero amplitude and duration (to rounding: the jump of [`PreparedProfile::stim`]
    /// lies within a few ulps of each). A constant, an off and a smooth-edged profile are
    /// continuous.
    pub fn jumps(&self, t0: f64, t1: f64, out: &mut Vec<f64>) {
        let PreparedProfile::Pulse {
            onset,
            period,
            duration,
            amplitude,
        } = *self
        else {
            return;
        };
        if amplitude == 0.0
            || duration <= 0.0
            || !(t0.is_finite() && t1.is_finite() && t0 < t1 && onset.is_finite())
        {
            return;
        }
        for edge in [onset, onset + duration] {
            let mut k = ((t0 - edge) / period).floor();
            loop {
                let t = edge + k * period;
                if t >= t1 {
                    break;
                }
                if t > t0 {
                    out.push(t);
                }
                k += 1.0;
            }
        }
    }
}

/// A pulse starting at 0, on for `d`, with smoothstep edges of width `ramp > 0`, at `x ≥ 0`.
fn pulse(x: f64, d: f64, ramp: f64) -> f64 {
    edge(x, ramp) * (1.0 - edge(x - d, ramp))
}

/// `smoothstep(x / ramp)` for `ramp > 0`, bit for bit, without the division on the flat
/// parts: `x ≤ 0` gives a quotient `≤ 0` and `x ≥ ramp` one `≥ 1` (correctly rounded division
/// is monotonic and exact at 0 and 1), where smoothstep is 0 and 1. Only a muscle inside one
/// of its ramps divides; the others (nearly all of them at any instant of a walk) skip the
/// four divisions a profile's two pulses would cost. NaN takes the division, as before.
#[inline]
fn edge(x: f64, ramp: f64) -> f64 {
    if x <= 0.0 {
        0.0
    } else if x >= ramp {
        1.0
    } else {
        smoothstep(x / ramp)
    }
}

fn smoothstep(s: f64) -> f64 {
    if s <= 0.0 {
        0.0
    } else if s >= 1.0 {
        1.0
    } else {
        s * s * (3.0 - 2.0 * s)
    }
}

/// A profile with the name of its muscle, as read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedProfile {
    /// Muscle name.
    pub muscle: String,
    /// The profile.
    pub profile: StimulationProfile,
    /// 1-based line of the file it was read from (0 when it was not read from a file).
    pub line: usize,
}

/// A stimulation table that could not be read.
#[derive(Debug, Error, PartialEq)]
pub enum StimulationError {
    /// A line of the table is malformed.
    #[error("{source_name}:{line}: {message}")]
    Line {
        /// File (or other source) name, for the message.
        source_name: String,
        /// 1-based line number.
        line: usize,
        /// What was wrong and what was expected.
        message: String,
    },
    /// The cycle period is not a positive number.
    #[error("{source_name}: cycle period must be a positive number of seconds, got {period}")]
    Period {
        /// File name.
        source_name: String,
        /// The period given.
        period: f64,
    },
}

/// Parse a stimulation table: one profile per line, `muscle,onset_s,offset_s,amplitude`,
/// times in seconds within a cycle of `period` s. An optional header line starting with
/// `muscle`, blank lines and lines starting with `#` are skipped. Every profile gets the ramp
/// `ramp`. `source_name` names the file in error messages.
pub fn parse_csv(
    text: &str,
    source_name: &str,
    period: f64,
    ramp: f64,
) -> Result<Vec<NamedProfile>, StimulationError> {
    if !period.is_finite() || period <= 0.0 {
        return Err(StimulationError::Period {
            source_name: source_name.to_string(),
            period,
        });
    }
    let err = |line: usize, message: String| StimulationError::Line {
        source_name: source_name.to_string(),
        line,
        message,
    };
    let mut out: Vec<NamedProfile> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields[0].eq_ignore_ascii_case("muscle") {
            continue;
        }
        if fields.len() != 4 {
            return Err(err(
                line_no,
                format!(
                    "expected 4 comma-separated fields `muscle,onset_s,offset_s,amplitude`, found {}",
                    fields.len()
                ),
            ));
        }
        let muscle = fields[0];
        if muscle.is_empty() {
            return Err(err(line_no, "empty muscle name".to_string()));
        }
        if let Some(first) = out.iter().find(|p| p.muscle == muscle) {
            return Err(err(
                line_no,
                format!(
                    "muscle `{muscle}` listed twice (first on line {}); expected one line per muscle",
                    first.line
                ),
            ));
        }
        let number = |col: usize, what: &str| -> Result<f64, StimulationError> {
            match fields[col].parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(err(
                    line_no,
                    format!(
                        "{what} of `{muscle}`: expected a number, found `{}`",
                        fields[col]
                    ),
                )),
            }
        };
        let onset = number(1, "onset_s")?;
        let offset = number(2, "offset_s")?;
        let amplitude = number(3, "amplitude")?;
        for (what, t) in [("onset_s", onset), ("offset_s", offset)] {
            if !(0.0..=period).contains(&t) {
                return Err(err(
                    line_no,
                    format!("{what} of `{muscle}` is {t} s; expected a time within the cycle, 0 to {period} s"),
                ));
            }
        }
        if !(0.0..=1.0).contains(&amplitude) {
            return Err(err(
                line_no,
                format!("amplitude of `{muscle}` is {amplitude}; expected 0 to 1"),
            ));
        }
        out.push(NamedProfile {
            line: line_no,
            muscle: muscle.to_string(),
            profile: StimulationProfile {
                onset,
                offset,
                amplitude,
                period,
                ramp,
            },
        });
    }
    Ok(out)
}

/// One muscle's periodic piecewise-linear stimulation, the richer parametrisation of the
/// walking optimisation: `K` node values spaced evenly over the cycle, node `k` at time
/// `phase + k · period / K`, joined by straight lines, the last joined to the first of the
/// next cycle. With `K` nodes it can represent two bursts, ramps and a tonic level, which the
/// thesis's one rectangular pulse cannot (its own main limitation, 6.4).
#[derive(Clone, Debug, PartialEq)]
pub struct PiecewiseLinearProfile {
    /// Node values, in `[0, 1]` (values outside are clamped when evaluated); at least one.
    pub nodes: Vec<f64>,
    /// Cycle period (s), > 0.
    pub period: f64,
    /// Time of node 0 within the cycle (s): 0 for a profile read from a file, half a period
    /// for a mirrored one.
    pub phase: f64,
}

impl PiecewiseLinearProfile {
    /// Nodes from time 0.
    pub fn new(nodes: Vec<f64>, period: f64) -> Self {
        PiecewiseLinearProfile {
            nodes,
            period,
            phase: 0.0,
        }
    }

    /// The same profile half a cycle later (the left side of a right-side profile).
    pub fn mirrored(&self) -> Self {
        PiecewiseLinearProfile {
            nodes: self.nodes.clone(),
            period: self.period,
            phase: (self.phase + 0.5 * self.period).rem_euclid(self.period),
        }
    }

    /// `STIM(t)` in `[0, 1]` at any real `t`; zero for a bad period or no nodes.
    pub fn stim(&self, t: f64) -> f64 {
        let k = self.nodes.len();
        if k == 0 || !self.period.is_finite() || self.period <= 0.0 || !t.is_finite() {
            return 0.0;
        }
        let s = periodic_remainder((t - self.phase) / self.period, 1.0) * k as f64;
        let i = (s.floor() as usize).min(k - 1);
        let w = s - i as f64;
        let clamp = |v: f64| if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
        let (a, b) = (clamp(self.nodes[i]), clamp(self.nodes[(i + 1) % k]));
        a + w * (b - a)
    }

    /// Mean stimulation over a cycle (the trapezoid rule is exact for the linear pieces).
    pub fn mean(&self) -> f64 {
        let k = self.nodes.len();
        if k == 0 {
            return 0.0;
        }
        self.nodes
            .iter()
            .map(|v| if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) })
            .sum::<f64>()
            / k as f64
    }
}

/// A piecewise-linear profile with the name of its muscle, as read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedPiecewiseLinear {
    pub muscle: String,
    pub profile: PiecewiseLinearProfile,
    /// 1-based line of the file (0 when not read from a file).
    pub line: usize,
}

/// A stimulation file's contents, in whichever of the two forms the file is in.
#[derive(Clone, Debug, PartialEq)]
pub enum StimulationTable {
    /// `muscle,onset_s,offset_s,amplitude` (the thesis's form; [`parse_csv`]).
    Profiles(Vec<NamedProfile>),
    /// `muscle,node_0,…,node_{K−1}` (periodic piecewise-linear; [`parse_piecewise_linear`]).
    PiecewiseLinear(Vec<NamedPiecewiseLinear>),
}

/// The header of a piecewise-linear stimulation file with `k` nodes.
pub fn piecewise_linear_header(k: usize) -> String {
    let mut h = String::from("muscle");
    for i in 0..k {
        h.push_str(&format!(",node_{i}"));
    }
    h
}

/// Reads a stimulation file in either form. The form is the header's: the first line that
/// is not blank or a `#` comment is, for the piecewise-linear form, `muscle,node_0,…,node_{K−1}`
/// (K ≥ 1 columns of nodes); anything else (`muscle,onset_s,offset_s,amplitude`, or no header)
/// is the thesis's form ([`parse_csv`]).
pub fn parse_table(
    text: &str,
    source_name: &str,
    period: f64,
    ramp: f64,
) -> Result<StimulationTable, StimulationError> {
    let first = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'));
    let pwl = first.is_some_and(|l| {
        let mut f = l.split(',').map(str::trim);
        f.next().is_some_and(|m| m.eq_ignore_ascii_case("muscle"))
            && f.next().is_some_and(|n| n.starts_with("node_"))
    });
    if pwl {
        parse_piecewise_linear(text, source_name, period).map(StimulationTable::PiecewiseLinear)
    } else {
        parse_csv(text, source_name, period, ramp).map(StimulationTable::Profiles)
    }
}

/// Parses the piecewise-linear form: a header `muscle,node_0,…,node_{K−1}`, then one line per
/// muscle with its K node values in `[0, 1]`; node `k` is at `k · period / K` s into the cycle.
/// Blank lines and `#` comments are skipped. Errors name the file, line and column.
pub fn parse_piecewise_linear(
    text: &str,
    source_name: &str,
    period: f64,
) -> Result<Vec<NamedPiecewiseLinear>, StimulationError> {
    if !period.is_finite() || period <= 0.0 {
        return Err(StimulationError::Period {
            source_name: source_name.to_string(),
            period,
        });
    }
    let err = |line: usize, column: usize, message: String| StimulationError::Line {
        source_name: source_name.to_string(),
        line,
        message: if column > 0 {
            format!("column {column}: {message}")
        } else {
            message
        },
    };
    let mut k = None;
    let mut out: Vec<NamedPiecewiseLinear> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        if raw.trim().is_empty() || raw.trim_start().starts_with('#') {
            continue;
        }
        // Fields with their 1-based character columns.
        let mut fields: Vec<(usize, &str)> = Vec::new();
        let mut start = 0;
        for part in raw.split(',') {
            let lead = part.len() - part.trim_start().len();
            fields.push((raw[..start + lead].chars().count() + 1, part.trim()));
            start += part.len() + 1;
        }
        let Some(k) = k else {
            for (j, (col, name)) in fields.iter().enumerate().skip(1) {
                let want = format!("node_{}", j - 1);
                if *name != want {
                    return Err(err(
                        line_no,
                        *col,
                        format!("header: expected `{want}`, found `{name}` (the header is `muscle,node_0,…,node_{{K−1}}`)"),
                    ));
                }
            }
            if fields.len() < 2 {
                return Err(err(
                    line_no,
                    0,
                    "header: expected at least one node column".into(),
                ));
            }
            k = Some(fields.len() - 1);
            continue;
        };
        if fields.len() != k + 1 {
            return Err(err(
                line_no,
                0,
                format!(
                    "expected {} comma-separated fields (a muscle and {k} nodes, as the header says), found {}",
                    k + 1,
                    fields.len()
                ),
            ));
        }
        let (col, muscle) = fields[0];
        if muscle.is_empty() {
            return Err(err(line_no, col, "empty muscle name".into()));
        }
        if let Some(first) = out.iter().find(|p| p.muscle == muscle) {
            return Err(err(
                line_no,
                col,
                format!(
                    "muscle `{muscle}` listed twice (first on line {}); expected one line per muscle",
                    first.line
                ),
            ));
        }
        let mut nodes = Vec::with_capacity(k);
        for (j, (col, field)) in fields.iter().enumerate().skip(1) {
            match field.parse::<f64>() {
                Ok(v) if (0.0..=1.0).contains(&v) => nodes.push(v),
                _ => {
                    return Err(err(
                        line_no,
                        *col,
                        format!(
                            "node_{} of `{muscle}`: expected a number from 0 to 1, found `{field}`",
                            j - 1
                        ),
                    ))
                }
            }
        }
        out.push(NamedPiecewiseLinear {
            muscle: muscle.to_string(),
            profile: PiecewiseLinearProfile::new(nodes, period),
            line: line_no,
        });
    }
    if k.is_none() {
        return Err(err(
            0,
            0,
            "no header; expected `muscle,node_0,…,node_{K−1}`".into(),
        ));
    }
    Ok(out)
}

/// The names among `candidates` closest to `name`, for "did you mean" messages: those within
/// an edit distance (ignoring case) of a third of the name's length (at least 2), nearest
/// first, at most five; or else those sharing the first four characters.
pub fn close_names<'c>(name: &str, candidates: &[&'c str]) -> Vec<&'c str> {
    let lower = name.to_lowercase();
    let limit = (name.chars().count() / 3).max(2);
    let mut scored: Vec<(usize, &str)> = candidates
        .iter()
        .map(|c| (edit_distance(&lower, &c.to_lowercase()), *c))
        .filter(|(d, _)| *d <= limit)
        .collect();
    scored.sort();
    let mut close: Vec<&str> = scored.into_iter().take(5).map(|(_, c)| c).collect();
    if close.is_empty() {
        let prefix: String = lower.chars().take(4).collect();
        close = candidates
            .iter()
            .filter(|c| c.to_lowercase().starts_with(&prefix))
            .take(5)
            .copied()
            .collect();
    }
    close
}

/// Levenshtein distance between `a` and `b` (in characters).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut previous: Vec<usize> = (0..=b.len()).collect();
    let mut current = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        current[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitution = previous[j] + usize::from(ca != *cb);
            current[j + 1] = substitution.min(previous[j + 1] + 1).min(current[j] + 1);
        }
        std::mem::swap(&mut previous, &mut current);
    }
    previous[b.len()]
}

#[cfg(test)]
mod remainder_tests {
    use super::periodic_remainder;
    use proptest::prelude::*;

    fn same(x: f64, p: f64) {
        let (a, b) = (periodic_remainder(x, p), x.rem_euclid(p));
        assert!(
            a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
            "x = {x:e}, p = {p:e}: {a:e} against rem_euclid's {b:e}"
        );
    }

    #[test]
    fn edges_have_rem_euclids_bits() {
        for p in [1.12, 1.0, 0.56, 3.0e-300, 1.0e300, f64::MAX, 5e-324] {
            for x in [
                0.0,
                -0.0,
                p,
                -p,
                2.0 * p,
                -2.0 * p,
                p * (1.0 - f64::EPSILON),
                -p * (1.0 - f64::EPSILON),
                p * (1.0 + f64::EPSILON),
                -p * (1.0 + f64::EPSILON),
                2.0 * p * (1.0 - f64::EPSILON),
                -2.0 * p * (1.0 - f64::EPSILON),
                1e-320,
                -1e-320,
                f64::MAX,
                f64::MIN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NAN,
            ] {
                same(x, p);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn random_values_have_rem_euclids_bits(x in -10.0f64..10.0, p in 0.01f64..3.0) {
            same(x, p);
            same(x * 1e-3, p);
            same(x * 1e3, p);
        }

        #[test]
        fn any_bits_have_rem_euclids_bits(x in any::<f64>(), p in 1e-300f64..1e300) {
            same(x, p);
        }
    }
}

#[cfg(test)]
mod edge_tests {
    use super::{edge, smoothstep};
    use proptest::prelude::*;

    fn same(x: f64, ramp: f64) {
        let (a, b) = (edge(x, ramp), smoothstep(x / ramp));
        assert!(
            a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
            "x = {x:e}, ramp = {ramp:e}: {a:e} against smoothstep(x / ramp) = {b:e}"
        );
    }

    #[test]
    fn edges_have_the_quotients_bits() {
        for ramp in [0.02, 0.01, 1.0, 0.56, 3.0e-300, 1.0e300, f64::MAX, 5e-324] {
            let near = |k: f64| [k * (1.0 - f64::EPSILON), k, k * (1.0 + f64::EPSILON)];
            let mut xs = vec![0.0, -0.0, 1e-320, -1e-320, f64::MAX, f64::MIN];
            xs.extend([f64::INFINITY, f64::NEG_INFINITY, f64::NAN]);
            xs.extend(near(ramp));
            xs.extend(near(0.5 * ramp));
            xs.extend(near(-ramp));
            xs.extend(near(f64::MIN_POSITIVE));
            for x in xs {
                same(x, ramp);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn random_values_have_the_quotients_bits(x in -2.0f64..2.0, ramp in 1e-4f64..1.0) {
            same(x, ramp);
            same(x * ramp, ramp);
            same(ramp * (1.0 - x * 1e-15), ramp);
        }

        #[test]
        fn any_bits_have_the_quotients_bits(x in any::<f64>(), ramp in 1e-300f64..1e300) {
            same(x, ramp);
        }
    }
}

#[cfg(test)]
mod prepared_tests {
    use super::StimulationProfile;
    use proptest::prelude::*;

    /// `jumps` lists exactly the times where `stim` changes: it differs just before and just
    /// after each, and is constant between consecutive ones.
    fn jumps_are_where_stim_changes(p: StimulationProfile, t0: f64, t1: f64) {
        let prepared = p.prepared();
        let mut jumps = Vec::new();
        prepared.jumps(t0, t1, &mut jumps);
        jumps.sort_by(f64::total_cmp);
        let eps = 1e-9;
        for &j in &jumps {
            assert!(t0 < j && j < t1, "{p:?}: jump {j} outside ({t0}, {t1})");
            assert_ne!(p.stim(j - eps), p.stim(j + eps), "{p:?}: no jump at {j}");
        }
        let mut edges = vec![t0];
        edges.extend(&jumps);
        edges.push(t1);
        for w in edges.windows(2) {
            if w[1] - w[0] < 4.0 * eps {
                continue;
            }
            let first = p.stim(w[0] + eps);
            for k in 1..8 {
                let t = w[0] + eps + (w[1] - w[0] - 2.0 * eps) * k as f64 / 8.0;
                assert_eq!(
                    p.stim(t),
                    first,
                    "{p:?}: a change at {t} between jumps {w:?}"
                );
            }
        }
    }

    #[test]
    fn constant_off_and_smooth_profiles_have_no_jumps() {
        let base = StimulationProfile {
            onset: 0.1,
            offset: 0.4,
            amplitude: 0.5,
            period: 1.12,
            ramp: 0.0,
        };
        for p in [
            StimulationProfile {
                amplitude: 0.0,
                ..base
            },
            StimulationProfile { ramp: 0.02, ..base },
            StimulationProfile {
                period: 0.0,
                ..base
            },
            StimulationProfile {
                offset: 0.1,
                ..base
            },
        ] {
            let mut jumps = Vec::new();
            p.prepared().jumps(-1.0, 5.0, &mut jumps);
            assert!(jumps.is_empty(), "{p:?}: {jumps:?}");
        }
        let mut jumps = Vec::new();
        base.prepared().jumps(0.0, 2.3, &mut jumps);
        jumps.sort_by(f64::total_cmp);
        let expected = [0.1, 0.4, 0.1 + 1.12, 0.4 + 1.12];
        assert_eq!(jumps.len(), expected.len(), "{jumps:?}");
        for (j, e) in jumps.iter().zip(expected) {
            assert!((j - e).abs() < 1e-12, "{jumps:?}");
        }
        base.prepared().jumps(1.0, f64::INFINITY, &mut jumps);
        assert_eq!(jumps.len(), 4, "an unbounded interval adds nothing");
    }

    /// `STIM(t)` from the module's definition, written without the prepared form: zero at a
    /// non-finite time or a non-positive or non-finite period; the amplitude clamped to
    /// `[0, 1]` (NaN to 0); always on when the time on per cycle (`offset − onset` modulo the
    /// period, or the period if `offset − onset ≥ period`) is the period; otherwise on from the
    /// onset for `(offset − onset) mod period` per cycle, rectangular, or with smoothstep edges
    /// `3s² − 2s³` of width `min(ramp, period/2)` starting at the onset and at the offset,
    /// this cycle's pulse taken with the previous cycle's tail.
    fn reference(p: StimulationProfile, t: f64) -> f64 {
        if !t.is_finite() || !p.period.is_finite() || p.period <= 0.0 {
            return 0.0;
        }
        let amplitude = if p.amplitude.is_nan() {
            0.0
        } else {
            p.amplitude.clamp(0.0, 1.0)
        };
        let d = p.offset - p.onset;
        let on_time = if d >= p.period {
            p.period
        } else {
            d.rem_euclid(p.period)
        };
        // On for the whole cycle, also when the remainder rounds to the period (an offset
        // a hair before the onset).
        if on_time >= p.period {
            return amplitude;
        }
        let since_onset = (t - p.onset).rem_euclid(p.period);
        // Rectangular unless the ramp is a positive number (NaN included).
        let ramped = p.ramp > 0.0;
        if !ramped {
            return if since_onset < on_time {
                amplitude
            } else {
                0.0
            };
        }
        let width = p.ramp.min(0.5 * p.period);
        let smooth = |x: f64| {
            let s = x / width;
            if s <= 0.0 {
                0.0
            } else if s >= 1.0 {
                1.0
            } else {
                s * s * (3.0 - 2.0 * s)
            }
        };
        let one_pulse = |x: f64| smooth(x) * (1.0 - smooth(x - on_time));
        amplitude * one_pulse(since_onset).max(one_pulse(since_onset + p.period))
    }

    /// The prepared profile, the profile's own `stim` and [`reference`] agree to the bit.
    fn same(p: StimulationProfile, t: f64) {
        let (a, b, r) = (p.prepared().stim(t), p.stim(t), reference(p, t));
        let bits = |x: f64, y: f64| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan());
        assert!(
            bits(a, b),
            "{p:?} at t = {t:e}: prepared {a:e} against {b:e}"
        );
        // The profile's `stim` gives 0 at a non-finite time; the prepared form leaves that
        // to its caller.
        if t.is_finite() {
            assert!(
                bits(b, r),
                "{p:?} at t = {t:e}: {b:e} against the definition's {r:e}"
            );
        }
    }

    #[test]
    fn special_profiles_have_the_profiles_bits() {
        let specials = [
            0.0,
            -0.0,
            1.12,
            0.56,
            -0.3,
            2.5,
            f64::NAN,
            f64::INFINITY,
            -1e-300,
        ];
        for onset in specials {
            for offset in specials {
                for amplitude in [0.0, 0.5, 1.0, 1.7, -0.2, f64::NAN] {
                    for period in [1.12, 0.0, -1.0, f64::NAN, f64::INFINITY] {
                        for ramp in [0.0, 0.02, 1.0, f64::NAN, -0.1] {
                            let p = StimulationProfile {
                                onset,
                                offset,
                                amplitude,
                                period,
                                ramp,
                            };
                            for t in [0.0, 0.3, 0.56, 1.119, 1.12, 1.8, -0.4, 1e9] {
                                same(p, t);
                            }
                        }
                    }
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn random_profiles_have_the_profiles_bits(
            onset in -0.5f64..1.5,
            offset in -0.5f64..1.5,
            amplitude in -0.2f64..1.2,
            period in 0.1f64..2.0,
            ramp in prop_oneof![Just(0.0), 0.0f64..0.2],
            t in -1.0f64..4.0,
        ) {
            let p = StimulationProfile { onset, offset, amplitude, period, ramp };
            same(p, t);
            same(p, onset);
            same(p, offset);
            same(p, t.round());
        }

        #[test]
        fn random_pulses_jump_where_listed(
            onset in 0.0f64..1.12,
            offset in 0.0f64..1.12,
            amplitude in 0.01f64..1.0,
            t0 in -1.0f64..2.0,
            length in 0.001f64..3.0,
        ) {
            let p = StimulationProfile { onset, offset, amplitude, period: 1.12, ramp: 0.0 };
            jumps_are_where_stim_changes(p, t0, t0 + length);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn close_names_are_near_misses() {
        let muscles = [
            "GMAXI_r", "GMAXS_r", "GMED_r", "VASL_r", "SOLEU_r", "GMAXI_l",
        ];
        assert_eq!(
            close_names("GMAX_r", &muscles),
            ["GMAXI_r", "GMAXS_r", "GMAXI_l", "GMED_r"]
        );
        assert_eq!(close_names("soleu_r", &muscles), ["SOLEU_r"]);
        assert_eq!(close_names("VASLATERALIS", &muscles), ["VASL_r"]);
        assert!(close_names("XYZ", &muscles).is_empty());
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    const STRIDE: f64 = THESIS_STRIDE;

    #[test]
    fn rectangular_pulse_and_wrap_around() {
        let p = StimulationProfile::new(0.2, 0.5, 0.7, STRIDE);
        assert_eq!(p.stim(0.1), 0.0);
        assert_eq!(p.stim(0.2), 0.7);
        assert_eq!(p.stim(0.49), 0.7);
        assert_eq!(p.stim(0.5), 0.0);
        // It repeats every cycle, also for negative times.
        assert_eq!(p.stim(0.3 + 2.0 * STRIDE), 0.7);
        assert_eq!(p.stim(0.3 - STRIDE), 0.7);
        // Offset before onset: on across the end of the cycle.
        let w = StimulationProfile::new(0.9, 0.1, 0.4, STRIDE);
        assert!((w.duration() - 0.32).abs() < 1e-12);
        for (t, on) in [
            (0.05, true),
            (0.95, true),
            (1.11, true),
            (0.1, false),
            (0.5, false),
        ] {
            assert_eq!(w.stim(t), if on { 0.4 } else { 0.0 }, "t={t}");
        }
        // Degenerate durations, clamped amplitude, bad period.
        assert_eq!(
            StimulationProfile::new(0.3, 0.3, 1.0, STRIDE).stim(0.3),
            0.0
        );
        let always = StimulationProfile::new(0.0, STRIDE, 1.0, STRIDE);
        assert!((0..100).all(|i| always.stim(i as f64 * 0.037) == 1.0));
        assert_eq!(
            StimulationProfile::new(0.0, 0.5, 3.0, STRIDE).stim(0.1),
            1.0
        );
        assert_eq!(StimulationProfile::new(0.0, 0.5, 1.0, 0.0).stim(0.1), 0.0);
    }

    #[test]
    fn mirrored_side_is_half_a_stride_later() {
        let right = [
            StimulationProfile::new(0.2, 0.5, 0.7, STRIDE),
            StimulationProfile::new(0.9, 0.1, 0.4, STRIDE),
            StimulationProfile {
                ramp: 0.02,
                ..StimulationProfile::new(0.7, 0.65, 0.3, STRIDE)
            },
        ];
        for r in right {
            let l = r.mirrored();
            assert!((l.duration() - r.duration()).abs() < 1e-12);
            for i in 0..500 {
                let t = i as f64 * 0.00731;
                let lt = l.stim(t + 0.5 * STRIDE);
                assert!((lt - r.stim(t)).abs() < 1e-12, "{r:?} t={t}");
            }
            // Mirroring twice is the identity (up to a whole period).
            let twice = l.mirrored();
            assert!((twice.onset - r.onset).abs() < 1e-12);
            assert!((twice.offset - r.offset).abs() < 1e-12);
        }
    }

    #[test]
    fn ramped_pulse_is_continuous_and_keeps_its_area() {
        for (onset, offset) in [(0.2, 0.5), (0.9, 0.1), (1.1, 1.05)] {
            let p = StimulationProfile {
                ramp: 0.03,
                ..StimulationProfile::new(onset, offset, 0.8, STRIDE)
            };
            let n = 112_000;
            let dt = STRIDE / n as f64;
            let mut area = 0.0;
            let mut prev = p.stim(0.0);
            for i in 0..n {
                let s = p.stim((i as f64 + 0.5) * dt);
                assert!((0.0..=0.8).contains(&s));
                // Smoothstep slope is at most 1.5·amplitude/ramp.
                assert!((s - prev).abs() <= 1.5 * 0.8 / 0.03 * dt * 1.01 + 1e-12);
                prev = s;
                area += s * dt;
            }
            assert!(
                (area - 0.8 * p.duration()).abs() < 1e-6,
                "{onset}-{offset}: {area}"
            );
        }
    }

    #[test]
    fn piecewise_linear_interpolates_wraps_and_mirrors() {
        let p = PiecewiseLinearProfile::new(vec![0.0, 0.4, 0.8, 0.2], 1.0);
        for (t, want) in [
            (0.0, 0.0),
            (0.125, 0.2),
            (0.25, 0.4),
            (0.5, 0.8),
            (0.625, 0.5),
            (0.875, 0.1),
            (1.25, 0.4),
            (-0.75, 0.4),
        ] {
            assert!((p.stim(t) - want).abs() < 1e-12, "t={t}: {}", p.stim(t));
        }
        assert!((p.mean() - 0.35).abs() < 1e-15);
        // Mirroring: the same values half a cycle later, for odd K too.
        for nodes in [vec![0.1, 0.9, 0.3, 0.5], vec![0.2, 0.7, 0.0]] {
            let r = PiecewiseLinearProfile::new(nodes, 1.12);
            let l = r.mirrored();
            for i in 0..300 {
                let t = i as f64 * 0.0137;
                assert!((l.stim(t + 0.56) - r.stim(t)).abs() < 1e-12);
            }
            assert!(l.mirrored().phase.abs() < 1e-12);
        }
    }

    #[test]
    fn piecewise_linear_table_and_its_errors() {
        let text =
            "# two muscles\nmuscle,node_0,node_1,node_2\nGMAXI_r, 0.1, 0.5,0.0\nVASL_r,0,1,0.25\n";
        let StimulationTable::PiecewiseLinear(t) = parse_table(text, "s.csv", 1.12, 0.0).unwrap()
        else {
            panic!("expected the piecewise-linear form");
        };
        assert_eq!(t.len(), 2);
        assert_eq!(t[0].profile.nodes, [0.1, 0.5, 0.0]);
        assert_eq!(t[1].line, 4);
        // The thesis's form is still read by the same function.
        let old = "muscle,onset_s,offset_s,amplitude\nA,0,0.1,0.5\n";
        assert!(matches!(
            parse_table(old, "s", 1.12, 0.0).unwrap(),
            StimulationTable::Profiles(_)
        ));
        let bad = |text: &str| {
            parse_table(text, "s.csv", 1.12, 0.0)
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            bad("muscle,node_0,node_1\nA,0.1,x\n"),
            "s.csv:2: column 7: node_1 of `A`: expected a number from 0 to 1, found `x`"
        );
        assert_eq!(
            bad("muscle,node_0,node_2\n"),
            "s.csv:1: column 15: header: expected `node_1`, found `node_2` (the header is `muscle,node_0,…,node_{K−1}`)"
        );
        assert!(bad("muscle,node_0\nA,1.5\n").contains("s.csv:2: column 3: node_0 of `A`"));
        assert!(bad("muscle,node_0,node_1\nA,0.1\n").contains("expected 3 comma-separated"));
        assert!(bad("muscle,node_0\nA,0\nA,1\n").contains("listed twice"));
    }

    #[test]
    fn csv_table() {
        let text = "# right side\nmuscle,onset_s,offset_s,amplitude\nGMAXI, 0.0, 0.25, 0.6\n\nVASL,1.0,0.1,0.35\n";
        let t = parse_csv(text, "stim.csv", STRIDE, 0.0).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t[0].muscle, "GMAXI");
        assert_eq!(
            t[1].profile,
            StimulationProfile::new(1.0, 0.1, 0.35, STRIDE)
        );
        let bad = |text: &str| {
            parse_csv(text, "stim.csv", STRIDE, 0.0)
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            bad("GMAXI,0.1,0.2\n"),
            "stim.csv:1: expected 4 comma-separated fields `muscle,onset_s,offset_s,amplitude`, found 3"
        );
        assert!(bad("\nGMAXI,0.1,x,0.5")
            .starts_with("stim.csv:2: offset_s of `GMAXI`: expected a number"));
        assert!(bad("GMAXI,0.1,2.0,0.5").contains("expected a time within the cycle"));
        assert!(bad("GMAXI,0.1,0.2,1.5").contains("expected 0 to 1"));
        assert!(bad("A,0,0.1,0.5\nA,0,0.1,0.5").contains("listed twice"));
        assert!(parse_csv("", "s", 0.0, 0.0).is_err());
    }
}
