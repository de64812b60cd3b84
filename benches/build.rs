//! Lists the generated modules (the `pub mod` lines of `generated/src/lib.rs`) so that the
//! benchmarks reach every model's fixed-array functions without naming the models by hand.

use std::fmt::Write as _;
use std::path::Path;

fn main() {
    let lib = Path::new(env!("CARGO_MANIFEST_DIR")).join("../generated/src/lib.rs");
    println!("cargo:rerun-if-changed={}", lib.display());
    let text = std::fs::read_to_string(&lib)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", lib.display()));
    let mut out = String::from("/// Every generated module, through `$m!(module)`.\n");
    out.push_str(
        "#[macro_export]\nmacro_rules! for_each_generated_module {\n    ($m:ident) => {\n",
    );
    for line in text.lines() {
        if let Some(name) = line
            .trim()
            .strip_prefix("pub mod ")
            .and_then(|r| r.strip_suffix(';'))
        {
            let _ = writeln!(out, "        $m!({name});");
        }
    }
    out.push_str("    };\n}\n");
    let dest = Path::new(&std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("modules.rs");
    std::fs::write(&dest, out).unwrap_or_else(|e| panic!("cannot write {}: {e}", dest.display()));
}
