//! Checkpoints: round trip, determinism, and one precise error per way a checkpoint can be bad.

use platoon_core::{CarFollowingModel, MetresPerSecondSquared, Seconds};
use platoon_model::bench::bench_inputs;
use platoon_model::{
    Checkpoint, CheckpointError, LstmModel, LstmWeights, META_FILE, ModelError, Normalizer,
    PAPER_HIDDEN, WEIGHTS_FILE, load, load_for_dt, load_model, save,
};
use serde_json::{Value, json};
use std::path::Path;

fn checkpoint(hidden: &[usize]) -> Checkpoint {
    Checkpoint::new(
        "int-lstm",
        Seconds(0.5),
        Normalizer {
            mean: [11.3, -0.1, 21.7],
            std: [5.9, 1.3, 9.1],
            accel_mean: 0.01,
            accel_std: 0.83,
        },
        LstmWeights::random(hidden, 77),
        json!({
            "variant": "int",
            "schedule": {"kind": "inverse_sigmoid", "k": 10.0},
            "epochs": 40,
            "seed": 7,
            "losses": [1.5, 0.9, 0.1],
            "command": "platoon train --variant int",
        }),
    )
}

fn read_json(dir: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(dir.join(META_FILE)).unwrap()).unwrap()
}

fn write_json(dir: &Path, v: &Value) {
    std::fs::write(
        dir.join(META_FILE),
        serde_json::to_string_pretty(v).unwrap(),
    )
    .unwrap();
}

fn bits(w: &LstmWeights) -> Vec<u32> {
    w.layers
        .iter()
        .flat_map(|l| l.w_x.iter().chain(&l.w_h).chain(&l.b))
        .chain(&w.head_w)
        .chain([&w.head_b])
        .map(|x| x.to_bits())
        .collect()
}

#[test]
fn round_trip_is_bit_identical() {
    let dir = tempfile::tempdir().unwrap();
    let ck = checkpoint(&PAPER_HIDDEN);
    let hash = save(dir.path(), &ck).unwrap();
    assert_eq!(hash.len(), 64);
    assert!(hash.bytes().all(|b| b.is_ascii_hexdigit()));

    let back = load(dir.path()).unwrap();
    assert_eq!(back.content_hash.as_deref(), Some(hash.as_str()));
    assert_eq!(bits(&back.weights), bits(&ck.weights));
    assert_eq!(
        Checkpoint {
            content_hash: None,
            ..back.clone()
        },
        ck
    );

    // Outputs of the reloaded model equal the original's bit for bit, over carried steps.
    let original = LstmModel::new(&ck.name, ck.dt, ck.normalizer, ck.weights.clone()).unwrap();
    let reloaded = back.into_model().unwrap();
    assert_eq!(reloaded.content_hash(), Some(hash.as_str()));
    assert_eq!(reloaded.training()["epochs"], 40);
    assert_eq!(reloaded.name(), "int-lstm");
    let n = 11;
    let inputs = bench_inputs(n, 5);
    let s = original.state_len();
    let (mut s1, mut s2) = (vec![0.0f32; n * s], vec![0.0f32; n * s]);
    let (mut a1, mut a2) = (
        vec![MetresPerSecondSquared::ZERO; n],
        vec![MetresPerSecondSquared::ZERO; n],
    );
    for _ in 0..4 {
        original.step(&inputs, &mut s1, &mut a1);
        reloaded.step(&inputs, &mut s2, &mut a2);
        assert!(
            a1.iter()
                .zip(&a2)
                .all(|(x, y)| x.0.to_bits() == y.0.to_bits())
        );
        assert!(s1.iter().zip(&s2).all(|(x, y)| x.to_bits() == y.to_bits()));
    }

    // The description is readable and complete.
    let meta = read_json(dir.path());
    assert_eq!(meta["format"], 1);
    assert_eq!(meta["name"], "int-lstm");
    assert_eq!(meta["dt_s"], 0.5);
    assert_eq!(meta["inputs"], json!(["v_mps", "delta_v_mps", "spacing_m"]));
    assert_eq!(meta["output"], "accel_mps2");
    assert_eq!(meta["hidden"], json!([10, 10, 5]));
    assert_eq!(meta["normalizer"]["std"], json!([5.9, 1.3, 9.1]));
    assert_eq!(meta["training"]["variant"], "int");
    assert_eq!(meta["content_hash"], hash.as_str());

    // Saving leaves only the two files behind (no temporary files).
    let mut names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, vec![META_FILE, WEIGHTS_FILE]);
}

#[test]
fn saving_is_deterministic_and_overwrites() {
    let (d1, d2) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let ck = checkpoint(&PAPER_HIDDEN);
    let sub = d1.path().join("models/int-lstm"); // created on demand
    let h1 = save(&sub, &ck).unwrap();
    let h2 = save(d2.path(), &ck).unwrap();
    assert_eq!(h1, h2);
    for f in [WEIGHTS_FILE, META_FILE] {
        assert_eq!(
            std::fs::read(sub.join(f)).unwrap(),
            std::fs::read(d2.path().join(f)).unwrap()
        );
    }
    // Overwriting with another model replaces both files.
    let other = checkpoint(&[4, 3]);
    let h3 = save(&sub, &other).unwrap();
    assert_ne!(h3, h1);
    assert_eq!(load(&sub).unwrap().weights.hidden(), vec![4, 3]);
}

#[test]
fn reformatted_json_still_loads() {
    let dir = tempfile::tempdir().unwrap();
    let hash = save(dir.path(), &checkpoint(&PAPER_HIDDEN)).unwrap();
    // Compact, and keys in another order: the canonical form, hence the hash, is the same.
    let meta = read_json(dir.path());
    let Value::Object(m) = meta else { panic!() };
    let mut text = String::from("{");
    for (i, (k, v)) in m.iter().rev().enumerate() {
        if i > 0 {
            text.push(',');
        }
        text.push_str(&format!("{}:{}", Value::String(k.clone()), v));
    }
    text.push('}');
    std::fs::write(dir.path().join(META_FILE), text).unwrap();
    assert_eq!(
        load(dir.path()).unwrap().content_hash.as_deref(),
        Some(hash.as_str())
    );
}

#[test]
fn tampered_weights_are_detected() {
    let dir = tempfile::tempdir().unwrap();
    save(dir.path(), &checkpoint(&PAPER_HIDDEN)).unwrap();
    let path = dir.path().join(WEIGHTS_FILE);
    let mut bytes = std::fs::read(&path).unwrap();
    let last = bytes.len() - 7; // inside the tensor data
    bytes[last] ^= 0x01;
    std::fs::write(&path, bytes).unwrap();
    let err = load(dir.path()).unwrap_err();
    assert!(matches!(err, CheckpointError::HashMismatch { .. }), "{err}");
    assert!(
        err.to_string()
            .contains("content hash mismatch: the weights or model.json were changed after saving"),
        "{err}"
    );
}

#[test]
fn tampered_json_is_detected() {
    let dir = tempfile::tempdir().unwrap();
    save(dir.path(), &checkpoint(&PAPER_HIDDEN)).unwrap();
    for (field, value) in [
        ("name", json!("other")),
        ("dt_s", json!(0.25)),
        ("training", json!({"epochs": 41})),
    ] {
        let mut meta = read_json(dir.path());
        let keep = meta.clone();
        meta[field] = value;
        write_json(dir.path(), &meta);
        let err = load(dir.path()).unwrap_err();
        assert!(
            matches!(err, CheckpointError::HashMismatch { .. }),
            "{field}: {err}"
        );
        write_json(dir.path(), &keep);
    }
    let mut meta = read_json(dir.path());
    meta["normalizer"]["mean"][0] = json!(11.4);
    write_json(dir.path(), &meta);
    assert!(matches!(
        load(dir.path()).unwrap_err(),
        CheckpointError::HashMismatch { .. }
    ));
}

#[test]
fn shapes_must_match_hidden() {
    let dir = tempfile::tempdir().unwrap();
    // Weights of a 10-8-5 model under a model.json that says 10-10-5.
    save(dir.path(), &checkpoint(&[10, 8, 5])).unwrap();
    let mut meta = read_json(dir.path());
    meta["hidden"] = json!([10, 10, 5]);
    write_json(dir.path(), &meta);
    let err = load(dir.path()).unwrap_err();
    assert!(matches!(err, CheckpointError::Tensors { .. }), "{err}");
    assert!(
        err.to_string().ends_with(
            "model.json says hidden [10, 10, 5] but weights.safetensors has layers.1.w_x of \
             shape [32, 10] (expected [40, 10])"
        ),
        "{err}"
    );

    // One layer fewer in model.json: the third layer's tensors are extra.
    meta["hidden"] = json!([10, 8]);
    write_json(dir.path(), &meta);
    let err = load(dir.path()).unwrap_err().to_string();
    assert!(err.contains("has tensor layers.2.b"), "{err}");

    // One layer more: a tensor is missing.
    meta["hidden"] = json!([10, 8, 5, 2]);
    write_json(dir.path(), &meta);
    let err = load(dir.path()).unwrap_err().to_string();
    assert!(err.contains("has no tensor"), "{err}");
}

#[test]
fn bad_tensor_files_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    save(dir.path(), &checkpoint(&[2])).unwrap();
    let meta = read_json(dir.path());
    // Not a safetensors file at all.
    std::fs::write(dir.path().join(WEIGHTS_FILE), b"not a tensor file").unwrap();
    let err = load(dir.path()).unwrap_err();
    assert!(matches!(err, CheckpointError::Safetensors { .. }), "{err}");
    assert!(err.to_string().contains("weights.safetensors"), "{err}");

    // Right names and shapes, wrong dtype.
    let f64s = [0u8; 8 * 8 * 3];
    let tensors = [
        ("layers.0.w_x", vec![8usize, 3], 8 * 3),
        ("layers.0.w_h", vec![8, 2], 8 * 2),
        ("layers.0.b", vec![8], 8),
        ("head.w", vec![2], 2),
        ("head.b", vec![1], 1),
    ];
    let views: Vec<_> = tensors
        .iter()
        .map(|(n, shape, len)| {
            (
                *n,
                safetensors::tensor::TensorView::new(
                    safetensors::Dtype::F64,
                    shape.clone(),
                    &f64s[..len * 8],
                )
                .unwrap(),
            )
        })
        .collect();
    std::fs::write(
        dir.path().join(WEIGHTS_FILE),
        safetensors::serialize(views, None).unwrap(),
    )
    .unwrap();
    write_json(dir.path(), &meta);
    let err = load(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("is F64; the checkpoint format stores F32"),
        "{err}"
    );
}

#[test]
fn missing_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    save(dir.path(), &checkpoint(&[3])).unwrap();
    std::fs::remove_file(dir.path().join(WEIGHTS_FILE)).unwrap();
    let err = load(dir.path()).unwrap_err();
    assert!(
        matches!(
            err,
            CheckpointError::MissingFile {
                file: WEIGHTS_FILE,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().ends_with("has no weights.safetensors"));

    save(dir.path(), &checkpoint(&[3])).unwrap();
    std::fs::remove_file(dir.path().join(META_FILE)).unwrap();
    assert!(matches!(
        load(dir.path()).unwrap_err(),
        CheckpointError::MissingFile {
            file: META_FILE,
            ..
        }
    ));

    let err = load(dir.path().join("nowhere")).unwrap_err();
    assert!(matches!(err, CheckpointError::NoDirectory { .. }), "{err}");
}

#[test]
fn json_problems_are_precise() {
    let dir = tempfile::tempdir().unwrap();
    save(dir.path(), &checkpoint(&[3])).unwrap();
    let good = read_json(dir.path());

    let mut meta = good.clone();
    meta["format"] = json!(2);
    write_json(dir.path(), &meta);
    let err = load(dir.path()).unwrap_err();
    assert!(
        matches!(err, CheckpointError::UnknownFormat { .. }),
        "{err}"
    );
    assert!(
        err.to_string()
            .ends_with("format 2 is not a checkpoint format this build reads (it reads format 1)"),
        "{err}"
    );

    for field in ["format", "hidden", "training", "content_hash", "normalizer"] {
        let mut meta = good.clone();
        meta.as_object_mut().unwrap().remove(field);
        write_json(dir.path(), &meta);
        let err = load(dir.path()).unwrap_err();
        assert!(
            err.to_string()
                .ends_with(&format!("model.json: missing field `{field}`")),
            "{field}: {err}"
        );
    }

    let mut meta = good.clone();
    meta["inputs"] = json!(["v_mps", "spacing_m", "delta_v_mps"]);
    write_json(dir.path(), &meta);
    let err = load(dir.path()).unwrap_err();
    assert!(matches!(err, CheckpointError::Invalid { .. }), "{err}");
    assert!(err.to_string().contains("inputs are"), "{err}");

    let mut meta = good.clone();
    meta["hidden"] = json!("ten");
    write_json(dir.path(), &meta);
    let err = load(dir.path()).unwrap_err();
    assert!(matches!(err, CheckpointError::Json { .. }), "{err}");

    let mut meta = good.clone();
    meta["surprise"] = json!(1);
    write_json(dir.path(), &meta);
    let err = load(dir.path()).unwrap_err().to_string();
    assert!(err.contains("unknown field `surprise`"), "{err}");

    std::fs::write(dir.path().join(META_FILE), "{ not json").unwrap();
    let err = load(dir.path()).unwrap_err().to_string();
    assert!(err.contains("model.json: not valid JSON"), "{err}");

    write_json(dir.path(), &good);
    load(dir.path()).unwrap();
}

#[test]
fn dt_is_checked_on_request() {
    let dir = tempfile::tempdir().unwrap();
    save(dir.path(), &checkpoint(&[3])).unwrap();
    let m = load_for_dt(dir.path(), Seconds(0.5)).unwrap();
    assert_eq!(m.dt(), Some(Seconds(0.5)));
    let err = load_for_dt(dir.path(), Seconds(0.1)).unwrap_err();
    assert!(matches!(
        err,
        CheckpointError::Model {
            source: ModelError::DtMismatch { .. },
            ..
        }
    ));
    assert!(
        err.to_string().ends_with(
            "model int-lstm was trained at dt = 0.5 s and cannot be stepped at dt = 0.1 s"
        ),
        "{err}"
    );
    assert!(load_model(dir.path()).is_ok());
}

#[test]
fn invalid_checkpoints_are_not_saved() {
    let dir = tempfile::tempdir().unwrap();
    let mut ck = checkpoint(&[3]);
    ck.weights.layers[0].b.pop();
    let err = save(dir.path(), &ck).unwrap_err();
    assert!(err.to_string().contains("layers.0.b"), "{err}");
    let mut ck = checkpoint(&[3]);
    ck.normalizer.std[1] = 0.0;
    assert!(save(dir.path(), &ck).is_err());
    let mut ck = checkpoint(&[3]);
    ck.dt = Seconds(f64::NAN);
    assert!(save(dir.path(), &ck).is_err());
    assert!(!dir.path().join(META_FILE).exists());
}

/// A residual checkpoint (`base`): the IDM survives the round trip, the model answers the
/// network's acceleration plus that IDM's (fast and reference step alike), removing or changing
/// the base breaks the hash, and a base that is no IDM is refused naming its field.
#[test]
fn residual_checkpoints_add_their_base_idm() {
    use platoon_core::IdmParams;
    let dir = tempfile::tempdir().unwrap();
    let base = IdmParams {
        accel: platoon_core::MetresPerSecondSquared(0.9),
        ..IdmParams::PAPER
    };
    let ck = checkpoint(&PAPER_HIDDEN).with_base(base);
    save(dir.path(), &ck).unwrap();
    assert_eq!(read_json(dir.path())["base"]["accel"], 0.9);
    let back = load(dir.path()).unwrap();
    assert_eq!(back.base, Some(base));
    let residual = back.into_model().unwrap();
    assert_eq!(residual.base(), Some(&base));
    let alone = LstmModel::new(&ck.name, ck.dt, ck.normalizer, ck.weights.clone()).unwrap();
    assert_eq!(alone.base(), None);

    let n = 13;
    let inputs = bench_inputs(n, 9);
    let s = alone.state_len();
    let (mut s1, mut s2, mut s3) = (
        vec![0.0f32; n * s],
        vec![0.0f32; n * s],
        vec![0.0f32; n * s],
    );
    let zero = || vec![MetresPerSecondSquared::ZERO; n];
    let (mut a1, mut a2, mut a3) = (zero(), zero(), zero());
    for _ in 0..3 {
        alone.step(&inputs, &mut s1, &mut a1);
        residual.step(&inputs, &mut s2, &mut a2);
        residual.step_reference(&inputs, &mut s3, &mut a3);
        // The carried state is the network's alone: the base adds to the answer only.
        assert_eq!(s1, s2);
        for k in 0..n {
            let want = a1[k].get() + base.acceleration(&inputs[k]).get();
            assert!((a2[k].get() - want).abs() < 1e-9, "fast step, vehicle {k}");
            assert!(
                (a3[k].get() - want).abs() < 1e-4,
                "reference step, vehicle {k}"
            );
        }
    }

    let keep = read_json(dir.path());
    for edit in ["remove", "change"] {
        let mut meta = keep.clone();
        if edit == "remove" {
            meta.as_object_mut().unwrap().remove("base");
        } else {
            meta["base"]["time_headway"] = json!(1.2);
        }
        write_json(dir.path(), &meta);
        let err = load(dir.path()).unwrap_err();
        assert!(
            matches!(err, CheckpointError::HashMismatch { .. }),
            "{edit}: {err}"
        );
    }
    for (field, value) in [("accel", json!(-1.0)), ("min_gap", json!(-0.5))] {
        let mut meta = keep.clone();
        meta["base"][field] = value;
        write_json(dir.path(), &meta);
        let err = load(dir.path()).unwrap_err().to_string();
        assert!(err.contains(&format!("base.{field}")), "{field}: {err}");
        assert!(err.contains(META_FILE), "{field}: {err}");
    }
}

/// The card's `scaled_below_accel_mps2` of a residual model.
fn card_scale(model: &platoon_model::LstmModel) -> Option<f64> {
    use platoon_core::CarFollowingModel;
    model
        .card()
        .residual
        .and_then(|r| r.scaled_below_accel_mps2)
}

/// A bounded residual on the vehicle's own IDM (`residual_bound`, `drop_in_base: "vehicle"`):
/// both survive the round trip; offline the model stays within the bound of its trained base;
/// in a drop-in step the same residual is added to each vehicle's own IDM instead, scaled by
/// the vehicle's accel over the base's where that is lower (and the card says so); a model
/// without a vehicle base ignores the vehicles; bad values are refused naming their field.
#[test]
fn bounded_residuals_on_the_vehicles_own_idm() {
    use platoon_core::drive::VehicleLimits;
    use platoon_core::{IdmParams, Metres, MetresPerSecond, Seconds as S};
    use platoon_model::DropInBase;
    let dir = tempfile::tempdir().unwrap();
    let base = IdmParams::PAPER;
    let bound = 0.2;
    let mut ck = checkpoint(&PAPER_HIDDEN).with_base(base);
    ck.residual_bound = Some(bound);
    ck.drop_in_base = DropInBase::Vehicle;
    save(dir.path(), &ck).unwrap();
    let json = read_json(dir.path());
    assert_eq!(json["residual_bound"], bound);
    assert_eq!(json["drop_in_base"], "vehicle");
    let back = load(dir.path()).unwrap();
    assert_eq!(
        (back.residual_bound, back.drop_in_base),
        (Some(bound), DropInBase::Vehicle)
    );
    let model = back.into_model().unwrap();
    assert!(model.vehicle_base());
    assert_eq!(model.residual_bound(), Some(bound));

    // SUMO's default passenger car on a 13.89 m/s street: not the trained base, and more able
    // than it (its residual is not scaled); every other vehicle a truck with 0.8 m/s² (scaled
    // by 0.8 / 1.4).
    let car = VehicleLimits {
        allowed_speed: MetresPerSecond(13.89),
        accel: MetresPerSecondSquared(2.6),
        decel: MetresPerSecondSquared(4.5),
        emergency_decel: MetresPerSecondSquared(9.0),
        min_gap: Metres(2.5),
        time_headway: S(1.0),
    };
    let truck = VehicleLimits {
        accel: MetresPerSecondSquared(0.8),
        decel: MetresPerSecondSquared(4.0),
        time_headway: S(1.5),
        ..car
    };
    assert_eq!(card_scale(&model), Some(base.accel.get()));
    let n = 13;
    let inputs = bench_inputs(n, 9);
    let limits: Vec<_> = (0..n)
        .map(|k| if k % 2 == 0 { car } else { truck })
        .collect();
    let s = model.state_len();
    let (mut s1, mut s2) = (vec![0.0f32; n * s], vec![0.0f32; n * s]);
    let zero = || vec![MetresPerSecondSquared::ZERO; n];
    let (mut offline, mut drop_in) = (zero(), zero());
    let mut hit = 0;
    for _ in 0..3 {
        model.step(&inputs, &mut s1, &mut offline);
        model.step_vehicles(&inputs, &limits, &mut s2, &mut drop_in);
        assert_eq!(s1, s2, "the state is the network's, whatever the base");
        for k in 0..n {
            let residual = offline[k].get() - base.acceleration(&inputs[k]).get();
            assert!(residual.abs() <= bound + 1e-9, "vehicle {k}: {residual}");
            hit += usize::from(residual.abs() > 0.5 * bound);
            // The vType's accel, decel, minGap and tau; the trained base's desired speed.
            let v = limits[k];
            let own = IdmParams {
                accel: v.accel,
                decel: v.decel,
                min_gap: v.min_gap,
                time_headway: v.time_headway,
                ..base
            };
            let scale = if k % 2 == 0 { 1.0 } else { 0.8 / 1.4 };
            let want = own.acceleration(&inputs[k]).get() + scale * residual;
            assert!((drop_in[k].get() - want).abs() < 1e-9, "vehicle {k}");
        }
    }
    assert!(
        hit > 0,
        "the bound was never approached: the test shows nothing"
    );

    // Trained base (the default): a drop-in step is the offline step.
    let trained = Checkpoint {
        drop_in_base: DropInBase::Trained,
        ..ck.clone()
    }
    .into_model()
    .unwrap();
    let (mut s1, mut s2) = (vec![0.0f32; n * s], vec![0.0f32; n * s]);
    trained.step(&inputs, &mut s1, &mut offline);
    trained.step_vehicles(&inputs, &limits, &mut s2, &mut drop_in);
    assert_eq!(offline, drop_in);
    assert_eq!(
        card_scale(&trained),
        None,
        "the trained base is never scaled"
    );

    let keep = read_json(dir.path());
    for (field, value, says) in [
        ("residual_bound", json!(-1.0), "residual_bound"),
        ("residual_bound", json!(0.0), "residual_bound"),
        ("drop_in_base", json!("sumo"), "drop_in_base"),
    ] {
        let mut meta = keep.clone();
        meta[field] = value;
        write_json(dir.path(), &meta);
        let err = load(dir.path()).unwrap_err().to_string();
        assert!(err.contains(says), "{field}: {err}");
        assert!(err.contains(META_FILE), "{field}: {err}");
    }
    let mut meta = keep.clone();
    meta.as_object_mut().unwrap().remove("base");
    write_json(dir.path(), &meta);
    let err = load(dir.path()).unwrap_err().to_string();
    assert!(err.contains("without base"), "{err}");
}
