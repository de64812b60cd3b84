//! `nmsim simulate`: forward simulation of any generated model through the runtime's one
//! driver ([`runtime::simulation`]), with OpenSim `.sto` files, a CSV and PNG plots. This
//! module only parses, reads the input files and formats the rows.
//!
//! A model with muscles is a musculoskeletal model ([`MusculoskeletalOde`]: skeleton,
//! muscles, ground contact, passive moments, driven by a stimulation; Rosenbrock-W by default);
//! any other is passive ([`PassiveOde`]: zero inputs; Dormand-Prince by default). One set of
//! flags serves both; the stimulation and support flags on a passive model are refused.
//!
//! Stimulation: either a table of thesis-style profiles (`--stim FILE`, one
//! `muscle,onset_s,offset_s,amplitude` line per muscle) or of periodic piecewise-linear
//! excitations (header `muscle,node_0,…,node_{K−1}`), read by
//! [`runtime::stimulation::parse_table`]; the left side mirrors the right half a cycle later
//! unless `--no-mirror`; unlisted muscles get none) or one constant for every muscle
//! (`--constant-stim X`; the default is 0).
//!
//! Initial state: `--initial-state FILE.json` with `{"q": [...], "u": [...], "activation": x
//! or [...]}` (`u` and `activation` optional; `activation` only for a model with muscles), or
//! else, for a musculoskeletal model, the neutral posture (every coordinate 0) with the pelvis
//! (`pelvis_ty`) lowered until each contact point carries an equal share of the body weight,
//! and for a passive model the zero state. The activation defaults to the stimulation at
//! t = 0, and every CE length starts in isometric equilibrium, so there is no start-up
//! transient in the muscles.
//!
//! `--support` adds [`Support::pelvis_except_height`]: springs holding the pelvis's horizontal
//! position and orientation, but not its height, for quiet standing.
//!
//! Files in `--out-dir`, one row at a time as the simulation runs, whole rows only
//! ([`crate::row_file`]), so a run that fails or is killed keeps every finished row:
//! `states.sto` (every state variable, named as [`runtime::simulation::state_variable_name`]
//! says: `<coordinate>` in rad or m, `<coordinate>_u`, `<muscle>.activation`,
//! `<muscle>.fiber_length` in m), for a musculoskeletal model `muscle_forces.sto`
//! (`<muscle>.tendon_force`, N) and `contact_forces.sto` (`<point>.force_x|y|z` in the ground
//! frame and `total.force_x|y|z`, N), `simulation.csv` (the state and those outputs, or for a
//! passive model `kinetic_energy` and `potential_energy`, J), and at the end the plots
//! `joint_angles.png` and, with muscles, `muscle_forces.png` (the six muscles with the largest
//! peak force) and `vertical_grf.png` (vertical ground reaction force per foot).

use crate::row_file::RowFile;
use anyhow::Context;
use plotters::prelude::*;
use runtime::dynamics::{Data, PassiveOde};
use runtime::muscle::ACTIVATION_MIN;
use runtime::musculoskeletal::{
    contact_names, contact_sides, initial_state, standing_posture, ConstantStimulation,
    MusculoskeletalOde, Outputs, PelvisSupportGains, Stimulation, Support, TableStimulation,
};
use runtime::simulation::{
    state_variable_names, Method, Output, Row, Settings, SimulationError, SimulationStats,
    Simulator, StepLeader,
};
use runtime::stimulation::{parse_table, THESIS_STRIDE};
use runtime::system::{Energy, System};
use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// Integration methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum IntegratorArg {
    /// Rosenbrock-W ROS34PW2, order 3, with the stiff part of the Jacobian implicit (contact,
    /// tendons, muscle states); the default for a model with muscles
    Rosenbrock,
    /// Explicit Dormand-Prince 5(4); the default for a passive model
    Dopri5,
    /// Classical Runge-Kutta with the fixed step `--step`
    Rk4,
}

/// Arguments of `nmsim simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Generated model name (`nmsim list` shows them).
    #[arg(long)]
    pub model: String,
    /// Simulated time (s).
    #[arg(long, default_value_t = 1.68, allow_negative_numbers = true)]
    pub duration: f64,
    /// Initial state, JSON {"q": [...], "u": [...], "activation": x or [...]}.
    #[arg(long)]
    pub initial_state: Option<PathBuf>,
    /// Stimulation table (CSV: muscle,onset_s,offset_s,amplitude; or muscle,node_0,…,node_{K−1}). models with muscles.
    #[arg(long, conflicts_with = "constant_stim")]
    pub stim: Option<PathBuf>,
    /// One constant stimulation for every muscle, from 0 to 1 (default 0 without --stim);
    /// models with muscles.
    #[arg(long)]
    pub constant_stim: Option<f64>,
    /// Cycle period of the stimulation table (s) [default: 1.12, the thesis's stride].
    #[arg(long)]
    pub period: Option<f64>,
    /// Smooth edges of the stimulation pulses (s) [default: 0, the thesis's rectangular
    /// pulses].
    #[arg(long)]
    pub ramp: Option<f64>,
    /// Do not drive left muscles with their right counterparts' profiles half a cycle later.
    #[arg(long)]
    pub no_mirror: bool,
    /// Hold the pelvis's horizontal position and orientation (not its height) with springs;
    /// models with muscles.
    #[arg(long)]
    pub support: bool,
    /// Integration method [default: rosenbrock with muscles, dopri5 without].
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorArg>,
    /// Relative tolerance of rosenbrock and dopri5 [default: 1e-4 with muscles (0.009° on
    /// kudo2seg over 1.68 s; OpenSim's default accuracy is 1e-3), 1e-8 without].
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance [default: 1e-6 with muscles, 1e-10 without].
    #[arg(long)]
    pub atol: Option<f64>,
    /// Steps one Jacobian approximation of rosenbrock serves (1: renewed every step; 4 saves
    /// about 14 % on kudo2seg at rtol 1e-3, nothing at 1e-4).
    #[arg(long, default_value_t = 1)]
    pub jacobian_reuse: usize,
    /// Step (s): the fixed step of rk4 (needed), the largest step of rosenbrock and dopri5.
    #[arg(long)]
    pub step: Option<f64>,
    /// Interval between output rows (s) [default: 0.002].
    #[arg(long, conflicts_with = "every_step")]
    pub output_step: Option<f64>,
    /// A row after every accepted step instead of on a grid.
    #[arg(long)]
    pub every_step: bool,
    /// Directory for the .sto, CSV and PNG files (created if missing).
    #[arg(long)]
    pub out_dir: PathBuf,
    /// Do not draw a progress bar.
    #[arg(long)]
    pub no_progress: bool,
}

/// Output rows every 2 ms unless asked otherwise.
const OUTPUT_STEP: f64 = 0.002;

/// The driver's settings from the flags, with the defaults of the model's kind.
fn settings(args: &SimulateArgs, musculoskeletal: bool) -> anyhow::Result<Settings> {
    let defaults = if musculoskeletal {
        Settings::musculoskeletal(args.duration)
    } else {
        Settings::passive(args.duration)
    };
    let integrator = args.integrator.unwrap_or(if musculoskeletal {
        IntegratorArg::Rosenbrock
    } else {
        IntegratorArg::Dopri5
    });
    let (method, max_step) = match integrator {
        IntegratorArg::Rosenbrock => (Method::RosenbrockW, args.step),
        IntegratorArg::Dopri5 => (Method::DormandPrince, args.step),
        IntegratorArg::Rk4 => match args.step {
            Some(step) => (Method::Rk4 { step }, None),
            None => anyhow::bail!("--integrator rk4 needs a fixed step: give --step"),
        },
    };
    if integrator == IntegratorArg::Rosenbrock && !musculoskeletal {
        anyhow::bail!(
            "--integrator rosenbrock needs the stiff Jacobian of a model with muscles; `{}` has none: use dopri5 or rk4",
            args.model
        );
    }
    if matches!(method, Method::Rk4 { .. }) && (args.rtol.is_some() || args.atol.is_some()) {
        anyhow::bail!("--rtol and --atol apply to rosenbrock and dopri5, not to rk4's fixed step");
    }
    let settings = Settings {
        duration: args.duration,
        output: if args.every_step {
            Output::EveryStep
        } else {
            Output::Interval(args.output_step.unwrap_or(OUTPUT_STEP))
        },
        method,
        rtol: args.rtol.unwrap_or(defaults.rtol),
        atol: args.atol.unwrap_or(defaults.atol),
        max_step,
        jacobian_reuse: args.jacobian_reuse,
        stop_at_breakpoints: false,
    };
    settings.check()?;
    Ok(settings)
}

/// The flags that need muscles, refused on a passive model.
fn refuse_muscle_flags(args: &SimulateArgs, sys: &dyn System) -> anyhow::Result<()> {
    let given: Vec<&str> = [
        ("--stim", args.stim.is_some()),
        ("--constant-stim", args.constant_stim.is_some()),
        ("--period", args.period.is_some()),
        ("--ramp", args.ramp.is_some()),
        ("--no-mirror", args.no_mirror),
        ("--support", args.support),
    ]
    .into_iter()
    .filter_map(|(flag, on)| on.then_some(flag))
    .collect();
    if given.is_empty() {
        return Ok(());
    }
    anyhow::bail!(
        "{} appl{} to models with muscles; `{}` has none (it is simulated passively, with zero inputs)",
        given.join(", "),
        if given.len() == 1 { "ies only" } else { "y only" },
        sys.name()
    )
}

/// The initial-state file's contents.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct InitialFile {
    q: Vec<f64>,
    #[serde(default)]
    u: Option<Vec<f64>>,
    #[serde(default)]
    activation: Option<Activation>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(untagged)]
enum Activation {
    All(f64),
    Each(Vec<f64>),
}

/// `q`, `u` and (with muscles) the activation from the file at `path`; `stim0` is the
/// activation when the file gives none.
pub fn read_initial(
    path: &Path,
    sys: &dyn System,
    stim0: &[f64],
) -> anyhow::Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    const EXPECTED: &str = r#"expected {"q": [...], "u": [...], "activation": x or [...]} ("u" and "activation" optional)"#;
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read initial state `{}`", path.display()))?;
    let file: InitialFile = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("initial state `{}`: {e}; {EXPECTED}", path.display()))?;
    let (n, n_m) = (sys.n_q(), sys.muscle_names().len());
    let check = |key: &str, len: usize, expected: usize, what: &str| {
        if len == expected {
            Ok(())
        } else {
            Err(anyhow::anyhow!(
                "initial state `{}`: `{key}` has {len} values but model `{}` has {expected} {what}",
                path.display(),
                sys.name()
            ))
        }
    };
    check("q", file.q.len(), n, "coordinates")?;
    let u = file.u.unwrap_or_else(|| vec![0.0; n]);
    check("u", u.len(), n, "coordinates")?;
    let activation = match file.activation {
        Some(_) if n_m == 0 => anyhow::bail!(
            "initial state `{}`: `activation` given, but model `{}` has no muscles",
            path.display(),
            sys.name()
        ),
        None => stim0.to_vec(),
        Some(Activation::All(a)) => vec![a; n_m],
        Some(Activation::Each(a)) => {
            check("activation", a.len(), n_m, "muscles")?;
            a
        }
    };
    for (key, values) in [("q", &file.q), ("u", &u), ("activation", &activation)] {
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            anyhow::bail!(
                "initial state `{}`: `{key}[{i}]` is {}; expected a finite number",
                path.display(),
                values[i]
            );
        }
    }
    Ok((file.q, u, activation))
}

fn build_stimulation(
    args: &SimulateArgs,
    sys: &dyn System,
) -> anyhow::Result<(Box<dyn Stimulation + Send>, String)> {
    let period = args.period.unwrap_or(THESIS_STRIDE);
    let ramp = args.ramp.unwrap_or(0.0);
    if !(ramp.is_finite() && ramp >= 0.0) {
        anyhow::bail!("--ramp must be a non-negative number of seconds, got {ramp}");
    }
    if let Some(path) = &args.stim {
        let (stimulation, name) = read_stimulation(path, sys, period, ramp, !args.no_mirror)?;
        let note = format!(
            "stimulation from `{name}` ({}): {} of {} muscles stimulated (period {period} s{})",
            stimulation.form(),
            stimulation.n_stimulated(),
            sys.muscle_names().len(),
            if args.no_mirror {
                ""
            } else {
                ", left mirrors right"
            }
        );
        return Ok((Box::new(stimulation), note));
    }
    let value = args.constant_stim.unwrap_or(0.0);
    if !(0.0..=1.0).contains(&value) {
        anyhow::bail!("--constant-stim must be from 0 to 1, got {value}");
    }
    Ok((
        Box::new(ConstantStimulation(value)),
        format!("constant stimulation {value} for every muscle"),
    ))
}

/// The stimulation file at `path` for `sys`, in either form
/// ([`runtime::stimulation::parse_table`]: `muscle,onset_s,offset_s,amplitude` profiles, or
/// `muscle,node_0,…` piecewise-linear nodes, told apart by the header), and the name it is
/// reported by. `ramp` applies to the profiles only.
pub fn read_stimulation(
    path: &Path,
    sys: &dyn System,
    period: f64,
    ramp: f64,
    mirror: bool,
) -> anyhow::Result<(TableStimulation, String)> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read stimulation table `{}`", path.display()))?;
    let name = path.display().to_string();
    let table = parse_table(&text, &name, period, ramp)?;
    let stimulation =
        TableStimulation::from_table(sys.muscle_names(), &table, mirror, &name, sys.name())?;
    Ok((stimulation, name))
}

/// The open output files.
struct Files {
    states: RowFile,
    /// With muscles: tendon forces and contact forces.
    forces: Option<(RowFile, RowFile)>,
    csv: RowFile,
    /// Scratch: a row of contact forces and their totals.
    contact_row: Vec<f64>,
}

impl Files {
    fn create(dir: &Path, sys: &dyn System, dim: usize) -> anyhow::Result<Self> {
        let states = state_variable_names(sys, dim);
        let sto = |file: &str, columns: &[String]| {
            let path = dir.join(file);
            RowFile::sto(&path, sys.name(), columns)
                .with_context(|| format!("cannot create `{}`", path.display()))
        };
        let mut csv_columns = states.clone();
        let forces = if sys.muscle_names().is_empty() {
            csv_columns.extend(["kinetic_energy", "potential_energy"].map(String::from));
            None
        } else {
            let tendon: Vec<String> = sys
                .muscle_names()
                .iter()
                .map(|m| format!("{m}.tendon_force"))
                .collect();
            let mut contacts: Vec<String> = Vec::new();
            for name in contact_names(sys).into_iter().chain(["total"]) {
                for axis in ["x", "y", "z"] {
                    contacts.push(format!("{name}.force_{axis}"));
                }
            }
            csv_columns.extend(tendon.iter().cloned());
            csv_columns.extend(contacts.iter().cloned());
            Some((
                sto("muscle_forces.sto", &tendon)?,
                sto("contact_forces.sto", &contacts)?,
            ))
        };
        let csv_path = dir.join("simulation.csv");
        let csv = RowFile::csv(&csv_path, &csv_columns)
            .with_context(|| format!("cannot create `{}`", csv_path.display()))?;
        Ok(Files {
            states: sto("states.sto", &states)?,
            forces,
            csv,
            contact_row: Vec::with_capacity(3 * sys.contact_points().len() + 3),
        })
    }

    fn passive_row(&mut self, t: f64, x: &[f64], energy: &Energy) -> std::io::Result<()> {
        self.states.row(t, &[x])?;
        self.csv.row(t, &[x, &[energy.kinetic, energy.potential]])
    }

    fn musculoskeletal_row(&mut self, t: f64, x: &[f64], o: &Outputs) -> std::io::Result<()> {
        self.states.row(t, &[x])?;
        self.contact_row.clear();
        self.contact_row
            .extend(o.contact_forces.iter().flatten().copied());
        self.contact_row.extend(o.total_contact_force());
        if let Some((tendon, contacts)) = &mut self.forces {
            tendon.row(t, &[&o.tensions])?;
            contacts.row(t, &[&self.contact_row])?;
        }
        self.csv.row(t, &[x, &o.tensions, &self.contact_row])
    }
}

/// What the plots and the summary need, kept in memory.
#[derive(Default)]
struct Series {
    times: Vec<f64>,
    /// Per plotted coordinate, its values (deg).
    angles: Vec<Vec<f64>>,
    /// Per muscle, its tendon force (N).
    forces: Vec<Vec<f64>>,
    /// Right and left vertical GRF (N).
    grf: [Vec<f64>; 2],
    /// Energy at the first row, the largest |E − E(0)| and the largest kinetic energy (J).
    energy_start: f64,
    max_energy_drift: f64,
    max_kinetic: f64,
}

impl Series {
    fn push(&mut self, t: f64, x: &[f64], plotted: &[usize]) {
        self.times.push(t);
        for (s, &k) in self.angles.iter_mut().zip(plotted) {
            s.push(x[k].to_degrees());
        }
    }

    fn energy(&mut self, e: &Energy) {
        if self.times.len() == 1 {
            self.energy_start = e.total();
        }
        self.max_energy_drift = self
            .max_energy_drift
            .max((e.total() - self.energy_start).abs());
        self.max_kinetic = self.max_kinetic.max(e.kinetic);
    }
}

/// The coordinates worth plotting: the sagittal joint angles by name, or else every
/// coordinate that is not a pelvis translation (at most eight).
fn plotted_coordinates(sys: &dyn System) -> Vec<usize> {
    let names = sys.coordinate_names();
    let sagittal: Vec<usize> = (0..names.len())
        .filter(|&k| {
            let n = names[k];
            n.starts_with("hip_flexion")
                || n.starts_with("knee_angle")
                || n.starts_with("ankle_angle")
                || n.ends_with("_extension")
        })
        .collect();
    if !sagittal.is_empty() {
        return sagittal;
    }
    (0..names.len())
        .filter(|&k| !matches!(names[k], "pelvis_tx" | "pelvis_ty" | "pelvis_tz"))
        .take(8)
        .collect()
}

fn progress_bar(args: &SimulateArgs, name: &'static str) -> indicatif::ProgressBar {
    if args.no_progress {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new((args.duration.max(0.0) * 1000.0).ceil() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} ms simulated ({elapsed}, eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_message(name);
    bar
}

/// `nmsim simulate`.
pub fn run(args: &SimulateArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let sys = crate::models::system(&args.model)?;
    let musculoskeletal = !sys.muscle_names().is_empty();
    if !musculoskeletal {
        refuse_muscle_flags(args, sys)?;
    }
    let settings = settings(args, musculoskeletal)?;
    let (n, n_m) = (sys.n_q(), sys.muscle_names().len());
    let plotted = plotted_coordinates(sys);
    let mut series = Series {
        angles: vec![Vec::new(); plotted.len()],
        forces: vec![Vec::new(); n_m],
        ..Default::default()
    };
    let mut io_error = None;
    let started;
    let (result, rows, dim, leaders) = if musculoskeletal {
        let (mut stimulation, stim_note) = build_stimulation(args, sys)?;
        let mut stim0 = vec![0.0; n_m];
        stimulation.fill(0.0, &mut stim0);
        let stim0: Vec<f64> = stim0.iter().map(|s| s.clamp(ACTIVATION_MIN, 1.0)).collect();
        let (q, u, activation) = match &args.initial_state {
            Some(path) => read_initial(path, sys, &stim0)?,
            None => (standing_posture(sys), vec![0.0; n], stim0.clone()),
        };
        let init =
            initial_state(sys, &q, &u, &activation).map_err(|e| match &args.initial_state {
                Some(path) => anyhow::anyhow!("initial state `{}`: {e}", path.display()),
                None => anyhow::anyhow!("{e}"),
            })?;
        let mut ode = MusculoskeletalOde::new(sys, stimulation);
        if args.support {
            ode.support = Support::pelvis_except_height(sys, &q, PelvisSupportGains::default())?;
        }
        create_dir(&args.out_dir)?;
        writeln!(out, "{}: {stim_note}", sys.name())?;
        if !init.slack.is_empty() {
            let names: Vec<&str> = init.slack.iter().map(|&i| sys.muscle_names()[i]).collect();
            writeln!(
                out,
                "slack tendons at the initial posture (CE length set to just taut): {}",
                names.join(", ")
            )?;
        }
        let dim = init.x.len();
        let mut files = Files::create(&args.out_dir, sys, dim)?;
        let (right, left) = contact_sides(sys);
        let progress = progress_bar(args, sys.name());
        let mut x = init.x;
        let mut simulator = Simulator::new(dim, settings)?;
        simulator.count_step_leaders(true);
        started = std::time::Instant::now();
        let result = simulator.run(&mut ode, &mut x, &mut |r: Row<Outputs>| {
            if let Err(e) = files.musculoskeletal_row(r.t, r.state, r.outputs) {
                io_error = Some(e);
                return ControlFlow::Break(());
            }
            series.push(r.t, r.state, &plotted);
            for (s, f) in series.forces.iter_mut().zip(&r.outputs.tensions) {
                s.push(*f);
            }
            series.grf[0].push(r.outputs.vertical_contact_force(&right));
            series.grf[1].push(r.outputs.vertical_contact_force(&left));
            progress.set_position((r.t * 1000.0) as u64);
            ControlFlow::Continue(())
        });
        progress.finish_and_clear();
        let leaders = simulator.ranked_step_leaders(&ode);
        (result, files.states.rows(), dim, leaders)
    } else {
        let dim = 2 * n;
        let mut x = vec![0.0; dim];
        if let Some(path) = &args.initial_state {
            let (q, u, _) = read_initial(path, sys, &[])?;
            x[..n].copy_from_slice(&q);
            x[n..].copy_from_slice(&u);
        }
        create_dir(&args.out_dir)?;
        let mut files = Files::create(&args.out_dir, sys, dim)?;
        let mut data = Data::new(sys);
        let mut ode = PassiveOde::new(sys, &mut data);
        let progress = progress_bar(args, sys.name());
        let mut simulator = Simulator::new(dim, settings)?;
        simulator.count_step_leaders(true);
        started = std::time::Instant::now();
        let result = simulator.run(&mut ode, &mut x, &mut |r: Row<Energy>| {
            if let Err(e) = files.passive_row(r.t, r.state, r.outputs) {
                io_error = Some(e);
                return ControlFlow::Break(());
            }
            series.push(r.t, r.state, &plotted);
            series.energy(r.outputs);
            progress.set_position((r.t * 1000.0) as u64);
            ControlFlow::Continue(())
        });
        progress.finish_and_clear();
        let leaders = simulator.ranked_step_leaders(&ode);
        (result, files.states.rows(), dim, leaders)
    };
    let elapsed = started.elapsed();
    if let Some(e) = io_error {
        anyhow::bail!(
            "cannot write the output in `{}`: {e}",
            args.out_dir.display()
        );
    }
    let plots = draw_plots(&args.out_dir, sys, &plotted, &series);
    let stats: SimulationStats = match result {
        Ok(stats) => stats,
        Err(e) => {
            let plots_note = match &plots {
                Ok(()) => " with the plots",
                Err(_) => " (the plots failed)",
            };
            let kept = match &e {
                SimulationError::Invalid(_) => String::new(),
                _ => format!(
                    "\n(the {rows} rows computed up to t = {} s are in `{}`{plots_note})",
                    series.times.last().copied().unwrap_or(0.0),
                    args.out_dir.display()
                ),
            };
            anyhow::bail!("{e}{kept}");
        }
    };
    plots?;
    let method = match settings.method {
        Method::Rk4 { step } => format!("rk4 (step {step} s)"),
        m => format!(
            "{} (rtol {:e}, atol {:e})",
            m.name(),
            settings.rtol,
            settings.atol
        ),
    };
    writeln!(
        out,
        "t = 0 to {} s with {method} in {:.2} s: {} steps, {} rejected, {} derivative evaluations ({:.1} µs each)",
        stats.t_end,
        elapsed.as_secs_f64(),
        stats.accepted,
        stats.rejected,
        stats.evaluations,
        elapsed.as_secs_f64() * 1e6 / stats.evaluations.max(1) as f64
    )?;
    if let Some(line) = step_leaders_line(&leaders, 3) {
        writeln!(out, "{line}")?;
    }
    writeln!(
        out,
        "wrote {rows} rows of {dim} state variables and the plots to {}",
        args.out_dir.display()
    )?;
    if !musculoskeletal {
        let scale = series.energy_start.abs().max(series.max_kinetic);
        let relative = if scale > 0.0 {
            format!(" ({:.2e} relative)", series.max_energy_drift / scale)
        } else {
            String::new()
        };
        writeln!(
            out,
            "energy: E(0) = {} J, max |E(t) - E(0)| = {:.3e} J{relative}",
            series.energy_start, series.max_energy_drift
        )?;
    }
    Ok(())
}

/// `step size set by A 20 %, B 17 %, …`: the first `n` of a run's ranked step leaders
/// ([`Simulator::ranked_step_leaders`]) with their shares of all step attempts; `None` when
/// nothing was counted.
pub fn step_leaders_line(leaders: &[StepLeader], n: usize) -> Option<String> {
    if leaders.is_empty() {
        return None;
    }
    let first: Vec<String> = leaders
        .iter()
        .take(n)
        .map(|l| format!("{} {:.0} %", l.variable, 100.0 * l.share))
        .collect();
    Some(format!("step size set by {}", first.join(", ")))
}

fn create_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the directory `{}`", dir.display()))
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

fn draw_plots(
    dir: &Path,
    sys: &dyn System,
    plotted: &[usize],
    series: &Series,
) -> anyhow::Result<()> {
    if series.times.len() < 2 {
        return Ok(());
    }
    let t = &series.times;
    let curves = |values: &[Vec<f64>], names: Vec<String>| -> Vec<(String, Vec<(f64, f64)>)> {
        names
            .into_iter()
            .zip(values)
            .map(|(name, v)| (name, t.iter().copied().zip(v.iter().copied()).collect()))
            .collect()
    };
    let names = sys.coordinate_names();
    plot(
        &dir.join("joint_angles.png"),
        &format!("{}: joint angles", sys.name()),
        "angle (deg)",
        &curves(
            &series.angles,
            plotted.iter().map(|&k| names[k].to_string()).collect(),
        ),
    )?;
    if sys.muscle_names().is_empty() {
        return Ok(());
    }
    let mut by_peak: Vec<usize> = (0..series.forces.len()).collect();
    let peak = |i: usize| series.forces[i].iter().copied().fold(0.0, f64::max);
    by_peak.sort_by(|&a, &b| peak(b).total_cmp(&peak(a)));
    by_peak.truncate(6);
    let forces: Vec<Vec<f64>> = by_peak.iter().map(|&i| series.forces[i].clone()).collect();
    plot(
        &dir.join("muscle_forces.png"),
        &format!("{}: largest muscle forces", sys.name()),
        "tendon force (N)",
        &curves(
            &forces,
            by_peak
                .iter()
                .map(|&i| sys.muscle_names()[i].to_string())
                .collect(),
        ),
    )?;
    let mut grf = curves(
        &series.grf,
        vec!["right foot".to_string(), "left foot".to_string()],
    );
    let weight = sys.total_mass() * 9.81;
    grf.push((
        "body weight".to_string(),
        vec![(t[0], weight), (t[t.len() - 1], weight)],
    ));
    plot(
        &dir.join("vertical_grf.png"),
        &format!("{}: vertical ground reaction force", sys.name()),
        "force (N)",
        &grf,
    )
}

/// Curves against time on shared axes with a legend, as a PNG.
fn plot(
    path: &Path,
    title: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> anyhow::Result<()> {
    let fail = |e: &dyn std::fmt::Display| anyhow::anyhow!("cannot draw `{}`: {e}", path.display());
    let points = || series.iter().flat_map(|s| s.1.iter().copied());
    let (x0, x1) = points().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.0), b.max(p.0))
    });
    let (y0, y1) = points().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.1), b.max(p.1))
    });
    if !(x0.is_finite() && x1 > x0 && y0.is_finite() && y1.is_finite()) {
        return Ok(());
    }
    let pad = if y1 > y0 { 0.05 * (y1 - y0) } else { 1.0 };
    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_label)
        .axis_desc_style(("sans-serif", 16))
        .draw()
        .map_err(|e| fail(&e))?;
    for (i, (name, pts)) in series.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(2)))
            .map_err(|e| fail(&e))?
            .label(name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn args(model: &str, dir: &Path) -> SimulateArgs {
        SimulateArgs {
            model: model.into(),
            duration: 0.01,
            initial_state: None,
            stim: None,
            constant_stim: None,
            period: None,
            ramp: None,
            no_mirror: false,
            support: false,
            integrator: None,
            rtol: None,
            atol: None,
            jacobian_reuse: 1,
            step: None,
            output_step: None,
            every_step: false,
            out_dir: dir.to_path_buf(),
            no_progress: true,
        }
    }

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("nmsim-sim-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    fn msk_args(dir: &Path) -> SimulateArgs {
        SimulateArgs {
            constant_stim: Some(0.05),
            support: true,
            ..args("kudo2seg", dir)
        }
    }

    #[test]
    fn writes_sto_csv_and_plots() {
        let dir = temp_dir("run");
        let mut out = Vec::new();
        run(&msk_args(&dir), &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains("constant stimulation 0.05"), "{text}");
        assert!(
            text.contains("with rosenbrock (rtol 1e-4, atol 1e-6)"),
            "{text}"
        );
        for file in [
            "states.sto",
            "muscle_forces.sto",
            "contact_forces.sto",
            "simulation.csv",
            "joint_angles.png",
            "muscle_forces.png",
            "vertical_grf.png",
        ] {
            assert!(dir.join(file).is_file(), "{file}");
        }
        let sto = std::fs::read_to_string(dir.join("states.sto")).unwrap();
        assert!(sto.contains("nRows=0000000006"), "{sto}");
        assert!(sto.contains("nColumns=229\n"), "{sto}");
        assert!(sto.contains("time\tpelvis_tx\tpelvis_ty"));
        assert!(sto.contains("\tpelvis_tx_u\t"));
        assert!(sto.contains("\tGMAXI_r.activation\t"));
        assert!(sto.contains("\tGMAXI_r.fiber_length\t"));
        let csv = std::fs::read_to_string(dir.join("simulation.csv")).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 7);
        let columns = lines[0].split(',').count();
        // time, q, u, activation, L_CE, forces, 10 contact points × 3 and the totals.
        assert_eq!(columns, 1 + 24 * 2 + 90 * 3 + 10 * 3 + 3);
        assert!(lines.iter().all(|l| l.split(',').count() == columns));
        let forces = std::fs::read_to_string(dir.join("contact_forces.sto")).unwrap();
        let last: Vec<f64> = forces
            .lines()
            .last()
            .unwrap()
            .split('\t')
            .map(|v| v.parse().unwrap())
            .collect();
        // Standing on the floor: the total vertical force is of the order of the weight.
        let fy = last[last.len() - 2];
        assert!(fy > 300.0 && fy < 1500.0, "{fy}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_diverging_run_names_the_variables_and_keeps_its_rows() {
        // A speed of 1e200 overflows the velocity-product terms at once.
        let dir = temp_dir("diverge");
        std::fs::create_dir_all(&dir).unwrap();
        let state = dir.join("s.json");
        let mut q = standing_posture(crate::models::system("kudo2seg").unwrap());
        q[9] = 0.1;
        let mut u = vec![0.0; 24];
        u[9] = 1e200;
        std::fs::write(
            &state,
            serde_json::json!({"q": q, "u": u, "activation": 0.05}).to_string(),
        )
        .unwrap();
        let mut a = msk_args(&dir);
        a.initial_state = Some(state);
        let err = run(&a, &mut Vec::new()).unwrap_err().to_string();
        assert!(
            err.starts_with("simulation of `kudo2seg` diverged after t = 0 s: non-finite "),
            "{err}"
        );
        assert!(err.contains("_u"), "{err}");
        assert!(err.contains("rows computed up to t = 0 s are in"), "{err}");
        let sto = std::fs::read_to_string(dir.join("states.sto")).unwrap();
        assert!(sto.contains("nRows=0000000001"), "{sto}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_input_is_explained() {
        let dir = temp_dir("bad");
        std::fs::create_dir_all(&dir).unwrap();
        let state = dir.join("s.json");
        std::fs::write(&state, r#"{"q": [0, 1]}"#).unwrap();
        let mut a = msk_args(&dir);
        a.initial_state = Some(state.clone());
        let err = run(&a, &mut Vec::new()).unwrap_err().to_string();
        assert!(
            err.ends_with("`q` has 2 values but model `kudo2seg` has 24 coordinates"),
            "{err}"
        );
        std::fs::write(&state, "{\"q\": [0, 1],\n \"speed\": [0]}").unwrap();
        let err = run(&a, &mut Vec::new()).unwrap_err().to_string();
        assert!(
            err.contains("unknown field `speed`") && err.contains("at line 2 column"),
            "{err}"
        );
        assert!(err.contains(r#"expected {"q": [...]"#), "{err}");
        let mut a = msk_args(&dir);
        a.constant_stim = Some(1.5);
        let err = run(&a, &mut Vec::new()).unwrap_err().to_string();
        assert_eq!(err, "--constant-stim must be from 0 to 1, got 1.5");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
