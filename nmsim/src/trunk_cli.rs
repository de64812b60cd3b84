//! `nmsim trunk …`: the trunk kinematics commands (thesis chapters 2 to 4).
//!
//! The commands live in the `trunk` crate (`trunk::cli`) so that they can be tested there;
//! wire them in with a `Trunk(trunk_cli::TrunkArgs)` variant of the top-level command enum
//! and call `trunk_cli::run(args)`:
//!
//! ```text
//! nmsim trunk synth --truth M1|M2|M3|M6|deformable --noise-mm X --seed N --out FILE.trc
//! nmsim trunk deform FILE [--markers A,B,C] [--out-dir DIR]
//! nmsim trunk fit FILE --models M1,M2,M3,M6 [--static FILE] [--out-dir DIR]
//! nmsim trunk aicc FILE... [--static FILE]... [--out-dir DIR]   (prints JSON)
//! ```

#[allow(unused_imports)]
pub use trunk::cli::{run, TrunkArgs, TrunkCommand};
