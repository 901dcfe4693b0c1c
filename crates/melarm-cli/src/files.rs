//! The tools' file helpers: an I/O error tied to its path (reading or
//! writing), and a CSV file
//! written from a header and rows.

use std::fs;
use std::io::Write;
use std::path::Path;

use crate::error::ToolError;

/// Turns an I/O error on `path` into [`ToolError::Io`] (for `map_err`).
pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ToolError + '_ {
    move |source| ToolError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Turns an I/O error reading `path` into [`ToolError::Read`] (for
/// `map_err`).
pub(crate) fn read_err(path: &Path) -> impl FnOnce(std::io::Error) -> ToolError + '_ {
    move |source| ToolError::Read {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `header` and then each of `rows` as one line of `path`.
///
/// # Errors
/// [`ToolError::Io`] when the file cannot be written.
pub(crate) fn write_csv(
    path: &Path,
    header: &str,
    rows: impl Iterator<Item = String>,
) -> Result<(), ToolError> {
    let mut f = std::io::BufWriter::new(fs::File::create(path).map_err(io_err(path))?);
    writeln!(f, "{header}").map_err(io_err(path))?;
    for r in rows {
        writeln!(f, "{r}").map_err(io_err(path))?;
    }
    f.flush().map_err(io_err(path))
}
