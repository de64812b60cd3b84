//! C3D reader (to come).
use super::{MarkerData, MarkerError};
/// Reads a C3D file.
pub fn read_c3d(path: &std::path::Path) -> Result<MarkerData, MarkerError> {
    Err(MarkerError::UnknownFormat {
        path: path.display().to_string(),
    })
}
