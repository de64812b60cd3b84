//! The generation loop: ask a batch, evaluate it, tell it, record it, checkpoint it.
//!
//! Files in the run directory (each written whole, so a run killed at any moment leaves
//! readable files):
//! - `checkpoint.json`: the optimiser's complete state, the best candidate and counters,
//!   replaced atomically (written beside, synced, renamed) after every batch;
//! - `history.csv`: one row per batch (batch, iteration, evaluations, the batch's best and
//!   median values, the best so far and its terms), each row one write; on resume, rows after the
//!   checkpoint's count are dropped, so the file matches an uninterrupted run;
//! - `best.json`: the best candidate with its value and terms, replaced atomically when it
//!   improves.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::evaluate::{BatchEvaluator, Evaluation};
use crate::Optimizer;

const FORMAT: &str = "nmsim-optimize-checkpoint-1";

/// When a run stops (besides the optimiser's own criteria).
#[derive(Clone, Debug, Default)]
pub struct RunSettings {
    /// Stop after this many optimiser iterations in total (including before a resume).
    pub max_iterations: Option<u64>,
    /// Stop after this many evaluations in total.
    pub max_evaluations: Option<u64>,
    /// Stop after this much wall time in this process (the run can be resumed).
    pub max_wall_time: Option<Duration>,
    /// Do not fsync the checkpoint files (they are still replaced atomically). Only for
    /// tests and cheap objectives: a power cut may then lose the last checkpoints.
    pub skip_fsync: bool,
}

/// The best candidate of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BestCandidate {
    pub x: Vec<f64>,
    #[serde(with = "crate::nonfinite::scalar")]
    pub value: f64,
    /// The candidate's objective terms; a failed simulation's are NaN (written `"NaN"`).
    #[serde(with = "crate::nonfinite::vec")]
    pub terms: Vec<f64>,
    pub term_names: Vec<String>,
    /// Evaluation count at which it was found (1-based).
    pub evaluation: u64,
}

/// Everything needed to continue a run exactly.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Checkpoint<O> {
    pub format: String,
    pub optimizer: O,
    pub best: Option<BestCandidate>,
    pub batches: u64,
    pub evaluations: u64,
    pub term_names: Vec<String>,
}

/// What the observer sees after each batch.
#[derive(Clone, Debug)]
pub struct GenerationReport<'a> {
    pub batch: u64,
    pub iteration: u64,
    pub evaluations: u64,
    pub batch_best: f64,
    /// The median of the batch's values (non-finite values count as worst).
    pub batch_median: f64,
    pub best: Option<&'a BestCandidate>,
    pub elapsed: Duration,
}

/// How a run ended.
#[derive(Clone, Debug)]
pub struct RunSummary {
    pub best: Option<BestCandidate>,
    pub batches: u64,
    pub iterations: u64,
    pub evaluations: u64,
    /// Why it stopped: the optimiser's criterion or a limit of [`RunSettings`].
    pub stop: String,
    /// Evaluations in this process (not counting those before a resume).
    pub evaluations_here: u64,
    pub wall_time: Duration,
}

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a checkpoint of this program: {message}")]
    BadCheckpoint { path: PathBuf, message: String },
    #[error("{path}: a run already exists here (resume it, or choose another directory)")]
    Exists { path: PathBuf },
    #[error("{path}: no checkpoint to resume from")]
    Missing { path: PathBuf },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `contents` to `path` atomically: a sibling temporary file, synced, renamed.
pub fn write_atomically(path: &Path, contents: &[u8]) -> Result<(), RunError> {
    write_replacing(path, contents, true)
}

fn write_replacing(path: &Path, contents: &[u8], sync: bool) -> Result<(), RunError> {
    let tmp = path.with_extension("tmp");
    {
        let mut f = fs::File::create(&tmp).map_err(io(&tmp))?;
        f.write_all(contents).map_err(io(&tmp))?;
        if sync {
            f.sync_all().map_err(io(&tmp))?;
        }
    }
    fs::rename(&tmp, path).map_err(io(path))?;
    if !sync {
        return Ok(());
    }
    if let Some(dir) = path.parent() {
        if let Ok(d) = fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// The paths of a run directory's files.
pub struct RunFiles {
    pub checkpoint: PathBuf,
    pub history: PathBuf,
    pub best: PathBuf,
}

impl RunFiles {
    pub fn new(dir: &Path) -> Self {
        RunFiles {
            checkpoint: dir.join("checkpoint.json"),
            history: dir.join("history.csv"),
            best: dir.join("best.json"),
        }
    }
}

/// The median of `values`, non-finite values ranked last (the mean of the middle two for an
/// even count; infinite if one of them is not finite).
pub fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v: Vec<f64> = values
        .iter()
        .map(|x| if x.is_finite() { *x } else { f64::INFINITY })
        .collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Starts a new run in `dir` (created if needed; an existing checkpoint there is an error).
pub fn run<O: Optimizer, E: BatchEvaluator + ?Sized>(
    optimizer: O,
    term_names: Vec<String>,
    evaluator: &E,
    dir: &Path,
    settings: &RunSettings,
    observer: &mut dyn FnMut(&GenerationReport),
) -> Result<RunSummary, RunError> {
    fs::create_dir_all(dir).map_err(io(dir))?;
    let files = RunFiles::new(dir);
    if files.checkpoint.exists() {
        return Err(RunError::Exists {
            path: files.checkpoint,
        });
    }
    let mut header = String::from("batch,iteration,evaluations,batch_best,batch_median,best");
    for t in &term_names {
        header.push(',');
        header.push_str(t);
    }
    header.push('\n');
    write_atomically(&files.history, header.as_bytes())?;
    let checkpoint = Checkpoint {
        format: FORMAT.to_string(),
        optimizer,
        best: None,
        batches: 0,
        evaluations: 0,
        term_names,
    };
    drive(checkpoint, evaluator, &files, settings, observer)
}

/// Reads the checkpoint of the run in `dir`.
pub fn read_checkpoint<O: Optimizer>(dir: &Path) -> Result<Checkpoint<O>, RunError> {
    let files = RunFiles::new(dir);
    let text = match fs::read_to_string(&files.checkpoint) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(RunError::Missing {
                path: files.checkpoint,
            })
        }
        Err(e) => return Err(io(&files.checkpoint)(e)),
    };
    let cp: Checkpoint<O> = serde_json::from_str(&text).map_err(|e| RunError::BadCheckpoint {
        path: files.checkpoint.clone(),
        message: e.to_string(),
    })?;
    if cp.format != FORMAT {
        return Err(RunError::BadCheckpoint {
            path: files.checkpoint,
            message: format!("format {:?}, expected {FORMAT:?}", cp.format),
        });
    }
    Ok(cp)
}

/// Continues the run in `dir` from its checkpoint. The history is cut back to the
/// checkpoint's batches first, so the continued run's files equal an uninterrupted run's.
pub fn resume<O: Optimizer, E: BatchEvaluator + ?Sized>(
    evaluator: &E,
    dir: &Path,
    settings: &RunSettings,
    observer: &mut dyn FnMut(&GenerationReport),
) -> Result<RunSummary, RunError> {
    let checkpoint: Checkpoint<O> = read_checkpoint(dir)?;
    let files = RunFiles::new(dir);
    let text = fs::read_to_string(&files.history).map_err(io(&files.history))?;
    let keep = 1 + checkpoint.batches as usize;
    let lines: Vec<&str> = text.lines().collect();
    if lines.len() < keep {
        return Err(RunError::BadCheckpoint {
            path: files.history.clone(),
            message: format!(
                "history has {} rows, the checkpoint {} batches",
                lines.len().saturating_sub(1),
                checkpoint.batches
            ),
        });
    }
    let mut kept = lines[..keep].join("\n");
    kept.push('\n');
    write_atomically(&files.history, kept.as_bytes())?;
    drive(checkpoint, evaluator, &files, settings, observer)
}

fn drive<O: Optimizer, E: BatchEvaluator + ?Sized>(
    mut cp: Checkpoint<O>,
    evaluator: &E,
    files: &RunFiles,
    settings: &RunSettings,
    observer: &mut dyn FnMut(&GenerationReport),
) -> Result<RunSummary, RunError> {
    let started = Instant::now();
    let mut evaluations_here = 0;
    let stop = loop {
        if let Some(reason) = cp.optimizer.stop_reason() {
            break reason;
        }
        if let Some(max) = settings.max_iterations {
            if cp.optimizer.iteration() >= max {
                break format!("{max} iterations");
            }
        }
        if let Some(max) = settings.max_evaluations {
            if cp.evaluations >= max {
                break format!("{max} evaluations");
            }
        }
        if let Some(max) = settings.max_wall_time {
            if started.elapsed() >= max {
                break format!("wall time {:.0} s (resume to continue)", max.as_secs_f64());
            }
        }

        let batch = cp.optimizer.ask();
        let results: Vec<Evaluation> = evaluator.evaluate_batch(&batch);
        assert_eq!(results.len(), batch.len(), "the evaluator lost candidates");
        let values: Vec<f64> = results.iter().map(|r| r.value).collect();
        cp.optimizer.tell(&values);

        let mut batch_best = f64::INFINITY;
        let mut improved = false;
        for (k, (x, r)) in batch.iter().zip(&results).enumerate() {
            let v = r.value;
            if v.is_finite() && v < batch_best {
                batch_best = v;
            }
            if v.is_finite() && cp.best.as_ref().is_none_or(|b| v < b.value) {
                cp.best = Some(BestCandidate {
                    x: x.clone(),
                    value: v,
                    // The run's own terms: a run resumed by code that reports more terms
                    // (appended) keeps the names and columns it started with.
                    terms: r.terms.iter().take(cp.term_names.len()).copied().collect(),
                    term_names: cp.term_names.clone(),
                    evaluation: cp.evaluations + k as u64 + 1,
                });
                improved = true;
            }
        }
        cp.evaluations += batch.len() as u64;
        evaluations_here += batch.len() as u64;
        cp.batches += 1;

        // History row, then best, then the checkpoint: a kill between them leaves at most
        // rows that resume drops.
        let batch_median = median(&values);
        let mut row = format!(
            "{},{},{},{},{},{}",
            cp.batches,
            cp.optimizer.iteration(),
            cp.evaluations,
            batch_best,
            batch_median,
            cp.best.as_ref().map_or(f64::INFINITY, |b| b.value)
        );
        for i in 0..cp.term_names.len() {
            row.push(',');
            let t = cp.best.as_ref().and_then(|b| b.terms.get(i).copied());
            row.push_str(&t.map_or(String::new(), |t| t.to_string()));
        }
        row.push('\n');
        let mut h = fs::OpenOptions::new()
            .append(true)
            .open(&files.history)
            .map_err(io(&files.history))?;
        h.write_all(row.as_bytes()).map_err(io(&files.history))?;
        drop(h);
        if improved {
            let json = serde_json::to_vec_pretty(&cp.best).expect("best candidate serialises");
            write_replacing(&files.best, &json, !settings.skip_fsync)?;
        }
        let json = serde_json::to_vec(&cp).expect("checkpoint serialises");
        write_replacing(&files.checkpoint, &json, !settings.skip_fsync)?;

        observer(&GenerationReport {
            batch: cp.batches,
            iteration: cp.optimizer.iteration(),
            evaluations: cp.evaluations,
            batch_best,
            batch_median,
            best: cp.best.as_ref(),
            elapsed: started.elapsed(),
        });
    };
    Ok(RunSummary {
        best: cp.best,
        batches: cp.batches,
        iterations: cp.optimizer.iteration(),
        evaluations: cp.evaluations,
        stop,
        evaluations_here,
        wall_time: started.elapsed(),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn median_ranks_non_finite_values_last() {
        use super::median;
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&[f64::NAN, 1.0, 5.0]), 5.0);
        assert!(median(&[]).is_nan());
    }
}
