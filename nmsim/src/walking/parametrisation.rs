//! Stimulation parametrisations of the walking optimisation: how a parameter vector `x`
//! becomes the 90 muscles' stimulation.
//!
//! Both drive the model's right-side muscles (`*_r`, in model order) and mirror each onto
//! its left counterpart half a stride later (thesis 6.2.1), so `x` holds right-side numbers
//! only:
//! - [`Form::Thesis`]: onset, offset and amplitude per muscle (`3 × 45 = 135` numbers for
//!   kudo2seg), the thesis's rectangular pulse ([`StimulationProfile`]); onset and offset in
//!   `[0, period]` s, amplitude in `[0, 1]`. Decoding rounds them to the thesis's resolution,
//!   0.001 s and 0.001.
//! - [`Form::PiecewiseLinear`]: `K` node values per muscle in `[0, 1]`
//!   ([`PiecewiseLinearProfile`]: node `k` at `k · period / K` s, linear between, periodic),
//!   `45 · K` numbers; rounded to 0.001 when decoded.
//!
//! Time 0 of the stimulation is the simulation's start (the right toe-off). Decoding rounds,
//! so the stimulation file written for a candidate ([`Parametrisation::file_text`]) is exactly
//! what was simulated, and reading it back gives the same stimulation.

use runtime::musculoskeletal::{
    left_counterpart, PiecewiseLinearStimulation, ProfileStimulation, TableStimulation,
};
use runtime::stimulation::{
    piecewise_linear_header, PiecewiseLinearProfile, StimulationProfile, StimulationTable,
};

/// Which parametrisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Form {
    /// Onset, offset, amplitude per muscle.
    Thesis,
    /// `nodes` values per muscle per stride.
    PiecewiseLinear { nodes: usize },
}

/// The thesis's resolution of onset, offset and amplitude (and of the node values).
pub const RESOLUTION: f64 = 0.001;

/// `v` to the nearest multiple of [`RESOLUTION`], as the nearest double to `n / 1000` (so it
/// prints and reads back as three decimals exactly).
fn round(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// A parametrisation bound to a model's muscles.
#[derive(Clone, Debug)]
pub struct Parametrisation {
    pub form: Form,
    /// Stride (s).
    pub period: f64,
    /// Right-side muscle names, in model order.
    pub muscles: Vec<String>,
    /// Model index of each right-side muscle, and of its left counterpart if the model has one.
    right: Vec<usize>,
    left: Vec<Option<usize>>,
    n_model_muscles: usize,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Parametrisation {
    /// The parametrisation of `form` for a model's `muscles` (model order). The model must
    /// have right-side muscles (`*_r`).
    pub fn new(form: Form, period: f64, muscles: &[&str]) -> Result<Self, String> {
        if !(period.is_finite() && period > 0.0) {
            return Err(format!("stride period must be positive, got {period}"));
        }
        if let Form::PiecewiseLinear { nodes } = form {
            if nodes < 2 {
                return Err(format!(
                    "piecewise-linear parametrisation: nodes must be at least 2, got {nodes}"
                ));
            }
        }
        let mut right = Vec::new();
        let mut left = Vec::new();
        let mut names = Vec::new();
        for (i, m) in muscles.iter().enumerate() {
            if let Some(l) = left_counterpart(m).filter(|_| m.ends_with("_r")) {
                right.push(i);
                left.push(muscles.iter().position(|n| *n == l));
                names.push(m.to_string());
            }
        }
        if right.is_empty() {
            return Err("the model has no right-side muscles (`*_r`) to parametrise".into());
        }
        let per = match form {
            Form::Thesis => 3,
            Form::PiecewiseLinear { nodes } => nodes,
        };
        let (mut lower, mut upper) = (Vec::new(), Vec::new());
        for _ in &right {
            match form {
                Form::Thesis => {
                    lower.extend([0.0, 0.0, 0.0]);
                    upper.extend([period, period, 1.0]);
                }
                Form::PiecewiseLinear { .. } => {
                    lower.extend(std::iter::repeat_n(0.0, per));
                    upper.extend(std::iter::repeat_n(1.0, per));
                }
            }
        }
        Ok(Parametrisation {
            form,
            period,
            muscles: names,
            right,
            left,
            n_model_muscles: muscles.len(),
            lower,
            upper,
        })
    }

    /// Numbers per muscle.
    pub fn per_muscle(&self) -> usize {
        match self.form {
            Form::Thesis => 3,
            Form::PiecewiseLinear { nodes } => nodes,
        }
    }

    pub fn dimension(&self) -> usize {
        self.lower.len()
    }

    /// Lower and upper bounds of `x`.
    pub fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.lower, &self.upper)
    }

    /// The parameter names, `<muscle>.onset_s` / `.offset_s` / `.amplitude` or
    /// `<muscle>.node_<k>`.
    pub fn parameter_names(&self) -> Vec<String> {
        let mut out = Vec::with_capacity(self.dimension());
        for m in &self.muscles {
            match self.form {
                Form::Thesis => {
                    for p in ["onset_s", "offset_s", "amplitude"] {
                        out.push(format!("{m}.{p}"));
                    }
                }
                Form::PiecewiseLinear { nodes } => {
                    for k in 0..nodes {
                        out.push(format!("{m}.node_{k}"));
                    }
                }
            }
        }
        out
    }

    /// `x` clamped into the bounds (a non-finite value to its lower bound) and rounded to
    /// [`RESOLUTION`]: the numbers actually used.
    pub fn rounded(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(self.lower.iter().zip(&self.upper))
            .map(|(v, (lo, hi))| {
                let v = if v.is_finite() {
                    v.clamp(*lo, *hi)
                } else {
                    *lo
                };
                round(v).clamp(*lo, *hi)
            })
            .collect()
    }

    /// The stimulation of every model muscle for `x` (right side from `x`, left mirrored,
    /// muscles without a side unstimulated). `x` must have [`Self::dimension`] values.
    pub fn decode(&self, x: &[f64]) -> TableStimulation {
        assert_eq!(x.len(), self.dimension(), "parameter vector length");
        let x = self.rounded(x);
        let per = self.per_muscle();
        match self.form {
            Form::Thesis => {
                let mut profiles = vec![None; self.n_model_muscles];
                for (m, chunk) in x.chunks(per).enumerate() {
                    let p = StimulationProfile::new(chunk[0], chunk[1], chunk[2], self.period);
                    profiles[self.right[m]] = Some(p);
                    if let Some(l) = self.left[m] {
                        profiles[l] = Some(p.mirrored());
                    }
                }
                TableStimulation::Profiles(ProfileStimulation::new(profiles))
            }
            Form::PiecewiseLinear { .. } => {
                let mut profiles = vec![None; self.n_model_muscles];
                for (m, chunk) in x.chunks(per).enumerate() {
                    let p = PiecewiseLinearProfile::new(chunk.to_vec(), self.period);
                    if let Some(l) = self.left[m] {
                        profiles[l] = Some(p.mirrored());
                    }
                    profiles[self.right[m]] = Some(p);
                }
                TableStimulation::PiecewiseLinear(PiecewiseLinearStimulation { profiles })
            }
        }
    }

    /// `x` for a right-side stimulation table (for starting guesses): the thesis's form from
    /// profiles directly; the piecewise-linear form from nodes directly or, from profiles, each
    /// node the profile's mean over the node's neighbourhood (± half a node spacing). Muscles
    /// the table does not list get `missing` (onset, offset, amplitude for the thesis's form;
    /// its amplitude as a constant for the nodes). Errors name a listed muscle that is not a
    /// right-side muscle of the model, or a table in the wrong form.
    pub fn encode(
        &self,
        table: &StimulationTable,
        missing: [f64; 3],
        source: &str,
    ) -> Result<Vec<f64>, String> {
        let mut x = Vec::with_capacity(self.dimension());
        let unknown = |name: &str, line: usize| {
            format!(
                "{source}:{line}: `{name}` is not one of the model's right-side muscles ({}); the left side is mirrored from the right",
                self.muscles.join(", ")
            )
        };
        match table {
            StimulationTable::Profiles(rows) => {
                for r in rows {
                    if !self.muscles.contains(&r.muscle) {
                        return Err(unknown(&r.muscle, r.line));
                    }
                }
                for m in &self.muscles {
                    let p = rows.iter().find(|r| &r.muscle == m).map(|r| r.profile);
                    match self.form {
                        Form::Thesis => match p {
                            Some(p) => x.extend([p.onset, p.offset, p.amplitude]),
                            None => x.extend(missing),
                        },
                        Form::PiecewiseLinear { nodes } => {
                            let p = p.unwrap_or(StimulationProfile::new(
                                0.0,
                                self.period,
                                missing[2],
                                self.period,
                            ));
                            let h = self.period / nodes as f64;
                            for k in 0..nodes {
                                let samples = 64;
                                let mean = (0..samples)
                                    .map(|i| {
                                        let t = k as f64 * h
                                            + ((i as f64 + 0.5) / samples as f64 - 0.5) * h;
                                        p.stim(t)
                                    })
                                    .sum::<f64>()
                                    / samples as f64;
                                x.push(mean);
                            }
                        }
                    }
                }
            }
            StimulationTable::PiecewiseLinear(rows) => {
                let Form::PiecewiseLinear { nodes } = self.form else {
                    return Err(format!(
                        "{source}: a piecewise-linear table cannot start the thesis's onset/offset/amplitude parametrisation; give a `muscle,onset_s,offset_s,amplitude` table"
                    ));
                };
                for r in rows {
                    if !self.muscles.contains(&r.muscle) {
                        return Err(unknown(&r.muscle, r.line));
                    }
                    if r.profile.nodes.len() != nodes {
                        return Err(format!(
                            "{source}:{}: `{}` has {} nodes; the parametrisation has {nodes}",
                            r.line,
                            r.muscle,
                            r.profile.nodes.len()
                        ));
                    }
                }
                for m in &self.muscles {
                    match rows.iter().find(|r| &r.muscle == m) {
                        Some(r) => x.extend(&r.profile.nodes),
                        None => x.extend(std::iter::repeat_n(missing[2], nodes)),
                    }
                }
            }
        }
        Ok(self.rounded(&x))
    }

    /// The stimulation file of `x` (right side; the readers mirror it onto the left), in the
    /// form `nmsim simulate --stim` and `nmsim objective --stim` read. `comment` lines go
    /// first, each prefixed with `# `.
    pub fn file_text(&self, x: &[f64], comment: &[String]) -> String {
        let x = self.rounded(x);
        let mut s = String::new();
        for c in comment {
            s.push_str("# ");
            s.push_str(c);
            s.push('\n');
        }
        s.push_str(&format!(
            "# stride period {} s; time 0 is the simulation's start (right toe-off); left muscles mirror the right half a stride later\n",
            self.period
        ));
        let per = self.per_muscle();
        match self.form {
            Form::Thesis => s.push_str("muscle,onset_s,offset_s,amplitude\n"),
            Form::PiecewiseLinear { nodes } => {
                s.push_str(&piecewise_linear_header(nodes));
                s.push('\n');
            }
        }
        for (m, chunk) in self.muscles.iter().zip(x.chunks(per)) {
            s.push_str(m);
            for v in chunk {
                s.push_str(&format!(",{v:.3}"));
            }
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use runtime::musculoskeletal::Stimulation;
    use runtime::stimulation::parse_table;

    const MUSCLES: [&str; 5] = ["A_r", "B_r", "MID", "A_l", "B_l"];

    fn stim_at(s: &mut TableStimulation, t: f64) -> Vec<f64> {
        let mut v = vec![0.0; MUSCLES.len()];
        s.fill(t, &mut v);
        v
    }

    #[test]
    fn thesis_form_rounds_mirrors_and_round_trips_through_its_file() {
        let p = Parametrisation::new(Form::Thesis, 1.12, &MUSCLES).unwrap();
        assert_eq!(p.dimension(), 6);
        assert_eq!(p.muscles, ["A_r", "B_r"]);
        let x = [0.10049, 0.5004, 0.33333, 1.0, 0.2, 0.8];
        let r = p.rounded(&x);
        assert_eq!(r, [0.1, 0.5, 0.333, 1.0, 0.2, 0.8]);
        let mut s = p.decode(&x);
        // Right on at 0.1 s (B wraps around the stride's end), the mirrors 0.56 s later; the
        // unsided muscle never.
        assert_eq!(stim_at(&mut s, 0.1), [0.333, 0.8, 0.0, 0.0, 0.0]);
        assert_eq!(stim_at(&mut s, 0.66), [0.0, 0.0, 0.0, 0.333, 0.8]);
        for i in 0..400 {
            let t = i as f64 * 0.0071;
            let a = stim_at(&mut s, t);
            let b = stim_at(&mut s, t + 0.56);
            assert!((a[0] - b[3]).abs() < 1e-12 && (a[1] - b[4]).abs() < 1e-12);
        }
        // File → table → x gives the same numbers, and the file read by the simulator's reader
        // gives the same stimulation.
        let text = p.file_text(&x, &["test".into()]);
        let table = parse_table(&text, "best.csv", 1.12, 0.0).unwrap();
        assert_eq!(p.encode(&table, [0.0, 0.0, 0.0], "best.csv").unwrap(), r);
        let mut read =
            TableStimulation::from_table(&MUSCLES, &table, true, "best.csv", "m").unwrap();
        for i in 0..300 {
            let t = i as f64 * 0.0113;
            assert_eq!(stim_at(&mut read, t), stim_at(&mut s, t), "t={t}");
        }
    }

    #[test]
    fn piecewise_linear_form_round_trips_and_encodes_profiles() {
        let p = Parametrisation::new(Form::PiecewiseLinear { nodes: 4 }, 1.0, &MUSCLES).unwrap();
        assert_eq!(p.dimension(), 8);
        assert_eq!(p.parameter_names()[5], "B_r.node_1");
        let x = [0.0, 0.5, 1.0, 0.5, 0.2, 0.2, 0.2, 0.9];
        let mut s = p.decode(&x);
        let v = stim_at(&mut s, 0.375);
        for (a, b) in v.iter().zip([0.75, 0.2, 0.0, 0.25, 0.55]) {
            assert!((a - b).abs() < 1e-12, "{v:?}");
        }
        let text = p.file_text(&x, &[]);
        let table = parse_table(&text, "best.csv", 1.0, 0.0).unwrap();
        assert_eq!(
            p.encode(&table, [0.0; 3], "best.csv").unwrap(),
            p.rounded(&x)
        );
        let mut read =
            TableStimulation::from_table(&MUSCLES, &table, true, "best.csv", "m").unwrap();
        for i in 0..200 {
            let t = i as f64 * 0.0173;
            assert_eq!(stim_at(&mut read, t), stim_at(&mut s, t));
        }
        // A profile table: each node the pulse's mean around it; a muscle not listed gets
        // the constant.
        let profiles = parse_table(
            "muscle,onset_s,offset_s,amplitude\nA_r,0.125,0.375,0.8\n",
            "g.csv",
            1.0,
            0.0,
        )
        .unwrap();
        let e = p.encode(&profiles, [0.0, 0.0, 0.05], "g.csv").unwrap();
        assert_eq!(e, [0.0, 0.8, 0.0, 0.0, 0.05, 0.05, 0.05, 0.05]);
        let bad = parse_table(
            "muscle,onset_s,offset_s,amplitude\nA_l,0,0.1,0.5\n",
            "g.csv",
            1.0,
            0.0,
        )
        .unwrap();
        assert!(p
            .encode(&bad, [0.0; 3], "g.csv")
            .unwrap_err()
            .starts_with("g.csv:2: `A_l` is not one of"));
    }

    #[test]
    fn out_of_bounds_and_non_finite_values_decode_inside() {
        let p = Parametrisation::new(Form::Thesis, 1.12, &MUSCLES).unwrap();
        let r = p.rounded(&[-1.0, f64::NAN, 7.0, 2.0, 0.5, f64::INFINITY]);
        // Non-finite values go to the lower bound, as `optimize::evaluate::reflect_into` maps them.
        assert_eq!(r, [0.0, 0.0, 1.0, 1.12, 0.5, 0.0]);
        assert!(Parametrisation::new(Form::PiecewiseLinear { nodes: 1 }, 1.0, &MUSCLES).is_err());
        assert!(Parametrisation::new(Form::Thesis, 1.0, &["MID"]).is_err());
    }
}
