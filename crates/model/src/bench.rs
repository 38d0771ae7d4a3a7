//! Inference timings, for `platoon bench inference`.
//!
//! [`step_timings_on`] times, for several batch sizes, with random weights of the paper's size,
//! the fast step ([`LstmModel::step_with`]) on one thread with the [`Kernel::Baseline`] and the
//! [`Kernel::Dispatched`] kernel and split across T threads with the dispatched one, and the
//! reference step ([`LstmModel::step_reference`]); [`mul_add_peak`] measures what this
//! machine's core does on the same kind of arithmetic at its best, for both kernels, so that a
//! table can say what fraction of it the step reaches. Printing is the caller's job.

use crate::model::{Kernel, LstmModel, raw_inputs};
use crate::weights::{LstmWeights, Normalizer, PAPER_HIDDEN, SplitMix64};
use multiversion::multiversion;
use platoon_core::{
    CarFollowingModel, FollowerInput, Metres, MetresPerSecond, MetresPerSecondSquared, Seconds,
};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Timings of one batch size: median and best µs per step call of each path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepTiming {
    /// Vehicles per step call.
    pub n: usize,
    /// Fast path, [`Kernel::Dispatched`], one thread: median µs per call.
    pub fast_us: f64,
    /// Fast path, [`Kernel::Dispatched`], one thread: best µs per call.
    pub fast_best_us: f64,
    /// Fast path, [`Kernel::Baseline`], one thread: median µs per call.
    pub baseline_us: f64,
    /// Fast path, [`Kernel::Baseline`], one thread: best µs per call.
    pub baseline_best_us: f64,
    /// Threads of the split step ([`StepTiming::parallel_us`]).
    pub threads: usize,
    /// Fast path, [`Kernel::Dispatched`], split across [`StepTiming::threads`] threads whatever
    /// the batch size: median µs per call.
    pub parallel_us: f64,
    /// The same, best µs per call.
    pub parallel_best_us: f64,
    /// Reference path, median µs per call.
    pub reference_us: f64,
    /// Reference path, best µs per call.
    pub reference_best_us: f64,
    /// Multiply-add FLOPs per vehicle-step ([`LstmWeights::flops_per_step`]).
    pub flops_per_vehicle: usize,
}

impl StepTiming {
    /// GFLOP/s of the fast path at its median time (multiply-adds only).
    pub fn fast_gflops(&self) -> f64 {
        gflops(self.n, self.flops_per_vehicle, self.fast_us)
    }
    /// GFLOP/s of the reference path at its median time.
    pub fn reference_gflops(&self) -> f64 {
        gflops(self.n, self.flops_per_vehicle, self.reference_us)
    }
    /// Nanoseconds per vehicle of the fast path (median).
    pub fn fast_ns_per_vehicle(&self) -> f64 {
        self.fast_us * 1e3 / self.n.max(1) as f64
    }
    /// Baseline median ÷ dispatched median (one thread): the gain of the dispatched kernel.
    pub fn dispatch_speedup(&self) -> f64 {
        self.baseline_us / self.fast_us
    }
    /// One-thread median ÷ split median (dispatched kernel): the gain of the threads.
    pub fn parallel_speedup(&self) -> f64 {
        self.fast_us / self.parallel_us
    }
}

fn gflops(n: usize, flops: usize, us: f64) -> f64 {
    (n * flops) as f64 / (us * 1e3)
}

/// The paper-sized model (3 → 10 → 10 → 5 → 1) with random weights, as benchmarked.
pub fn bench_model() -> LstmModel {
    LstmModel::new(
        "bench-lstm",
        Seconds(0.5),
        Normalizer {
            mean: [10.0, 0.0, 20.0],
            std: [5.0, 1.5, 10.0],
            accel_mean: 0.0,
            accel_std: 1.0,
        },
        LstmWeights::random(&PAPER_HIDDEN, 42),
    )
    .expect("random paper-sized weights are valid")
}

/// Plausible random inputs: v in [0, 30) m/s, Δv in [−3, 3) m/s, Δx in [5, 60) m.
pub fn bench_inputs(n: usize, seed: u64) -> Vec<FollowerInput> {
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            let v = 30.0 * rng.next_f64();
            FollowerInput {
                speed: MetresPerSecond(v),
                leader_speed: MetresPerSecond(v + 6.0 * rng.next_f64() - 3.0),
                spacing: Metres(5.0 + 55.0 * rng.next_f64()),
                leader_length: Metres(4.5),
            }
        })
        .collect()
}

/// [`step_timings_on`] with 2 threads for the split step.
pub fn step_timings(ns: &[usize], budget: Duration) -> Vec<StepTiming> {
    step_timings_on(ns, 2, budget)
}

/// Times the four paths of [`StepTiming`] for each batch size in `ns`, spending about `budget`
/// per row (at least three samples of each path, however long they take); the split step uses
/// `threads` threads (at least 1).
///
/// The paths take turns, one sample each, so that whatever else the machine does during the row
/// weighs on all of them alike and their ratios hold. Each path carries its own state from call
/// to call, as in a simulation.
pub fn step_timings_on(ns: &[usize], threads: usize, budget: Duration) -> Vec<StepTiming> {
    let model = bench_model();
    let s = model.state_len();
    let threads = threads.max(1);
    ns.iter()
        .map(|&n| {
            let inputs = bench_inputs(n, n as u64);
            let mut state = [(); 4].map(|()| vec![0.0f32; n * s]);
            let mut accel = [(); 4].map(|()| vec![MetresPerSecondSquared::ZERO; n]);
            let [s0, s1, s2, s3] = &mut state;
            let [a0, a1, a2, a3] = &mut accel;
            let inputs = &inputs;
            let model = &model;
            let t = measure_turns(
                budget,
                &mut [
                    &mut || model.step_with(Kernel::Dispatched, 1, black_box(inputs), s0, a0),
                    &mut || model.step_with(Kernel::Baseline, 1, black_box(inputs), s1, a1),
                    &mut || model.step_with(Kernel::Dispatched, threads, black_box(inputs), s2, a2),
                    &mut || model.step_reference(black_box(inputs), s3, a3),
                ],
            );
            black_box(&accel);
            StepTiming {
                n,
                fast_us: t[0].0,
                fast_best_us: t[0].1,
                baseline_us: t[1].0,
                baseline_best_us: t[1].1,
                threads,
                parallel_us: t[2].0,
                parallel_best_us: t[2].1,
                reference_us: t[3].0,
                reference_best_us: t[3].1,
                flops_per_vehicle: model.weights().flops_per_step(),
            }
        })
        .collect()
}

/// (median, best) µs per call of each of `fs`, in samples of about 0.2 ms or one call, the
/// functions taking turns until `budget` is spent (at least three samples each).
fn measure_turns(budget: Duration, fs: &mut [&mut dyn FnMut()]) -> Vec<(f64, f64)> {
    let reps: Vec<usize> = fs
        .iter_mut()
        .map(|f| {
            let t = Instant::now();
            f(); // warm-up, and the first estimate of the cost
            let one = t.elapsed().as_secs_f64().max(1e-9);
            ((2e-4 / one) as usize).clamp(1, 1 << 20)
        })
        .collect();
    let mut samples = vec![Vec::new(); fs.len()];
    let start = Instant::now();
    while samples[0].len() < 3 || start.elapsed() < budget {
        for ((f, &reps), samples) in fs.iter_mut().zip(&reps).zip(&mut samples) {
            let t = Instant::now();
            for _ in 0..reps {
                f();
            }
            samples.push(t.elapsed().as_secs_f64() * 1e6 / reps as f64);
        }
    }
    samples
        .into_iter()
        .map(|mut s| {
            s.sort_by(f64::total_cmp);
            (s[s.len() / 2], s[0])
        })
        .collect()
}

/// Median and best µs per call of `f`, as [`step_timings_on`] measures: in samples of about
/// 0.2 ms or one call, until `budget` is spent (at least three samples).
pub fn measure(budget: Duration, mut f: impl FnMut()) -> (f64, f64) {
    measure_turns(budget, &mut [&mut f])[0]
}

/// The measured arithmetic limit of one core on this kind of code.
#[derive(Clone, Debug, PartialEq)]
pub struct Peak {
    /// Best GFLOP/s of the kernel compiled as [`Kernel::Dispatched`] is (a multiply and an add
    /// counted as 2 FLOPs): the limit of the fast step's default path.
    pub gflops: f64,
    /// Best GFLOP/s of the kernel compiled for the crate's target ([`Kernel::Baseline`]).
    pub baseline_gflops: f64,
    /// The SIMD features the code was compiled for (`sse2`, `avx2`, `fma`, …).
    pub target_features: String,
    /// The target [`Kernel::Dispatched`] runs on this CPU ([`Kernel::dispatched_target`]).
    pub dispatched: &'static str,
}

/// Width of the peak kernel's accumulator block.
const PEAK_ROWS: usize = 32;
/// Columns of the peak kernel's weight block (32 × 64 f32 = 8 KiB, in L1).
const PEAK_COLS: usize = 64;

/// GFLOP/s of a tight `f32` multiply-add kernel written in the same style as the step's
/// matrix-vector products — broadcast one input, multiply a column of weights, accumulate into a
/// block of accumulators — at its best shape (32 accumulators, weights in L1), compiled as each
/// kernel of the step is. It uses a separate multiply and add, as the step does (a fused
/// `mul_add` is only fast where the target has FMA, which the default x86-64 target does not);
/// the best of the samples taken within `budget` (half for each kernel) is returned.
pub fn mul_add_peak(budget: Duration) -> Peak {
    Peak {
        gflops: peak_of(budget / 2, peak_sweep_dispatched),
        baseline_gflops: peak_of(budget / 2, peak_sweep_baseline),
        target_features: target_features(),
        dispatched: Kernel::dispatched_target(),
    }
}

type Sweep = fn(&[[f32; PEAK_ROWS]], &[f32], &mut [f32; PEAK_ROWS]);

fn peak_of(budget: Duration, sweep: Sweep) -> f64 {
    let mut rng = SplitMix64::new(7);
    let w: Vec<[f32; PEAK_ROWS]> = (0..PEAK_COLS)
        .map(|_| std::array::from_fn(|_| rng.uniform(1e-3)))
        .collect();
    let x: Vec<f32> = (0..PEAK_COLS).map(|_| rng.uniform(1.0)).collect();
    let mut acc = [0.0f32; PEAK_ROWS];
    let sweeps = 2000;
    let flops = (2 * PEAK_ROWS * PEAK_COLS * sweeps) as f64;
    let mut best = 0.0f64;
    let start = Instant::now();
    let mut samples = 0;
    while samples < 3 || start.elapsed() < budget {
        let t = Instant::now();
        for _ in 0..sweeps {
            sweep(black_box(&w), black_box(&x), &mut acc);
        }
        best = best.max(flops / t.elapsed().as_secs_f64() / 1e9);
        black_box(&acc);
        samples += 1;
    }
    best
}

#[inline(never)]
fn peak_sweep_baseline(w: &[[f32; PEAK_ROWS]], x: &[f32], out: &mut [f32; PEAK_ROWS]) {
    peak_sweep(w, x, out);
}

// The targets of the step's dispatched kernel (crate::fast).
#[multiversion(targets("x86_64+avx2+fma"))]
fn peak_sweep_dispatched(w: &[[f32; PEAK_ROWS]], x: &[f32], out: &mut [f32; PEAK_ROWS]) {
    peak_sweep(w, x, out);
}

#[inline(always)]
fn peak_sweep(w: &[[f32; PEAK_ROWS]], x: &[f32], out: &mut [f32; PEAK_ROWS]) {
    let mut acc = *out;
    for (wk, &xk) in w.iter().zip(x) {
        for r in 0..PEAK_ROWS {
            acc[r] += wk[r] * xk;
        }
    }
    *out = acc;
}

/// The x86 SIMD features of the CPU it runs on, detected at run time (`sse2,…,avx2,fma`).
pub fn cpu_features() -> String {
    #[cfg(target_arch = "x86_64")]
    {
        let mut f = Vec::new();
        if std::arch::is_x86_feature_detected!("sse2") {
            f.push("sse2");
        }
        if std::arch::is_x86_feature_detected!("sse4.1") {
            f.push("sse4.1");
        }
        if std::arch::is_x86_feature_detected!("avx") {
            f.push("avx");
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            f.push("avx2");
        }
        if std::arch::is_x86_feature_detected!("fma") {
            f.push("fma");
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            f.push("avx512f");
        }
        f.join(",")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        "not x86-64".to_string()
    }
}

/// The x86 SIMD features this crate was compiled for, e.g. `sse2` for the default target.
pub fn target_features() -> String {
    let mut f = Vec::new();
    if cfg!(target_feature = "sse2") {
        f.push("sse2");
    }
    if cfg!(target_feature = "sse4.1") {
        f.push("sse4.1");
    }
    if cfg!(target_feature = "avx") {
        f.push("avx");
    }
    if cfg!(target_feature = "avx2") {
        f.push("avx2");
    }
    if cfg!(target_feature = "fma") {
        f.push("fma");
    }
    if cfg!(target_feature = "avx512f") {
        f.push("avx512f");
    }
    if cfg!(target_feature = "neon") {
        f.push("neon");
    }
    if f.is_empty() {
        "scalar".into()
    } else {
        f.join(",")
    }
}

/// Checks the fast step against the reference on the benchmark's model: the largest absolute
/// difference of the accelerations over `steps` steps of `n` vehicles (m/s²), a sanity line for
/// the benchmark table.
pub fn fast_vs_reference(n: usize, steps: usize) -> f64 {
    let model = bench_model();
    let s = model.state_len();
    let inputs = bench_inputs(n, 3);
    let raw: Vec<[f32; 3]> = inputs.iter().map(raw_inputs).collect();
    let (mut s1, mut s2) = (vec![0.0f32; n * s], vec![0.0f32; n * s]);
    let (mut a1, mut a2) = (vec![0.0f32; n], vec![0.0f32; n]);
    let mut worst = 0.0f32;
    for _ in 0..steps {
        model.step_raw(&raw, &mut s1, &mut a1);
        model.step_reference_raw(&raw, &mut s2, &mut a2);
        for (x, y) in a1.iter().zip(&a2) {
            worst = worst.max((x - y).abs());
        }
    }
    f64::from(worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timings_have_every_row() {
        let rows = step_timings_on(&[1, 10], 3, Duration::from_millis(2));
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].n, 10);
        assert_eq!(rows[1].threads, 3);
        assert_eq!(rows[0].flops_per_vehicle, 3250);
        assert!(rows.iter().all(|r| r.fast_us > 0.0
            && r.baseline_us > 0.0
            && r.parallel_us > 0.0
            && r.reference_us > 0.0));
        assert!(rows[1].fast_gflops() > 0.0);
        assert!(rows[1].dispatch_speedup() > 0.0 && rows[1].parallel_speedup() > 0.0);
        let p = mul_add_peak(Duration::from_millis(1));
        assert!(p.gflops > 0.0 && p.baseline_gflops > 0.0);
        assert!(!p.dispatched.is_empty());
        assert!(fast_vs_reference(10, 3) < 1e-5);
    }
}
