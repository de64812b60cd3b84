//! Writer of OpenSim storage (`.sto`) files, version 1, one row at a time.
//!
//! The header is written first with a fixed-width `nRows` field that [`StoWriter::finish`]
//! fills in, so every row computed so far is on disk even when a simulation fails midway
//! (call `finish` on the error path too).

use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Width of the zero-padded `nRows` value, patched in place at the end.
const ROW_COUNT_WIDTH: usize = 10;

/// An open `.sto` file.
pub struct StoWriter {
    out: BufWriter<File>,
    path: PathBuf,
    n_columns: usize,
    rows: usize,
    /// Byte offset of the `nRows` value in the file.
    row_count_offset: u64,
}

impl StoWriter {
    /// Create `path` and write the header of a table named `name` with columns `time` and
    /// `columns`.
    pub fn create(path: &Path, name: &str, columns: &[String]) -> std::io::Result<StoWriter> {
        let mut out = BufWriter::new(File::create(path)?);
        let first = format!("{name}\nversion=1\n");
        let row_count_offset = (first.len() + "nRows=".len()) as u64;
        writeln!(out, "{first}nRows={:0width$}", 0, width = ROW_COUNT_WIDTH)?;
        writeln!(out, "nColumns={}", columns.len() + 1)?;
        writeln!(out, "inDegrees=no")?;
        writeln!(out, "endheader")?;
        write!(out, "time")?;
        for column in columns {
            write!(out, "\t{column}")?;
        }
        writeln!(out)?;
        Ok(StoWriter {
            out,
            path: path.to_path_buf(),
            n_columns: columns.len(),
            rows: 0,
            row_count_offset,
        })
    }

    /// Append a row.
    ///
    /// # Panics
    /// If `values` does not have one value per column (a caller contract).
    pub fn row(&mut self, time: f64, values: &[f64]) -> std::io::Result<()> {
        assert_eq!(values.len(), self.n_columns, "one value per .sto column");
        crate::export::write_num(&mut self.out, time)?;
        for &v in values {
            self.out.write_all(b"\t")?;
            crate::export::write_num(&mut self.out, v)?;
        }
        writeln!(self.out)?;
        self.rows += 1;
        Ok(())
    }

    /// Rows written so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flush, write the row count into the header and close the file.
    pub fn finish(mut self) -> std::io::Result<usize> {
        self.out.flush()?;
        let mut file = self.out.into_inner().map_err(|e| e.into_error())?;
        file.seek(SeekFrom::Start(self.row_count_offset))?;
        write!(file, "{:0width$}", self.rows, width = ROW_COUNT_WIDTH)?;
        file.flush()?;
        Ok(self.rows)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_rows_and_row_count() {
        let dir = std::env::temp_dir().join(format!("nmsim-sto-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.sto");
        let mut w =
            StoWriter::create(&path, "pendulum", &["theta".into(), "theta_u".into()]).unwrap();
        w.row(0.0, &[0.5, 0.0]).unwrap();
        w.row(0.01, &[0.4999, -1e-20]).unwrap();
        assert_eq!(w.finish().unwrap(), 2);
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            text,
            "pendulum\nversion=1\nnRows=0000000002\nnColumns=3\ninDegrees=no\nendheader\n\
             time\ttheta\ttheta_u\n0\t0.5\t0\n0.01\t0.4999\t-1e-20\n"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
