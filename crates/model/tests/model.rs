//! The model's definition, fast against reference, carried state, and offline generation.

use platoon_core::{
    CarFollowingModel, FollowerInput, GenerateError, GenerationOptions, Metres, MetresPerSecond,
    MetresPerSecondSquared, PlatoonWindow, Seconds, WindowId, generate,
};
use platoon_model::{
    Kernel, LayerWeights, LstmModel, LstmWeights, ModelError, Normalizer, PARALLEL_MIN_CHUNK,
    SplitMix64,
};

fn input(v: f64, leader: f64, spacing: f64) -> FollowerInput {
    FollowerInput {
        speed: MetresPerSecond(v),
        leader_speed: MetresPerSecond(leader),
        spacing: Metres(spacing),
        leader_length: Metres(4.5),
    }
}

/// A one-layer model with H = 1, worked out by hand.
///
/// Normaliser: mean (10, 0, 20), std (2, 1, 4), accel mean 0.1, std 2. Input v = 12, leader
/// speed 11 (Δv = −1), spacing 24, so z = ((12 − 10)/2, −1/1, (24 − 20)/4) = (1, −1, 1).
/// Carried state h = 0.2, c = 0.4.
///
/// Gate rows (i, f, g, o), `w_x`, `w_h`, `b` and the pre-activation:
/// - i: (1, 1, 0), 0, 0          → 1 − 1 = 0,                 i = σ(0) = 0.5
/// - f: (0, 0, 0), 0, ln 3       → ln 3,                      f = σ(ln 3) = 1/(1 + 1/3) = 0.75
/// - g: (0, 0, 0), 1, ln3/2 − 0.2 → 0.2 + ln3/2 − 0.2 = ln3/2, g = tanh(ln3/2) = (3 − 1)/(3 + 1) = 0.5
/// - o: (0, 0, −ln 3), 0, 0      → −ln 3,                     o = σ(−ln 3) = 0.25
///
/// c' = f·c + i·g = 0.75·0.4 + 0.5·0.5 = 0.55; h' = o·tanh(0.55) = 0.25·0.500520211 = 0.125130053.
/// Head w = 2, b = −0.05: y = 2·0.125130053 − 0.05 = 0.200260106, a = 0.1 + 2·y = 0.500520211.
#[test]
fn one_step_by_hand() {
    let ln3 = 3.0f32.ln();
    let w = LstmWeights {
        layers: vec![LayerWeights {
            input: 3,
            hidden: 1,
            w_x: vec![1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -ln3],
            w_h: vec![0.0, 0.0, 1.0, 0.0],
            b: vec![0.0, ln3, ln3 / 2.0 - 0.2, 0.0],
        }],
        head_w: vec![2.0],
        head_b: -0.05,
    };
    let norm = Normalizer {
        mean: [10.0, 0.0, 20.0],
        std: [2.0, 1.0, 4.0],
        accel_mean: 0.1,
        accel_std: 2.0,
    };
    let m = LstmModel::new("hand", Seconds(0.5), norm, w).unwrap();
    assert_eq!(m.state_len(), 2);
    let inp = [input(12.0, 11.0, 24.0)];
    let (h, c, a) = (0.125_130_05, 0.55, 0.500_520_2);

    let mut st = [0.2f32, 0.4];
    let mut acc = [MetresPerSecondSquared::ZERO];
    m.step(&inp, &mut st, &mut acc);
    assert!((st[0] - h).abs() < 1e-6, "fast h {}", st[0]);
    assert!((st[1] - c).abs() < 1e-6, "fast c {}", st[1]);
    assert!((acc[0].get() - a).abs() < 1e-6, "fast a {}", acc[0]);

    let mut st = [0.2f32, 0.4];
    m.step_reference(&inp, &mut st, &mut acc);
    assert!((st[0] - h).abs() < 1e-6, "reference h {}", st[0]);
    assert!((st[1] - c).abs() < 1e-6, "reference c {}", st[1]);
    assert!((acc[0].get() - a).abs() < 1e-6, "reference a {}", acc[0]);

    // The same through the raw entry points.
    let mut st = [0.2f32, 0.4];
    let mut a32 = [0.0f32];
    m.step_raw(&[[12.0, -1.0, 24.0]], &mut st, &mut a32);
    assert!((f64::from(a32[0]) - a).abs() < 1e-6);
}

fn random_inputs(rng: &mut SplitMix64, n: usize) -> Vec<FollowerInput> {
    (0..n)
        .map(|i| {
            let v = 35.0 * rng.next_f64();
            // Mostly plausible traffic, a few extremes (standstill, huge spacing, fast closing).
            match i % 17 {
                0 => input(0.0, 0.0, 2.0),
                1 => input(v, v + 15.0, 250.0),
                2 => input(v, 0.0, 3.0),
                _ => input(
                    v,
                    v + 6.0 * rng.next_f64() - 3.0,
                    4.0 + 80.0 * rng.next_f64(),
                ),
            }
        })
        .collect()
}

fn model(hidden: &[usize], seed: u64) -> LstmModel {
    LstmModel::new(
        "test-lstm",
        Seconds(0.5),
        Normalizer {
            mean: [12.0, 0.0, 25.0],
            std: [6.0, 1.5, 12.0],
            accel_mean: 0.05,
            accel_std: 0.9,
        },
        LstmWeights::random(hidden, seed),
    )
    .unwrap()
}

/// The fast step against the reference, several steps with carried state, for batch sizes that
/// exercise full blocks, partial blocks and single vehicles, and for several layer shapes.
#[test]
fn fast_matches_reference() {
    let cases: &[(&[usize], &[usize])] = &[
        (&[10, 10, 5], &[1, 7, 100, 1000]),
        (&[1], &[1, 5, 9]),
        (&[3, 6], &[2, 4, 17]),
        (&[16, 2, 9, 4], &[3, 8, 33]),
    ];
    let mut rng = SplitMix64::new(11);
    for &(hidden, ns) in cases {
        // Larger weights than the default init push the gates into saturation too.
        let mut m_weights = LstmWeights::random(hidden, 5);
        for l in &mut m_weights.layers {
            for w in l.w_x.iter_mut().chain(&mut l.w_h) {
                *w *= 3.0;
            }
        }
        let m =
            LstmModel::new("t", Seconds(0.5), *model(hidden, 0).normalizer(), m_weights).unwrap();
        let s = m.state_len();
        for &n in ns {
            let mut st_fast = vec![0.0f32; n * s];
            let mut st_ref = vec![0.0f32; n * s];
            let mut a_fast = vec![MetresPerSecondSquared::ZERO; n];
            let mut a_ref = vec![MetresPerSecondSquared::ZERO; n];
            let steps = if n >= 1000 { 3 } else { 6 };
            let mut worst_a = 0.0f64;
            let mut worst_s = 0.0f32;
            for _ in 0..steps {
                let inputs = random_inputs(&mut rng, n);
                m.step(&inputs, &mut st_fast, &mut a_fast);
                m.step_reference(&inputs, &mut st_ref, &mut a_ref);
                for (x, y) in a_fast.iter().zip(&a_ref) {
                    worst_a = worst_a.max((x.get() - y.get()).abs());
                }
                for (x, y) in st_fast.iter().zip(&st_ref) {
                    worst_s = worst_s.max((x - y).abs());
                }
            }
            assert!(
                worst_a <= 1e-5,
                "hidden {hidden:?}, n {n}: accel differs by {worst_a:e}"
            );
            assert!(
                worst_s <= 1e-5,
                "hidden {hidden:?}, n {n}: state differs by {worst_s:e}"
            );
        }
    }
}

fn bits(a: &[MetresPerSecondSquared]) -> Vec<u64> {
    a.iter().map(|x| x.get().to_bits()).collect()
}

fn bits32(s: &[f32]) -> Vec<u32> {
    s.iter().map(|x| x.to_bits()).collect()
}

/// The baseline (SSE2) and the dispatched (AVX2 where the CPU has it) kernels: both within the
/// fast-vs-reference tolerance, and in fact bit-identical, accelerations and carried state, since
/// they run the same IEEE operations in the same order (no FMA contraction).
#[test]
fn kernels_agree() {
    eprintln!("dispatched kernel: {}", Kernel::dispatched_target());
    let cases: &[(&[usize], &[usize])] = &[
        (&[10, 10, 5], &[1, 3, 7, 8, 100, 1000]),
        (&[1], &[1, 5, 9]),
        (&[3, 6], &[2, 4, 17]),
        (&[16, 2, 9, 4], &[3, 8, 33]),
        (&[7, 12], &[13, 40]),
    ];
    let mut rng = SplitMix64::new(21);
    for &(hidden, ns) in cases {
        let m = model(hidden, 8);
        let s = m.state_len();
        for &n in ns {
            let mut st = [
                vec![0.0f32; n * s],
                vec![0.0f32; n * s],
                vec![0.0f32; n * s],
            ];
            let mut acc = [(); 3].map(|()| vec![MetresPerSecondSquared::ZERO; n]);
            let [s_base, s_disp, s_ref] = &mut st;
            let [a_base, a_disp, a_ref] = &mut acc;
            for step in 0..4 {
                let inputs = random_inputs(&mut rng, n);
                m.step_with(Kernel::Baseline, 1, &inputs, s_base, a_base);
                m.step_with(Kernel::Dispatched, 1, &inputs, s_disp, a_disp);
                m.step_reference(&inputs, s_ref, a_ref);
                for (x, y) in a_disp.iter().zip(a_ref.iter()) {
                    assert!(
                        (x.get() - y.get()).abs() <= 1e-5,
                        "hidden {hidden:?}, n {n}, step {step}: dispatched {x:?} vs reference {y:?}"
                    );
                }
                assert_eq!(
                    bits(a_base),
                    bits(a_disp),
                    "hidden {hidden:?}, n {n}, step {step}"
                );
                assert_eq!(bits32(s_base), bits32(s_disp), "hidden {hidden:?}, n {n}");
            }
        }
    }
    // And through the raw entry points.
    let m = model(&[10, 10, 5], 2);
    let n = 29;
    let raw: Vec<[f32; 3]> = random_inputs(&mut rng, n)
        .iter()
        .map(platoon_model::model::raw_inputs)
        .collect();
    let (mut s1, mut s2) = (vec![0.0f32; n * 50], vec![0.0f32; n * 50]);
    let (mut a1, mut a2) = (vec![0.0f32; n], vec![0.0f32; n]);
    m.step_raw_with(Kernel::Baseline, 1, &raw, &mut s1, &mut a1);
    m.step_raw(&raw, &mut s2, &mut a2);
    assert_eq!(bits32(&a1), bits32(&a2));
    assert_eq!(bits32(&s1), bits32(&s2));
}

/// A batch split across threads gives bit for bit the one-thread answer, accelerations and
/// carried state, over several steps: whole blocks of 8 per thread, so each vehicle goes
/// through the same block shape as in one thread.
#[test]
fn split_step_is_bit_identical() {
    let m = model(&[10, 10, 5], 4);
    let s = m.state_len();
    let mut rng = SplitMix64::new(5);
    for n in [1, 7, 8, 1000, 10007] {
        let k = if n > 1000 { 2 } else { 3 };
        let steps: Vec<Vec<FollowerInput>> = (0..k).map(|_| random_inputs(&mut rng, n)).collect();
        let run = |kernel: Kernel, threads: usize| {
            let mut st = vec![0.0f32; n * s];
            let mut acc = vec![MetresPerSecondSquared::ZERO; n];
            let mut out = Vec::new();
            for inputs in &steps {
                m.step_with(kernel, threads, inputs, &mut st, &mut acc);
                out.push(bits(&acc));
            }
            (out, bits32(&st))
        };
        let one = run(Kernel::Dispatched, 1);
        for threads in [2, 3] {
            assert_eq!(
                run(Kernel::Dispatched, threads),
                one,
                "n {n}, {threads} threads"
            );
        }
        assert_eq!(run(Kernel::Baseline, 3), one, "n {n}, baseline, 3 threads");
        // More threads than blocks (10007 vehicles: 1251 blocks, the last one partial).
        assert_eq!(run(Kernel::Dispatched, 64), one, "n {n}, 64 threads");
        if n < 1000 {
            assert_eq!(
                run(Kernel::Dispatched, 0),
                one,
                "n {n}, 0 threads (taken as 1)"
            );
        }

        // The raw entry point.
        let raw: Vec<[f32; 3]> = steps[0]
            .iter()
            .map(platoon_model::model::raw_inputs)
            .collect();
        let (mut s1, mut s3) = (vec![0.0f32; n * s], vec![0.0f32; n * s]);
        let (mut a1, mut a3) = (vec![0.0f32; n], vec![0.0f32; n]);
        m.step_raw(&raw, &mut s1, &mut a1);
        m.step_raw_with(Kernel::Dispatched, 3, &raw, &mut s3, &mut a3);
        assert_eq!(bits32(&a1), bits32(&a3), "raw, n {n}");
        assert_eq!(bits32(&s1), bits32(&s3), "raw, n {n}");
    }
}

/// [`CarFollowingModel::step`] splits big batches across the model's threads (as the server
/// calls it) and answers exactly as one thread does.
#[test]
fn step_splits_big_batches_with_the_same_answers() {
    let one = model(&[10, 10, 5], 6).with_threads(1);
    let three = one.clone().with_threads(3);
    assert_eq!((one.threads(), three.threads()), (1, 3));
    assert_eq!(one.clone().with_threads(0).threads(), 1);
    assert!(model(&[4], 1).threads() >= 1);
    let s = one.state_len();
    let mut rng = SplitMix64::new(9);
    // Below the threshold (no split), at it (2 threads), well above it (3 threads).
    for n in [2 * PARALLEL_MIN_CHUNK - 1, 2 * PARALLEL_MIN_CHUNK, 10_007] {
        let (mut s1, mut s3) = (vec![0.0f32; n * s], vec![0.0f32; n * s]);
        let mut a1 = vec![MetresPerSecondSquared::ZERO; n];
        let mut a3 = a1.clone();
        for _ in 0..2 {
            let inputs = random_inputs(&mut rng, n);
            one.step(&inputs, &mut s1, &mut a1);
            three.step(&inputs, &mut s3, &mut a3);
            assert_eq!(bits(&a1), bits(&a3), "n {n}");
        }
        assert_eq!(bits32(&s1), bits32(&s3), "n {n}");
    }
}

/// A new vehicle starts from zeros; the state row is all the model remembers; each vehicle's
/// row is independent of its neighbours in the batch.
#[test]
fn state_is_carried_per_vehicle() {
    let m = model(&[10, 10, 5], 3);
    let s = m.state_len();
    assert_eq!(s, 50);
    let a = input(10.0, 9.0, 20.0);
    let b = input(25.0, 27.0, 60.0);

    // Step 1 from zeros, step 2 carrying the state.
    let mut st = vec![0.0f32; s];
    let mut acc = [MetresPerSecondSquared::ZERO];
    m.step(&[a], &mut st, &mut acc);
    let first = acc[0];
    assert!(st.iter().any(|&x| x != 0.0));
    assert!(st.iter().all(|x| x.is_finite()));
    m.step(&[a], &mut st, &mut acc);
    let second = acc[0];
    assert_ne!(first, second, "the carried state must change the answer");
    // A fresh zero row reproduces step 1 exactly.
    let mut fresh = vec![0.0f32; s];
    m.step(&[a], &mut fresh, &mut acc);
    assert_eq!(acc[0], first);

    // In a batch of 13 (a full block of 8 plus a partial one), vehicle 11 behaves as if alone.
    let n = 13;
    let inputs: Vec<_> = (0..n).map(|i| if i == 11 { a } else { b }).collect();
    let mut st = vec![0.0f32; n * s];
    let mut acc = vec![MetresPerSecondSquared::ZERO; n];
    m.step(&inputs, &mut st, &mut acc);
    assert_eq!(acc[11], first);
    m.step(&inputs, &mut st, &mut acc);
    assert_eq!(acc[11], second);
    // A new vehicle joining (its row zeroed) starts afresh while the others carry on.
    st[3 * s..4 * s].fill(0.0);
    let mut inputs = inputs;
    inputs[3] = a;
    m.step(&inputs, &mut st, &mut acc);
    assert_eq!(acc[3], first);
    assert!(acc[11] != first && acc[11] != second);
}

#[test]
fn refuses_other_dt_and_bad_weights() {
    let m = model(&[10, 10, 5], 1);
    assert_eq!(m.dt(), Some(Seconds(0.5)));
    assert!(m.check_dt(Seconds(0.5)).is_ok());
    let err = m.check_dt(Seconds(0.1)).unwrap_err();
    assert_eq!(
        err.to_string(),
        "model test-lstm was trained at dt = 0.5 s and cannot be stepped at dt = 0.1 s"
    );
    let mut w = LstmWeights::random(&[4], 1);
    w.layers[0].w_h.truncate(3);
    let err = LstmModel::new("x", Seconds(0.5), Normalizer::IDENTITY, w).unwrap_err();
    assert!(matches!(err, ModelError::Weights(_)));
    assert!(err.to_string().contains("layers.0.w_h"));
    let err = LstmModel::new(
        "x",
        Seconds(0.0),
        Normalizer::IDENTITY,
        LstmWeights::random(&[4], 1),
    )
    .unwrap_err();
    assert_eq!(err, ModelError::BadDt(0.0));
}

#[test]
#[should_panic(expected = "state must hold 50 f32 per vehicle")]
fn wrong_state_length_is_a_caller_bug() {
    let m = model(&[10, 10, 5], 1);
    let mut st = vec![0.0f32; 49];
    let mut acc = [MetresPerSecondSquared::ZERO];
    m.step(&[input(1.0, 1.0, 10.0)], &mut st, &mut acc);
}

fn window(dt: f64, vehicles: usize, samples: usize) -> PlatoonWindow {
    let x = (0..vehicles)
        .map(|i| {
            (0..samples)
                .map(|k| Metres(100.0 - 15.0 * i as f64 + 10.0 * dt * k as f64))
                .collect()
        })
        .collect();
    let v = (0..vehicles)
        .map(|_| vec![MetresPerSecond(10.0); samples])
        .collect();
    PlatoonWindow {
        id: WindowId {
            source: "synthetic".into(),
            span: 0,
            start: 0,
        },
        vehicle_ids: (0..vehicles).map(|i| i.to_string()).collect(),
        lengths: vec![None; vehicles],
        lane: None,
        t0: Seconds(0.0),
        dt: Seconds(dt),
        x,
        v,
        flags: vec![],
    }
}

/// Offline generation drives the model like any other; the first follower's first step is the
/// model's answer to the recorded situation, applied with Euler kinematics.
#[test]
fn drives_offline_generation() {
    let m = model(&[10, 10, 5], 9);
    let windows = vec![window(0.5, 5, 41), window(0.5, 5, 41)];
    let opts = GenerationOptions {
        default_length: Metres(4.5),
    };
    let out = generate(&m, &windows, opts).unwrap();
    assert_eq!(out.len(), 2);
    assert_eq!(out[0].x.len(), 5);
    assert_eq!(out[0].x[0], windows[0].x[0]);
    for t in &out {
        assert!(t.x.iter().flatten().all(|q| q.get().is_finite()));
        assert!(t.v.iter().flatten().all(|q| q.get().is_finite()));
    }
    let mut st = vec![0.0f32; m.state_len()];
    let mut acc = [MetresPerSecondSquared::ZERO];
    m.step(&[input(10.0, 10.0, 15.0)], &mut st, &mut acc);
    let v1 = (10.0 + acc[0].get() * 0.5).max(0.0);
    assert!((out[0].v[1][1].get() - v1).abs() < 1e-12);
    assert!((out[0].x[1][1].get() - (85.0 + v1 * 0.5)).abs() < 1e-9);

    let err = generate(&m, &[window(0.1, 3, 5)], opts).unwrap_err();
    assert_eq!(
        err,
        GenerateError::DtMismatch {
            model: 0.5,
            data: 0.1
        }
    );
}
