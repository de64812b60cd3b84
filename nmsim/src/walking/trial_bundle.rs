//! What a walk takes from the Gait2392 trial, saved beside the bundled runs so that `nmsim
//! walk` runs on a machine without the shared data folder: the model's initial state at the
//! trial's right toe-off, the target motion over the objective's steps, and the trial's right
//! gait cycle on the model with its events (the analysis's reference).
//!
//! The file is JSON with every number written so that it reads back to the same bits (serde's
//! shortest round-trip form, read with `float_roundtrip`), so a walk from the file is the
//! walk from the trial bit for bit (`nmsim/tests/walk.rs` checks both that and that the
//! committed file is what the trial gives today). Regenerate it with
//! `nmsim walk --write-trial-bundle FILE` after a change to the model or the trial mapping.

use std::path::{Path, PathBuf};

use anyhow::Context;
use measured_motion::walking::GaitTarget;
use runtime::walking::{SegmentAngles, TargetMotion};
use serde_json::{json, Value};

use super::analysis::events::ReferenceEvents;
use super::record::TrialReference;

/// Format tag of the file.
const FORMAT: &str = "nmsim-trial-bundle-1";

/// The trial's contribution to a walk of `model` over `steps` steps.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialBundle {
    pub model: String,
    pub steps: usize,
    /// The folder the bundle was derived from, as text.
    pub trial: String,
    /// Initial coordinates and speeds at the trial's right toe-off, and where they came from.
    pub q: Vec<f64>,
    pub u: Vec<f64>,
    pub initial_source: String,
    pub target: TargetMotion,
    pub target_source: String,
    pub reference: TrialReference,
    /// Time in the trial of the right toe-off (s).
    pub trial_start: f64,
}

/// The committed bundle of `model` and the Gait2392 trial, under the workspace's
/// `optimizations/` folder.
pub fn bundled_path(model: &str) -> PathBuf {
    super::bundled::BundledWalk::root().join(format!("optimizations/trial-gait2392-{model}.json"))
}

impl TrialBundle {
    /// The JSON text.
    pub fn to_json(&self) -> String {
        let r = &self.reference;
        let value = json!({
            "format": FORMAT,
            "model": self.model,
            "steps": self.steps,
            "trial": self.trial,
            "initial": {"q": self.q, "u": self.u, "source": self.initial_source},
            "target": {
                "phases": self.target.phases(),
                "angles": self.target.angles(),
                "source": self.target_source,
            },
            "reference": {
                "cycle": r.cycle.cycle,
                "phase": r.cycle.phase,
                "coordinates": r.cycle.coordinates,
                "joint_angles": r.cycle.joint_angles,
                "segments": r.cycle.segments,
                "segment_angles": r.cycle.segment_angles,
                "left_toe_off": r.events.left_toe_off,
                "right_toe_off": r.events.right_toe_off,
                "period": r.events.period,
                "trial_start": self.trial_start,
            },
        });
        serde_json::to_string_pretty(&value).expect("JSON of numbers and strings") + "\n"
    }

    /// Reads the bundle at `path`; errors name the file and the key.
    pub fn read(path: &Path) -> anyhow::Result<TrialBundle> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read the trial bundle `{}`", path.display()))?;
        Self::parse(&text).with_context(|| format!("trial bundle `{}`", path.display()))
    }

    fn parse(text: &str) -> anyhow::Result<TrialBundle> {
        let v: Value = serde_json::from_str(text)?;
        let get = |path: &[&str]| -> anyhow::Result<&Value> {
            let mut at = &v;
            for key in path {
                at = at
                    .get(key)
                    .with_context(|| format!("no key `{}`", path.join(".")))?;
            }
            Ok(at)
        };
        let de = |path: &[&str]| -> anyhow::Result<Value> { Ok(get(path)?.clone()) };
        macro_rules! field {
            ($($key:literal).+ as $t:ty) => {{
                let path = [$($key),+];
                serde_json::from_value::<$t>(de(&path)?).with_context(|| {
                    format!("`{}`: expected {}", path.join("."), stringify!($t))
                })?
            }};
        }
        let format = field!("format" as String);
        if format != FORMAT {
            anyhow::bail!("`format` is `{format}`; expected `{FORMAT}`");
        }
        let phases = field!("target"."phases" as Vec<f64>);
        let angles = field!("target"."angles" as Vec<SegmentAngles>);
        let target =
            TargetMotion::new(phases, angles).map_err(|e| anyhow::anyhow!("`target`: {e}"))?;
        let cycle = GaitTarget {
            cycle: field!("reference"."cycle" as (f64, f64)),
            phase: field!("reference"."phase" as Vec<f64>),
            coordinates: field!("reference"."coordinates" as Vec<String>),
            joint_angles: field!("reference"."joint_angles" as Vec<Vec<f64>>),
            segments: field!("reference"."segments" as Vec<String>),
            segment_angles: field!("reference"."segment_angles" as Vec<Vec<[f64; 3]>>),
        };
        Ok(TrialBundle {
            model: field!("model" as String),
            steps: field!("steps" as usize),
            trial: field!("trial" as String),
            q: field!("initial"."q" as Vec<f64>),
            u: field!("initial"."u" as Vec<f64>),
            initial_source: field!("initial"."source" as String),
            target,
            target_source: field!("target"."source" as String),
            reference: TrialReference {
                cycle,
                events: ReferenceEvents {
                    left_toe_off: field!("reference"."left_toe_off" as f64),
                    right_toe_off: field!("reference"."right_toe_off" as f64),
                    period: field!("reference"."period" as f64),
                },
            },
            trial_start: field!("reference"."trial_start" as f64),
        })
    }
}
