//! Models survive a save/load round trip exactly, and hostile files are rejected.

use cgmr_core::CoreError;
use cgmr_data::Demonstration;
use cgmr_sim::{CgmrConfig, CgmrModel, RolloutConfig, SimError};

fn demos() -> Vec<Demonstration> {
    (0..3)
        .map(|i| {
            let times: Vec<f64> = (0..150).map(|j| j as f64 * 0.02).collect();
            let positions = times
                .iter()
                .flat_map(|t| {
                    let s = (-1.2 * t).exp();
                    [
                        30.0 * s * (1.0 + 0.05 * i as f64),
                        20.0 * s * (3.0 * t).sin(),
                    ]
                })
                .collect();
            Demonstration::from_positions(times, positions, 2).unwrap()
        })
        .collect()
}

fn model() -> CgmrModel {
    let config = CgmrConfig::builder()
        .components(1..=5)
        .stall_detection(Some(0.05))
        .build()
        .unwrap();
    config.learn(&demos()).unwrap().0
}

#[test]
fn round_trip_gives_the_same_rollout() {
    let model = model();
    let dir = std::env::temp_dir().join(format!("cgmr-sim-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.cgmr");
    model.save(&path).unwrap();
    let loaded = CgmrModel::load(&path).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(loaded, model);
    let config = RolloutConfig::default();
    for start in [[30.0, 0.0], [-50.0, 80.0]] {
        let a = model.rollout(&start, &config).unwrap();
        let b = loaded.rollout(&start, &config).unwrap();
        assert_eq!(a, b, "rollouts differ after a round trip");
        assert!(a.trajectory.converged());
    }
    // A moved target survives too.
    let moved = model.with_target(vec![-25.0, 25.0]).unwrap();
    let back = CgmrModel::from_bytes(&moved.to_bytes().unwrap()).unwrap();
    assert_eq!(back.target(), &[-25.0, 25.0]);
    assert!(
        back.rollout(&[30.0, 0.0], &config)
            .unwrap()
            .trajectory
            .converged()
    );
}

#[test]
fn corrupt_model_bytes_are_typed_errors() {
    let bytes = model().to_bytes().unwrap();
    // Truncation anywhere.
    for cut in (0..bytes.len()).step_by(7) {
        assert!(
            CgmrModel::from_bytes(&bytes[..cut]).is_err(),
            "cut at {cut} accepted"
        );
    }
    // A trailing byte.
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(matches!(
        CgmrModel::from_bytes(&longer),
        Err(SimError::Gmm(_))
    ));
    // Flipped bytes never panic; whatever decodes is a valid, stabilised model.
    let config = RolloutConfig::default();
    for i in (0..bytes.len()).step_by(3) {
        let mut flipped = bytes.clone();
        flipped[i] ^= 0xA5;
        if let Ok(m) = CgmrModel::from_bytes(&flipped) {
            assert!(m.certified_rate() > 0.0);
            let r = m.rollout(&[30.0, 0.0], &config).unwrap();
            assert!(r.trajectory.positions().iter().all(|v| v.is_finite()));
        }
    }
    // Another model kind is refused.
    let mixture = model().gmr().mixture().clone();
    let other = cgmr_gmm::io::to_bytes(&mixture, cgmr_gmm::ModelKind::MIXTURE).unwrap();
    assert!(CgmrModel::from_bytes(&other).is_err());
}

#[test]
fn learning_rejects_bad_input() {
    assert!(matches!(
        CgmrConfig::builder().build().unwrap().learn(&[]),
        Err(SimError::NoDemonstrations)
    ));
    let d2 = demos();
    let d3 = Demonstration::from_positions(vec![0.0, 1.0], vec![0.0; 6], 3).unwrap();
    let mixed = vec![d2[0].clone(), d3];
    assert!(matches!(
        CgmrConfig::builder().build().unwrap().learn(&mixed),
        Err(SimError::DemonstrationDimension {
            index: 1,
            actual: 3,
            expected: 2
        })
    ));
    // More components than samples: a typed error from the mixture crate.
    let short =
        Demonstration::from_positions(vec![0.0, 1.0, 2.0], vec![3.0, 1.0, 2.0, 1.0, 0.0, 0.0], 2)
            .unwrap();
    assert!(matches!(
        CgmrConfig::builder()
            .components(1..=15)
            .build()
            .unwrap()
            .learn(&[short]),
        Err(SimError::Gmm(_))
    ));
    for bad in [
        CgmrConfig::builder().alpha(0.0).build(),
        CgmrConfig::builder().gamma(-1.0).build(),
        CgmrConfig::builder().subsample(0).build(),
        CgmrConfig::builder().components(0..=3).build(),
        CgmrConfig::builder().t_max_factor(f64::NAN).build(),
        CgmrConfig::builder()
            .target(Some(vec![f64::NAN, 0.0]))
            .build(),
    ] {
        assert!(bad.is_err());
    }
    let model = model();
    assert!(matches!(
        model.rollout(&[1.0, f64::INFINITY], &RolloutConfig::default()),
        Err(SimError::Core(CoreError::NonFinite {
            what: "start",
            index: 1
        }))
    ));
    assert!(matches!(
        model.rollout(&[1.0], &RolloutConfig::default()),
        Err(SimError::Core(CoreError::DimensionMismatch {
            what: "start",
            ..
        }))
    ));
    assert!(model.with_target(vec![0.0, 0.0, 0.0]).is_err());
}
