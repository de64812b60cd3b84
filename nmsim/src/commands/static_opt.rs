//! `nmsim static-opt`: simulate a walk (the bundled result unless `--stim`) and find, along its
//! energy window, the least activations that produce its joint moments, for its own model and
//! any variant ([`crate::walking::analysis::static_optimum`]); what the motion costs without
//! the co-contraction its stimulation buys. Only parsing and formatting here.

use super::walk::{inputs, WalkSource};
use crate::row_file::RowFile;
use crate::walking::analysis::static_optimum::{analyse, MET_TOLERANCE_NM};
use crate::walking::simulate_walk;
use anyhow::Context;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `nmsim static-opt`.
#[derive(Debug, clap::Args)]
pub struct StaticOptArgs {
    /// Output directory (created if missing): `static_optimum_<MODEL>.sto` (the optimal
    /// activations), `.png` (against the walk's) and `static_optimum.json`.
    #[arg(long, default_value = "out/static-opt")]
    pub out: PathBuf,
    #[command(flatten)]
    pub source: WalkSource,
    /// Models to optimise on (same coordinates and muscles as the walk's; repeatable; default
    /// the walk's own): e.g. `--model kudo2seg_hip` asks what a kudo2seg walk's motion would
    /// cost with the re-pathed hip muscles.
    #[arg(long = "model")]
    pub models: Vec<String>,
}

pub fn run(args: &StaticOptArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    // The models first, so that a wrong name fails before the simulation.
    let variants = args
        .models
        .iter()
        .map(|name| crate::models::system(name).map_err(anyhow::Error::from))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let rec = simulate_walk(&inputs(&args.source)?)?;
    let systems = if variants.is_empty() {
        vec![rec.sys]
    } else {
        variants
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create the directory `{}`", args.out.display()))?;
    writeln!(
        out,
        "walk on {}: {} steps, energy window 0 to {:.3} s over {:.3} m",
        rec.sys.name(),
        rec.terms.steps_completed,
        rec.terms.t_end,
        rec.terms.distance
    )?;
    let mut results = Vec::new();
    for sys in systems {
        let so = analyse(&rec, sys)?;
        let labels: Vec<String> = sys
            .muscle_names()
            .iter()
            .map(|m| format!("{m}.activation"))
            .collect();
        let sto = args.out.join(format!("static_optimum_{}.sto", so.model));
        let mut file = RowFile::storage(&sto, &so.model, &labels, false)
            .with_context(|| format!("cannot create `{}`", sto.display()))?;
        for (t, a) in so.times.iter().zip(&so.activations) {
            file.row(*t, &[a])
                .with_context(|| format!("cannot write in `{}`", sto.display()))?;
        }
        so.draw(12, &args.out)?;
        writeln!(
            out,
            "{}: {} of {} samples missed by over {MET_TOLERANCE_NM} N·m (largest {:.1} N·m){}",
            so.model,
            so.samples_missed,
            so.times.len(),
            so.largest_miss_nm,
            if so.rigid_tendon.is_empty() {
                String::new()
            } else {
                format!("; on rigid tendons: {}", so.rigid_tendon.join(", "))
            }
        )?;
        writeln!(
            out,
            "  the force model with the walk's own activations: joint moments off by {:.1} N·m RMS (the joint moments' RMS {:.1} N·m)",
            so.walk_moment_error_rms_nm, so.joint_moment_rms_nm
        )?;
        for (label, c) in [
            ("the walk's activations", &so.walk),
            ("static optimum", &so.optimum),
        ] {
            writeln!(
                out,
                "  {label:24} activation heat {:6.2}, muscles {:6.2}, gross {:6.2} J/(kg·m); mean Σa² {:.2}",
                c.activation_maintenance, c.muscles, c.gross, c.mean_sum_a2
            )?;
        }
        results.push(so.to_json());
    }
    let json = args.out.join("static_optimum.json");
    std::fs::write(&json, serde_json::to_string_pretty(&results)? + "\n")
        .with_context(|| format!("cannot write `{}`", json.display()))?;
    writeln!(out, "wrote {}", args.out.display())?;
    Ok(())
}
