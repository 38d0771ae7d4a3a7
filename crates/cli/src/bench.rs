//! `platoon bench …`: throughput tables.

use anyhow::Result;

/// Benchmarks.
#[derive(clap::Subcommand, Debug)]
pub enum BenchCommand {}

/// Runs a benchmark.
pub fn run(c: BenchCommand) -> Result<()> {
    match c {}
}
