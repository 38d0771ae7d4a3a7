//! Runs only the fast step, N vehicles for a number of steps, for profiling:
//! `cargo run --release -p platoon-model --example profile_step -- [N] [steps]`.

use platoon_core::{CarFollowingModel, MetresPerSecondSquared};
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(1000, |s| s.parse().expect("N"));
    let steps: usize = args.next().map_or(5000, |s| s.parse().expect("steps"));
    let model = platoon_model::bench::bench_model();
    let inputs = platoon_model::bench::bench_inputs(n, 1);
    let mut state = vec![0.0f32; n * model.state_len()];
    let mut accel = vec![MetresPerSecondSquared::ZERO; n];
    let mut best = f64::MAX;
    for _ in 0..steps {
        let t = Instant::now();
        model.step(std::hint::black_box(&inputs), &mut state, &mut accel);
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("N={n}: best {:.2} µs per step", best * 1e6);
}
