//! The training forward pass, checked against the framework-free inference model on real
//! `i80-lane2` windows: ε = 1 is teacher forcing, ε = 0 is offline generation, the batched
//! inference step equals the training step, checkpoints round-trip bit for bit, training is
//! deterministic for a seed and its loss falls.

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use platoon_core::{
    CarFollowingModel, FollowerInput, GenerationOptions, Metres, MetresPerSecond,
    MetresPerSecondSquared, PlatoonWindow, Seconds, generate,
};
use platoon_data::split::{SplitOptions, load_split};
use platoon_model::LstmModel;
use platoon_train::rollout::{RolloutBatch, bernoulli_mask, rollout};
use platoon_train::{Backend, LstmNet, TrainConfig, Variant, normalizer, train};
use std::path::PathBuf;

#[path = "../../../tests/support/shared_data.rs"]
mod shared_data;
use shared_data::data_dir;

fn windows(n: usize) -> Vec<PlatoonWindow> {
    let sp = load_split(&data_dir(), "i80-lane2", &SplitOptions::default()).expect("split");
    // Unflagged windows spread over the fit part, so the tests see varied traffic.
    let clean: Vec<PlatoonWindow> = sp.fit.into_iter().filter(|w| w.flags.is_empty()).collect();
    let step = (clean.len() / n).max(1);
    clean.into_iter().step_by(step).take(n).collect()
}

/// An untrained but non-trivial network (seeded) and its exported inference model.
fn net_and_model(ws: &[PlatoonWindow], seed: u64) -> (LstmNet, LstmModel) {
    let device = Backend::Flex.device();
    device.seed(seed);
    let net = LstmNet::new(&[10, 10, 5], &device);
    let model = LstmModel::new("test", Seconds(0.5), normalizer(ws), net.to_weights())
        .expect("valid weights");
    (net, model)
}

fn ones_or_zeros(ws: &[PlatoonWindow], v: f32) -> Tensor<3> {
    let dims = [ws.len(), ws[0].vehicles() - 1, ws[0].samples() - 1];
    Tensor::from_data(
        TensorData::new(vec![v; dims.iter().product()], dims),
        &Backend::Flex.device(),
    )
}

/// The largest |generated − rolled-out| follower position (m): `x` is the rollout's `[B, F, T]`
/// positions (relative to each window's last vehicle at sample 0), `generated` offline
/// generation of the same windows.
fn worst_position_gap(
    ws: &[PlatoonWindow],
    generated: &[platoon_core::PlatoonTrajectory],
    x: &[f32],
    f: usize,
    t: usize,
) -> f64 {
    let mut worst = 0.0f64;
    for (b, (w, g)) in ws.iter().zip(generated).enumerate() {
        let origin = w.x[w.vehicles() - 1][0].get();
        for i in 1..=f {
            for k in 0..t {
                let got = f64::from(x[(b * f + i - 1) * t + k]) + origin;
                worst = worst.max((g.x[i][k].get() - got).abs());
            }
        }
    }
    worst
}

fn positions(t: Tensor<3>) -> (Vec<f32>, [usize; 3]) {
    let dims = t.dims();
    (platoon_train::net::values(t), dims)
}

/// ε = 1: every step starts from the record, so x̂(t+1) = x(t) + max(0, v(t) + a·dt)·dt with a
/// from the recorded inputs and the carried LSTM state — computed here with the inference model.
#[test]
fn epsilon_one_is_teacher_forcing() {
    let ws = windows(6);
    let (net, model) = net_and_model(&ws, 7);
    let refs: Vec<&PlatoonWindow> = ws.iter().collect();
    let batch = RolloutBatch::new(&refs, &Backend::Flex.device());
    for platoon in [false, true] {
        let (x, [_, f, t]) = positions(rollout(
            &net,
            &batch,
            ones_or_zeros(&ws, 1.0),
            platoon,
            model.normalizer(),
            0.5,
            None,
            None,
        ));
        let mut worst = 0.0f64;
        for (b, w) in ws.iter().enumerate() {
            let origin = w.x[w.vehicles() - 1][0].get();
            let mut state = vec![0.0f32; f * model.state_len()];
            let mut acc = vec![MetresPerSecondSquared::ZERO; f];
            for k in 0..t - 1 {
                let inputs: Vec<FollowerInput> = (1..=f)
                    .map(|i| FollowerInput {
                        speed: w.v[i][k],
                        leader_speed: w.v[i - 1][k],
                        spacing: w.x[i - 1][k] - w.x[i][k],
                        leader_length: Metres(0.0),
                    })
                    .collect();
                model.step(&inputs, &mut state, &mut acc);
                for i in 1..=f {
                    let v = (w.v[i][k].get() + acc[i - 1].get() * 0.5).max(0.0);
                    let want = w.x[i][k].get() + v * 0.5 - origin;
                    let got = f64::from(x[(b * f + i - 1) * t + k + 1]);
                    worst = worst.max((want - got).abs());
                }
            }
        }
        assert!(
            worst < 2e-4,
            "platoon = {platoon}: teacher forcing differs by {worst} m"
        );
    }
}

/// ε = 0 with platoon training is free-running generation: the same positions as
/// `platoon_core::generate` with the inference model, over all 40 steps of every window.
#[test]
fn epsilon_zero_is_closed_loop_generation() {
    let ws = windows(8);
    let (net, model) = net_and_model(&ws, 11);
    let refs: Vec<&PlatoonWindow> = ws.iter().collect();
    let batch = RolloutBatch::new(&refs, &Backend::Flex.device());
    let (x, [_, f, t]) = positions(rollout(
        &net,
        &batch,
        ones_or_zeros(&ws, 0.0),
        true,
        model.normalizer(),
        0.5,
        None,
        None,
    ));
    let generated = generate(
        &model,
        &ws,
        GenerationOptions {
            default_length: Metres(4.7),
        },
    )
    .unwrap();
    let worst = worst_position_gap(&ws, &generated, &x, f, t);
    assert!(
        worst < 1e-3,
        "closed-loop training forward and offline generation differ by {worst} m"
    );
}

/// The server's hot path (the batched inference step of `platoon_model`) equals the burn step,
/// acceleration by acceleration, to 1e-5 m/s², over several steps with carried state.
#[test]
fn batched_inference_step_equals_training_forward() {
    let ws = windows(4);
    let (net, model) = net_and_model(&ws, 3);
    let device = Backend::Flex.device();
    let n = 257;
    let mut state = net.zero_state(n, &device);
    let mut fast_state = vec![0.0f32; n * model.state_len()];
    let mut acc = vec![MetresPerSecondSquared::ZERO; n];
    let norm = *model.normalizer();
    let mut worst = 0.0f64;
    for step in 0..5 {
        let inputs: Vec<FollowerInput> = (0..n)
            .map(|j| {
                let s = (j * 7 + step * 13) as f64;
                FollowerInput {
                    speed: MetresPerSecond(2.0 + (s * 0.37).sin().abs() * 20.0),
                    leader_speed: MetresPerSecond(2.0 + (s * 0.11).cos().abs() * 20.0),
                    spacing: Metres(5.0 + (s * 0.05).sin().abs() * 60.0),
                    leader_length: Metres(4.5),
                }
            })
            .collect();
        let z: Vec<f32> = inputs
            .iter()
            .flat_map(|i| {
                norm.normalize([
                    i.speed.get() as f32,
                    i.delta_v().get() as f32,
                    i.spacing.get() as f32,
                ])
            })
            .collect();
        let (out, next) = net.step(
            Tensor::from_data(TensorData::new(z, [n, 3]), &device),
            state,
        );
        state = next;
        let burn_a: Vec<f32> = platoon_train::net::values(out);
        model.step(&inputs, &mut fast_state, &mut acc);
        for (b, f) in burn_a.iter().zip(&acc) {
            let a = f64::from(norm.accel_mean + norm.accel_std * b);
            worst = worst.max((a - f.get()).abs());
        }
    }
    assert!(
        worst <= 1e-5,
        "inference step and training step differ by {worst} m/s²"
    );
}

fn small_config(seed: u64, backend: Backend) -> TrainConfig {
    TrainConfig {
        epochs: 3,
        batch_size: 8,
        seed,
        backend,
        learning_rate: 3e-3,
        ..TrainConfig::new(Variant::IntLstm)
    }
}

/// Same seed and backend → the same weights, bit for bit; another seed → other weights.
#[test]
fn training_is_deterministic_for_a_seed() {
    let ws = windows(24);
    for backend in Backend::ALL {
        let a = train(&small_config(5, backend), &ws[..16], &ws[16..], &mut |_| {}).unwrap();
        let b = train(&small_config(5, backend), &ws[..16], &ws[16..], &mut |_| {}).unwrap();
        let c = train(&small_config(6, backend), &ws[..16], &ws[16..], &mut |_| {}).unwrap();
        assert_eq!(
            a.weights, b.weights,
            "{backend:?}: same seed, different weights"
        );
        assert_eq!(
            a.log.iter().map(|e| e.train_loss).collect::<Vec<_>>(),
            b.log.iter().map(|e| e.train_loss).collect::<Vec<_>>()
        );
        assert_ne!(
            a.weights, c.weights,
            "{backend:?}: the seed changes nothing"
        );
    }
}

/// The CI smoke training: a few epochs on a few real windows, and the training loss falls.
#[test]
fn smoke_training_loss_falls() {
    let ws = windows(40);
    // Free-running (ε = 0): the loss is the closed-loop position error, large at first.
    let cfg = TrainConfig {
        epochs: 6,
        schedule: platoon_train::Schedule::AlwaysGenerated,
        ..small_config(1, Backend::Flex)
    };
    let t = train(&cfg, &ws[..32], &ws[32..], &mut |_| {}).unwrap();
    let first = t.log.first().unwrap().train_loss;
    let last = t.log.last().unwrap().train_loss;
    assert!(last < first * 0.8, "loss {first} → {last} did not fall");
    assert!(
        t.log.iter().all(|e| e.val_mae_m.is_finite()),
        "validation ran every epoch"
    );
}

/// weights → checkpoint → weights is bit-identical, and so are the outputs; and the burn network
/// rebuilt from exported weights computes exactly what the original did.
#[test]
fn checkpoint_round_trip_is_bit_identical() {
    let ws = windows(20);
    let t = train(
        &small_config(2, Backend::Flex),
        &ws[..16],
        &ws[16..],
        &mut |_| {},
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let ck = platoon_model::Checkpoint::new(
        "int-lstm",
        Seconds(0.5),
        t.norm,
        t.weights.clone(),
        serde_json::json!({"test": true}),
    );
    platoon_model::checkpoint::save(dir.path(), &ck).unwrap();
    let loaded = platoon_model::checkpoint::load(dir.path()).unwrap();
    assert_eq!(loaded.weights, t.weights);
    assert_eq!(loaded.normalizer, t.norm);
    let m1 = LstmModel::new("a", Seconds(0.5), t.norm, t.weights.clone()).unwrap();
    let m2 = loaded.into_model().unwrap();
    let g1 = generate(
        &m1,
        &ws,
        GenerationOptions {
            default_length: Metres(4.7),
        },
    )
    .unwrap();
    let g2 = generate(
        &m2,
        &ws,
        GenerationOptions {
            default_length: Metres(4.7),
        },
    )
    .unwrap();
    assert_eq!(g1, g2, "reloaded model generates other trajectories");

    let device = Backend::Flex.device();
    let net = LstmNet::from_weights(&t.weights, &device);
    assert_eq!(
        net.to_weights(),
        t.weights,
        "burn ↔ weights conversion is lossless"
    );
    let _ = net.valid();
}

/// Scheduled sampling's draws follow ε: about ε of the mask is ones.
#[test]
fn bernoulli_mask_follows_epsilon() {
    let mut rng = platoon_core::rng::SplitMix64::new(9);
    let m = bernoulli_mask([50, 4, 40], 0.3, &mut rng, &Backend::Flex.device());
    let v = platoon_train::net::values(m);
    let frac = v.iter().sum::<f32>() / v.len() as f32;
    assert!(
        (frac - 0.3).abs() < 0.03,
        "fraction of actual states {frac}"
    );
}

/// The shipped checkpoint's training record reads as the typed `TrainingRecord<TrainConfig>`
/// and writes back to the very JSON it came from (no field lost or renamed).
#[test]
fn shipped_training_record_is_typed_without_loss() {
    let dir = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/int-lstm"
    ));
    let ck = platoon_model::checkpoint::load(&dir).expect("the shipped checkpoint loads");
    let r = ck
        .training_record::<TrainConfig>()
        .expect("its record has the trainer's shape");
    assert_eq!(r.config.variant, Variant::IntLstm);
    assert_eq!(r.split, "i80-lane2");
    assert_eq!(serde_json::to_value(&r).unwrap(), ck.training);
}

/// A residual on IDM (`TrainConfig::base`): the training forward pass at ε = 0 is offline
/// generation with the inference model carrying the same base; with the head at zero the
/// model is its base IDM exactly (plus the normaliser's mean acceleration, a constant); and its
/// training loss falls.
#[test]
fn residual_on_idm_is_generation_and_starts_at_its_base() {
    let ws = windows(24);
    let base = platoon_core::IdmParams::PAPER;
    let opts = GenerationOptions {
        default_length: Metres(4.7),
    };
    let device = Backend::Flex.device();
    let refs: Vec<&PlatoonWindow> = ws[..8].iter().collect();
    let batch = RolloutBatch::new(&refs, &device);
    // A bound small enough that a random head's answers hit it.
    for (zero_head, bound) in [(false, None), (true, None), (false, Some(0.02))] {
        device.seed(13);
        let mut net = LstmNet::new(&[10, 10, 5], &device);
        if zero_head {
            net = net.with_zero_head();
        }
        let norm = normalizer(&ws);
        let model = LstmModel::new("residual", Seconds(0.5), norm, net.to_weights())
            .unwrap()
            .with_base(Some(base))
            .with_residual_bound(bound);
        let (x, [_, f, t]) = positions(rollout(
            &net,
            &batch,
            ones_or_zeros(&ws[..8], 0.0),
            true,
            &norm,
            0.5,
            Some(&base),
            bound.map(|b| b as f32),
        ));
        let generated = generate(&model, &ws[..8], opts).unwrap();
        let worst = worst_position_gap(&ws, &generated, &x, f, t);
        assert!(
            worst < 1e-3,
            "zero head {zero_head}, bound {bound:?}: training forward and generation differ by {worst} m"
        );
        if let Some(b) = bound {
            // Never further than the bound from the base IDM, step by step.
            let inputs: Vec<FollowerInput> = platoon_core::drive::window_inputs(&ws[0]).collect();
            let mut state = vec![0.0f32; inputs.len() * model.state_len()];
            let mut acc = vec![MetresPerSecondSquared::ZERO; inputs.len()];
            model.step(&inputs, &mut state, &mut acc);
            let off: Vec<f64> = acc
                .iter()
                .zip(&inputs)
                .map(|(a, inp)| (a.get() - base.acceleration(inp).get()).abs())
                .collect();
            assert!(off.iter().all(|d| *d <= b + 1e-9), "{off:?} beyond ±{b}");
            assert!(
                off.iter().any(|d| *d > 0.5 * b),
                "the bound was never approached: {off:?}"
            );
        }
        if zero_head {
            // Step by step: the model's answer is the base IDM's plus the mean acceleration.
            let inputs: Vec<FollowerInput> = platoon_core::drive::window_inputs(&ws[0]).collect();
            let mut state = vec![0.0f32; inputs.len() * model.state_len()];
            let mut acc = vec![MetresPerSecondSquared::ZERO; inputs.len()];
            model.step(&inputs, &mut state, &mut acc);
            for (a, inp) in acc.iter().zip(&inputs) {
                let want = base.acceleration(inp).get() + f64::from(norm.accel_mean);
                assert!((a.get() - want).abs() < 1e-6, "{} against {want}", a.get());
            }
        }
    }
    // Free-running training from the base: the loss falls.
    let cfg = TrainConfig {
        base: Some(base),
        epochs: 6,
        schedule: platoon_train::Schedule::AlwaysGenerated,
        ..small_config(3, Backend::Flex)
    };
    let trained = train(&cfg, &ws[..16], &ws[16..], &mut |_| {}).unwrap();
    let (first, last) = (trained.log[0].train_loss, trained.log[5].train_loss);
    assert!(last < first, "loss {first} → {last} did not fall");
}

/// A residual bound that is no positive number, or one without a base to bound a residual on,
/// is refused before any training, saying why.
#[test]
fn a_residual_bound_needs_a_base_and_a_positive_value() {
    let ws = windows(4);
    for (base, bound, says) in [
        (Some(platoon_core::IdmParams::PAPER), -1.0, "positive"),
        (Some(platoon_core::IdmParams::PAPER), f64::NAN, "positive"),
        (None, 1.0, "needs a base"),
    ] {
        let cfg = TrainConfig {
            base,
            residual_bound: Some(bound),
            ..small_config(1, Backend::Flex)
        };
        let err = train(&cfg, &ws[..2], &ws[2..], &mut |_| {})
            .unwrap_err()
            .to_string();
        assert!(err.contains(says), "{bound}: {err}");
    }
}
