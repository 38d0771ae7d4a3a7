//! `platoon bench inference`: µs per LSTM step for several batch sizes, fast path against the
//! reference, beside the measured multiply-add peak of one core.
//!
//! Single-threaded, random weights of the paper's size (3 → 10 → 10 → 5 → 1). Absolute numbers
//! move ±30 % on a shared machine; the ratios within one table (fast vs reference, fraction of
//! the peak) are what to compare.

use anyhow::{Result, ensure};
use platoon_lstm::bench::{bench_model, fast_vs_reference, mul_add_peak, step_timings};
use std::time::Duration;

/// Options of `platoon bench inference`.
#[derive(clap::Args, Debug)]
pub struct InferenceArgs {
    /// Batch sizes: vehicles per step call.
    #[arg(long, value_delimiter = ',', default_values_t = [1, 100, 1000, 10000])]
    pub ns: Vec<usize>,
    /// Seconds of measurement per row (half on the fast path, half on the reference).
    #[arg(long, default_value_t = 1.0)]
    pub seconds: f64,
}

/// Runs the benchmark and prints the table.
pub fn run(args: &InferenceArgs) -> Result<()> {
    ensure!(!args.ns.is_empty(), "--ns needs at least one batch size");
    ensure!(
        args.ns.iter().all(|&n| n > 0),
        "--ns: batch sizes must be ≥ 1"
    );
    ensure!(
        args.seconds.is_finite() && args.seconds > 0.0,
        "--seconds must be a positive number"
    );
    let budget = Duration::from_secs_f64(args.seconds);
    let model = bench_model();
    let w = model.weights();
    let peak = mul_add_peak(budget / 4);
    let diff = fast_vs_reference(1000, 20);
    println!(
        "LSTM step, one thread: hidden {:?}, {} parameters, {} multiply-add FLOP per vehicle-step",
        w.hidden(),
        w.parameter_count(),
        w.flops_per_step()
    );
    println!(
        "compiled for {}; measured mul+add peak of this core: {:.1} GFLOP/s",
        peak.target_features, peak.gflops
    );
    println!("fast vs reference: max |Δa| = {diff:.1e} m/s² (1000 vehicles, 20 steps)\n");
    println!(
        "{:>7} {:>11} {:>10} {:>9} {:>8} {:>7} {:>13} {:>9}",
        "N", "fast µs", "best µs", "ns/veh", "GFLOP/s", "% peak", "reference µs", "speed-up"
    );
    let rows = step_timings(&args.ns, budget);
    for r in &rows {
        println!(
            "{:>7} {:>11.2} {:>10.2} {:>9.1} {:>8.1} {:>6.0}% {:>13.2} {:>8.1}×",
            r.n,
            r.fast_us,
            r.fast_best_us,
            r.fast_ns_per_vehicle(),
            r.fast_gflops(),
            100.0 * r.fast_gflops() / peak.gflops,
            r.reference_us,
            r.reference_us / r.fast_us
        );
    }
    println!(
        "\nµs: median per step call (best: fastest sample); GFLOP/s counts the multiply-adds only \
         (not σ/tanh, {} of them per vehicle-step)",
        5 * w.hidden().iter().sum::<usize>()
    );
    if rows.iter().any(|r| r.fast_us > 1.25 * r.fast_best_us) {
        println!(
            "note: some medians are well above the best sample: the core was shared with other \
             work during the run; the best column is the more reproducible one"
        );
    }
    Ok(())
}
