//! Regenerates the figures and tables of `docs/trunk-study.md`:
//! `cargo run --release -p trunk --example trunk_study -- docs/figures/trunk`.
//! Prints the tables as Markdown on stdout.

#![allow(clippy::needless_range_loop)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use trunk::aicc::select_at_m1_peak;
use trunk::deformation::{deformation, marker_set_deformation, mean_sd, PLANES};
use trunk::gait_events::{detect, EventOptions};
use trunk::layout::find_back_grid;
use trunk::lrb::{FitOptions, LrbModel, ModelKind};
use trunk::markers::read_markers;
use trunk::synth::{generate, generate_static, grid_frames, SynthConfig, Truth};
use trunk::{plots, study};

fn shared(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data")
        .join(path)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "docs/figures/trunk".into()),
    );
    std::fs::create_dir_all(&out)?;
    let mut md = String::new();

    // 1. Deformation maps of one synthetic deformable subject (1 mm noise).
    let config = SynthConfig {
        truth: Truth::Deformable,
        noise_sd: 0.001,
        seed: 11,
        n_frame: 600,
        ..SynthConfig::default()
    };
    let synth = generate(&config);
    let (cycles, note) = study::gait_cycles(&synth.data, 1);
    let grid = find_back_grid(&synth.data)?;
    let d = deformation(&synth.data, &grid, &cycles)?;
    let noiseless = generate(&SynthConfig {
        noise_sd: 0.0,
        ..config.clone()
    });
    let d0 = deformation(&noiseless.data, &grid, &cycles)?;
    let (nr, nc) = (d.n_row, d.n_col);
    plots::heatmap(
        &out.join("deform_horizontal_cv.png"),
        "Deformable truth, 1 mm noise: CV of horizontal lengths",
        &d.horizontal_cv,
        (nr, nc - 1),
        "H",
        "CV (%)",
    )?;
    plots::heatmap(
        &out.join("deform_vertical_cv.png"),
        "Deformable truth, 1 mm noise: CV of vertical lengths",
        &d.vertical_cv,
        (nr - 1, nc),
        "C",
        "CV (%)",
    )?;
    plots::heatmap(
        &out.join("deform_vertical_cv_noiseless.png"),
        "Deformable truth, no noise: CV of vertical lengths",
        &d0.vertical_cv,
        (nr - 1, nc),
        "C",
        "CV (%)",
    )?;
    for (p, plane) in PLANES.iter().enumerate() {
        plots::heatmap(
            &out.join(format!("deform_normal_sd_{plane}.png")),
            &format!("Deformable truth, 1 mm noise: SD of normal angle, {plane}"),
            &d.normal_sd[p],
            (nr - 1, 2 * (nc - 1)),
            "T",
            "SD (rad)",
        )?;
    }
    let mm = |v: &[f64]| {
        let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    let _ = writeln!(
        md,
        "### Deformation measures (deformable truth, {} cycles; {note})\n",
        d.n_cycle
    );
    let _ = writeln!(md, "| measure | unit | min (1 mm noise) | max (1 mm noise) | min (no noise) | max (no noise) |");
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    let rows: Vec<(&str, &str, &Vec<f64>, &Vec<f64>)> = vec![
        (
            "CV horizontal length",
            "%",
            &d.horizontal_cv,
            &d0.horizontal_cv,
        ),
        ("CV vertical length", "%", &d.vertical_cv, &d0.vertical_cv),
        (
            "SD normal, transverse",
            "rad",
            &d.normal_sd[0],
            &d0.normal_sd[0],
        ),
        (
            "SD normal, sagittal",
            "rad",
            &d.normal_sd[1],
            &d0.normal_sd[1],
        ),
        (
            "SD normal, frontal",
            "rad",
            &d.normal_sd[2],
            &d0.normal_sd[2],
        ),
    ];
    for (name, unit, a, b) in rows {
        let (a0, a1) = mm(a);
        let (b0, b1) = mm(b);
        let _ = writeln!(
            md,
            "| {name} | {unit} | {a0:.3} | {a1:.3} | {b0:.3} | {b1:.3} |"
        );
    }

    // 2. Ten synthetic deformable "subjects": table 3.2, AICc, tests.
    let models = ModelKind::ALL.to_vec();
    let mut pe_by_model = vec![Vec::new(); 4];
    let mut tad_by_model = vec![vec![Vec::new(); 4]; 4];
    let mut aicc_rows: Vec<Vec<f64>> = Vec::new();
    let mut selected_counts = [0usize; 4];
    let mut example_fits = None;
    for subject in 0..10u64 {
        let scale = 0.8 + 0.04 * subject as f64;
        let cfg = SynthConfig {
            truth: Truth::Deformable,
            noise_sd: 0.001,
            soft_tissue_sd: 0.001,
            seed: 100 + subject,
            n_frame: 400,
            stride_period: 1.0 + 0.03 * subject as f64,
            amplitudes: [
                3f64.to_radians() * scale,
                8f64.to_radians() * scale,
                12f64.to_radians() * scale,
            ],
            ..SynthConfig::default()
        };
        let s = generate(&cfg);
        let stat = generate_static(&SynthConfig {
            n_frame: 100,
            ..cfg.clone()
        });
        let template = study::template_from_static(&stat)?;
        let pelvis_ref = study::pelvis_rotations(&stat).map(|r| r[0]);
        let frames = grid_frames(&s.data)?;
        let (cycles, _) = study::gait_cycles(&s.data, 1);
        let fits = study::fit_models(&models, &template, &frames, "synthetic")?;
        let pelvis = study::pelvis_rotations(&s.data);
        for (i, fit) in fits.iter().enumerate() {
            let model = LrbModel::new(fit.kind, &template)?;
            let angles =
                study::joint_angles_with_pelvis(&model, fit, pelvis.as_deref().zip(pelvis_ref));
            let summary = study::summarise(fit, &angles, &cycles);
            let pe: Vec<f64> = summary.iter().map(|c| c.position_error_mm).collect();
            pe_by_model[i].push(mean_sd(&pe).0);
            for k in 0..4 {
                let v: Vec<f64> = summary
                    .iter()
                    .map(|c| c.angular_displacement_deg[k])
                    .collect();
                tad_by_model[i][k].push(mean_sd(&v).0);
            }
        }
        let selections = study::aicc_per_cycle(&fits, &cycles, "synthetic")?;
        let means = study::mean_aicc(&selections);
        let best = (0..4)
            .min_by(|&a, &b| means[a].1.total_cmp(&means[b].1))
            .unwrap_or(0);
        selected_counts[best] += 1;
        aicc_rows.push(means.iter().map(|m| m.1).collect());
        if subject == 0 {
            example_fits = Some((fits, s.data.times.clone(), cycles));
        }
    }
    let _ = writeln!(md, "\n### Table 3.2 analogue: deformable truth, 10 synthetic subjects (1 mm white noise + 1 mm soft-tissue artefact)\n");
    let _ = writeln!(
        md,
        "| model | DOF | position error (mm) | LB_x (°) | AR_z (°) | TE_y (°) | TF_y (°) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for (i, kind) in models.iter().enumerate() {
        let (m, s) = mean_sd(&pe_by_model[i]);
        let _ = write!(md, "| {kind} | {} | {m:.2} ± {s:.2} |", kind.dof());
        for k in 0..4 {
            let (m, s) = mean_sd(&tad_by_model[i][k]);
            let _ = write!(md, " {m:.1} ± {s:.1} |");
        }
        md.push('\n');
    }
    let _ = writeln!(md, "\n### AICc (deformable truth, 10 subjects)\n");
    let _ = writeln!(md, "| model | DOF | AICc (mean ± SD) | selected in |");
    let _ = writeln!(md, "|---|---|---|---|");
    let mut means = Vec::new();
    let mut sds = Vec::new();
    for (j, kind) in models.iter().enumerate() {
        let v: Vec<f64> = aicc_rows.iter().map(|r| r[j]).collect();
        let (m, s) = mean_sd(&v);
        means.push(m);
        sds.push(s);
        let _ = writeln!(
            md,
            "| {kind} | {} | {m:.1} ± {s:.1} | {} of 10 |",
            kind.dof(),
            selected_counts[j]
        );
    }
    plots::bars(
        &out.join("aicc_deformable.png"),
        "AICc, deformable synthetic trunk (10 subjects)",
        "AICc",
        &models.iter().map(|m| m.to_string()).collect::<Vec<_>>(),
        &means,
        &sds,
    )?;
    let cmp = study::compare_models(&aicc_rows);
    if let Some(f) = cmp.friedman {
        let _ = writeln!(
            md,
            "\nFriedman χ²(3) = {:.2}, p = {:.2e}.\n",
            f.statistic, f.p_value
        );
    }
    let _ = writeln!(md, "| pair | Wilcoxon T | p | p (Holm) |");
    let _ = writeln!(md, "|---|---|---|---|");
    for ((i, j), r, adj) in &cmp.pairwise {
        let _ = writeln!(
            md,
            "| {}–{} | {} | {:.4} | {:.4} |",
            models[*i], models[*j], r.statistic, r.p_value, adj
        );
    }
    if let Some((fits, times, cycles)) = example_fits {
        let (start, end) = cycles[0];
        let series: Vec<(String, Vec<(f64, f64)>)> = fits
            .iter()
            .map(|fit| {
                let t: Vec<f64> = (start..end).map(|f| times[f]).collect();
                let v: Vec<f64> = (start..end).map(|f| fit.mean_error(f) * 1e3).collect();
                let n = trunk::gait_events::time_normalise(&t, &v, t[0], t[t.len() - 1], 101);
                (
                    fit.kind.to_string(),
                    n.iter().enumerate().map(|(p, v)| (p as f64, *v)).collect(),
                )
            })
            .collect();
        plots::lines(
            &out.join("position_error_deformable.png"),
            "Mean position error over one gait cycle, deformable truth",
            "% of gait cycle",
            "mean position error (mm)",
            &series,
        )?;
    }

    // 3. Selection rates of AICc for each rigid truth and noise level.
    let _ = writeln!(md, "\n### AICc selection rates (100 trials each, 12 frames over one stride, noise-free template)\n");
    let _ = writeln!(md, "| truth | noise (mm) | M1 | M2 | M3 | M6 |");
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for truth in ModelKind::ALL {
        for noise in [1.0, 2.0, 4.0] {
            let mut counts = [0usize; 4];
            for seed in 0..100 {
                let cfg = SynthConfig {
                    truth: Truth::Rigid(truth),
                    noise_sd: noise * 1e-3,
                    seed: 5000 + seed,
                    rate: 10.0,
                    n_frame: 12,
                    ..SynthConfig::default()
                };
                let s = generate(&cfg);
                let frames = grid_frames(&s.data)?;
                let fits: Vec<_> = models
                    .iter()
                    .map(|&k| {
                        LrbModel::new(k, &s.template)
                            .and_then(|m| m.fit_trial(&s.template, &frames, &FitOptions::default()))
                    })
                    .collect::<Result<_, _>>()?;
                let sel = select_at_m1_peak(&fits, 0, frames.len())?;
                counts[models.iter().position(|m| *m == sel.selected).unwrap_or(0)] += 1;
            }
            let _ = writeln!(
                md,
                "| {truth} | {noise} | {} | {} | {} | {} |",
                counts[0], counts[1], counts[2], counts[3]
            );
        }
    }

    // 4. Real data: gait events of the Gait2392 trial.
    let gait = shared("opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1.trc");
    if gait.exists() {
        let data = read_markers(&gait)?;
        let _ = writeln!(md, "\n### Gait2392 heel strikes (60 Hz; force plate Fy > 20 N: right 0.618, 1.853 s; left 1.247 s)\n");
        let _ = writeln!(
            md,
            "| marker | heel strike (s) | frame | velocity trough (s) | toe-offs (s) |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|");
        for m in ["R.Midfoot.Sup", "L.Midfoot.Sup"] {
            let e = detect(&data, m, &EventOptions::default())?;
            for h in &e.heel_strikes {
                let _ = writeln!(
                    md,
                    "| {m} | {:.3} | {} | {:.3} | {} |",
                    h.time,
                    h.frame,
                    h.trough_time,
                    e.toe_offs
                        .iter()
                        .map(|t| format!("{t:.3}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
        }
        let (cycles, note) = study::gait_cycles(&data, 1);
        let names: Vec<String> = ["Sternum", "R.Acromium", "L.Acromium", "V.Sacral"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let d = marker_set_deformation(&data, &names, &cycles)?;
        write_marker_set(&mut md, "Gait2392 walking trial", &note, &d);
        plots::lines(
            &out.join("gait2392_rigid_residual.png"),
            "Gait2392: rigid fit of Sternum, acromia, V.Sacral",
            "time (s)",
            "RMS residual (mm)",
            &[(
                "Sternum, R/L.Acromium, V.Sacral".into(),
                d.rigid_rms
                    .iter()
                    .enumerate()
                    .map(|(f, v)| (data.times[f], v * 1e3))
                    .collect(),
            )],
        )?;
    }
    if gait.exists() {
        thorax_pelvis(&mut md, &out, &gait)?;
    }
    let c3d = shared("millard2017-lifting/simulation/OCP/PRE/VUA2UHEI/3D/stoop1_t169_f620f800.c3d");
    if c3d.exists() {
        let data = read_markers(&c3d)?;
        let names: Vec<String> = ["C7", "T10", "CLAV", "STRN", "RBAK"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let cycles = vec![(0, data.n_frame())];
        let d = marker_set_deformation(&data, &names, &cycles)?;
        write_marker_set(
            &mut md,
            "Millard 2017 stoop lift (C3D, whole trial)",
            "lifting: the whole trial is one cycle",
            &d,
        );
        plots::lines(
            &out.join("millard_rigid_residual.png"),
            "Stoop lift: rigid fit of C7, T10, CLAV, STRN, RBAK",
            "time (s)",
            "RMS residual (mm)",
            &[(
                "C7, T10, CLAV, STRN, RBAK".into(),
                d.rigid_rms
                    .iter()
                    .enumerate()
                    .map(|(f, v)| (data.times[f], v * 1e3))
                    .collect(),
            )],
        )?;
    }
    println!("{md}");
    Ok(())
}

fn write_marker_set(
    md: &mut String,
    title: &str,
    note: &str,
    d: &trunk::deformation::MarkerSetDeformation,
) {
    let _ = writeln!(md, "\n### {title}: sparse trunk markers ({note})\n");
    let _ = writeln!(md, "| pair | CV of distance (%) |");
    let _ = writeln!(md, "|---|---|");
    for (a, b, cv) in &d.pairs {
        let _ = writeln!(md, "| {a}–{b} | {cv:.2} |");
    }
    let _ = writeln!(
        md,
        "\n| triangle | SD transverse (rad) | SD sagittal (rad) | SD frontal (rad) |"
    );
    let _ = writeln!(md, "|---|---|---|---|");
    for (n, sd) in &d.triangles {
        let _ = writeln!(
            md,
            "| {}, {}, {} | {:.3} | {:.3} | {:.3} |",
            n[0], n[1], n[2], sd[0], sd[1], sd[2]
        );
    }
    let finite: Vec<f64> = d
        .rigid_rms
        .iter()
        .cloned()
        .filter(|v| v.is_finite())
        .collect();
    let max = finite.iter().cloned().fold(0.0, f64::max);
    let _ = writeln!(md, "\nRigid (Kabsch) fit of the set to its first-frame shape: RMS residual up to {:.1} mm, mean {:.1} mm.", max * 1e3, mean_sd(&finite).0 * 1e3);
}

/// Thorax (Sternum, acromia) relative to pelvis (ASIS, V.Sacral) over the right gait cycle of
/// the Gait2392 trial, as Y-X-Z Euler angles from the cycle's first frame, against the
/// OpenSim reference IK's lumbar angles over the same cycle.
fn thorax_pelvis(
    md: &mut String,
    out: &Path,
    trc: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    use nalgebra::{Matrix3, Vector3};
    use trunk::lrb::fit::euler_yxz_of;
    let data = read_markers(trc)?;
    let ix = data.require(
        &["Sternum", "R.Acromium", "L.Acromium"]
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>(),
    )?;
    let pelvis = study::pelvis_rotations(&data).ok_or("no pelvis markers")?;
    let (cycles, _) = study::gait_cycles(&data, 1);
    let (start, end) = cycles[0];
    let thorax: Vec<Matrix3<f64>> = (0..data.n_frame())
        .map(|f| {
            let s = data.position(f, ix[0]);
            let (r, l) = (data.position(f, ix[1]), data.position(f, ix[2]));
            let y = (l - r).normalize();
            let up = (r + l) * 0.5 - s;
            let x = y.cross(&up).normalize();
            let z = x.cross(&y);
            Matrix3::from_columns(&[x, y, z])
        })
        .collect();
    let relative = |f: usize| pelvis[f].transpose() * thorax[f];
    let r0 = relative(start);
    let angles: Vec<[f64; 3]> = (start..end)
        .map(|f| euler_yxz_of(&(r0.transpose() * relative(f))).map(|a| a.to_degrees()))
        .collect();
    let _ = Vector3::<f64>::zeros();
    // Reference IK lumbar angles (degrees) over the same times.
    let ik_path = trc.with_file_name("subject01_walk1_ik.mot");
    let text = std::fs::read_to_string(&ik_path)?;
    let mut lines = text
        .lines()
        .skip_while(|l| !l.starts_with("endheader"))
        .skip(1);
    let header: Vec<&str> = lines.next().ok_or("empty IK file")?.split('\t').collect();
    let col = |name: &str| header.iter().position(|h| h.trim() == name);
    let (t_col, ext, bend, rot) = (
        col("time").ok_or("no time")?,
        col("lumbar_extension").ok_or("no lumbar_extension")?,
        col("lumbar_bending").ok_or("no lumbar_bending")?,
        col("lumbar_rotation").ok_or("no lumbar_rotation")?,
    );
    let (t0, t1) = (data.times[start], data.times[end - 1]);
    let rows: Vec<Vec<f64>> = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split('\t')
                .map(|v| v.trim().parse().unwrap_or(f64::NAN))
                .collect()
        })
        .filter(|r: &Vec<f64>| r[t_col] >= t0 - 1e-6 && r[t_col] <= t1 + 1e-6)
        .collect();
    let range = |v: &[f64]| {
        let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        hi - lo
    };
    let ours = [0, 1, 2].map(|k| range(&angles.iter().map(|a| a[k]).collect::<Vec<_>>()));
    let ik = [ext, bend, rot].map(|c| range(&rows.iter().map(|r| r[c]).collect::<Vec<_>>()));
    let _ = writeln!(md, "\n### Gait2392: thorax (Sternum, acromia) relative to pelvis over the right cycle {t0:.3}–{t1:.3} s\n");
    let _ = writeln!(
        md,
        "| angle | range, marker thorax vs pelvis (°) | range, OpenSim IK lumbar joint (°) |"
    );
    let _ = writeln!(md, "|---|---|---|");
    for (k, name) in [
        "flexion–extension (Y / lumbar_extension)",
        "lateral bending (X / lumbar_bending)",
        "axial rotation (Z / lumbar_rotation)",
    ]
    .iter()
    .enumerate()
    {
        let _ = writeln!(md, "| {name} | {:.1} | {:.1} |", ours[k], ik[k]);
    }
    let names = ["flexion (Y)", "lateral bending (X)", "axial rotation (Z)"];
    let n = angles.len();
    let series: Vec<(String, Vec<(f64, f64)>)> = (0..3)
        .map(|k| {
            (
                names[k].to_string(),
                angles
                    .iter()
                    .enumerate()
                    .map(|(i, a)| (100.0 * i as f64 / (n - 1) as f64, a[k]))
                    .collect(),
            )
        })
        .collect();
    plots::lines(
        &out.join("gait2392_thorax_pelvis.png"),
        "Gait2392: thorax relative to pelvis (from first frame of the cycle)",
        "% of gait cycle",
        "angle (deg)",
        &series,
    )?;
    Ok(())
}
