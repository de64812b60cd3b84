//! `nmsim simulate-msk`: forward simulation of a musculoskeletal model (skeleton, muscles,
//! ground contact, passive moments) driven by muscle stimulation, with OpenSim `.sto` files, a
//! CSV and PNG plots of the result.
//!
//! Stimulation: either a table of thesis-style profiles (`--stim FILE`, one
//! `muscle,onset_s,offset_s,amplitude` line per muscle, read by
//! [`runtime::stimulation::parse_csv`]; the left side mirrors the right half a cycle later
//! unless `--no-mirror`; unlisted muscles get none) or one constant for every muscle
//! (`--constant-stim X`; the default is 0).
//!
//! Initial state: `--initial-state FILE.json` with `{"q": [...], "u": [...], "activation": x
//! or [...]}` (`u` and `activation` optional), or else the neutral posture (every coordinate 0)
//! with the pelvis (`pelvis_ty`) lowered until each contact point carries an equal share of
//! the body weight. The activation defaults to the stimulation at t = 0, and every CE length
//! starts in isometric equilibrium, so there is no start-up transient in the muscles.
//!
//! `--support` adds [`Support::pelvis_except_height`]: springs holding the pelvis's horizontal
//! position and orientation, but not its height, for quiet standing.
//!
//! Files in `--out-dir`, written as the simulation runs (so a run that fails keeps what it
//! computed): `coordinates.sto` (q, in rad and m), `speeds.sto` (u), `activations.sto`,
//! `muscle_forces.sto` (tendon forces, N), `contact_forces.sto` (each contact point's force in
//! the ground frame and the totals, N), `simulation.csv` (all of these in one table), and at the
//! end the plots `joint_angles.png`, `muscle_forces.png` (the six muscles with the largest peak
//! force) and `vertical_grf.png` (vertical ground reaction force per foot).

use crate::sto::StoWriter;
use anyhow::Context;
use plotters::prelude::*;
use runtime::muscle::ACTIVATION_MIN;
use runtime::musculoskeletal::{
    contact_names, contact_sides, initial_state, simulate, standing_posture, ConstantStimulation,
    Integrator, MusculoskeletalOde, Outputs, PelvisSupportGains, ProfileStimulation,
    SimulationSettings, SimulationStats, Stimulation, Support,
};
use runtime::stimulation::{parse_csv, THESIS_STRIDE};
use runtime::system::System;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// Integration methods of `nmsim simulate-msk`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MskIntegrator {
    /// Rosenbrock-W ROS34PW2, order 3, with the contact damping and the muscle states'
    /// diagonal implicit (stiff-capable; the default)
    Rosenbrock,
    /// Explicit Dormand-Prince 5(4) (an independent check; held to small steps by stiffness)
    Dopri5,
}

/// Arguments of `nmsim simulate-msk`.
#[derive(Debug, clap::Args)]
pub struct SimulateMskArgs {
    /// Generated model name (`nmsim list` shows them).
    #[arg(long, default_value = "kudo2seg")]
    pub model: String,
    /// Stimulation table (CSV: muscle,onset_s,offset_s,amplitude).
    #[arg(long, conflicts_with = "constant_stim")]
    pub stim: Option<PathBuf>,
    /// One constant stimulation for every muscle, from 0 to 1 (default 0 without --stim).
    #[arg(long)]
    pub constant_stim: Option<f64>,
    /// Cycle period of the stimulation table (s).
    #[arg(long, default_value_t = THESIS_STRIDE)]
    pub period: f64,
    /// Smooth edges of the stimulation pulses (s); 0 for the thesis's rectangular pulses.
    #[arg(long, default_value_t = 0.0)]
    pub ramp: f64,
    /// Do not drive left muscles with their right counterparts' profiles half a cycle later.
    #[arg(long)]
    pub no_mirror: bool,
    /// Simulated time (s).
    #[arg(long, default_value_t = 1.68, allow_negative_numbers = true)]
    pub duration: f64,
    /// Integration method.
    #[arg(long, value_enum, default_value_t = MskIntegrator::Rosenbrock)]
    pub integrator: MskIntegrator,
    /// Relative tolerance of the integrator (1e-4 keeps kudo2seg's coordinates within about
    /// 5e-4 rad of a tight reference over 1.68 s; OpenSim's default accuracy is 1e-3).
    #[arg(long, default_value_t = 1e-4)]
    pub rtol: f64,
    /// Absolute tolerance of the integrator.
    #[arg(long, default_value_t = 1e-6)]
    pub atol: f64,
    /// Interval between output rows (s).
    #[arg(long, default_value_t = 0.002)]
    pub output_step: f64,
    /// Directory for the .sto, CSV and PNG files (created if missing).
    #[arg(long)]
    pub out_dir: PathBuf,
    /// Initial state, JSON {"q": [...], "u": [...], "activation": x or [...]}.
    #[arg(long)]
    pub initial_state: Option<PathBuf>,
    /// Hold the pelvis's horizontal position and orientation (not its height) with springs.
    #[arg(long)]
    pub support: bool,
    /// Do not draw a progress bar.
    #[arg(long)]
    pub no_progress: bool,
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

fn read_initial(
    path: &Path,
    sys: &dyn System,
    stim0: &[f64],
) -> anyhow::Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read initial state `{}`", path.display()))?;
    let file: InitialFile = serde_json::from_str(&text).with_context(|| {
        format!(
            "initial state `{}`: expected {{\"q\": [...], \"u\": [...], \"activation\": x or [...]}}",
            path.display()
        )
    })?;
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
        None => stim0.to_vec(),
        Some(Activation::All(a)) => vec![a; n_m],
        Some(Activation::Each(a)) => {
            check("activation", a.len(), n_m, "muscles")?;
            a
        }
    };
    Ok((file.q, u, activation))
}

fn build_stimulation(
    args: &SimulateMskArgs,
    sys: &dyn System,
) -> anyhow::Result<(Box<dyn Stimulation>, String)> {
    if let Some(path) = &args.stim {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read stimulation table `{}`", path.display()))?;
        let name = path.display().to_string();
        let table = parse_csv(&text, &name, args.period, args.ramp)?;
        let stimulation = ProfileStimulation::from_named(
            sys.muscle_names(),
            &table,
            !args.no_mirror,
            &name,
            sys.name(),
        )?;
        let note = format!(
            "stimulation from `{name}`: {} of {} muscles stimulated (period {} s{})",
            stimulation.n_stimulated(),
            sys.muscle_names().len(),
            args.period,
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

/// The open output files.
struct Writers {
    coordinates: StoWriter,
    speeds: StoWriter,
    activations: StoWriter,
    forces: StoWriter,
    contacts: StoWriter,
    csv: BufWriter<File>,
    csv_path: PathBuf,
    row: Vec<f64>,
}

impl Writers {
    fn create(dir: &Path, sys: &dyn System) -> anyhow::Result<Self> {
        let coordinates: Vec<String> = sys
            .coordinate_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let speeds: Vec<String> = coordinates.iter().map(|c| format!("{c}_u")).collect();
        let muscles: Vec<String> = sys.muscle_names().iter().map(|s| s.to_string()).collect();
        let activations: Vec<String> = muscles.iter().map(|m| format!("{m}_activation")).collect();
        let forces: Vec<String> = muscles.iter().map(|m| format!("{m}_force")).collect();
        let mut contacts: Vec<String> = Vec::new();
        for name in contact_names(sys) {
            for axis in ["fx", "fy", "fz"] {
                contacts.push(format!("{name}_{axis}"));
            }
        }
        contacts.extend(["total_fx", "total_fy", "total_fz"].map(String::from));
        let sto = |file: &str, columns: &[String]| {
            let path = dir.join(file);
            StoWriter::create(&path, sys.name(), columns)
                .with_context(|| format!("cannot create `{}`", path.display()))
        };
        let csv_path = dir.join("simulation.csv");
        let mut csv = BufWriter::new(
            File::create(&csv_path)
                .with_context(|| format!("cannot create `{}`", csv_path.display()))?,
        );
        let header: Vec<String> = std::iter::once("time".to_string())
            .chain(coordinates.iter().cloned())
            .chain(speeds.iter().cloned())
            .chain(activations.iter().cloned())
            .chain(muscles.iter().map(|m| format!("{m}_l_ce")))
            .chain(forces.iter().cloned())
            .chain(contacts.iter().cloned())
            .collect();
        writeln!(csv, "{}", header.join(","))?;
        Ok(Writers {
            coordinates: sto("coordinates.sto", &coordinates)?,
            speeds: sto("speeds.sto", &speeds)?,
            activations: sto("activations.sto", &activations)?,
            forces: sto("muscle_forces.sto", &forces)?,
            contacts: sto("contact_forces.sto", &contacts)?,
            csv,
            csv_path,
            row: Vec::new(),
        })
    }

    fn write(
        &mut self,
        n_q: usize,
        n_m: usize,
        t: f64,
        x: &[f64],
        o: &Outputs,
    ) -> std::io::Result<()> {
        self.coordinates.row(t, &x[..n_q])?;
        self.speeds.row(t, &x[n_q..2 * n_q])?;
        self.activations.row(t, &x[2 * n_q..2 * n_q + n_m])?;
        self.forces.row(t, &o.tensions)?;
        self.row.clear();
        for f in &o.contact_forces {
            self.row.extend_from_slice(f);
        }
        self.row.extend_from_slice(&o.total_contact_force());
        self.contacts.row(t, &self.row)?;
        crate::export::write_num(&mut self.csv, t)?;
        for v in x.iter().chain(&o.tensions).chain(&self.row) {
            self.csv.write_all(b",")?;
            crate::export::write_num(&mut self.csv, *v)?;
        }
        writeln!(self.csv)
    }

    /// Close every file; the number of rows written.
    fn finish(self) -> anyhow::Result<usize> {
        let rows = self.coordinates.rows();
        for w in [
            self.coordinates,
            self.speeds,
            self.activations,
            self.forces,
            self.contacts,
        ] {
            let path = w.path().to_path_buf();
            w.finish()
                .with_context(|| format!("cannot write `{}`", path.display()))?;
        }
        let mut csv = self.csv;
        csv.flush()
            .with_context(|| format!("cannot write `{}`", self.csv_path.display()))?;
        Ok(rows)
    }
}

/// What the plots need, kept in memory.
#[derive(Default)]
struct Series {
    times: Vec<f64>,
    /// Per plotted coordinate, its values (deg).
    angles: Vec<Vec<f64>>,
    /// Per muscle, its tendon force (N).
    forces: Vec<Vec<f64>>,
    /// Right and left vertical GRF (N).
    grf: [Vec<f64>; 2],
}

/// The coordinates worth plotting: the sagittal joint angles by name, or else every angle
/// that is not a pelvis translation (at most eight).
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

/// `nmsim simulate-msk`.
pub fn run(args: &SimulateMskArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let sys = crate::models::system(&args.model)?;
    let (n, n_m) = (sys.n_q(), sys.muscle_names().len());
    let (mut stimulation, stim_note) = build_stimulation(args, sys)?;
    let mut stim0 = vec![0.0; n_m];
    stimulation.fill(0.0, &mut stim0);
    let stim0: Vec<f64> = stim0.iter().map(|s| s.clamp(ACTIVATION_MIN, 1.0)).collect();
    let (q, u, activation) = match &args.initial_state {
        Some(path) => read_initial(path, sys, &stim0)?,
        None => (standing_posture(sys), vec![0.0; n], stim0.clone()),
    };
    let init = initial_state(sys, &q, &u, &activation).map_err(|e| match &args.initial_state {
        Some(path) => anyhow::anyhow!("initial state `{}`: {e}", path.display()),
        None => anyhow::anyhow!("{e}"),
    })?;
    let settings = SimulationSettings {
        duration: args.duration,
        output_step: args.output_step,
        rtol: args.rtol,
        atol: args.atol,
        h_max: None,
        integrator: match args.integrator {
            MskIntegrator::Rosenbrock => Integrator::RosenbrockW,
            MskIntegrator::Dopri5 => Integrator::DormandPrince,
        },
    };
    let mut ode = MusculoskeletalOde::new(sys, stimulation);
    if args.support {
        ode.support = Support::pelvis_except_height(sys, &q, PelvisSupportGains::default())?;
    }
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("cannot create the directory `{}`", args.out_dir.display()))?;
    writeln!(out, "{}: {stim_note}", sys.name())?;
    if !init.slack.is_empty() {
        let names: Vec<&str> = init.slack.iter().map(|&i| sys.muscle_names()[i]).collect();
        writeln!(
            out,
            "slack tendons at the initial posture (CE length set to just taut): {}",
            names.join(", ")
        )?;
    }
    let mut writers = Writers::create(&args.out_dir, sys)?;
    let plotted = plotted_coordinates(sys);
    let (right, left) = contact_sides(sys);
    let mut series = Series {
        angles: vec![Vec::new(); plotted.len()],
        forces: vec![Vec::new(); n_m],
        ..Default::default()
    };
    let progress = if args.no_progress {
        indicatif::ProgressBar::hidden()
    } else {
        let bar = indicatif::ProgressBar::new((args.duration.max(0.0) * 1000.0).ceil() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg} [{bar:40}] {pos}/{len} ms simulated ({elapsed}, eta {eta})",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_message(sys.name());
        bar
    };
    let mut io_error = None;
    let mut x = init.x;
    let started = std::time::Instant::now();
    let result = simulate(&mut ode, &mut x, &settings, &mut |t, x, o| {
        if let Err(e) = writers.write(n, n_m, t, x, o) {
            io_error = Some(e);
            return ControlFlow::Break(());
        }
        series.times.push(t);
        for (s, &k) in series.angles.iter_mut().zip(&plotted) {
            s.push(x[k].to_degrees());
        }
        for (s, f) in series.forces.iter_mut().zip(&o.tensions) {
            s.push(*f);
        }
        series.grf[0].push(o.vertical_contact_force(&right));
        series.grf[1].push(o.vertical_contact_force(&left));
        progress.set_position((t * 1000.0) as u64);
        ControlFlow::Continue(())
    });
    progress.finish_and_clear();
    let elapsed = started.elapsed();
    let rows = writers.finish()?;
    if let Some(e) = io_error {
        anyhow::bail!(
            "cannot write the output in `{}`: {e}",
            args.out_dir.display()
        );
    }
    let plots = draw_plots(
        &args.out_dir,
        sys,
        &plotted,
        &series,
        sys.total_mass() * 9.81,
    );
    let stats: SimulationStats = match result {
        Ok(stats) => stats,
        Err(e) => {
            let plots_note = match &plots {
                Ok(()) => "and the plots",
                Err(_) => "(the plots failed)",
            };
            anyhow::bail!(
                "{e}\n(the {rows} rows computed up to t = {} s are in `{}` {plots_note})",
                series.times.last().copied().unwrap_or(0.0),
                args.out_dir.display()
            );
        }
    };
    plots?;
    writeln!(
        out,
        "t = 0 to {} s in {:.2} s: {} steps, {} rejected, {} derivative evaluations ({:.1} µs each)",
        stats.t_end,
        elapsed.as_secs_f64(),
        stats.accepted,
        stats.rejected,
        stats.evaluations,
        elapsed.as_secs_f64() * 1e6 / stats.evaluations.max(1) as f64
    )?;
    writeln!(
        out,
        "wrote {rows} rows and the plots to {}",
        args.out_dir.display()
    )?;
    Ok(())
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
    weight: f64,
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

    fn args(dir: &Path) -> SimulateMskArgs {
        SimulateMskArgs {
            model: "kudo2seg".into(),
            stim: None,
            constant_stim: Some(0.05),
            period: THESIS_STRIDE,
            ramp: 0.0,
            no_mirror: false,
            duration: 0.01,
            integrator: MskIntegrator::Rosenbrock,
            rtol: 1e-4,
            atol: 1e-6,
            output_step: 0.002,
            out_dir: dir.to_path_buf(),
            initial_state: None,
            support: true,
            no_progress: true,
        }
    }

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("nmsim-msk-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn writes_sto_csv_and_plots() {
        let dir = temp_dir("run");
        let mut out = Vec::new();
        run(&args(&dir), &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains("constant stimulation 0.05"), "{text}");
        for file in [
            "coordinates.sto",
            "speeds.sto",
            "activations.sto",
            "muscle_forces.sto",
            "contact_forces.sto",
            "simulation.csv",
            "joint_angles.png",
            "muscle_forces.png",
            "vertical_grf.png",
        ] {
            assert!(dir.join(file).is_file(), "{file}");
        }
        let sto = std::fs::read_to_string(dir.join("coordinates.sto")).unwrap();
        assert!(sto.contains("nRows=0000000006"), "{sto}");
        assert!(sto.contains("time\tpelvis_tx\tpelvis_ty"));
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
        let mut a = args(&dir);
        a.initial_state = Some(state);
        let err = run(&a, &mut Vec::new()).unwrap_err().to_string();
        assert!(
            err.starts_with("simulation of `kudo2seg` diverged after t = 0 s: non-finite "),
            "{err}"
        );
        assert!(err.contains("u:"), "{err}");
        assert!(err.contains("rows computed up to t = 0 s are in"), "{err}");
        let sto = std::fs::read_to_string(dir.join("coordinates.sto")).unwrap();
        assert!(sto.contains("nRows=0000000001"), "{sto}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_input_is_explained() {
        let dir = temp_dir("bad");
        std::fs::create_dir_all(&dir).unwrap();
        let state = dir.join("s.json");
        std::fs::write(&state, r#"{"q": [0, 1]}"#).unwrap();
        let mut a = args(&dir);
        a.initial_state = Some(state.clone());
        let err = run(&a, &mut Vec::new()).unwrap_err().to_string();
        assert!(
            err.ends_with("`q` has 2 values but model `kudo2seg` has 24 coordinates"),
            "{err}"
        );
        let stim = dir.join("stim.csv");
        std::fs::write(&stim, "NOPE_r,0.1,0.2,0.5\n").unwrap();
        let mut a = args(&dir);
        a.constant_stim = None;
        a.stim = Some(stim);
        let err = run(&a, &mut Vec::new()).unwrap_err().to_string();
        assert!(err.contains("has no muscle `NOPE_r`"), "{err}");
        let mut a = args(&dir);
        a.constant_stim = Some(1.5);
        let err = run(&a, &mut Vec::new()).unwrap_err().to_string();
        assert_eq!(err, "--constant-stim must be from 0 to 1, got 1.5");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
