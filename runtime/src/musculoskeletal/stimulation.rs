//! Stimulation inputs of a simulation: `STIM(t)` for every muscle.

use crate::stimulation::{
    NamedPiecewiseLinear, NamedProfile, PiecewiseLinearProfile, PreparedProfile,
    StimulationProfile, StimulationTable,
};

/// A source of muscle stimulation: fills `STIM` (one value per muscle, in model order) at time
/// `t`. Values outside `[0, 1]` are clamped by the activation dynamics. Called once per
/// derivative evaluation, so implementations should not allocate.
pub trait Stimulation {
    /// Write `STIM(t)` of every muscle into `stim`.
    fn fill(&mut self, t: f64, stim: &mut [f64]);

    /// Append to `out` the times in `(t0, t1)` where some muscle's `STIM` jumps (none by
    /// default: a continuous source). The simulation stops its integrator there when asked
    /// to ([`crate::simulation::Settings::stop_at_breakpoints`]).
    fn breakpoints(&self, t0: f64, t1: f64, out: &mut Vec<f64>) {
        let _ = (t0, t1, out);
    }
}

impl<S: Stimulation + ?Sized> Stimulation for Box<S> {
    fn fill(&mut self, t: f64, stim: &mut [f64]) {
        (**self).fill(t, stim)
    }

    fn breakpoints(&self, t0: f64, t1: f64, out: &mut Vec<f64>) {
        (**self).breakpoints(t0, t1, out)
    }
}

/// The same constant stimulation for every muscle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstantStimulation(pub f64);

impl Stimulation for ConstantStimulation {
    fn fill(&mut self, _t: f64, stim: &mut [f64]) {
        stim.fill(self.0);
    }
}

/// Stimulation from a closure `f(t, stim)`.
pub struct FnStimulation<F>(pub F);

impl<F: FnMut(f64, &mut [f64])> Stimulation for FnStimulation<F> {
    fn fill(&mut self, t: f64, stim: &mut [f64]) {
        (self.0)(t, stim)
    }
}

/// One periodic [`StimulationProfile`] per muscle; `None` means no stimulation.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileStimulation {
    /// In model muscle order.
    profiles: Vec<Option<StimulationProfile>>,
    /// The same, prepared for evaluation ([`StimulationProfile::prepared`]).
    prepared: Vec<PreparedProfile>,
}

/// A stimulation table that does not fit the model's muscles.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ProfileMatchError {
    /// The table names a muscle the model does not have; `close` are the model's muscles
    /// with similar names ([`crate::stimulation::close_names`]).
    #[error(
        "{source_name}{}: model `{model}` has no muscle `{muscle}`; {}",
        line_note(*.line),
        close_note(.close, *.n_muscles)
    )]
    UnknownMuscle {
        source_name: String,
        /// 1-based line of the table (0: unknown).
        line: usize,
        model: String,
        muscle: String,
        close: Vec<String>,
        n_muscles: usize,
    },
    /// With mirroring, a left muscle is listed as well as its right counterpart.
    #[error(
        "{source_name}{}: `{left}` is listed, but it is also the mirror of the listed `{right}`; \
         list only the right side, or turn mirroring off",
        line_note(*.line)
    )]
    MirroredTwice {
        source_name: String,
        /// 1-based line of the left muscle (0: unknown).
        line: usize,
        left: String,
        right: String,
    },
}

fn line_note(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(":{line}")
    }
}

fn close_note(close: &[String], n_muscles: usize) -> String {
    if close.is_empty() {
        format!("expected one of its {n_muscles} muscle names (`nmsim list` shows them)")
    } else {
        format!(
            "expected one of its {n_muscles} muscle names, such as the close {} (`nmsim list` shows all)",
            close.join(", ")
        )
    }
}

/// The left-side name of a right-side muscle name: suffix `_r` → `_l` (`_R` → `_L`) or prefix
/// `r_` → `l_` (`R_` → `L_`). `None` for a name with no side marker.
pub fn left_counterpart(name: &str) -> Option<String> {
    for (right, left) in [("_r", "_l"), ("_R", "_L")] {
        if let Some(stem) = name.strip_suffix(right) {
            return Some(format!("{stem}{left}"));
        }
    }
    for (right, left) in [("r_", "l_"), ("R_", "L_")] {
        if let Some(stem) = name.strip_prefix(right) {
            return Some(format!("{left}{stem}"));
        }
    }
    None
}

impl ProfileStimulation {
    /// One profile per muscle, in model muscle order (`None`: no stimulation).
    pub fn new(profiles: Vec<Option<StimulationProfile>>) -> Self {
        let prepared = profiles
            .iter()
            .map(|p| p.map_or(PreparedProfile::Off, |p| p.prepared()))
            .collect();
        ProfileStimulation { profiles, prepared }
    }

    /// Every muscle with the same profile.
    pub fn uniform(n_muscle: usize, profile: StimulationProfile) -> Self {
        Self::new(vec![Some(profile); n_muscle])
    }

    /// The profiles, in model muscle order.
    pub fn profiles(&self) -> &[Option<StimulationProfile>] {
        &self.profiles
    }

    /// Match a table of named profiles (as from [`crate::stimulation::parse_csv`]) to the
    /// model's `muscles`. With `mirror`, a right-side muscle's profile also drives its left
    /// counterpart ([`left_counterpart`]) half a cycle later
    /// ([`StimulationProfile::mirrored`]), as in the thesis (6.2.1). Muscles the table does not
    /// cover get no stimulation. `source_name` and `model` name the table and the model in
    /// errors.
    pub fn from_named(
        muscles: &[&str],
        table: &[NamedProfile],
        mirror: bool,
        source_name: &str,
        model: &str,
    ) -> Result<Self, ProfileMatchError> {
        let entries: Vec<(&str, usize, StimulationProfile)> = table
            .iter()
            .map(|e| (e.muscle.as_str(), e.line, e.profile))
            .collect();
        let profiles = match_named(muscles, &entries, mirror, source_name, model, |p| {
            p.mirrored()
        })?;
        Ok(Self::new(profiles))
    }

    /// Number of muscles with a profile.
    pub fn n_stimulated(&self) -> usize {
        self.profiles.iter().filter(|p| p.is_some()).count()
    }
}

/// Matches named entries `(muscle, line, profile)` to the model's `muscles` in model order,
/// mirroring right-side entries onto their left counterparts with `mirrored` when `mirror`.
fn match_named<P: Clone>(
    muscles: &[&str],
    entries: &[(&str, usize, P)],
    mirror: bool,
    source_name: &str,
    model: &str,
    mirrored: impl Fn(&P) -> P,
) -> Result<Vec<Option<P>>, ProfileMatchError> {
    let mut profiles = vec![None; muscles.len()];
    let index = |name: &str| muscles.iter().position(|m| *m == name);
    for (muscle, line, profile) in entries {
        let Some(i) = index(muscle) else {
            return Err(ProfileMatchError::UnknownMuscle {
                source_name: source_name.to_string(),
                line: *line,
                model: model.to_string(),
                muscle: muscle.to_string(),
                close: crate::stimulation::close_names(muscle, muscles)
                    .into_iter()
                    .map(str::to_string)
                    .collect(),
                n_muscles: muscles.len(),
            });
        };
        profiles[i] = Some(profile.clone());
    }
    if mirror {
        for (muscle, _, profile) in entries {
            let Some(left) = left_counterpart(muscle) else {
                continue;
            };
            let Some(j) = index(&left) else {
                continue;
            };
            if let Some((_, line, _)) = entries.iter().find(|e| e.0 == left) {
                return Err(ProfileMatchError::MirroredTwice {
                    source_name: source_name.to_string(),
                    line: *line,
                    left,
                    right: muscle.to_string(),
                });
            }
            profiles[j] = Some(mirrored(profile));
        }
    }
    Ok(profiles)
}

/// One periodic [`PiecewiseLinearProfile`] per muscle; `None` means no stimulation.
#[derive(Clone, Debug, PartialEq)]
pub struct PiecewiseLinearStimulation {
    /// In model muscle order.
    pub profiles: Vec<Option<PiecewiseLinearProfile>>,
}

impl PiecewiseLinearStimulation {
    /// Match a table of named piecewise-linear profiles to the model's muscles, as
    /// [`ProfileStimulation::from_named`] does (the same mirroring and errors).
    pub fn from_named(
        muscles: &[&str],
        table: &[NamedPiecewiseLinear],
        mirror: bool,
        source_name: &str,
        model: &str,
    ) -> Result<Self, ProfileMatchError> {
        let entries: Vec<(&str, usize, PiecewiseLinearProfile)> = table
            .iter()
            .map(|e| (e.muscle.as_str(), e.line, e.profile.clone()))
            .collect();
        let profiles = match_named(muscles, &entries, mirror, source_name, model, |p| {
            p.mirrored()
        })?;
        Ok(PiecewiseLinearStimulation { profiles })
    }

    /// Number of muscles with a profile.
    pub fn n_stimulated(&self) -> usize {
        self.profiles.iter().filter(|p| p.is_some()).count()
    }
}

impl Stimulation for PiecewiseLinearStimulation {
    fn fill(&mut self, t: f64, stim: &mut [f64]) {
        for (s, p) in stim.iter_mut().zip(&self.profiles) {
            *s = p.as_ref().map_or(0.0, |p| p.stim(t));
        }
    }
}

/// The stimulation of a file in either form ([`StimulationTable`]).
#[derive(Clone, Debug, PartialEq)]
pub enum TableStimulation {
    Profiles(ProfileStimulation),
    PiecewiseLinear(PiecewiseLinearStimulation),
}

impl TableStimulation {
    /// Match a table read by [`crate::stimulation::parse_table`] to the model's muscles.
    pub fn from_table(
        muscles: &[&str],
        table: &StimulationTable,
        mirror: bool,
        source_name: &str,
        model: &str,
    ) -> Result<Self, ProfileMatchError> {
        Ok(match table {
            StimulationTable::Profiles(t) => TableStimulation::Profiles(
                ProfileStimulation::from_named(muscles, t, mirror, source_name, model)?,
            ),
            StimulationTable::PiecewiseLinear(t) => TableStimulation::PiecewiseLinear(
                PiecewiseLinearStimulation::from_named(muscles, t, mirror, source_name, model)?,
            ),
        })
    }

    /// Number of muscles with a profile.
    pub fn n_stimulated(&self) -> usize {
        match self {
            TableStimulation::Profiles(s) => s.n_stimulated(),
            TableStimulation::PiecewiseLinear(s) => s.n_stimulated(),
        }
    }

    /// The form's name, for messages (`profiles` or `piecewise-linear`).
    pub fn form(&self) -> &'static str {
        match self {
            TableStimulation::Profiles(_) => "onset/offset/amplitude profiles",
            TableStimulation::PiecewiseLinear(_) => "piecewise-linear",
        }
    }
}

impl Stimulation for TableStimulation {
    fn fill(&mut self, t: f64, stim: &mut [f64]) {
        match self {
            TableStimulation::Profiles(s) => s.fill(t, stim),
            TableStimulation::PiecewiseLinear(s) => s.fill(t, stim),
        }
    }

    /// The profiles' pulse edges; piecewise-linear excitations are continuous.
    fn breakpoints(&self, t0: f64, t1: f64, out: &mut Vec<f64>) {
        if let TableStimulation::Profiles(s) = self {
            s.breakpoints(t0, t1, out);
        }
    }
}

impl Stimulation for ProfileStimulation {
    /// Each muscle's [`StimulationProfile::stim`], bit for bit, from the prepared profiles.
    fn fill(&mut self, t: f64, stim: &mut [f64]) {
        let n = stim.len().min(self.prepared.len());
        let (stim, prepared) = (&mut stim[..n], &self.prepared[..n]);
        if !t.is_finite() {
            stim.fill(0.0);
            return;
        }
        for (s, p) in stim.iter_mut().zip(prepared) {
            *s = p.stim(t);
        }
    }

    /// The rectangular pulses' edges ([`PreparedProfile::jumps`]); smooth-edged and constant
    /// profiles have none.
    fn breakpoints(&self, t0: f64, t1: f64, out: &mut Vec<f64>) {
        for p in &self.prepared {
            p.jumps(t0, t1, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sides_are_matched_and_mirrored() {
        assert_eq!(left_counterpart("GMAXI_r").as_deref(), Some("GMAXI_l"));
        assert_eq!(left_counterpart("r_GMAXI").as_deref(), Some("l_GMAXI"));
        assert_eq!(left_counterpart("RECABD"), None);
        let muscles = ["A_r", "A_l", "B_r", "B_l", "C"];
        let p = StimulationProfile::new(0.1, 0.3, 0.5, 1.0);
        let table = [
            NamedProfile {
                muscle: "A_r".into(),
                profile: p,
                line: 0,
            },
            NamedProfile {
                muscle: "C".into(),
                profile: p,
                line: 0,
            },
        ];
        let s = ProfileStimulation::from_named(&muscles, &table, true, "t.csv", "m").unwrap();
        assert_eq!(s.n_stimulated(), 3);
        assert_eq!(s.profiles()[1], Some(p.mirrored()));
        assert_eq!(s.profiles()[2], None);
        let mut stim = [9.0; 5];
        let mut s = s;
        s.fill(0.2, &mut stim);
        assert_eq!(stim, [0.5, 0.0, 0.0, 0.0, 0.5]);
        s.fill(0.7, &mut stim);
        assert_eq!(stim, [0.0, 0.5, 0.0, 0.0, 0.0]);
        let unmirrored = ProfileStimulation::from_named(&muscles, &table, false, "t", "m").unwrap();
        assert_eq!(unmirrored.n_stimulated(), 2);

        let bad = [NamedProfile {
            muscle: "D".into(),
            profile: p,
            line: 3,
        }];
        let err = ProfileStimulation::from_named(&muscles, &bad, true, "t.csv", "m")
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "t.csv:3: model `m` has no muscle `D`; expected one of its 5 muscle names, such as the close C (`nmsim list` shows all)"
        );
        let twice = [
            NamedProfile {
                muscle: "A_r".into(),
                profile: p,
                line: 0,
            },
            NamedProfile {
                muscle: "A_l".into(),
                profile: p,
                line: 0,
            },
        ];
        assert!(ProfileStimulation::from_named(&muscles, &twice, true, "t", "m").is_err());
        assert!(ProfileStimulation::from_named(&muscles, &twice, false, "t", "m").is_ok());
    }

    #[test]
    fn piecewise_linear_tables_are_matched_and_mirrored() {
        let muscles = ["A_r", "A_l", "C"];
        let p = PiecewiseLinearProfile::new(vec![0.0, 1.0], 1.0);
        let table = StimulationTable::PiecewiseLinear(vec![NamedPiecewiseLinear {
            muscle: "A_r".into(),
            profile: p.clone(),
            line: 2,
        }]);
        let mut s = TableStimulation::from_table(&muscles, &table, true, "t", "m").unwrap();
        assert_eq!(s.n_stimulated(), 2);
        let mut stim = [9.0; 3];
        s.fill(0.25, &mut stim);
        assert_eq!(stim, [0.5, 0.5, 0.0]);
        s.fill(0.5, &mut stim);
        assert_eq!(stim, [1.0, 0.0, 0.0]);
        let unknown = StimulationTable::PiecewiseLinear(vec![NamedPiecewiseLinear {
            muscle: "B_r".into(),
            profile: p,
            line: 4,
        }]);
        let e = TableStimulation::from_table(&muscles, &unknown, true, "t.csv", "m").unwrap_err();
        assert!(e
            .to_string()
            .starts_with("t.csv:4: model `m` has no muscle `B_r`"));
    }

    #[test]
    fn closures_and_constants() {
        let mut stim = [0.0; 3];
        ConstantStimulation(0.2).fill(1.0, &mut stim);
        assert_eq!(stim, [0.2; 3]);
        let mut f = FnStimulation(|t: f64, s: &mut [f64]| s.fill(t));
        f.fill(0.4, &mut stim);
        assert_eq!(stim, [0.4; 3]);
        let mut boxed: Box<dyn Stimulation> = Box::new(ConstantStimulation(0.1));
        boxed.fill(0.0, &mut stim);
        assert_eq!(stim, [0.1; 3]);
    }
}
