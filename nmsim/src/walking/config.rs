//! The run configuration of `nmsim optimize`: a TOML file, documented key by key in
//! `docs/optimize.md`. Every error names the file, the line and column, the key and what was
//! expected (toml's spans). Paths in the file are relative to the file's folder.

use std::path::{Path, PathBuf};

use runtime::simulation::{Method, Output, Settings};
use runtime::walking::{ObjectiveSettings, Penalties, StepRule, Weights};
use serde::Deserialize;
use toml::Spanned;

use super::parametrisation::Form;

/// A configuration file that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read run configuration `{path}`: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}:{line}:{column}: {message}")]
    At {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
}

/// The parsed, checked configuration.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// The file it was read from.
    pub file: PathBuf,
    pub model: String,
    pub seed: u64,
    /// Threads of the evaluator (0: one per core).
    pub threads: usize,
    /// The run's folder (checkpoint, history, best, plots).
    pub out_dir: PathBuf,
    pub form: Form,
    /// Stride (s).
    pub period: f64,
    pub optimizer: OptimizerConfig,
    /// Stop after this many evaluations / iterations (generations or line searches).
    pub max_evaluations: Option<u64>,
    pub max_iterations: Option<u64>,
    pub duration: f64,
    pub steps: usize,
    pub rtol: f64,
    pub atol: f64,
    /// Steps one Rosenbrock-W Jacobian approximation serves (`simulation.jacobian_reuse`; 1,
    /// a new one every step, unless set).
    pub jacobian_reuse: usize,
    /// Stop the integrator at every edge of a rectangular stimulation pulse
    /// (`simulation.stop_at_stimulation_edges`; off unless set: it changes what a candidate
    /// scores).
    pub stop_at_stimulation_edges: bool,
    pub output_step: f64,
    /// Derivative evaluations allowed per simulation; beyond it a candidate counts as failed.
    pub evaluation_budget: u64,
    /// C1..C4.
    pub weights: [f64; 4],
    /// Weight of RMS_ang over the whole motion (`objective.c_rms_motion`; 0, the thesis's
    /// objective, unless set).
    pub rms_motion_weight: f64,
    /// What counts as a step, and the penalties beside the four terms.
    pub step_rule: StepRule,
    pub penalties: Penalties,
    pub initial: InitialSource,
    pub start: StartGuess,
}

#[derive(Clone, Debug, PartialEq)]
pub enum OptimizerConfig {
    Cmaes(optimize::CmaesSettings),
    Bremermann(optimize::BremermannSettings),
    Compass(optimize::CompassSettings),
}

#[derive(Clone, Debug, PartialEq)]
pub enum InitialSource {
    /// The Gait2392 trial at right toe-off (its folder); the target is its gait cycle.
    Gait2392(PathBuf),
    /// The standing posture; the target is the posture (mirrored for an odd step count).
    Standing,
}

#[derive(Clone, Debug, PartialEq)]
pub enum StartGuess {
    /// From the Rajagopal trial's EMG (`start_guess`): the shared data folder, the scale of
    /// the normalised envelopes, the on/off threshold, the default amplitude of muscles
    /// without EMG.
    Emg {
        data_dir: PathBuf,
        scale: f64,
        threshold: f64,
        default_amplitude: f64,
    },
    /// From a stimulation file (either form).
    File(PathBuf),
    /// The middle of every parameter's range.
    Middle,
}

// The file's shape. Spanned values are checked after parsing, with their place.

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    model: Spanned<String>,
    seed: Spanned<i64>,
    #[serde(default)]
    threads: Option<Spanned<i64>>,
    #[serde(default)]
    out_dir: Option<Spanned<String>>,
    parametrisation: RawParametrisation,
    optimizer: RawOptimizer,
    #[serde(default)]
    simulation: Option<RawSimulation>,
    #[serde(default)]
    objective: Option<RawObjective>,
    #[serde(default)]
    initial_state: Option<RawInitial>,
    #[serde(default)]
    start: Option<RawStart>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParametrisation {
    form: Spanned<String>,
    #[serde(default)]
    nodes: Option<Spanned<i64>>,
    #[serde(default)]
    period_s: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOptimizer {
    method: Spanned<String>,
    #[serde(default)]
    sigma0: Option<Spanned<f64>>,
    #[serde(default)]
    population: Option<Spanned<i64>>,
    #[serde(default)]
    diagonal: Option<Spanned<bool>>,
    #[serde(default)]
    min_std: Option<Spanned<f64>>,
    #[serde(default)]
    step: Option<Spanned<f64>>,
    #[serde(default)]
    max_lambda: Option<Spanned<f64>>,
    #[serde(default)]
    score_start: Option<Spanned<bool>>,
    #[serde(default)]
    min_step: Option<Spanned<f64>>,
    #[serde(default)]
    max_step: Option<Spanned<f64>>,
    #[serde(default)]
    stagnation_iterations: Option<Spanned<i64>>,
    #[serde(default)]
    max_evaluations: Option<Spanned<i64>>,
    #[serde(default)]
    max_iterations: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSimulation {
    #[serde(default)]
    duration_s: Option<Spanned<f64>>,
    #[serde(default)]
    steps: Option<Spanned<i64>>,
    #[serde(default)]
    rtol: Option<Spanned<f64>>,
    #[serde(default)]
    atol: Option<Spanned<f64>>,
    #[serde(default)]
    output_step_s: Option<Spanned<f64>>,
    #[serde(default)]
    jacobian_reuse: Option<Spanned<i64>>,
    #[serde(default)]
    stop_at_stimulation_edges: Option<Spanned<bool>>,
    #[serde(default)]
    evaluation_budget: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObjective {
    #[serde(default)]
    c1: Option<Spanned<f64>>,
    #[serde(default)]
    c2: Option<Spanned<f64>>,
    #[serde(default)]
    c3: Option<Spanned<f64>>,
    #[serde(default)]
    c4: Option<Spanned<f64>>,
    #[serde(default)]
    c_rms_motion: Option<Spanned<f64>>,
    #[serde(default)]
    min_step_time_s: Option<Spanned<f64>>,
    #[serde(default)]
    missing_step_penalty: Option<Spanned<f64>>,
    #[serde(default)]
    low_pelvis_fraction: Option<Spanned<f64>>,
    #[serde(default)]
    low_pelvis_penalty: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInitial {
    source: Spanned<String>,
    #[serde(default)]
    gait2392: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStart {
    guess: Spanned<String>,
    #[serde(default)]
    file: Option<Spanned<String>>,
    #[serde(default)]
    data_dir: Option<Spanned<String>>,
    #[serde(default)]
    emg_scale: Option<Spanned<f64>>,
    #[serde(default)]
    emg_threshold: Option<Spanned<f64>>,
    #[serde(default)]
    default_amplitude: Option<Spanned<f64>>,
}

/// Place of byte `offset` in `text`: 1-based line and character column.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[start..].chars().count() + 1)
}

struct Checker<'a> {
    file: String,
    text: &'a str,
    dir: PathBuf,
}

impl Checker<'_> {
    fn at(&self, span: std::ops::Range<usize>, message: String) -> ConfigError {
        let (line, column) = line_column(self.text, span.start);
        ConfigError::At {
            file: self.file.clone(),
            line,
            column,
            message,
        }
    }

    fn positive(&self, key: &str, v: &Spanned<f64>) -> Result<f64, ConfigError> {
        let x = *v.get_ref();
        if x.is_finite() && x > 0.0 {
            Ok(x)
        } else {
            Err(self.at(
                v.span(),
                format!("`{key}` is {x}; expected a positive number"),
            ))
        }
    }

    fn non_negative(&self, key: &str, v: &Spanned<f64>) -> Result<f64, ConfigError> {
        let x = *v.get_ref();
        if x.is_finite() && x >= 0.0 {
            Ok(x)
        } else {
            Err(self.at(v.span(), format!("`{key}` is {x}; expected a number ≥ 0")))
        }
    }

    fn fraction(&self, key: &str, v: &Spanned<f64>) -> Result<f64, ConfigError> {
        let x = *v.get_ref();
        if (0.0..=1.0).contains(&x) {
            Ok(x)
        } else {
            Err(self.at(
                v.span(),
                format!("`{key}` is {x}; expected a number from 0 to 1"),
            ))
        }
    }

    fn count(&self, key: &str, v: &Spanned<i64>, min: i64) -> Result<u64, ConfigError> {
        let x = *v.get_ref();
        if x >= min {
            Ok(x as u64)
        } else {
            Err(self.at(
                v.span(),
                format!("`{key}` is {x}; expected an integer ≥ {min}"),
            ))
        }
    }

    fn choice<'s>(
        &self,
        key: &str,
        v: &'s Spanned<String>,
        allowed: &[&str],
    ) -> Result<&'s str, ConfigError> {
        let s = v.get_ref().as_str();
        if allowed.contains(&s) {
            Ok(s)
        } else {
            let list: Vec<String> = allowed.iter().map(|a| format!("\"{a}\"")).collect();
            Err(self.at(
                v.span(),
                format!("`{key}` is \"{s}\"; expected one of {}", list.join(", ")),
            ))
        }
    }

    fn path(&self, v: &Spanned<String>) -> PathBuf {
        let p = Path::new(v.get_ref());
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.dir.join(p)
        }
    }

    fn not_for(
        &self,
        key: &str,
        v: Option<std::ops::Range<usize>>,
        what: &str,
    ) -> Result<(), ConfigError> {
        match v {
            Some(span) => Err(self.at(span, format!("`{key}` does not apply {what}; remove it"))),
            None => Ok(()),
        }
    }
}

/// The simulation driver's settings of a walking simulation: Rosenbrock-W over `duration`
/// with rows every `output_step`, one Jacobian approximation for `jacobian_reuse` steps,
/// stopping at the stimulation's pulse edges if asked (the one rule `nmsim optimize` and
/// `nmsim walk` share).
pub fn walking_simulation(
    duration: f64,
    output_step: f64,
    rtol: f64,
    atol: f64,
    jacobian_reuse: usize,
    stop_at_stimulation_edges: bool,
) -> Settings {
    Settings {
        duration,
        output: Output::Interval(output_step),
        method: Method::RosenbrockW,
        rtol,
        atol,
        max_step: None,
        jacobian_reuse,
        stop_at_breakpoints: stop_at_stimulation_edges,
    }
}

/// The objective's settings for `steps` steps, the weights C1..C4 of equation 6.4, what
/// counts as a step and the penalties beside the four terms; `rms_motion_weight` weighs
/// RMS_ang over the whole motion (0 in the thesis).
pub fn walking_objective(
    steps: usize,
    weights: [f64; 4],
    rms_motion_weight: f64,
    step_rule: StepRule,
    penalties: Penalties,
) -> ObjectiveSettings {
    let [c1, c2, c3, c4] = weights;
    ObjectiveSettings {
        steps,
        step_rule,
        penalties,
        weights: Weights {
            rms_ang: c1,
            energy: c2,
            head_acceleration: c3,
            head_excursion: c4,
            rms_ang_motion: rms_motion_weight,
        },
        ..Default::default()
    }
}

impl RunConfig {
    /// The simulation settings this run scores its candidates with.
    pub fn simulation_settings(&self) -> Settings {
        walking_simulation(
            self.duration,
            self.output_step,
            self.rtol,
            self.atol,
            self.jacobian_reuse,
            self.stop_at_stimulation_edges,
        )
    }

    /// The objective settings this run scores its candidates with.
    pub fn objective_settings(&self) -> ObjectiveSettings {
        walking_objective(
            self.steps,
            self.weights,
            self.rms_motion_weight,
            self.step_rule,
            self.penalties,
        )
    }
}

/// Reads and checks the configuration file at `path`.
pub fn read_config(path: &Path) -> Result<RunConfig, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_config(&text, path)
}

/// Parses and checks configuration text read from `path` (which names it in errors and
/// anchors its relative paths).
pub fn parse_config(text: &str, path: &Path) -> Result<RunConfig, ConfigError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    let c = Checker {
        file: path.display().to_string(),
        text,
        dir,
    };
    let raw: RawConfig = toml::from_str(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        c.at(span, e.message().trim().to_string())
    })?;

    let model = raw.model.get_ref().clone();
    if crate::models::system(&model).is_err() {
        return Err(c.at(
            raw.model.span(),
            format!(
                "`model` is \"{model}\"; expected a generated model with muscles, one of {}",
                crate::models::available().join(", ")
            ),
        ));
    }
    let seed = c.count("seed", &raw.seed, 0)?;
    let threads = match &raw.threads {
        Some(t) => c.count("threads", t, 0)? as usize,
        None => 0,
    };
    let out_dir = match &raw.out_dir {
        Some(p) => c.path(p),
        None => c.dir.join("run"),
    };

    let p = &raw.parametrisation;
    let form = match c.choice(
        "parametrisation.form",
        &p.form,
        &["thesis", "piecewise-linear"],
    )? {
        "thesis" => {
            c.not_for(
                "parametrisation.nodes",
                p.nodes.as_ref().map(|n| n.span()),
                "to form = \"thesis\"",
            )?;
            Form::Thesis
        }
        _ => {
            let nodes = p.nodes.as_ref().ok_or_else(|| {
                c.at(
                    p.form.span(),
                    "form = \"piecewise-linear\" needs `nodes` (nodes per muscle per stride, e.g. 6)".into(),
                )
            })?;
            Form::PiecewiseLinear {
                nodes: c.count("parametrisation.nodes", nodes, 2)? as usize,
            }
        }
    };
    let period = match &p.period_s {
        Some(v) => c.positive("parametrisation.period_s", v)?,
        None => runtime::stimulation::THESIS_STRIDE,
    };

    let o = &raw.optimizer;
    let method = c.choice(
        "optimizer.method",
        &o.method,
        &["cmaes", "bremermann", "compass"],
    )?;
    // Which keys belong to which method; any other method's key is refused by name.
    let span = |v: &Option<Spanned<f64>>| v.as_ref().map(|v| v.span());
    type Key<'k> = (&'k str, Option<std::ops::Range<usize>>, &'k [&'k str]);
    let keys: [Key; 9] = [
        ("sigma0", span(&o.sigma0), &["cmaes"]),
        (
            "population",
            o.population.as_ref().map(|v| v.span()),
            &["cmaes"],
        ),
        (
            "diagonal",
            o.diagonal.as_ref().map(|v| v.span()),
            &["cmaes"],
        ),
        ("min_std", span(&o.min_std), &["cmaes"]),
        (
            "score_start",
            o.score_start.as_ref().map(|v| v.span()),
            &["cmaes"],
        ),
        ("step", span(&o.step), &["bremermann", "compass"]),
        ("max_lambda", span(&o.max_lambda), &["bremermann"]),
        ("min_step", span(&o.min_step), &["compass"]),
        ("max_step", span(&o.max_step), &["compass"]),
    ];
    for (key, v, methods) in keys {
        if !methods.contains(&method) {
            let owners = methods
                .iter()
                .map(|m| format!("\"{m}\""))
                .collect::<Vec<_>>()
                .join(" and ");
            c.not_for(
                &format!("optimizer.{key}"),
                v,
                &format!("to method = \"{method}\" (it is for method = {owners})"),
            )?;
        }
    }
    let optimizer = match method {
        "cmaes" => {
            let mut s = optimize::CmaesSettings::default();
            if let Some(v) = &o.sigma0 {
                s.sigma0 = c.positive("optimizer.sigma0", v)?;
            }
            if let Some(v) = &o.population {
                s.population = c.count("optimizer.population", v, 0)? as usize;
                if s.population == 1 {
                    return Err(c.at(
                        v.span(),
                        "`optimizer.population` is 1; expected 0 (the default λ) or at least 2"
                            .into(),
                    ));
                }
            }
            if let Some(v) = &o.stagnation_iterations {
                s.stagnation_generations = c.count("optimizer.stagnation_iterations", v, 1)?;
            }
            if let Some(v) = &o.diagonal {
                s.diagonal = *v.get_ref();
            }
            if let Some(v) = &o.score_start {
                s.score_start = *v.get_ref();
            }
            if let Some(v) = &o.min_std {
                let x = *v.get_ref();
                if !(x.is_finite() && (0.0..1.0).contains(&x)) {
                    return Err(c.at(
                        v.span(),
                        format!("`optimizer.min_std` is {x}; expected a fraction of each range, at least 0 and below 1"),
                    ));
                }
                s.min_std = x;
            }
            OptimizerConfig::Cmaes(s)
        }
        "bremermann" => {
            let mut s = optimize::BremermannSettings::default();
            if let Some(v) = &o.step {
                s.step = c.positive("optimizer.step", v)?;
            }
            if let Some(v) = &o.max_lambda {
                s.max_lambda = c.positive("optimizer.max_lambda", v)?;
            }
            if let Some(v) = &o.stagnation_iterations {
                s.stagnation_iterations = c.count("optimizer.stagnation_iterations", v, 1)?;
            }
            OptimizerConfig::Bremermann(s)
        }
        _ => {
            let mut s = optimize::CompassSettings::default();
            if let Some(v) = &o.step {
                s.step = c.positive("optimizer.step", v)?;
            }
            if let Some(v) = &o.min_step {
                s.min_step = c.positive("optimizer.min_step", v)?;
            }
            if let Some(v) = &o.max_step {
                s.max_step = c.positive("optimizer.max_step", v)?;
            }
            if !(s.min_step <= s.step && s.step <= s.max_step) {
                let v = o
                    .step
                    .as_ref()
                    .or(o.min_step.as_ref())
                    .or(o.max_step.as_ref());
                return Err(c.at(
                    v.map(|v| v.span()).unwrap_or_else(|| o.method.span()),
                    format!(
                        "the compass steps are min_step {} ≤ step {} ≤ max_step {}; expected them in that order",
                        s.min_step, s.step, s.max_step
                    ),
                ));
            }
            if let Some(v) = &o.stagnation_iterations {
                s.stagnation_iterations = c.count("optimizer.stagnation_iterations", v, 1)?;
            }
            OptimizerConfig::Compass(s)
        }
    };
    let max_evaluations = o
        .max_evaluations
        .as_ref()
        .map(|v| c.count("optimizer.max_evaluations", v, 1))
        .transpose()?;
    let max_iterations = o
        .max_iterations
        .as_ref()
        .map(|v| c.count("optimizer.max_iterations", v, 1))
        .transpose()?;

    let sim = raw.simulation.as_ref();
    let duration = match sim.and_then(|s| s.duration_s.as_ref()) {
        Some(v) => c.positive("simulation.duration_s", v)?,
        None => 1.68,
    };
    let steps = match sim.and_then(|s| s.steps.as_ref()) {
        Some(v) => c.count("simulation.steps", v, 1)? as usize,
        None => 3,
    };
    let rtol = match sim.and_then(|s| s.rtol.as_ref()) {
        Some(v) => c.positive("simulation.rtol", v)?,
        None => 1e-4,
    };
    let atol = match sim.and_then(|s| s.atol.as_ref()) {
        Some(v) => c.positive("simulation.atol", v)?,
        None => 1e-6,
    };
    let output_step = match sim.and_then(|s| s.output_step_s.as_ref()) {
        Some(v) => c.positive("simulation.output_step_s", v)?,
        None => 0.002,
    };
    let jacobian_reuse = match sim.and_then(|s| s.jacobian_reuse.as_ref()) {
        Some(v) => c.count("simulation.jacobian_reuse", v, 1)? as usize,
        None => 1,
    };
    let stop_at_stimulation_edges = sim
        .and_then(|s| s.stop_at_stimulation_edges.as_ref())
        .is_some_and(|v| *v.get_ref());

    let evaluation_budget = match sim.and_then(|s| s.evaluation_budget.as_ref()) {
        Some(v) => c.count("simulation.evaluation_budget", v, 1)?,
        None => 200_000,
    };
    let defaults = runtime::walking::Weights::default();
    let mut weights = [
        defaults.rms_ang,
        defaults.energy,
        defaults.head_acceleration,
        defaults.head_excursion,
    ];
    if let Some(obj) = &raw.objective {
        for (k, (key, v)) in [
            ("c1", &obj.c1),
            ("c2", &obj.c2),
            ("c3", &obj.c3),
            ("c4", &obj.c4),
        ]
        .into_iter()
        .enumerate()
        {
            if let Some(v) = v {
                weights[k] = c.non_negative(&format!("objective.{key}"), v)?;
            }
        }
    }
    let mut rms_motion_weight = 0.0;
    if let Some(v) = raw.objective.as_ref().and_then(|o| o.c_rms_motion.as_ref()) {
        rms_motion_weight = c.non_negative("objective.c_rms_motion", v)?;
    }
    let mut step_rule = StepRule::default();
    let mut penalties = Penalties::default();
    if let Some(obj) = &raw.objective {
        if let Some(v) = &obj.min_step_time_s {
            step_rule.min_step_time = c.non_negative("objective.min_step_time_s", v)?;
        }
        if let Some(v) = &obj.missing_step_penalty {
            penalties.missing_step = c.non_negative("objective.missing_step_penalty", v)?;
        }
        if let Some(v) = &obj.low_pelvis_fraction {
            penalties.low_pelvis_fraction = c.non_negative("objective.low_pelvis_fraction", v)?;
            if penalties.low_pelvis_fraction >= 1.0 {
                return Err(c.at(
                    v.span(),
                    format!(
                        "`objective.low_pelvis_fraction` is {}; expected a fraction of the starting pelvis height below 1",
                        penalties.low_pelvis_fraction
                    ),
                ));
            }
        }
        if let Some(v) = &obj.low_pelvis_penalty {
            penalties.low_pelvis = c.non_negative("objective.low_pelvis_penalty", v)?;
        }
    }

    let data_dir = measured_motion::shared_data_dir(&c.dir.canonicalize().unwrap_or(c.dir.clone()));
    let initial = match &raw.initial_state {
        None => InitialSource::Gait2392(default_gait2392(data_dir.as_deref(), &c, None)?),
        Some(i) => match c.choice("initial_state.source", &i.source, &["gait2392", "standing"])? {
            "gait2392" => InitialSource::Gait2392(match &i.gait2392 {
                Some(p) => c.path(p),
                None => default_gait2392(data_dir.as_deref(), &c, Some(i.source.span()))?,
            }),
            _ => {
                c.not_for(
                    "initial_state.gait2392",
                    i.gait2392.as_ref().map(|v| v.span()),
                    "to source = \"standing\"",
                )?;
                InitialSource::Standing
            }
        },
    };

    let start = match &raw.start {
        None => StartGuess::Middle,
        Some(s) => {
            let guess = c.choice("start.guess", &s.guess, &["emg", "file", "middle"])?;
            let emg_keys = [
                ("start.data_dir", s.data_dir.as_ref().map(|v| v.span())),
                ("start.emg_scale", s.emg_scale.as_ref().map(|v| v.span())),
                (
                    "start.emg_threshold",
                    s.emg_threshold.as_ref().map(|v| v.span()),
                ),
                (
                    "start.default_amplitude",
                    s.default_amplitude.as_ref().map(|v| v.span()),
                ),
            ];
            if guess != "file" {
                c.not_for(
                    "start.file",
                    s.file.as_ref().map(|v| v.span()),
                    "unless guess = \"file\"",
                )?;
            }
            if guess != "emg" {
                for (key, span) in emg_keys {
                    c.not_for(key, span, "unless guess = \"emg\"")?;
                }
            }
            match guess {
                "emg" => StartGuess::Emg {
                    data_dir: match &s.data_dir {
                        Some(p) => c.path(p),
                        None => data_dir.clone().ok_or_else(|| {
                            c.at(
                                s.guess.span(),
                                "guess = \"emg\" needs the shared data folder: none found beside this file's folders; give `start.data_dir`".into(),
                            )
                        })?,
                    },
                    scale: match &s.emg_scale {
                        Some(v) => c.fraction("start.emg_scale", v)?,
                        None => 0.4,
                    },
                    threshold: match &s.emg_threshold {
                        Some(v) => c.fraction("start.emg_threshold", v)?,
                        None => 0.3,
                    },
                    default_amplitude: match &s.default_amplitude {
                        Some(v) => c.fraction("start.default_amplitude", v)?,
                        None => 0.05,
                    },
                },
                "file" => StartGuess::File(match &s.file {
                    Some(p) => c.path(p),
                    None => {
                        return Err(c.at(
                            s.guess.span(),
                            "guess = \"file\" needs `file` (a stimulation file)".into(),
                        ))
                    }
                }),
                _ => StartGuess::Middle,
            }
        }
    };

    Ok(RunConfig {
        file: path.to_path_buf(),
        model,
        seed,
        threads,
        out_dir,
        form,
        period,
        optimizer,
        max_evaluations,
        max_iterations,
        duration,
        steps,
        rtol,
        atol,
        jacobian_reuse,
        stop_at_stimulation_edges,
        output_step,
        evaluation_budget,
        weights,
        rms_motion_weight,
        step_rule,
        penalties,
        initial,
        start,
    })
}

fn default_gait2392(
    data_dir: Option<&Path>,
    _c: &Checker,
    _span: Option<std::ops::Range<usize>>,
) -> Result<PathBuf, ConfigError> {
    // Without a shared data folder, the conventional one beside the workspace: a walk then
    // falls back on the committed trial bundle (`walking::trial_bundle`), and an optimisation
    // says the trial is missing when it reads it.
    let data = data_dir
        .map(Path::to_path_buf)
        .unwrap_or_else(crate::models::default_data_dir);
    Ok(data.join("opensim-models/Pipelines/Gait2392_Simbody"))
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
model = "kudo2seg"
seed = 7
threads = 2

[parametrisation]
form = "piecewise-linear"
nodes = 6

[optimizer]
method = "cmaes"
sigma0 = 0.1
max_evaluations = 100

[simulation]
duration_s = 0.5

[objective]
c2 = 0.2

[initial_state]
source = "standing"
"#;

    fn err(text: &str) -> String {
        parse_config(text, Path::new("/tmp/runs/config.toml"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_good_file_and_its_defaults() {
        let c = parse_config(GOOD, Path::new("/tmp/runs/config.toml")).unwrap();
        assert_eq!(c.form, Form::PiecewiseLinear { nodes: 6 });
        assert_eq!(c.period, 1.12);
        assert_eq!(c.out_dir, Path::new("/tmp/runs/run"));
        assert_eq!(c.weights, [1.0, 0.2, 0.02, 0.1]);
        assert_eq!(
            c.rms_motion_weight, 0.0,
            "the thesis's objective unless asked"
        );
        assert_eq!(c.objective_settings().weights.rms_ang_motion, 0.0);
        let tracking = parse_config(
            &GOOD.replace("c2 = 0.2", "c2 = 0.2\nc_rms_motion = 0.5"),
            Path::new("/tmp/runs/config.toml"),
        )
        .unwrap();
        assert_eq!(tracking.objective_settings().weights.rms_ang_motion, 0.5);
        // A new W every step unless the file asks to keep one.
        assert_eq!(c.jacobian_reuse, 1);
        assert_eq!(c.simulation_settings().jacobian_reuse, 1);
        let kept = parse_config(
            &GOOD.replace(
                "duration_s = 0.5",
                "duration_s = 0.5
jacobian_reuse = 4",
            ),
            Path::new("/tmp/runs/config.toml"),
        )
        .unwrap();
        assert_eq!(kept.simulation_settings().jacobian_reuse, 4);
        // The integrator runs across the pulse edges unless the file asks it to stop there.
        assert!(!c.simulation_settings().stop_at_breakpoints);
        let edges = parse_config(
            &GOOD.replace(
                "duration_s = 0.5",
                "duration_s = 0.5
stop_at_stimulation_edges = true",
            ),
            Path::new("/tmp/runs/config.toml"),
        )
        .unwrap();
        assert!(edges.simulation_settings().stop_at_breakpoints);
        assert!(
            crate::walking::WalkSettings::from_run_config(&edges)
                .simulation()
                .stop_at_breakpoints
        );
        assert_eq!(c.steps, 3);
        assert_eq!(c.duration, 0.5);
        assert_eq!(c.max_evaluations, Some(100));
        assert_eq!(c.initial, InitialSource::Standing);
        assert_eq!(c.start, StartGuess::Middle);
        let OptimizerConfig::Cmaes(s) = &c.optimizer else {
            panic!("cmaes");
        };
        assert_eq!(s.sigma0, 0.1);
        assert!(!s.diagonal, "full CMA-ES unless asked");
        let sep = parse_config(
            &GOOD.replace("sigma0 = 0.1", "sigma0 = 0.1\ndiagonal = true"),
            Path::new("/tmp/runs/config.toml"),
        )
        .unwrap();
        let OptimizerConfig::Cmaes(s) = &sep.optimizer else {
            panic!("cmaes");
        };
        assert!(s.diagonal);
        assert_eq!(s.min_std, 0.0, "no floor unless asked");
        let floored = parse_config(
            &GOOD.replace("sigma0 = 0.1", "sigma0 = 0.1\nmin_std = 0.0015"),
            Path::new("/tmp/runs/config.toml"),
        )
        .unwrap();
        let OptimizerConfig::Cmaes(s) = &floored.optimizer else {
            panic!("cmaes");
        };
        assert_eq!(s.min_std, 0.0015);
    }

    #[test]
    fn bad_files_are_rejected_with_file_place_key_and_expectation() {
        assert_eq!(
            err(&GOOD.replace("sigma0 = 0.1", "sigma0 = -0.1")),
            "/tmp/runs/config.toml:12:10: `optimizer.sigma0` is -0.1; expected a positive number"
        );
        assert_eq!(
            err(&GOOD.replace("method = \"cmaes\"", "method = \"nelder-mead\"")),
            "/tmp/runs/config.toml:11:10: `optimizer.method` is \"nelder-mead\"; expected one of \"cmaes\", \"bremermann\", \"compass\""
        );
        let unknown = err(&GOOD.replace("nodes = 6", "nodes = 6\nknots = 3"));
        assert!(
            unknown
                .starts_with("/tmp/runs/config.toml:9:1: unknown field `knots`, expected one of"),
            "{unknown}"
        );
        let typed = err(&GOOD.replace("seed = 7", "seed = \"seven\""));
        assert!(
            typed.starts_with("/tmp/runs/config.toml:3:8: invalid type: string"),
            "{typed}"
        );
        assert_eq!(
            err(&GOOD.replace("nodes = 6", "nodes = 1")),
            "/tmp/runs/config.toml:8:9: `parametrisation.nodes` is 1; expected an integer ≥ 2"
        );
        assert!(err(&GOOD.replace("nodes = 6\n", "")).contains("needs `nodes`"));
        let typed = err(&GOOD.replace("sigma0 = 0.1", "diagonal = 1"));
        assert!(
            typed.starts_with(
                "/tmp/runs/config.toml:12:12: invalid type: integer `1`, expected a boolean"
            ),
            "{typed}"
        );
        assert_eq!(
            err(&GOOD.replace("sigma0 = 0.1", "min_std = 1.5")),
            "/tmp/runs/config.toml:12:11: `optimizer.min_std` is 1.5; expected a fraction of each range, at least 0 and below 1"
        );
        assert!(err(&GOOD.replace("sigma0 = 0.1", "step = 0.1"))
            .contains("`optimizer.step` does not apply to method = \"cmaes\""));
        assert!(
            err(&GOOD.replace("model = \"kudo2seg\"", "model = \"kudo9seg\"")).starts_with(
                "/tmp/runs/config.toml:2:9: `model` is \"kudo9seg\"; expected a generated model"
            )
        );
        assert_eq!(
            err(&GOOD.replace("duration_s = 0.5", "duration_s = 0.5\njacobian_reuse = 0")),
            "/tmp/runs/config.toml:17:18: `simulation.jacobian_reuse` is 0; expected an integer ≥ 1"
        );
        let missing = err(&GOOD.replace("seed = 7\n", ""));
        assert!(missing.contains("missing field `seed`"), "{missing}");
        assert!(err(&GOOD.replace("c2 = 0.2", "c2 = -1.0"))
            .contains("`objective.c2` is -1; expected a number ≥ 0"));
        assert_eq!(
            err(&GOOD.replace("c2 = 0.2", "c2 = 0.2\nc_rms_motion = -2.0")),
            "/tmp/runs/config.toml:20:16: `objective.c_rms_motion` is -2; expected a number ≥ 0"
        );
        assert!(err(&(GOOD.to_string() + "\n[start]\nguess = \"file\"\n")).contains("needs `file`"));
        assert!(
            err(&(GOOD.to_string() + "\n[start]\nguess = \"middle\"\nemg_scale = 0.5\n"))
                .contains("`start.emg_scale` does not apply unless guess = \"emg\"")
        );
    }

    #[test]
    fn the_bundled_configurations_parse() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../optimizations");
        // Reading them looks up the shared data folder (the Gait2392 trial, the EMG).
        if measured_motion::shared_data_dir(&root).is_none() {
            eprintln!("skipped: no shared data folder (set NMSIM_SHARED_DATA)");
            return;
        }
        let thesis = read_config(&root.join("kudo2seg-thesis/config.toml")).unwrap();
        assert_eq!(thesis.form, Form::Thesis);
        assert!(matches!(thesis.initial, InitialSource::Gait2392(_)));
        // Both start from the first run's best stimulation, which is committed.
        let StartGuess::File(start) = &thesis.start else {
            panic!("the bundled runs start from a file");
        };
        assert!(start.is_file(), "{}", start.display());
        let pwl = read_config(&root.join("kudo2seg-pwl/config.toml")).unwrap();
        assert_eq!(pwl.form, Form::PiecewiseLinear { nodes: 6 });
        assert_eq!(pwl.weights, thesis.weights);
        let StartGuess::File(pwl_start) = &pwl.start else {
            panic!("the bundled runs start from a file");
        };
        assert_eq!(
            pwl_start.canonicalize().unwrap(),
            start.canonicalize().unwrap()
        );
        assert_eq!(
            (thesis.rms_motion_weight, pwl.rms_motion_weight),
            (0.0, 0.0)
        );
        // The tracking runs: the same set-up plus RMS_ang over the motion, started from the
        // runs above.
        for (name, base) in [("thesis", &thesis), ("pwl", &pwl)] {
            let t =
                read_config(&root.join(format!("kudo2seg-{name}-tracking/config.toml"))).unwrap();
            assert_eq!(t.form, base.form);
            assert_eq!(t.weights, base.weights);
            assert_eq!(t.rms_motion_weight, 1.0);
            assert_eq!(
                (t.duration, t.steps, t.step_rule, t.penalties),
                (base.duration, base.steps, base.step_rule, base.penalties)
            );
            let StartGuess::File(f) = &t.start else {
                panic!("the tracking runs start from a file");
            };
            assert!(f.ends_with(format!("kudo2seg-{name}/run/best_stimulation.csv")));
        }
        // The restarts: the same set-up and objective from the first runs' bests, a smaller σ₀.
        for (name, base) in [("thesis", &thesis), ("pwl", &pwl)] {
            let r =
                read_config(&root.join(format!("kudo2seg-{name}-restart/config.toml"))).unwrap();
            assert_eq!(r.objective_settings(), base.objective_settings());
            assert_eq!(r.simulation_settings(), base.simulation_settings());
            assert_eq!((r.form, r.period), (base.form, base.period));
            let (OptimizerConfig::Cmaes(a), OptimizerConfig::Cmaes(b)) =
                (&r.optimizer, &base.optimizer)
            else {
                panic!("CMA-ES runs");
            };
            assert_eq!((a.sigma0, a.population), (0.005, b.population));
            let StartGuess::File(f) = &r.start else {
                panic!("the restarts start from a file");
            };
            assert!(f.ends_with(format!("kudo2seg-{name}/run/best_stimulation.csv")));
        }
    }

    #[test]
    fn bremermann_settings() {
        let text = GOOD.replace(
            "method = \"cmaes\"\nsigma0 = 0.1",
            "method = \"bremermann\"\nstep = 0.05\nstagnation_iterations = 500",
        );
        let c = parse_config(&text, Path::new("/tmp/runs/config.toml")).unwrap();
        let OptimizerConfig::Bremermann(b) = &c.optimizer else {
            panic!("bremermann");
        };
        assert_eq!((b.step, b.stagnation_iterations), (0.05, 500));
        assert!(err(&text.replace("step = 0.05", "sigma0 = 0.05"))
            .contains("`optimizer.sigma0` does not apply to method = \"bremermann\""));
    }

    #[test]
    fn compass_settings() {
        let text = GOOD.replace(
            "method = \"cmaes\"\nsigma0 = 0.1",
            "method = \"compass\"\nstep = 0.003\nmin_step = 0.001\nmax_step = 0.02\nstagnation_iterations = 40",
        );
        let c = parse_config(&text, Path::new("/tmp/runs/config.toml")).unwrap();
        let OptimizerConfig::Compass(o) = &c.optimizer else {
            panic!("compass");
        };
        assert_eq!(
            (o.step, o.min_step, o.max_step, o.stagnation_iterations),
            (0.003, 0.001, 0.02, 40)
        );
        let e = err(&text.replace("step = 0.003", "sigma0 = 0.003"));
        assert!(
            e.contains("`optimizer.sigma0` does not apply to method = \"compass\" (it is for method = \"cmaes\")"),
            "{e}"
        );
        let e = err(&text.replace("max_step = 0.02", "max_lambda = 2.0"));
        assert!(e.contains("`optimizer.max_lambda` does not apply"), "{e}");
        let e = err(&text.replace("min_step = 0.001", "min_step = 0.01"));
        assert!(
            e.starts_with("/tmp/runs/config.toml:")
                && e.contains(
                    "min_step 0.01 ≤ step 0.003 ≤ max_step 0.02; expected them in that order"
                ),
            "{e}"
        );
        let c = parse_config(
            &GOOD.replace("sigma0 = 0.1", "sigma0 = 0.1\nscore_start = true"),
            Path::new("/tmp/runs/config.toml"),
        )
        .unwrap();
        assert!(matches!(&c.optimizer, OptimizerConfig::Cmaes(s) if s.score_start));
        let e = err(&text.replace("max_step = 0.02", "max_step = 0.02\nscore_start = true"));
        assert!(e.contains("`optimizer.score_start` does not apply"), "{e}");
        let e = err(&GOOD.replace("sigma0 = 0.1", "sigma0 = 0.1\nmin_step = 0.001"));
        assert!(
            e.contains("`optimizer.min_step` does not apply to method = \"cmaes\" (it is for method = \"compass\")"),
            "{e}"
        );
    }
}
