//! `nmsim torque-angle`: joint torque–angle curves from all muscles at a fixed activation
//! (thesis figures 5.6 to 5.9: the lumbar joint in lateral bending, axial rotation, flexion and
//! extension).
//!
//! One coordinate at a time is swept over an angle range with every other coordinate at zero
//! (the neutral posture). At each angle every muscle is held isometric: its CE length is the
//! one in equilibrium with the tendon at the given activation
//! ([`runtime::muscle::isometric_fibre_length`], `V_CE = 0`), so the path force is
//! `F_SEE = cos α · (q·F_isom(L_CE)·F_max + F_PEE(L_CE))` and includes the muscle's passive
//! (PEE) force. A muscle whose path is shorter than its tendon slack length is slack and
//! pulls with zero force. The torque of muscle `m` about coordinate `k` is
//! `r_mk · F_m`, with the moment arm `r_mk = −∂L_m/∂q_k` from [`System::moment_arms`]. The
//! muscles are split, at each angle, by the sign of that torque: the *positive group* (muscles
//! turning the joint towards positive `q_k`, e.g. the extensors for `lumbar_extension`) and the
//! *negative group*. Their sum is the net muscle torque with every muscle active at once. The
//! model's passive joint moment (thesis equation 5.3, appendix C) is reported separately and is
//! not part of the muscle torque.
//!
//! Outputs in `--out-dir`, per coordinate `c`:
//! * `c.csv`: angle (deg), positive-group, negative-group, net muscle, passive joint and total
//!   torque (N·m), and the number of slack muscles;
//! * `c_muscles.csv`: each muscle's torque (N·m) for the muscles with a moment arm about `c`;
//! * PNG figures: for a `*_extension` coordinate one figure per direction, `<joint>_flexion.png`
//!   (the flexors' torque over the flexion angle, thesis figure 5.8) and
//!   `<joint>_extension.png` (figure 5.9); for any other coordinate `c.png` with both directions
//!   (figures 5.6 and 5.7).

use plotters::prelude::*;
use runtime::muscle::{isometric_fibre_length, tendon_force, ACTIVATION_MIN};
use runtime::system::System;
use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The lumbar coordinates, the default sweep.
pub const LUMBAR: [&str; 3] = ["lumbar_extension", "lumbar_bending", "lumbar_rotation"];

/// Moment arms below this (m) are rounding, taken as zero.
pub const ARM_ZERO: f64 = 1e-9;

/// Default sweep range (deg) for every coordinate.
pub const DEFAULT_RANGE_DEG: [f64; 2] = [-30.0, 30.0];

/// Arguments of `nmsim torque-angle`.
#[derive(Debug, clap::Args)]
pub struct TorqueAngleArgs {
    /// Generated model name (`nmsim list` shows them).
    #[arg(long, default_value = "kudo2seg")]
    pub model: String,
    /// Coordinates to sweep, comma-separated; `lumbar` means lumbar_extension,
    /// lumbar_bending and lumbar_rotation.
    #[arg(long, value_delimiter = ',', default_value = "lumbar")]
    pub coordinate: Vec<String>,
    /// Directory for the CSV and PNG files (created if missing).
    #[arg(long)]
    pub out_dir: PathBuf,
    /// Activation of every muscle, from 0 to 1 (the model's floor, 0.01, applies below it).
    #[arg(long, default_value_t = 1.0)]
    pub activation: f64,
    /// Angle range MIN,MAX in degrees of the swept coordinate.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true,
          default_values_t = DEFAULT_RANGE_DEG)]
    pub range_deg: Vec<f64>,
    /// Angle step in degrees.
    #[arg(long, default_value_t = 1.0)]
    pub step_deg: f64,
}

/// Bad arguments or a model the sweep cannot use.
#[derive(Debug, thiserror::Error)]
pub enum TorqueAngleError {
    #[error("unknown model `{name}`; available models: {}", .available.join(", "))]
    UnknownModel {
        name: String,
        available: Vec<&'static str>,
    },
    #[error("model `{0}` has no muscles, so it has no muscle torque-angle curves")]
    NoMuscles(String),
    #[error("--coordinate: model `{model}` has no coordinate `{name}`; its coordinates: {}",
            .available.join(", "))]
    UnknownCoordinate {
        model: String,
        name: String,
        available: Vec<&'static str>,
    },
    #[error("--activation is {0}; expected a number from 0 to 1")]
    Activation(f64),
    #[error(
        "--range-deg is {0:?}; expected two finite angles MIN,MAX with MIN < MAX, within -180..180"
    )]
    Range(Vec<f64>),
    #[error("--step-deg is {step}; expected a positive number giving at most 100000 angles over {span} deg")]
    Step { step: f64, span: f64 },
    #[error("model `{model}`, muscle `{muscle}`: {source}")]
    MuscleParams {
        model: String,
        muscle: String,
        source: runtime::muscle::MuscleParamError,
    },
    #[error("muscle `{muscle}` has no isometric equilibrium at {coordinate} = {angle_deg} deg (path length {length} m)")]
    NoEquilibrium {
        muscle: String,
        coordinate: String,
        angle_deg: f64,
        length: f64,
    },
    #[error("non-finite torque of muscle `{muscle}` at {coordinate} = {angle_deg} deg")]
    NonFinite {
        muscle: String,
        coordinate: String,
        angle_deg: f64,
    },
}

/// Path force of every muscle (N) at posture `q`, isometric at `activation`, written to
/// `forces`; `lengths` receives the path lengths (m). Returns the number of slack muscles.
/// `None` from the equilibrium search with the path longer than the slack length is reported
/// as the index of the muscle in `Err`.
pub fn isometric_forces(
    system: &dyn System,
    q: &[f64],
    activation: f64,
    lengths: &mut [f64],
    forces: &mut [f64],
) -> Result<usize, usize> {
    let zeros = vec![0.0; system.n_q()];
    let mut speeds = vec![0.0; lengths.len()];
    let mut lines = vec![[0.0; 6]; system.muscle_segments()];
    system.muscle_paths(q, &zeros, lengths, &mut speeds, &mut lines);
    let mut slack = 0;
    for (m, p) in system.muscle_params().iter().enumerate() {
        let l_mtu = lengths[m];
        forces[m] = if l_mtu <= p.l_slack {
            slack += 1;
            0.0
        } else {
            match isometric_fibre_length(p, activation, l_mtu) {
                Some(l_ce) => tendon_force(p, l_ce, l_mtu),
                None => return Err(m),
            }
        };
    }
    Ok(slack)
}

/// One coordinate's torque–angle curves.
#[derive(Clone, Debug, PartialEq)]
pub struct Curves {
    /// Swept coordinate.
    pub coordinate: String,
    /// Activation of every muscle.
    pub activation: f64,
    /// Angles (deg).
    pub angles_deg: Vec<f64>,
    /// Sum of the muscle torques that are positive at each angle (N·m, ≥ 0).
    pub positive: Vec<f64>,
    /// Sum of the muscle torques that are negative at each angle (N·m, ≤ 0).
    pub negative: Vec<f64>,
    /// Net torque of all muscles at the lowest activation the model allows
    /// ([`ACTIVATION_MIN`], 1 %) (N·m): essentially their passive (PEE) part.
    pub passive_muscles: Vec<f64>,
    /// The model's passive joint moment on the coordinate (N·m; zero without one).
    pub passive_joint: Vec<f64>,
    /// Number of slack muscles at each angle.
    pub slack: Vec<usize>,
    /// Muscles with a nonzero moment arm about the coordinate at some angle.
    pub muscles: Vec<String>,
    /// `muscle_torque[i][j]`: torque (N·m) of `muscles[j]` at `angles_deg[i]`.
    pub muscle_torque: Vec<Vec<f64>>,
}

impl Curves {
    /// Net muscle torque with every muscle active (N·m).
    pub fn net(&self) -> Vec<f64> {
        self.positive
            .iter()
            .zip(&self.negative)
            .map(|(p, n)| p + n)
            .collect()
    }

    /// Net muscle torque plus the passive joint moment (N·m).
    pub fn total(&self) -> Vec<f64> {
        self.net()
            .iter()
            .zip(&self.passive_joint)
            .map(|(a, b)| a + b)
            .collect()
    }
}

/// Sweep coordinate `k` of `system` over `angles_deg` with every other coordinate at zero and
/// every muscle isometric at `activation`.
pub fn sweep(
    system: &dyn System,
    k: usize,
    angles_deg: &[f64],
    activation: f64,
) -> Result<Curves, TorqueAngleError> {
    let n = system.n_q();
    let names = system.muscle_names();
    let n_m = names.len();
    let coordinate = system.coordinate_names()[k].to_string();
    let passive: Vec<_> = system
        .passive_moments()
        .iter()
        .filter(|(c, _)| *c == k)
        .map(|(_, law)| *law)
        .collect();
    let mut q = vec![0.0; n];
    let mut arms = vec![0.0; n_m * n];
    let mut lengths = vec![0.0; n_m];
    let mut forces = vec![0.0; n_m];
    let mut passive_forces = vec![0.0; n_m];
    let mut torque = Vec::with_capacity(angles_deg.len());
    let mut curves = Curves {
        coordinate: coordinate.clone(),
        activation,
        angles_deg: angles_deg.to_vec(),
        positive: Vec::new(),
        negative: Vec::new(),
        passive_muscles: Vec::new(),
        passive_joint: Vec::new(),
        slack: Vec::new(),
        muscles: Vec::new(),
        muscle_torque: Vec::new(),
    };
    for &angle_deg in angles_deg {
        q[k] = angle_deg.to_radians();
        system.moment_arms(&q, &mut arms);
        // `moment_arms` differences two forcings, so a muscle that does not cross the joint
        // gets a rounding-level arm (~1e-15 m); real arms are millimetres.
        for r in arms.iter_mut() {
            if r.abs() < ARM_ZERO {
                *r = 0.0;
            }
        }
        let slack =
            isometric_forces(system, &q, activation, &mut lengths, &mut forces).map_err(|m| {
                TorqueAngleError::NoEquilibrium {
                    muscle: names[m].to_string(),
                    coordinate: coordinate.clone(),
                    angle_deg,
                    length: lengths[m],
                }
            })?;
        let row: Vec<f64> = (0..n_m).map(|m| arms[m * n + k] * forces[m]).collect();
        if let Some(m) = row.iter().position(|t| !t.is_finite()) {
            return Err(TorqueAngleError::NonFinite {
                muscle: names[m].to_string(),
                coordinate,
                angle_deg,
            });
        }
        isometric_forces(
            system,
            &q,
            ACTIVATION_MIN,
            &mut lengths,
            &mut passive_forces,
        )
        .map_err(|m| TorqueAngleError::NoEquilibrium {
            muscle: names[m].to_string(),
            coordinate: coordinate.clone(),
            angle_deg,
            length: lengths[m],
        })?;
        curves
            .passive_muscles
            .push((0..n_m).map(|m| arms[m * n + k] * passive_forces[m]).sum());
        curves.positive.push(row.iter().filter(|t| **t > 0.0).sum());
        curves.negative.push(row.iter().filter(|t| **t < 0.0).sum());
        curves
            .passive_joint
            .push(passive.iter().map(|law| law.moment(q[k], 0.0)).sum());
        curves.slack.push(slack);
        // Which muscles cross the joint: a nonzero moment arm at this angle.
        torque.push((
            row,
            (0..n_m).map(|m| arms[m * n + k] != 0.0).collect::<Vec<_>>(),
        ));
    }
    let crossing: Vec<usize> = (0..n_m)
        .filter(|&m| torque.iter().any(|(_, crosses)| crosses[m]))
        .collect();
    curves.muscles = crossing.iter().map(|&m| names[m].to_string()).collect();
    curves.muscle_torque = torque
        .iter()
        .map(|(row, _)| crossing.iter().map(|&m| row[m]).collect())
        .collect();
    Ok(curves)
}

/// The angles `min, min + step, …` up to `max` (included when it falls on the grid, and
/// always as the last angle).
pub fn angle_grid(min: f64, max: f64, step: f64) -> Vec<f64> {
    let n = ((max - min) / step + 1e-9).floor() as usize;
    let mut angles: Vec<f64> = (0..=n).map(|i| min + step * i as f64).collect();
    if max - angles[n] > 1e-9 * step {
        angles.push(max);
    }
    angles
}

/// How the two directions of a coordinate are called, for labels.
fn direction_names(coordinate: &str) -> (&'static str, &'static str) {
    // Signs follow kudo_skeleton.toml (gait2392's): x forward, y up, z to the right. A positive
    // rotation about z tips the upper body backwards (extension); about x it tips the upper body
    // towards +z (bending to the right); about y it turns the front towards −z (rotation to the
    // left).
    if coordinate.ends_with("_extension") {
        ("extension", "flexion")
    } else if coordinate.starts_with("lumbar_") || coordinate.starts_with("thoracic_") {
        if coordinate.ends_with("_bending") {
            ("right bending", "left bending")
        } else if coordinate.ends_with("_rotation") {
            ("left rotation", "right rotation")
        } else {
            ("positive", "negative")
        }
    } else {
        ("positive", "negative")
    }
}

/// What the checked arguments ask for.
struct Plan {
    system: &'static dyn System,
    /// Coordinate indices to sweep, without repeats.
    coordinates: Vec<usize>,
    /// Angles (deg).
    angles: Vec<f64>,
}

/// Parse and check the arguments.
fn check(args: &TorqueAngleArgs) -> Result<Plan, TorqueAngleError> {
    let system = generated::find(&args.model).ok_or_else(|| TorqueAngleError::UnknownModel {
        name: args.model.clone(),
        available: generated::systems().iter().map(|s| s.name()).collect(),
    })?;
    if system.muscle_names().is_empty() {
        return Err(TorqueAngleError::NoMuscles(args.model.clone()));
    }
    for (name, p) in system.muscle_names().iter().zip(system.muscle_params()) {
        p.check().map_err(|source| TorqueAngleError::MuscleParams {
            model: args.model.clone(),
            muscle: name.to_string(),
            source,
        })?;
    }
    let coordinate_names = system.coordinate_names();
    let mut indices = Vec::new();
    for name in &args.coordinate {
        let wanted: Vec<&str> = if name == "lumbar" {
            LUMBAR.to_vec()
        } else {
            vec![name.as_str()]
        };
        for w in wanted {
            let k = coordinate_names
                .iter()
                .position(|c| *c == w)
                .ok_or_else(|| TorqueAngleError::UnknownCoordinate {
                    model: args.model.clone(),
                    name: w.to_string(),
                    available: coordinate_names.to_vec(),
                })?;
            if !indices.contains(&k) {
                indices.push(k);
            }
        }
    }
    if !(0.0..=1.0).contains(&args.activation) {
        return Err(TorqueAngleError::Activation(args.activation));
    }
    let range_ok = args.range_deg.len() == 2
        && args
            .range_deg
            .iter()
            .all(|a| a.is_finite() && (-180.0..=180.0).contains(a))
        && args.range_deg[0] < args.range_deg[1];
    if !range_ok {
        return Err(TorqueAngleError::Range(args.range_deg.clone()));
    }
    let (min, max) = (args.range_deg[0], args.range_deg[1]);
    let span = max - min;
    if !(args.step_deg.is_finite() && args.step_deg > 0.0 && span / args.step_deg <= 1e5) {
        return Err(TorqueAngleError::Step {
            step: args.step_deg,
            span,
        });
    }
    Ok(Plan {
        system,
        coordinates: indices,
        angles: angle_grid(min, max, args.step_deg),
    })
}

/// Run `nmsim torque-angle`: write the CSV and PNG files and print a summary (peaks per
/// direction, values at the neutral posture, files) to `out`.
pub fn run(args: &TorqueAngleArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let Plan {
        system,
        coordinates: indices,
        angles,
    } = check(args)?;
    std::fs::create_dir_all(&args.out_dir)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", args.out_dir.display()))?;
    for k in indices {
        let curves = sweep(system, k, &angles, args.activation)?;
        let files = write_outputs(&curves, &args.out_dir)?;
        out.write_all(summary(&curves, &files).as_bytes())?;
    }
    Ok(())
}

/// A text summary of one coordinate's curves.
pub fn summary(curves: &Curves, files: &[PathBuf]) -> String {
    let (pos_name, neg_name) = direction_names(&curves.coordinate);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} (activation {}, {} to {} deg):",
        curves.coordinate,
        curves.activation,
        curves.angles_deg[0],
        curves.angles_deg[curves.angles_deg.len() - 1]
    );
    let peak = |values: &[f64], sign: f64| {
        let (i, v) = values
            .iter()
            .enumerate()
            .map(|(i, v)| (i, v * sign))
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
        (v, curves.angles_deg[i])
    };
    let (p, pa) = peak(&curves.positive, 1.0);
    let (n, na) = peak(&curves.negative, -1.0);
    let _ = writeln!(
        s,
        "  peak {pos_name} torque {p:.1} N·m at {pa} deg; peak {neg_name} torque {n:.1} N·m at {na} deg"
    );
    if let Some(i) = curves.angles_deg.iter().position(|a| a.abs() < 1e-9) {
        let _ = writeln!(
            s,
            "  at 0 deg: {pos_name} {:.1}, {neg_name} {:.1}, net {:.1}, passive joint {:.1} N·m",
            curves.positive[i],
            -curves.negative[i],
            curves.positive[i] + curves.negative[i],
            curves.passive_joint[i]
        );
    }
    for f in files {
        let _ = writeln!(s, "  wrote {}", f.display());
    }
    s
}

/// Write `c.csv`, `c_muscles.csv` and the figures; returns the paths written.
pub fn write_outputs(curves: &Curves, dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let c = &curves.coordinate;
    let mut files = Vec::new();
    let net = curves.net();
    let total = curves.total();
    let mut csv = String::from(
        "angle_deg,positive_muscles_Nm,negative_muscles_Nm,net_muscles_Nm,passive_muscles_Nm,passive_joint_Nm,total_Nm,slack_muscles\n",
    );
    for i in 0..curves.angles_deg.len() {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{}",
            curves.angles_deg[i],
            curves.positive[i],
            curves.negative[i],
            net[i],
            curves.passive_muscles[i],
            curves.passive_joint[i],
            total[i],
            curves.slack[i]
        );
    }
    files.push(write_file(dir.join(format!("{c}.csv")), &csv)?);
    let mut csv = format!("angle_deg,{}\n", curves.muscles.join(","));
    for (a, row) in curves.angles_deg.iter().zip(&curves.muscle_torque) {
        let cells: Vec<String> = row.iter().map(|t| t.to_string()).collect();
        let _ = writeln!(csv, "{a},{}", cells.join(","));
    }
    files.push(write_file(dir.join(format!("{c}_muscles.csv")), &csv)?);

    let (pos_name, neg_name) = direction_names(c);
    let title_act = if curves.activation == 1.0 {
        "all muscles fully active".to_string()
    } else {
        format!("all muscles at activation {}", curves.activation)
    };
    if let Some(joint) = c.strip_suffix("_extension") {
        // One figure per direction, each in its own sense (thesis figures 5.8 and 5.9).
        for (sign, name, agonist, antagonist) in [
            (-1.0, "flexion", &curves.negative, &curves.positive),
            (1.0, "extension", &curves.positive, &curves.negative),
        ] {
            let path = dir.join(format!("{joint}_{name}.png"));
            let x = |i: usize| sign * curves.angles_deg[i];
            let series = |v: &[f64]| -> Vec<(f64, f64)> {
                (0..v.len()).map(|i| (x(i), sign * v[i])).collect()
            };
            let other = if sign > 0.0 { "flexors" } else { "extensors" };
            let own = if sign > 0.0 { "extensors" } else { "flexors" };
            plot(
                &path,
                &format!("{joint} {name} torque, {title_act}"),
                &format!("{joint} {name} angle (deg)"),
                &format!("{name} torque (N·m)"),
                &[
                    (format!("{own} ({name} muscle torque)"), series(agonist)),
                    (format!("{other} (opposing)"), series(antagonist)),
                    ("net, all muscles".to_string(), series(&net)),
                    (PASSIVE_MUSCLES.to_string(), series(&curves.passive_muscles)),
                    (PASSIVE_JOINT.to_string(), series(&curves.passive_joint)),
                ],
            )?;
            files.push(path);
        }
    } else {
        let path = dir.join(format!("{c}.png"));
        let series = |v: &[f64]| -> Vec<(f64, f64)> {
            curves
                .angles_deg
                .iter()
                .cloned()
                .zip(v.iter().cloned())
                .collect()
        };
        plot(
            &path,
            &format!("{c} torque, {title_act}"),
            &format!("{c} (deg; + = {pos_name})"),
            &format!("torque (N·m; + = {pos_name})"),
            &[
                (format!("{pos_name} muscles"), series(&curves.positive)),
                (format!("{neg_name} muscles"), series(&curves.negative)),
                ("net, all muscles".to_string(), series(&net)),
                (PASSIVE_MUSCLES.to_string(), series(&curves.passive_muscles)),
                (PASSIVE_JOINT.to_string(), series(&curves.passive_joint)),
            ],
        )?;
        files.push(path);
    }
    Ok(files)
}

fn write_file(path: PathBuf, text: &str) -> anyhow::Result<PathBuf> {
    std::fs::write(&path, text)
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
    Ok(path)
}

const PASSIVE_MUSCLES: &str = "net, all muscles at minimum activation (1 %)";
const PASSIVE_JOINT: &str = "passive joint moment (where within the axes)";

const PALETTE: [RGBColor; 5] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(0, 0, 0),
    RGBColor(148, 103, 189),
    RGBColor(44, 160, 44),
];

/// Curves on shared axes with a zero line and a legend, as a PNG. The last series (the
/// passive joint moment, exponential far outside its range) does not set the y range; it is
/// drawn where it lies within it.
fn plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> anyhow::Result<()> {
    let fail = |e: &dyn std::fmt::Display| anyhow::anyhow!("cannot draw {}: {e}", path.display());
    let ranging = &series[..series.len().saturating_sub(1).max(1)];
    let points = || ranging.iter().flat_map(|s| s.1.iter().cloned());
    let (x0, x1) = points().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.0), b.max(p.0))
    });
    let (y0, y1) = points().fold((0.0f64, 0.0f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let pad = if y1 > y0 { 0.05 * (y1 - y0) } else { 1.0 };
    let rows = series.len().div_ceil(2) as u32;
    let legend_height = 20 + 24 * rows;
    let root = BitMapBackend::new(path, (900, 540 + legend_height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let (plot_area, legend_area) = root.split_vertically(540);
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .axis_desc_style(("sans-serif", 16))
        .draw()
        .map_err(|e| fail(&e))?;
    chart
        .draw_series(LineSeries::new(
            [(x0, 0.0), (x1, 0.0)],
            RGBColor(150, 150, 150).stroke_width(1),
        ))
        .map_err(|e| fail(&e))?;
    let (lo, hi) = (y0 - pad, y1 + pad);
    for (i, (name, pts)) in series.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        let width = if i == 2 { 3 } else { 2 };
        // Only the last series can leave the range; it is monotonic, so what stays is one piece.
        let pts: Vec<(f64, f64)> = pts
            .iter()
            .cloned()
            .filter(|p| (lo..=hi).contains(&p.1))
            .collect();
        let style = if i + 1 == series.len() && series.len() > 1 {
            colour.stroke_width(1)
        } else {
            colour.stroke_width(width)
        };
        chart
            .draw_series(LineSeries::new(pts, style))
            .map_err(|e| fail(&e))?;
        // Legend below the plot, two entries per row.
        let (x, y) = (90 + 420 * (i as i32 % 2), 14 + 24 * (i as i32 / 2));
        legend_area
            .draw(&PathElement::new(vec![(x, y), (x + 30, y)], style))
            .map_err(|e| fail(&e))?;
        legend_area
            .draw(&Text::new(
                name.clone(),
                (x + 40, y - 9),
                ("sans-serif", 16).into_font(),
            ))
            .map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}
