//! The peers at their best: Pinocchio and MuJoCo on the skeletons built in their own joint
//! types (free base, ball joints, hinges; `xtask/src/peer_forms.rs`, `xtask/bench/*_best.cpp`),
//! against ours and against the same peers on our one-joint-per-coordinate URDF/MJCF export.
//!
//! Before any time counts, each form computes the accelerations and the mass matrix at our
//! benchmark state (our coordinates mapped to the form's), and a form that disagrees with ours
//! by more than [`TOLERANCE`] (relative) fails the whole benchmark.

use super::{check, key_values, number, output_of, Check, PeerSetup};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

/// The models compared in the peers' own joint types (the skeleton, the musculoskeletal
/// model's skeleton, and the test chain of a free base and ball joints).
pub const MODELS: [&str; 3] = ["kudo_skeleton", "kudo2seg", "chain"];

/// Interleaved rounds of every program per model; each time is the best round's (the machine is
/// shared: the best round is the one least disturbed). Six, not three: on the AMD EPYC virtual
/// machine of 2026-12-24 every program's medians fall into two modes some 40 % apart that switch
/// within seconds (ours: mass matrix 585–620 or 830–970 ns, forward dynamics 1640–1690 or
/// 2110–2170 ns, from one build, with ASLR on or off), and three rounds often caught only the
/// slow one.
const ROUNDS: usize = 6;

/// Largest accepted relative difference of a peer form's accelerations or mass matrix.
pub const TOLERANCE: f64 = 1e-9;

/// Pinocchio's forms, in report order, with what they are.
const PIN_FORMS: [(&str, &str); 3] = [
    (
        "quaternion",
        "FreeFlyer + Spherical (quaternion) + aligned revolute",
    ),
    ("zyx", "FreeFlyer + SphericalZYX + aligned revolute"),
    (
        "composite",
        "FreeFlyer + Composite(3 revolute) + aligned revolute",
    ),
];

/// One model's measurements (ns per call; best round of each).
#[derive(Default)]
pub struct BestForms {
    pub joints: String,
    /// Ours with the peers' method: fused forward dynamics, mass matrix.
    ours_fd: f64,
    ours_mass: f64,
    /// Pinocchio on the URDF export: ABA, CRBA.
    export_aba: f64,
    export_crba: f64,
    /// MuJoCo on the MJCF export: mj_forward.
    export_forward: f64,
    /// The export forms' accelerations at our state against ours.
    export_pin_check: Option<Check>,
    export_mj_check: Option<Check>,
    /// Pinocchio's forms: key `FORM.key` as printed by `pinocchio_best`.
    pin: BTreeMap<String, f64>,
    /// MuJoCo's free/ball/hinge form: `forward_ns`, `pipeline_ns`, `mass_ns`, checks.
    mj: BTreeMap<String, f64>,
}

fn min_into(into: &mut BTreeMap<String, f64>, from: BTreeMap<String, String>) {
    for (k, v) in from {
        // A form that cannot express the model (`FORM.skipped why`) is kept as a marker.
        if k.ends_with(".skipped") {
            into.insert(k, f64::NAN);
            continue;
        }
        let Ok(x) = v.parse::<f64>() else { continue };
        let e = into.entry(k.clone()).or_insert(x);
        // Times: the best round; checks: the worst.
        *e = if k.contains("check") {
            e.max(x)
        } else {
            e.min(x)
        };
    }
}

impl BestForms {
    /// Pinocchio's best ABA and CRBA over its forms and conventions: (ns, "form, convention").
    fn pin_best(&self, algorithm: &str) -> Option<(f64, String)> {
        PIN_FORMS
            .iter()
            .flat_map(|(form, _)| {
                ["local", "world"].map(|c| {
                    self.pin
                        .get(&format!("{form}.{algorithm}_{c}_ns"))
                        .map(|ns| (*ns, format!("{form}, {c}")))
                })
            })
            .flatten()
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// Every check of every form, as (what, relative difference).
    fn checks(&self) -> Vec<(String, f64)> {
        let mut out = Vec::new();
        for (form, _) in PIN_FORMS {
            for (check, label) in [
                ("check_fd_rel", "accelerations"),
                ("check_mass_rel", "mass matrix"),
                ("check_mass_local_rel", "mass matrix (LOCAL)"),
            ] {
                match self.pin.get(&format!("{form}.{check}")) {
                    Some(x) => out.push((format!("Pinocchio {form} {label}"), *x)),
                    None if !self.pin.contains_key(&format!("{form}.skipped")) => {
                        out.push((format!("Pinocchio {form} {label} (missing)"), f64::NAN))
                    }
                    None => {}
                }
            }
        }
        for (check, label) in [
            ("check_fd_rel", "accelerations"),
            ("check_mass_rel", "mass matrix"),
        ] {
            out.push((
                format!("MuJoCo free/ball/hinge {label}"),
                self.mj.get(check).copied().unwrap_or(f64::NAN),
            ));
        }
        out
    }

    /// The checks that fail (a NaN, a missing check, fails).
    pub fn failures(&self) -> Vec<String> {
        self.checks()
            .into_iter()
            .filter(|(_, x)| x.is_nan() || *x > TOLERANCE)
            .map(|(what, x)| format!("{what}: relative difference {x:.1e} > {TOLERANCE:.0e}"))
            .collect()
    }
}

/// Writes our state, mass matrix and the peers' description of `model`, exports it to URDF and
/// MJCF, and runs ours and every peer program in interleaved rounds.
pub fn run(
    root: &Path,
    dir: &Path,
    nmsim: &Path,
    probe: &Path,
    setup: &PeerSetup,
    model: &str,
) -> Result<BestForms, String> {
    let file = |ext: &str| dir.join(format!("{model}.{ext}"));
    output_of(
        Command::new(probe)
            .arg(model)
            .arg(file("state"))
            .arg(file("mass")),
        "probe",
    )?;
    let model_file = root.join("models").join(format!("{model}.toml"));
    let tree = modelc::model::load(&model_file)
        .map_err(|d| d.to_string())?
        .tree();
    let description = crate::peer_forms::describe(&tree)?;
    std::fs::write(file("peer"), description)
        .map_err(|e| format!("cannot write {}: {e}", file("peer").display()))?;
    for (format, ext) in [("urdf", "urdf"), ("mjcf", "xml")] {
        output_of(
            Command::new(nmsim)
                .args(["export", "--model", model, "--format", format, "--out"])
                .arg(file(ext))
                .arg("--models-dir")
                .arg(root.join("models")),
            &format!("nmsim export --format {format}"),
        )?;
    }
    let mut r = BestForms {
        joints: crate::peer_forms::summary(&tree)?,
        ours_fd: f64::INFINITY,
        ours_mass: f64::INFINITY,
        export_aba: f64::INFINITY,
        export_crba: f64::INFINITY,
        export_forward: f64::INFINITY,
        ..Default::default()
    };
    let g = tree.gravity;
    for _ in 0..ROUNDS {
        let kv = key_values(&output_of(
            Command::new(probe).args(["--time", model]),
            "probe --time",
        )?);
        r.ours_fd = r.ours_fd.min(number(&kv, "forward_dynamics_ns")?);
        r.ours_mass = r.ours_mass.min(number(&kv, "mass_matrix_ns")?);

        let kv = key_values(&output_of(
            Command::new(&setup.pinocchio_best)
                .arg(file("peer"))
                .arg(file("state"))
                .arg(file("mass")),
            "pinocchio_best",
        )?);
        min_into(&mut r.pin, kv);

        let kv = key_values(&output_of(
            Command::new(&setup.pinocchio_bench)
                .arg(file("urdf"))
                .args([g[0], g[1], g[2]].map(|x| format!("{x:e}")))
                .arg(file("state")),
            "pinocchio_bench",
        )?);
        r.export_aba = r.export_aba.min(number(&kv, "aba_ns")?);
        r.export_crba = r.export_crba.min(number(&kv, "crba_ns")?);
        r.export_pin_check = Some(check(&kv)?);

        let kv = key_values(&output_of(
            Command::new(&setup.mujoco_best)
                .arg(file("peer"))
                .arg(file("state"))
                .arg(file("mass"))
                .arg(dir.join(format!("{model}.best.xml"))),
            "mujoco_best",
        )?);
        min_into(&mut r.mj, kv);

        let kv = key_values(&output_of(
            Command::new(&setup.mujoco_bench)
                .arg(file("xml"))
                .arg(file("state")),
            "mujoco_bench",
        )?);
        r.export_forward = r.export_forward.min(number(&kv, "forward_ns")?);
        r.export_mj_check = Some(check(&kv)?);
    }
    Ok(r)
}

/// An export form's check as a relative difference (`DISAGREES` past the export checks' own
/// tolerance).
fn export_check(c: Option<&Check>) -> String {
    match c {
        Some(c) if c.agrees() => format!("{:.1e}", c.max_abs_diff / c.max_abs_udot.max(1e-300)),
        Some(c) => format!(
            "DISAGREES ({:.1e})",
            c.max_abs_diff / c.max_abs_udot.max(1e-300)
        ),
        None => String::from("—"),
    }
}

fn ns(x: f64) -> String {
    super::ns(x)
}

fn ratio(a: f64, b: f64) -> String {
    super::ratio(a, b)
}

/// The report section for the models measured (`Err`: why a model has no numbers).
pub fn render(results: &[(String, Result<BestForms, String>)], load: (&str, &str)) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "## The peers at their best: own joint types\n\n\
         Load average (1, 5, 15 min) at the start {}, at the end {}. ns per call, best of \
         {ROUNDS} interleaved rounds of each program, each the median of 15 runs of about 50 ms \
         cycling over 32 random states (our coordinates q, u in [-1, 1], tau in [-10, 10], mapped \
         to each form's coordinates). *ours*: the generated fused `accelerations` and \
         `mass_matrix` with the same method. The check columns are the relative difference \
         (max abs diff / max abs value) of the form's accelerations (in its own velocity \
         space, ours mapped) and of its mass matrix (as J^T M J in our coordinates) from ours \
         at our benchmark state; above {TOLERANCE:.0e} the benchmark fails.\n",
        load.0, load.1
    );
    for (model, result) in results {
        let _ = writeln!(s, "### {model}\n");
        let r = match result {
            Ok(r) => r,
            Err(e) => {
                let _ = writeln!(s, "Not measured: `{}`\n", super::first_line(e));
                continue;
            }
        };
        let _ = writeln!(
            s,
            "Peer joints: {}. Ours: forward dynamics {} ns, mass matrix {} ns.\n",
            r.joints,
            ns(r.ours_fd),
            ns(r.ours_mass)
        );
        let _ = writeln!(
            s,
            "| peer, form | forward dynamics (ns) | ours / peer | mass matrix (ns) | ours / peer | check fd | check M |\n\
             |---|---:|---:|---:|---:|---:|---:|"
        );
        let _ = writeln!(
            s,
            "| Pinocchio ABA / CRBA, URDF export (one revolute or prismatic joint per coordinate, massless links) | {} | {} | {} | {} | {} | |",
            ns(r.export_aba),
            ratio(r.ours_fd, r.export_aba),
            ns(r.export_crba),
            ratio(r.ours_mass, r.export_crba),
            export_check(r.export_pin_check.as_ref())
        );
        for (form, what) in PIN_FORMS {
            if r.pin.contains_key(&format!("{form}.skipped")) {
                let _ = writeln!(s, "| Pinocchio {what}: not applicable | | | | | | |");
                continue;
            }
            for c in ["local", "world"] {
                let get = |k: &str| r.pin.get(&format!("{form}.{k}")).copied();
                let (Some(aba), Some(crba)) =
                    (get(&format!("aba_{c}_ns")), get(&format!("crba_{c}_ns")))
                else {
                    continue;
                };
                let _ = writeln!(
                    s,
                    "| Pinocchio {what}, {} convention | {} | {} | {} | {} | {:.1e} | {:.1e} |",
                    c.to_uppercase(),
                    ns(aba),
                    ratio(r.ours_fd, aba),
                    ns(crba),
                    ratio(r.ours_mass, crba),
                    get("check_fd_rel").unwrap_or(f64::NAN),
                    get(if c == "local" {
                        "check_mass_local_rel"
                    } else {
                        "check_mass_rel"
                    })
                    .unwrap_or(f64::NAN)
                );
            }
        }
        let _ = writeln!(
            s,
            "| MuJoCo `mj_forward`, MJCF export (one hinge or slide per coordinate) | {} | {} | | | {} | |",
            ns(r.export_forward),
            ratio(r.ours_fd, r.export_forward),
            export_check(r.export_mj_check.as_ref())
        );
        let mj = |k: &str| r.mj.get(k).copied().unwrap_or(f64::NAN);
        let _ = writeln!(
            s,
            "| MuJoCo free + ball + hinge, `mj_forward` | {} | {} | | | {:.1e} | |",
            ns(mj("forward_ns")),
            ratio(r.ours_fd, mj("forward_ns")),
            mj("check_fd_rel")
        );
        let _ = writeln!(
            s,
            "| MuJoCo free + ball + hinge, smooth pipeline / `mj_makeM` | {} | {} | {} | {} | {:.1e} | {:.1e} |",
            ns(mj("pipeline_ns")),
            ratio(r.ours_fd, mj("pipeline_ns")),
            ns(mj("mass_ns")),
            ratio(r.ours_mass, mj("mass_ns")),
            mj("check_fd_rel"),
            mj("check_mass_rel")
        );
        s.push('\n');
        if let (Some((aba, aba_form)), Some((crba, crba_form))) =
            (r.pin_best("aba"), r.pin_best("crba"))
        {
            let mj_fd = mj("pipeline_ns").min(mj("forward_ns"));
            let _ = writeln!(
                s,
                "**Best forms**: ours / Pinocchio's best ABA ({aba_form}) = {} / {} = **{}**; \
                 ours / its best CRBA ({crba_form}) = {} / {} = **{}**; ours / MuJoCo's best \
                 forward dynamics = {} / {} = **{}**; ours / MuJoCo's mass matrix = {}. \
                 Against the export forms: {} (ABA), {} (CRBA), {} (`mj_forward`).\n",
                ns(r.ours_fd),
                ns(aba),
                ratio(r.ours_fd, aba),
                ns(r.ours_mass),
                ns(crba),
                ratio(r.ours_mass, crba),
                ns(r.ours_fd),
                ns(mj_fd),
                ratio(r.ours_fd, mj_fd),
                ratio(r.ours_mass, mj("mass_ns")),
                ratio(r.ours_fd, r.export_aba),
                ratio(r.ours_mass, r.export_crba),
                ratio(r.ours_fd, r.export_forward),
            );
        }
    }
    s
}
