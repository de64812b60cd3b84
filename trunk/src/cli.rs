//! The `nmsim trunk` subcommands: `synth`, `deform`, `fit` and `aicc`.
//!
//! Marker names the commands expect are those of [`crate::layout`]: the 7 × 5 grids
//! `B.R{row}C{col}` and `F.R{row}C{col}` (row 1 = C7 … row 7 = S1, column 1 on the left) for
//! `fit` and `aicc`; any `B.R{r}C{c}` grid for `deform` (or `--markers` for a sparse set);
//! `R.ASIS`, `L.ASIS` and `R.PSIS` + `L.PSIS` (or `V.Sacral`, or Plug-in-Gait `RASI`…) for the
//! pelvic frame; `R.Midfoot.Sup` for the gait cycles (without it the trial is one cycle).

use crate::deformation::{deformation, marker_set_deformation, PLANES};
use crate::layout::find_back_grid;
use crate::lrb::{LrbModel, ModelKind};
use crate::markers::{c3d, read_markers, trc, MarkerData};
use crate::synth::{generate, generate_static, SynthConfig, Truth};
use crate::{plots, study};
use std::error::Error;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Trunk kinematics (thesis chapters 2 to 4): synthetic trunks, deformation measures,
/// linked-rigid-body fits and AICc model selection.
#[derive(Debug, clap::Args)]
pub struct TrunkArgs {
    /// The trunk command.
    #[command(subcommand)]
    pub command: TrunkCommand,
}

/// Trunk kinematics commands (thesis chapters 2 to 4).
#[derive(Debug, clap::Subcommand)]
pub enum TrunkCommand {
    /// Write a synthetic walking trial with a known truth (.trc, or .c3d by extension).
    Synth(SynthArgs),
    /// Chapter 2's deformation measures of a back grid: CSV tables and colour maps.
    Deform(DeformArgs),
    /// Fit linked-rigid-body models (chapter 3): table 3.2, per-frame CSV, figures.
    Fit(FitArgs),
    /// AICc model selection (chapter 4): CSV, figure, JSON on stdout.
    Aicc(AiccArgs),
}

/// `nmsim trunk synth`.
#[derive(Debug, clap::Args)]
pub struct SynthArgs {
    /// Generating truth: M1, M2, M3, M6 or deformable.
    #[arg(long, default_value = "deformable")]
    pub truth: String,
    /// White noise SD per coordinate (mm).
    #[arg(long, default_value_t = 0.0)]
    pub noise_mm: f64,
    /// Smooth soft-tissue artefact SD per coordinate (mm).
    #[arg(long, default_value_t = 0.0)]
    pub soft_tissue_mm: f64,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of frames.
    #[arg(long, default_value_t = 400)]
    pub frames: usize,
    /// Sampling rate (Hz).
    #[arg(long, default_value_t = 100.0)]
    pub rate: f64,
    /// Output file (.trc or .c3d; both keep OpenSim axes, y up, so read a synthetic .c3d
    /// back with `--up y`).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write a static standing trial (100 frames, same noise) to this file.
    #[arg(long)]
    pub static_out: Option<PathBuf>,
}

/// `nmsim trunk deform`.
#[derive(Debug, clap::Args)]
pub struct DeformArgs {
    /// Marker file (.trc or .c3d).
    pub file: PathBuf,
    /// Output folder for CSV and PNG files.
    #[arg(long, default_value = "trunk-results")]
    pub out_dir: PathBuf,
    /// Vertical axis: x, y, z or auto (y for .trc, z for .c3d).
    #[arg(long, default_value = "auto")]
    pub up: String,
    /// Comma-separated trunk markers for a sparse marker set instead of a B.R{r}C{c} grid.
    #[arg(long)]
    pub markers: Option<String>,
}

/// `nmsim trunk fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Marker file (.trc or .c3d) with the 70-marker grid.
    pub file: PathBuf,
    /// Models to fit.
    #[arg(long, default_value = "M1,M2,M3,M6")]
    pub models: String,
    /// Static trial whose mean grid is the template (default: the trial's first full frame).
    #[arg(long = "static")]
    pub static_file: Option<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "trunk-results")]
    pub out_dir: PathBuf,
    /// Vertical axis: x, y, z or auto.
    #[arg(long, default_value = "auto")]
    pub up: String,
}

/// `nmsim trunk aicc`.
#[derive(Debug, clap::Args)]
pub struct AiccArgs {
    /// Marker files, one per subject (trial); two or more add Friedman and Wilcoxon tests.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Models to compare (M1 is always fitted: it chooses the frame).
    #[arg(long, default_value = "M1,M2,M3,M6")]
    pub models: String,
    /// Static trials, one per file in the same order (default: each trial's first full frame).
    #[arg(long = "static")]
    pub static_files: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "trunk-results")]
    pub out_dir: PathBuf,
    /// Vertical axis: x, y, z or auto.
    #[arg(long, default_value = "auto")]
    pub up: String,
}

/// Runs a trunk command.
pub fn run(args: TrunkArgs) -> Result<(), Box<dyn Error>> {
    match args.command {
        TrunkCommand::Synth(a) => run_synth(&a),
        TrunkCommand::Deform(a) => run_deform(&a),
        TrunkCommand::Fit(a) => run_fit(&a),
        TrunkCommand::Aicc(a) => run_aicc(&a).map(|json| println!("{json}")),
    }
}

fn up_axis(arg: &str, file: &Path) -> Result<usize, Box<dyn Error>> {
    match arg.to_ascii_lowercase().as_str() {
        "x" => Ok(0),
        "y" => Ok(1),
        "z" => Ok(2),
        "auto" => {
            let c3d = file
                .extension()
                .map(|e| e.eq_ignore_ascii_case("c3d"))
                .unwrap_or(false);
            Ok(if c3d { 2 } else { 1 })
        }
        other => Err(format!("--up must be x, y, z or auto, not {other:?}").into()),
    }
}

fn write_file(path: &Path, text: &str) -> Result<(), Box<dyn Error>> {
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()).into())
}

fn create_dir(dir: &Path) -> Result<(), Box<dyn Error>> {
    std::fs::create_dir_all(dir)
        .map_err(|e| format!("cannot create folder {}: {e}", dir.display()).into())
}

fn write_markers(path: &Path, data: &MarkerData) -> Result<(), Box<dyn Error>> {
    let c3d = path
        .extension()
        .map(|e| e.eq_ignore_ascii_case("c3d"))
        .unwrap_or(false);
    if c3d {
        c3d::write_c3d(path, data)?;
    } else {
        trc::write_trc(path, data)?;
    }
    Ok(())
}

fn run_synth(a: &SynthArgs) -> Result<(), Box<dyn Error>> {
    let truth: Truth = a.truth.parse()?;
    if !(a.noise_mm >= 0.0 && a.soft_tissue_mm >= 0.0) {
        return Err("--noise-mm and --soft-tissue-mm must be non-negative".into());
    }
    if a.frames == 0 || a.rate.is_nan() || a.rate <= 0.0 {
        return Err("--frames and --rate must be positive".into());
    }
    let config = SynthConfig {
        truth,
        noise_sd: a.noise_mm * 1e-3,
        soft_tissue_sd: a.soft_tissue_mm * 1e-3,
        seed: a.seed,
        n_frame: a.frames,
        rate: a.rate,
        ..SynthConfig::default()
    };
    let synth = generate(&config);
    write_markers(&a.out, &synth.data)?;
    println!(
        "wrote {} ({} frames at {} Hz, {} markers; truth {truth}, noise {} mm; right heel strikes at {} s)",
        a.out.display(),
        synth.data.n_frame(),
        a.rate,
        synth.data.n_marker(),
        a.noise_mm,
        synth
            .right_heel_strikes
            .iter()
            .map(|t| format!("{t:.2}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(path) = &a.static_out {
        let data = generate_static(&SynthConfig {
            n_frame: 100,
            ..config
        });
        write_markers(path, &data)?;
        println!("wrote {} (static trial, 100 frames)", path.display());
    }
    Ok(())
}

fn matrix_csv(values: &[f64], n_row: usize, n_col: usize, column_prefix: &str) -> String {
    let mut out = String::from("row");
    for c in 1..=n_col {
        let _ = write!(out, ",{column_prefix}{c}");
    }
    out.push('\n');
    for r in 0..n_row {
        let _ = write!(out, "R{}", r + 1);
        for c in 0..n_col {
            let _ = write!(out, ",{:.6}", values[r * n_col + c]);
        }
        out.push('\n');
    }
    out
}

fn min_max(values: &[f64]) -> (f64, f64) {
    values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        })
}

fn run_deform(a: &DeformArgs) -> Result<(), Box<dyn Error>> {
    let data = read_markers(&a.file)?;
    let up = up_axis(&a.up, &a.file)?;
    let (cycles, note) = study::gait_cycles(&data, up);
    create_dir(&a.out_dir)?;
    if let Some(list) = &a.markers {
        let names: Vec<String> = list.split(',').map(|s| s.trim().to_string()).collect();
        let d = marker_set_deformation(&data, &names, &cycles)?;
        let mut pairs = String::from("marker_a,marker_b,cv_percent\n");
        for (x, y, cv) in &d.pairs {
            let _ = writeln!(pairs, "{x},{y},{cv:.4}");
        }
        write_file(&a.out_dir.join("marker_set_distance_cv.csv"), &pairs)?;
        let mut tri = String::from(
            "marker_a,marker_b,marker_c,sd_transverse_rad,sd_sagittal_rad,sd_frontal_rad\n",
        );
        for (n, sd) in &d.triangles {
            let _ = writeln!(
                tri,
                "{},{},{},{:.5},{:.5},{:.5}",
                n[0], n[1], n[2], sd[0], sd[1], sd[2]
            );
        }
        write_file(&a.out_dir.join("marker_set_normal_sd.csv"), &tri)?;
        let mut rigid = String::from("time_s,rigid_fit_rms_mm\n");
        for (f, v) in d.rigid_rms.iter().enumerate() {
            let _ = writeln!(rigid, "{:.4},{:.4}", data.times[f], v * 1e3);
        }
        write_file(&a.out_dir.join("marker_set_rigid_residual.csv"), &rigid)?;
        plots::lines(
            &a.out_dir.join("marker_set_rigid_residual.png"),
            "Rigid fit of the trunk marker set: RMS residual",
            "time (s)",
            "RMS residual (mm)",
            &[(
                names.join(", "),
                d.rigid_rms
                    .iter()
                    .enumerate()
                    .map(|(f, v)| (data.times[f], v * 1e3))
                    .collect(),
            )],
        )?;
        println!(
            "{}: {} markers, {} cycle(s) ({note}); wrote {}",
            a.file.display(),
            names.len(),
            d.n_cycle,
            a.out_dir.display()
        );
        return Ok(());
    }
    let grid = find_back_grid(&data)?;
    let d = deformation(&data, &grid, &cycles)?;
    let (nr, nc) = (d.n_row, d.n_col);
    write_file(
        &a.out_dir.join("horizontal_cv.csv"),
        &matrix_csv(&d.horizontal_cv, nr, nc - 1, "C"),
    )?;
    write_file(
        &a.out_dir.join("vertical_cv.csv"),
        &matrix_csv(&d.vertical_cv, nr - 1, nc, "C"),
    )?;
    for (p, plane) in PLANES.iter().enumerate() {
        write_file(
            &a.out_dir.join(format!("normal_sd_{plane}.csv")),
            &matrix_csv(&d.normal_sd[p], nr - 1, 2 * (nc - 1), "T"),
        )?;
    }
    // Tables 2.1 and 2.2: minimum and maximum of each measure.
    let mut table = String::from("measure,unit,min,max\n");
    let (lo, hi) = min_max(&d.horizontal_cv);
    let _ = writeln!(table, "CV horizontal length,%,{lo:.2},{hi:.2}");
    let (lo, hi) = min_max(&d.vertical_cv);
    let _ = writeln!(table, "CV vertical length,%,{lo:.2},{hi:.2}");
    for (p, plane) in PLANES.iter().enumerate() {
        let (lo, hi) = min_max(&d.normal_sd[p]);
        let _ = writeln!(table, "SD normal {plane},rad,{lo:.3},{hi:.3}");
        let _ = writeln!(
            table,
            "SD normal {plane},deg,{:.1},{:.1}",
            lo.to_degrees(),
            hi.to_degrees()
        );
    }
    write_file(&a.out_dir.join("table_2_1.csv"), &table)?;
    plots::heatmap(
        &a.out_dir.join("horizontal_cv.png"),
        "CV of horizontal lengths (cf. figure 2.4)",
        &d.horizontal_cv,
        (nr, nc - 1),
        "H",
        "CV (%)",
    )?;
    plots::heatmap(
        &a.out_dir.join("vertical_cv.png"),
        "CV of vertical lengths (cf. figure 2.5)",
        &d.vertical_cv,
        (nr - 1, nc),
        "C",
        "CV (%)",
    )?;
    for (p, plane) in PLANES.iter().enumerate() {
        plots::heatmap(
            &a.out_dir.join(format!("normal_sd_{plane}.png")),
            &format!("SD of normal angle, {plane} plane (cf. figure 2.{})", 6 + p),
            &d.normal_sd[p],
            (nr - 1, 2 * (nc - 1)),
            "T",
            "SD (rad)",
        )?;
    }
    println!(
        "{}: {}x{} grid, {} cycle(s) ({note}); wrote {}",
        a.file.display(),
        nr,
        nc,
        d.n_cycle,
        a.out_dir.display()
    );
    print!("{table}");
    Ok(())
}

/// Everything `fit` and `aicc` compute for one trial.
struct TrialResult {
    fits: Vec<crate::lrb::TrialFit>,
    models: Vec<LrbModel>,
    cycles: Vec<(usize, usize)>,
    note: String,
    data: MarkerData,
    angles: Vec<Vec<Vec<[f64; 3]>>>,
}

fn analyse_trial(
    file: &Path,
    static_file: Option<&Path>,
    models: &[ModelKind],
    up: &str,
) -> Result<TrialResult, Box<dyn Error>> {
    let data = read_markers(file)?;
    let up = up_axis(up, file)?;
    let frames = study::grid_frames(&data)?;
    let (template, pelvis_ref) = match static_file {
        Some(path) => {
            let s = read_markers(path)?;
            let template = study::template_from_static(&s)?;
            let pelvis = study::pelvis_rotations(&s).and_then(|r| r.first().copied());
            (template, pelvis)
        }
        None => {
            let (template, frame) = study::template_from_trial(&frames, &data.source)?;
            let pelvis = study::pelvis_rotations(&data).map(|r| r[frame]);
            (template, pelvis)
        }
    };
    let (cycles, note) = study::gait_cycles(&data, up);
    let fits = study::fit_models(models, &template, &frames, &data.source)?;
    let lrb: Vec<LrbModel> = models
        .iter()
        .map(|&k| LrbModel::new(k, &template))
        .collect::<Result<_, _>>()?;
    let pelvis = study::pelvis_rotations(&data);
    let angles = fits
        .iter()
        .zip(&lrb)
        .map(|(fit, model)| {
            let p = match (&pelvis, pelvis_ref) {
                (Some(r), Some(reference)) => Some((r.as_slice(), reference)),
                _ => None,
            };
            study::joint_angles_with_pelvis(model, fit, p)
        })
        .collect();
    Ok(TrialResult {
        fits,
        models: lrb,
        cycles,
        note,
        data,
        angles,
    })
}

fn run_fit(a: &FitArgs) -> Result<(), Box<dyn Error>> {
    let models = ModelKind::parse_list(&a.models)?;
    if models.is_empty() {
        return Err("--models names no model".into());
    }
    let t = analyse_trial(&a.file, a.static_file.as_deref(), &models, &a.up)?;
    create_dir(&a.out_dir)?;
    let mut table = String::from(
        "model,dof,position_error_mm_mean,position_error_mm_sd,LB_x_deg_mean,LB_x_deg_sd,AR_z_deg_mean,AR_z_deg_sd,TE_y_deg_mean,TE_y_deg_sd,TF_y_deg_mean,TF_y_deg_sd,cycles\n",
    );
    for (i, fit) in t.fits.iter().enumerate() {
        let s = study::summarise(fit, &t.angles[i], &t.cycles);
        let pe: Vec<f64> = s.iter().map(|c| c.position_error_mm).collect();
        let (m, sd) = crate::deformation::mean_sd(&pe);
        let _ = write!(
            table,
            "{},{},{m:.3},{:.3}",
            fit.kind,
            fit.kind.dof(),
            nan0(sd)
        );
        for k in 0..4 {
            let v: Vec<f64> = s.iter().map(|c| c.angular_displacement_deg[k]).collect();
            let (m, sd) = crate::deformation::mean_sd(&v);
            let _ = write!(table, ",{m:.3},{:.3}", nan0(sd));
        }
        let _ = writeln!(table, ",{}", s.len());
    }
    write_file(&a.out_dir.join("table_3_2.csv"), &table)?;
    // Per-frame table.
    let mut frames_csv = String::from("model,frame,time_s,mean_position_error_mm,joint,flexion_y_deg,lateral_bending_x_deg,axial_rotation_z_deg\n");
    for (i, fit) in t.fits.iter().enumerate() {
        for f in 0..fit.params.len() {
            for (j, ang) in t.angles[i][f].iter().enumerate() {
                let _ = writeln!(
                    frames_csv,
                    "{},{f},{:.4},{:.4},{j},{:.4},{:.4},{:.4}",
                    fit.kind,
                    t.data.times[f],
                    fit.mean_error(f) * 1e3,
                    ang[0].to_degrees(),
                    ang[1].to_degrees(),
                    ang[2].to_degrees()
                );
            }
        }
    }
    write_file(&a.out_dir.join("fit_frames.csv"), &frames_csv)?;
    let series: Vec<(String, Vec<(f64, f64)>)> = t
        .fits
        .iter()
        .map(|fit| {
            (
                fit.kind.to_string(),
                (0..fit.params.len())
                    .map(|f| (t.data.times[f], fit.mean_error(f) * 1e3))
                    .collect(),
            )
        })
        .collect();
    plots::lines(
        &a.out_dir.join("position_error.png"),
        "Mean position error per frame",
        "time (s)",
        "position error (mm)",
        &series,
    )?;
    for (i, fit) in t.fits.iter().enumerate() {
        let n_joint = t.angles[i].first().map(|a| a.len()).unwrap_or(0);
        if n_joint == 0 {
            continue;
        }
        let (start, end) = t.cycles[0];
        let mut series = Vec::new();
        for j in 0..n_joint {
            for (k, axis) in ["Y flex", "X bend", "Z rot"].iter().enumerate() {
                let times: Vec<f64> = (start..end).map(|f| t.data.times[f]).collect();
                let values: Vec<f64> = (start..end)
                    .map(|f| t.angles[i][f][j][k].to_degrees())
                    .collect();
                let t0 = times[0];
                let t1 = *times.last().unwrap_or(&t0);
                let norm = crate::gait_events::time_normalise(&times, &values, t0, t1, 101);
                series.push((
                    format!("joint {j} {axis}"),
                    norm.iter()
                        .enumerate()
                        .map(|(p, v)| (p as f64, *v))
                        .collect(),
                ));
            }
        }
        plots::lines(
            &a.out_dir.join(format!("joint_angles_{}.png", fit.kind)),
            &format!(
                "{} joint angles over the first cycle (joint 0 = lowest)",
                fit.kind
            ),
            "% of gait cycle",
            "angle (deg)",
            &series,
        )?;
    }
    let _ = &t.models;
    println!(
        "{}: {} frames, {} cycle(s) ({}); wrote {}",
        a.file.display(),
        t.data.n_frame(),
        t.cycles.len(),
        t.note,
        a.out_dir.display()
    );
    print!("{table}");
    Ok(())
}

fn nan0(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

/// Runs `aicc` and returns the JSON it prints.
pub fn run_aicc(a: &AiccArgs) -> Result<String, Box<dyn Error>> {
    let mut models = ModelKind::parse_list(&a.models)?;
    if !models.contains(&ModelKind::M1) {
        models.insert(0, ModelKind::M1);
    }
    models.sort();
    models.dedup();
    if !a.static_files.is_empty() && a.static_files.len() != a.files.len() {
        return Err(format!(
            "give one --static file per trial: {} trials, {} static files",
            a.files.len(),
            a.static_files.len()
        )
        .into());
    }
    create_dir(&a.out_dir)?;
    let mut csv = String::from("file,cycle,frame,time_s,model,n,dof,mll,aic,aicc\n");
    let mut per_file: Vec<Vec<(ModelKind, f64)>> = Vec::new();
    let mut file_json = Vec::new();
    for (i, file) in a.files.iter().enumerate() {
        let t = analyse_trial(
            file,
            a.static_files.get(i).map(|p| p.as_path()),
            &models,
            &a.up,
        )?;
        let selections = study::aicc_per_cycle(&t.fits, &t.cycles, &t.data.source)?;
        for (c, s) in selections.iter().enumerate() {
            for (kind, v) in &s.values {
                let _ = writeln!(
                    csv,
                    "{},{c},{},{:.4},{kind},{},{},{:.4},{:.4},{:.4}",
                    file.display(),
                    s.frame,
                    t.data.times[s.frame],
                    v.n,
                    v.dof,
                    v.mll,
                    v.aic,
                    v.aicc
                );
            }
        }
        let means = study::mean_aicc(&selections);
        let selected = means
            .iter()
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .map(|m| m.0.to_string());
        file_json.push(serde_json::json!({
            "file": file.display().to_string(),
            "cycles": selections.len(),
            "cycle_source": t.note,
            "aicc": means.iter().map(|(k, v)| (k.to_string(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>(),
            "selected": selected,
        }));
        per_file.push(means);
    }
    write_file(&a.out_dir.join("aicc.csv"), &csv)?;
    let n_model = models.len();
    let mut summary = String::from("model,dof,aicc_mean,aicc_sd,subjects\n");
    let mut means = Vec::new();
    let mut sds = Vec::new();
    for j in 0..n_model {
        let v: Vec<f64> = per_file.iter().map(|m| m[j].1).collect();
        let (m, sd) = crate::deformation::mean_sd(&v);
        let _ = writeln!(
            summary,
            "{},{},{m:.4},{:.4},{}",
            models[j],
            models[j].dof(),
            nan0(sd),
            v.len()
        );
        means.push(m);
        sds.push(nan0(sd));
    }
    write_file(&a.out_dir.join("aicc_summary.csv"), &summary)?;
    let selected = (0..n_model)
        .min_by(|&x, &y| means[x].total_cmp(&means[y]))
        .map(|j| models[j])
        .unwrap_or(ModelKind::M1);
    plots::bars(
        &a.out_dir.join("aicc.png"),
        "AICc per model (cf. figure 4.3)",
        "AICc",
        &models.iter().map(|m| m.to_string()).collect::<Vec<_>>(),
        &means,
        &sds,
    )?;
    let values: Vec<Vec<f64>> = per_file
        .iter()
        .map(|m| m.iter().map(|v| v.1).collect())
        .collect();
    let comparison = study::compare_models(&values);
    let friedman = comparison
        .friedman
        .map(|r| serde_json::json!({"statistic": r.statistic, "p": r.p_value, "dof": n_model - 1}));
    let pairwise: Vec<serde_json::Value> = comparison
        .pairwise
        .iter()
        .map(|((i, j), r, adj)| {
            serde_json::json!({
                "a": models[*i].to_string(), "b": models[*j].to_string(),
                "statistic": r.statistic, "p": r.p_value, "p_holm": adj, "exact": r.exact,
            })
        })
        .collect();
    let json = serde_json::json!({
        "aicc": models.iter().zip(&means).map(|(k, v)| (k.to_string(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>(),
        "selected": selected.to_string(),
        "files": file_json,
        "friedman": friedman,
        "pairwise": pairwise,
    });
    Ok(serde_json::to_string_pretty(&json)?)
}
