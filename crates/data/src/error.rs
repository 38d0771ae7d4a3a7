//! Errors that name the file, line, column and field at fault.

use std::path::PathBuf;

/// Everything that can go wrong reading or interpreting trajectory data.
///
/// Lines and columns are 1-based, as an editor shows them; the header is line 1.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// The file could not be opened or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file has no header line at all.
    #[error("{}: empty file (expected a CSV header line)", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A required column is absent from the header.
    #[error("{}:1: missing column `{column}` in the header (found: {found})", path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The required column.
        column: String,
        /// The header as read, for the message.
        found: String,
    },
    /// A record has a different number of fields than the header (e.g. a truncated line).
    #[error(
        "{}:{line}:{column}: record has {found} fields but the header has {expected} (truncated line?)",
        path.display()
    )]
    FieldCount {
        /// The file.
        path: PathBuf,
        /// Line of the record.
        line: u64,
        /// First column that is missing or extra.
        column: usize,
        /// Fields in the record.
        found: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// A field could not be parsed or has an impossible value.
    #[error("{}:{line}:{column}: field `{field}`: {message}", path.display())]
    Field {
        /// The file.
        path: PathBuf,
        /// Line of the record.
        line: u64,
        /// Column of the field.
        column: usize,
        /// The column's name.
        field: String,
        /// What is wrong, with the offending text.
        message: String,
    },
    /// The records are individually fine but inconsistent as a whole (e.g. a span whose vehicles
    /// are sampled at different times).
    #[error("{}:{line}: {message}", path.display())]
    Inconsistent {
        /// The file.
        path: PathBuf,
        /// The line where the inconsistency was found.
        line: u64,
        /// What is wrong.
        message: String,
    },
}

/// Result alias of this crate.
pub type Result<T, E = DataError> = std::result::Result<T, E>;
