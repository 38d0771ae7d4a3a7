//! Prints the inference timings of [`platoon_model::bench`]: `cargo run --release -p platoon-model --example step_bench`.

use std::time::Duration;

fn main() {
    let peak = platoon_model::bench::mul_add_peak(Duration::from_millis(300));
    println!(
        "mul+add peak {:.1} GFLOP/s ({})",
        peak.gflops, peak.target_features
    );
    for r in platoon_model::bench::step_timings(&[1, 100, 1000, 10000], Duration::from_millis(1000))
    {
        println!(
            "N={:>6}: fast {:>9.2} µs (best {:>9.2}, {:>5.1} GFLOP/s, {:>4.0} % of peak)  reference {:>9.2} µs  ×{:.1}",
            r.n,
            r.fast_us,
            r.fast_best_us,
            r.fast_gflops(),
            100.0 * r.fast_gflops() / peak.gflops,
            r.reference_us,
            r.reference_us / r.fast_us
        );
    }
    println!(
        "max |fast − reference| = {:e}",
        platoon_model::bench::fast_vs_reference(1000, 20)
    );
}
