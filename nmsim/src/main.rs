//! `nmsim`: evaluate, simulate and export generated models.
//!
//! Errors go to standard error with a nonzero exit code; results go to standard output or the
//! files named by `--out`.

use clap::{Parser, Subcommand};
use nmsim::commands::{
    compare_runs, eval, export, list, objective, optimize, probe_sigma, segments, simulate, stand,
    static_opt, torque_angle, walk,
};
use nmsim::trunk_cli;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "nmsim",
    version,
    about = "Evaluate, simulate and export generated models"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the generated models and their coordinates.
    List(list::ListArgs),
    /// Print a model file's trunk segments (level ranges, masses) and the muscles crossing
    /// each of their joints (every moving joint without a [segmentation] declaration).
    Segments(segments::SegmentsArgs),
    /// Print the mass matrix, forcing and accelerations at a state, as JSON.
    Eval(eval::EvalArgs),
    /// Inverse dynamics: the generalised forces at JSON states (--state), or of a measured
    /// motion with its ground reaction forces, written as .sto (--motion).
    Inverse(eval::InverseArgs),
    /// Simulate a model: a musculoskeletal one (muscles, ground contact, passive moments)
    /// under a stimulation, a passive one with zero inputs; .sto, CSV and PNG outputs.
    Simulate(simulate::SimulateArgs),
    /// A constant stimulation that holds the trunk upright in the standing posture (static
    /// optimisation with a co-contraction floor), written as a stimulation file.
    Stand(stand::StandArgs),
    /// Write a model's kinematic tree as URDF or MJCF, one joint per coordinate.
    Export(export::ExportArgs),
    /// Joint torque–angle curves from all muscles at full activation (CSV and PNG; thesis
    /// figures 5.6 to 5.9).
    TorqueAngle(torque_angle::TorqueAngleArgs),
    /// Simulate under a stimulation and print the walking objective (thesis 6.1 to 6.4): its
    /// four terms, the weighted sum and the energy per metre gross and net, as JSON.
    Objective(objective::ObjectiveArgs),
    /// Optimise the muscle stimulation for walking (thesis chapter 6) as a run configuration
    /// file says, with a checkpoint after every generation (--resume continues a run).
    Optimize(optimize::OptimizeArgs),
    /// Score candidates around a run's starting point at several step sizes (to choose
    /// CMA-ES's sigma0): the objective's quartiles per step size, how many beat the start.
    ProbeSigma(probe_sigma::ProbeSigmaArgs),
    /// Draw several optimisation runs' convergence on one figure (best J, the best's RMS_ang
    /// and energy against the thesis's figures) and print where each stands.
    CompareRuns(compare_runs::CompareRunsArgs),
    /// Static optimisation along a walk (the bundled result unless --stim): the least
    /// activations that produce its joint moments, on its model or a variant, and what they
    /// and the walk's own activations cost per metre (.sto, PNG, JSON).
    StaticOpt(static_opt::StaticOptArgs),
    /// Simulate a walking result (the bundled optimised stimulation unless --stim) and write
    /// its motion (.mot), forces and activations (.sto), the analysis figures and summary.json.
    Walk(walk::WalkArgs),
    /// Trunk kinematics (thesis chapters 2 to 4): synthetic trunks, deformation, LRB fits, AICc.
    Trunk(trunk_cli::TrunkArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let mut stdout = std::io::stdout().lock();
    let result = match cli.command {
        Command::List(args) => list::run(&args, &mut stdout),
        Command::Segments(args) => segments::run(&args, &mut stdout),
        Command::Eval(args) => eval::run_eval(&args, &mut stdout),
        Command::Inverse(args) => eval::run_inverse(&args, &mut stdout),
        Command::Simulate(args) => simulate::run(&args, &mut stdout),
        Command::Stand(args) => stand::run(&args, &mut stdout),
        Command::Export(args) => export::run(&args, &mut stdout),
        Command::TorqueAngle(args) => torque_angle::run(&args, &mut stdout),
        Command::Objective(args) => objective::run(&args, &mut stdout),
        Command::Optimize(args) => optimize::run(&args, &mut stdout),
        Command::ProbeSigma(args) => probe_sigma::run(&args, &mut stdout),
        Command::CompareRuns(args) => compare_runs::run(&args, &mut stdout),
        Command::Walk(args) => walk::run(&args, &mut stdout),
        Command::StaticOpt(args) => static_opt::run(&args, &mut stdout),
        Command::Trunk(args) => {
            // The trunk commands print to standard output themselves.
            drop(stdout);
            trunk_cli::run(args).map_err(|e| anyhow::anyhow!("{e}"))
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
