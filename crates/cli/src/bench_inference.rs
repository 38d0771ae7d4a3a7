//! `platoon bench inference`: µs per LSTM step for several batch sizes: the fast path with the
//! kernel dispatched at run time (AVX2+FMA where the CPU has it) against the SSE2 baseline kernel,
//! split across threads against one thread, and against the reference, beside the measured
//! multiply-add peak of one core.
//!
//! Random weights of the paper's size (3 → 10 → 10 → 5 → 1). Absolute numbers move ±30 % on a
//! shared machine; the ratios within one table (dispatched vs baseline, T threads vs 1, fast vs
//! reference, fraction of the peak) are what to compare: the paths of a row take turns, one
//! sample each, so that a disturbance weighs on all of them.

use anyhow::{Result, ensure};
use platoon_model::bench::{
    bench_model, cpu_features, fast_vs_reference, mul_add_peak, step_timings_on,
};
use platoon_model::model::PARALLEL_MIN_CHUNK;
use std::time::Duration;

/// Options of `platoon bench inference`.
#[derive(clap::Args, Debug)]
pub struct InferenceArgs {
    /// Batch sizes: vehicles per step call.
    #[arg(long, value_delimiter = ',', default_values_t = [1, 100, 1000, 10000])]
    pub ns: Vec<usize>,
    /// Seconds of measurement per row (shared by its four paths).
    #[arg(long, default_value_t = 1.0)]
    pub seconds: f64,
    /// Threads of the split-step column (the step is split whatever N, to show the crossover).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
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
    ensure!(args.threads >= 1, "--threads must be at least 1");
    let budget = Duration::from_secs_f64(args.seconds);
    let model = bench_model();
    let w = model.weights();
    let peak = mul_add_peak(budget / 4);
    let diff = fast_vs_reference(1000, 20);
    println!(
        "LSTM step: hidden {:?}, {} parameters, {} multiply-add FLOP per vehicle-step",
        w.hidden(),
        w.parameter_count(),
        w.flops_per_step()
    );
    println!(
        "compiled for {}; CPU has {}; dispatched kernel: {}",
        peak.target_features,
        cpu_features(),
        peak.dispatched
    );
    println!(
        "measured mul+add peak of this core: {:.1} GFLOP/s dispatched, {:.1} GFLOP/s baseline",
        peak.gflops, peak.baseline_gflops
    );
    println!(
        "fast vs reference: max |Δa| = {diff:.1e} m/s² (1000 vehicles, 20 steps); \
         kernels and thread counts give bit-identical answers (tested)\n"
    );
    let t = args.threads;
    println!(
        "{:>7} {:>10} {:>10} {:>7} {:>10} {:>7} {:>8} {:>8} {:>7} {:>13} {:>8}",
        "N",
        "base µs",
        "disp µs",
        "×base",
        format!("{t} thr µs"),
        "×1 thr",
        "ns/veh",
        "GFLOP/s",
        "% peak",
        "reference µs",
        "×ref"
    );
    let rows = step_timings_on(&args.ns, t, budget);
    for r in &rows {
        println!(
            "{:>7} {:>10.2} {:>10.2} {:>6.2}× {:>10.2} {:>6.2}× {:>8.1} {:>8.1} {:>6.0}% {:>13.2} {:>7.1}×",
            r.n,
            r.baseline_us,
            r.fast_us,
            r.dispatch_speedup(),
            r.parallel_us,
            r.parallel_speedup(),
            r.fast_ns_per_vehicle(),
            r.fast_gflops(),
            100.0 * r.fast_gflops() / peak.gflops,
            r.reference_us,
            r.reference_us / r.fast_us
        );
    }
    println!(
        "\nµs: median per step call. base: the baseline kernel ({}), one thread; disp: the \
         dispatched kernel ({}), one thread, what the step uses below {} vehicles; {t} thr: \
         the dispatched kernel split across {t} threads (forced at every N; the step itself \
         splits only from {} vehicles per thread). ×base = base ÷ disp, ×1 thr = disp ÷ {t} thr, \
         ×ref = reference ÷ disp. ns/veh, GFLOP/s and % peak (of the dispatched peak) are the \
         disp column's; GFLOP/s counts the multiply-adds only (not σ/tanh, {} of them per \
         vehicle-step)",
        peak.target_features,
        peak.dispatched,
        2 * PARALLEL_MIN_CHUNK,
        PARALLEL_MIN_CHUNK,
        5 * w.hidden().iter().sum::<usize>()
    );
    let disturbed = |median: f64, best: f64| median > 1.25 * best;
    if rows.iter().any(|r| {
        disturbed(r.fast_us, r.fast_best_us)
            || disturbed(r.baseline_us, r.baseline_best_us)
            || disturbed(r.parallel_us, r.parallel_best_us)
    }) {
        println!(
            "note: some medians are well above their best sample: the cores were shared with \
             other work during the run; rerun for ratios you can trust"
        );
    }
    Ok(())
}
