//! Compiles one model file and prints the generated Rust: `cargo run -p modelc --example
//! compile_file -- models/pendulum.toml`.

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: compile_file MODEL.toml");
        std::process::exit(2);
    };
    let source = match std::fs::read_to_string(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("cannot read {path}: {e}");
            std::process::exit(1);
        }
    };
    let start = std::time::Instant::now();
    match modelc::compile(&source, &path) {
        Ok(c) => {
            eprintln!(
                "compiled {} in {:.3} s: {:?}",
                c.name,
                start.elapsed().as_secs_f64(),
                c.stats.operations
            );
            println!("{}", c.source);
        }
        Err(d) => {
            eprintln!("{d}");
            std::process::exit(1);
        }
    }
}
