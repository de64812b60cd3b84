//! `nmsim-bench-probe MODEL OUT_FILE`: write the benchmark state of a generated model and our
//! forward dynamics there (`name q u tau udot` per coordinate), for the peer benchmarks to check
//! their loaded model against. `nmsim-bench-probe --list` prints the generated models' names.

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.as_slice() {
        [flag] if flag == "--list" => {
            for sys in generated::systems() {
                println!("{}", sys.name());
            }
            ExitCode::SUCCESS
        }
        [model, out] => {
            let Some(sys) = generated::find(model) else {
                eprintln!("no generated model `{model}` (run `cargo xtask codegen`?)");
                return ExitCode::FAILURE;
            };
            let result = nmsim_benches::bench_state(sys).and_then(|data| {
                std::fs::write(out, nmsim_benches::state_file(sys, &data))
                    .map_err(|e| format!("cannot write {out}: {e}"))
            });
            match result {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        _ => {
            eprintln!("usage: nmsim-bench-probe MODEL OUT_FILE | --list");
            ExitCode::from(2)
        }
    }
}
