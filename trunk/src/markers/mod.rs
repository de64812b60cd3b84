//! Marker trajectories: the in-memory table and the readers for OpenSim `.trc` and C3D files.
//!
//! Every reader returns a [`MarkerData`] with positions in **metres**, whatever the file's
//! units, and missing samples as `NaN`. The axes are those of the file (OpenSim files are
//! y-up, most C3D files are z-up); tools that need the vertical axis take it as a parameter.

pub mod c3d;
pub mod trc;

use nalgebra::Vector3;
use std::path::Path;

/// Errors of the marker readers and of marker look-ups. Every message names the file and,
/// where there is one, the line or byte offset, and says what was expected.
#[derive(Debug, thiserror::Error)]
pub enum MarkerError {
    /// The file could not be read at all.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The file was read but its contents do not follow the format.
    #[error("{path}: {place}: {message}")]
    Malformed {
        /// The file.
        path: String,
        /// Where in the file ("line 4", "byte 512").
        place: String,
        /// What was found and what was expected.
        message: String,
    },
    /// Markers a tool needs are not in the file.
    #[error("{path}: missing markers {}: the file has {}", missing.join(", "), available.join(", "))]
    MissingMarkers {
        /// The file (or a description of the data set).
        path: String,
        /// The names that were looked for and not found.
        missing: Vec<String>,
        /// The names the file does have.
        available: Vec<String>,
    },
    /// The file extension is not one the readers know.
    #[error("{path}: unknown marker file type (expected a .trc or .c3d file)")]
    UnknownFormat {
        /// The file.
        path: String,
    },
}

/// A table of marker trajectories sampled at a constant rate.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerData {
    /// Marker names, in file order.
    pub names: Vec<String>,
    /// Sampling rate in Hz.
    pub rate: f64,
    /// Time of each frame in seconds.
    pub times: Vec<f64>,
    /// Positions in metres, frame-major: `positions[frame * n_marker + marker]`; `NaN` where
    /// the marker was not seen.
    pub positions: Vec<Vector3<f64>>,
    /// A label for error messages (usually the file path).
    pub source: String,
}

impl MarkerData {
    /// Number of frames.
    pub fn n_frame(&self) -> usize {
        self.times.len()
    }

    /// Number of markers.
    pub fn n_marker(&self) -> usize {
        self.names.len()
    }

    /// Position of marker `marker` at frame `frame` (metres, `NaN` if missing).
    pub fn position(&self, frame: usize, marker: usize) -> Vector3<f64> {
        self.positions[frame * self.names.len() + marker]
    }

    /// All marker positions of one frame.
    pub fn frame(&self, frame: usize) -> &[Vector3<f64>] {
        let n = self.names.len();
        &self.positions[frame * n..(frame + 1) * n]
    }

    /// Index of the marker called `name`, if present (exact match).
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Indices of the markers `wanted`, in that order, or an error naming every missing one.
    pub fn require(&self, wanted: &[String]) -> Result<Vec<usize>, MarkerError> {
        let mut indices = Vec::with_capacity(wanted.len());
        let mut missing = Vec::new();
        for name in wanted {
            match self.index_of(name) {
                Some(i) => indices.push(i),
                None => missing.push(name.clone()),
            }
        }
        if missing.is_empty() {
            Ok(indices)
        } else {
            Err(MarkerError::MissingMarkers {
                path: self.source.clone(),
                missing,
                available: self.names.clone(),
            })
        }
    }

    /// The trajectory of one marker over all frames.
    pub fn trajectory(&self, marker: usize) -> Vec<Vector3<f64>> {
        (0..self.n_frame())
            .map(|f| self.position(f, marker))
            .collect()
    }

    /// A copy holding only frames `start..end`.
    pub fn slice_frames(&self, start: usize, end: usize) -> MarkerData {
        let n = self.n_marker();
        MarkerData {
            names: self.names.clone(),
            rate: self.rate,
            times: self.times[start..end].to_vec(),
            positions: self.positions[start * n..end * n].to_vec(),
            source: self.source.clone(),
        }
    }
}

/// Reads a `.trc` or `.c3d` file, chosen by its extension (case-insensitive).
pub fn read_markers(path: &Path) -> Result<MarkerData, MarkerError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("trc") => trc::read_trc(path),
        Some("c3d") => c3d::read_c3d(path),
        _ => Err(MarkerError::UnknownFormat {
            path: path.display().to_string(),
        }),
    }
}

/// Metres per unit for a unit string of a marker file (`mm`, `cm`, `m`), if known.
pub fn unit_scale(units: &str) -> Option<f64> {
    match units.trim().to_ascii_lowercase().as_str() {
        "mm" | "millimeters" | "millimetres" => Some(1e-3),
        "cm" | "centimeters" | "centimetres" => Some(1e-2),
        "m" | "meters" | "metres" => Some(1.0),
        _ => None,
    }
}
