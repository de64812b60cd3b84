//! Stand-alone driver of the `nmsim trunk` commands (the same code `nmsim trunk …` runs):
//! `cargo run -p trunk --example trunk_cli -- synth --truth M2 --out x.trc`.

use clap::Parser;

#[derive(Parser)]
#[command(name = "trunk", about = "Trunk kinematics (thesis chapters 2 to 4)")]
struct Cli {
    #[command(flatten)]
    args: trunk::cli::TrunkArgs,
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = trunk::cli::run(cli.args) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
