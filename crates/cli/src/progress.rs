//! Progress bars on stderr (hidden when stderr is not a terminal, so logs and CI output stay clean).

use indicatif::{ProgressBar, ProgressStyle};

/// A bar over `len` bytes.
pub fn bytes(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(
            "{msg:>12} [{bar:30}] {bytes}/{total_bytes} {bytes_per_sec} eta {eta}",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// A byte counter for a stream of unknown length (e.g. a gzip file's decompressed size).
pub fn bytes_unknown(what: &str) -> ProgressBar {
    let pb = ProgressBar::new_spinner();
    pb.set_style(
        ProgressStyle::with_template("{spinner} {msg} {bytes} ({bytes_per_sec}) {elapsed_precise}")
            .expect("static template"),
    );
    pb.set_message(what.to_string());
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    pb
}

#[cfg(feature = "train")]
/// A bar over training epochs; the message carries the latest loss and validation error.
pub fn epochs(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(&format!(
            "{what:>12} epoch {{pos}}/{{len}} [{{bar:25}}] {{msg}} eta {{eta}}"
        ))
        .expect("static template")
        .progress_chars("=> "),
    );
    pb
}

/// A bar over `len` files; the message names the one being read.
pub fn files(len: u64) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("files {pos}/{len} [{bar:25}] {msg}")
            .expect("static template")
            .progress_chars("=> "),
    );
    pb
}

/// A spinner for work of unknown length.
pub fn spinner(what: &str) -> ProgressBar {
    let pb = ProgressBar::new_spinner();
    pb.set_message(what.to_string());
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    pb
}
