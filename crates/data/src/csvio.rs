//! Streaming CSV plumbing shared by the readers: transparent gzip, header lookup by name, and
//! zero-copy field parsing with precise errors.
//!
//! Records are read into one reused [`csv::ByteRecord`], so memory stays bounded by the longest
//! line whatever the file size, and no `String` is allocated per field.

use crate::error::{DataError, Result};
use flate2::read::MultiGzDecoder;
use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

/// Opens a file for reading, decompressing it when it starts with the gzip magic bytes (whatever
/// its extension says).
pub fn open(path: &Path) -> Result<Box<dyn Read + Send>> {
    let io = |source| DataError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut buf = BufReader::with_capacity(1 << 16, File::open(path).map_err(io)?);
    let gz = buf.fill_buf().map_err(io)?.starts_with(&[0x1f, 0x8b]);
    Ok(if gz {
        Box::new(BufReader::with_capacity(1 << 16, MultiGzDecoder::new(buf)))
    } else {
        Box::new(buf)
    })
}

/// A CSV file being read record by record, with its header.
pub struct CsvFile {
    path: PathBuf,
    reader: csv::Reader<Box<dyn Read + Send>>,
    header: csv::ByteRecord,
    record: csv::ByteRecord,
    line: u64,
}

impl CsvFile {
    /// Opens `path` and reads its header.
    pub fn open(path: &Path) -> Result<Self> {
        let reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true) // field counts are checked here, to report the column
            .buffer_capacity(1 << 16)
            .from_reader(open(path)?);
        let mut f = Self {
            path: path.to_path_buf(),
            reader,
            header: csv::ByteRecord::new(),
            record: csv::ByteRecord::new(),
            line: 0,
        };
        let mut header = csv::ByteRecord::new();
        if !f.read_raw(&mut header)? {
            return Err(DataError::Empty { path: f.path });
        }
        // A UTF-8 byte-order mark (as some spreadsheet exports write) is not part of the name.
        if let Some(first) = header.get(0)
            && first.starts_with(b"\xEF\xBB\xBF")
        {
            let mut fixed = csv::ByteRecord::new();
            fixed.push_field(&first[3..]);
            for f in header.iter().skip(1) {
                fixed.push_field(f);
            }
            header = fixed;
        }
        f.header = header;
        Ok(f)
    }

    /// The file being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Line number of the current record (the header is line 1).
    pub fn line(&self) -> u64 {
        self.line
    }

    /// Bytes read so far from the (decompressed) stream.
    pub fn byte_position(&self) -> u64 {
        self.reader.position().byte()
    }

    fn read_raw(&mut self, rec: &mut csv::ByteRecord) -> Result<bool> {
        loop {
            match self.reader.read_byte_record(rec) {
                Ok(false) => return Ok(false),
                Ok(true) => {
                    self.line = rec.position().map_or(self.line + 1, |p| p.line());
                    // Skip blank lines (a trailing newline pair is common in hand-edited files).
                    if rec.len() == 1
                        && rec
                            .get(0)
                            .is_some_and(|f| f.iter().all(u8::is_ascii_whitespace))
                    {
                        continue;
                    }
                    return Ok(true);
                }
                Err(e) => {
                    let line = e.position().map_or(self.line + 1, |p| p.line());
                    return Err(match e.into_kind() {
                        csv::ErrorKind::Io(source) => DataError::Io {
                            path: self.path.clone(),
                            source,
                        },
                        other => DataError::Inconsistent {
                            path: self.path.clone(),
                            line,
                            message: format!("malformed CSV: {other:?}"),
                        },
                    });
                }
            }
        }
    }

    /// Index of the column named `name` (ASCII case-insensitive, surrounding spaces ignored).
    pub fn column(&self, name: &str) -> Result<usize> {
        self.find_column(name)
            .ok_or_else(|| DataError::MissingColumn {
                path: self.path.clone(),
                column: name.to_string(),
                found: self
                    .header
                    .iter()
                    .map(|f| String::from_utf8_lossy(f).into_owned())
                    .collect::<Vec<_>>()
                    .join(","),
            })
    }

    /// Like [`CsvFile::column`] but `None` when absent.
    pub fn find_column(&self, name: &str) -> Option<usize> {
        self.header
            .iter()
            .position(|h| h.trim_ascii().eq_ignore_ascii_case(name.as_bytes()))
    }

    /// Advances to the next record; `false` at the end of the file.
    ///
    /// A record with another number of fields than the header is an error that names the first
    /// missing (or extra) column.
    pub fn next_record(&mut self) -> Result<bool> {
        let mut rec = std::mem::take(&mut self.record);
        let more = self.read_raw(&mut rec);
        self.record = rec;
        if !more? {
            return Ok(false);
        }
        if self.record.len() != self.header.len() {
            return Err(DataError::FieldCount {
                path: self.path.clone(),
                line: self.line,
                column: self.record.len().min(self.header.len()) + 1,
                found: self.record.len(),
                expected: self.header.len(),
            });
        }
        Ok(true)
    }

    /// The raw bytes of field `col` of the current record, trimmed.
    pub fn raw(&self, col: usize) -> &[u8] {
        self.record.get(col).unwrap_or_default().trim_ascii()
    }

    /// An error about field `col` of the current record.
    pub fn field_error(&self, col: usize, message: impl Into<String>) -> DataError {
        DataError::Field {
            path: self.path.clone(),
            line: self.line,
            column: col + 1,
            field: String::from_utf8_lossy(self.header.get(col).unwrap_or_default()).into_owned(),
            message: message.into(),
        }
    }

    /// An error about the current record as a whole.
    pub fn record_error(&self, message: impl Into<String>) -> DataError {
        DataError::Inconsistent {
            path: self.path.clone(),
            line: self.line,
            message: message.into(),
        }
    }

    /// Field `col` as a finite `f64`.
    pub fn f64(&self, col: usize) -> Result<f64> {
        let raw = self.raw(col);
        let parsed = std::str::from_utf8(raw)
            .ok()
            .and_then(|s| s.parse::<f64>().ok());
        match parsed {
            Some(v) if v.is_finite() => Ok(v),
            Some(_) => {
                Err(self.field_error(col, format!("`{}` is not a finite number", show(raw))))
            }
            None => Err(self.field_error(col, format!("`{}` is not a number", show(raw)))),
        }
    }

    /// Field `col` as a finite `f64`, or `None` when empty.
    pub fn opt_f64(&self, col: usize) -> Result<Option<f64>> {
        if self.raw(col).is_empty() {
            Ok(None)
        } else {
            self.f64(col).map(Some)
        }
    }

    /// Field `col` as an unsigned integer. NGSIM exports sometimes write integers as `12.0`; an
    /// integral float is accepted, a fractional one is an error.
    pub fn u64(&self, col: usize) -> Result<u64> {
        let raw = self.raw(col);
        if let Some(v) = std::str::from_utf8(raw)
            .ok()
            .and_then(|s| s.parse::<u64>().ok())
        {
            return Ok(v);
        }
        match std::str::from_utf8(raw)
            .ok()
            .and_then(|s| s.parse::<f64>().ok())
        {
            Some(v) if v >= 0.0 && v.fract() == 0.0 && v < 2f64.powi(53) => Ok(v as u64),
            _ => Err(self.field_error(
                col,
                format!("`{}` is not a non-negative integer", show(raw)),
            )),
        }
    }

    /// Field `col` as text.
    pub fn str(&self, col: usize) -> Result<&str> {
        std::str::from_utf8(self.raw(col)).map_err(|_| self.field_error(col, "not valid UTF-8"))
    }
}

fn show(raw: &[u8]) -> String {
    let s = String::from_utf8_lossy(raw);
    if s.len() > 40 {
        format!("{}…", &s[..s.floor_char_boundary(40)])
    } else {
        s.into_owned()
    }
}
