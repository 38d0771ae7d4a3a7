//! placeholder (helper-2 writes this crate)
