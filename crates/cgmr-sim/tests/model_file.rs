//! Models survive a save/load round trip exactly; hostile files are rejected with typed
//! errors, and a mutated file that loads is a model whose rollouts converge.

use std::time::{Duration, Instant};

use cgmr_core::{CoreError, RolloutConfig};
use cgmr_data::Demonstration;
use cgmr_data::synthetic::{Shape, SyntheticConfig};
use cgmr_gmm::GmmError;
use cgmr_region::RegionError;
use cgmr_sim::{CgmrConfig, CgmrModel, SimError};

#[global_allocator]
static GLOBAL: cgmr_testkit::CountingAllocator = cgmr_testkit::CountingAllocator;

fn demos() -> Vec<Demonstration> {
    SyntheticConfig::builder()
        .shape(Shape::SCurve)
        .samples(150)
        .dt(0.02)
        .scale(30.0)
        .build()
        .unwrap()
        .generate()
        .unwrap()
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

/// A small deterministic generator (xorshift64) for the mutants.
struct Mutator(u64);

impl Mutator {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// One to three byte changes: a bit flip, an XOR with 0xA5, or a random byte.
    fn mutate(&mut self, bytes: &[u8]) -> Vec<u8> {
        let mut out = bytes.to_vec();
        let changes = 1 + self.next() % 3;
        for _ in 0..changes {
            let r = self.next();
            let at = (r % out.len() as u64) as usize;
            match (r >> 32) % 3 {
                0 => out[at] ^= 1 << ((r >> 40) % 8),
                1 => out[at] ^= 0xA5,
                _ => out[at] = (r >> 48) as u8,
            }
        }
        out
    }
}

/// Issue 11 item 4: seeded mutants of a model file. Each is rejected with an error, or
/// loads as a model whose rollouts from near and far converge; never a panic, a NaN, a
/// runaway or a budget error. Decoding allocates at most the file-size limit (the bincode
/// limit bounds every length prefix) and each mutant takes far less than the hang
/// detector's 10 s (a normal one takes a few milliseconds: a 1000x margin).
#[test]
fn a_mutated_model_file_is_rejected_or_converges() {
    let model = model();
    let bytes = model.to_bytes().unwrap();
    let config = RolloutConfig::default();
    let starts = [[30.0, 0.0], [-300.0, 500.0], [3.0, 1.0]];
    let mut mutator = Mutator(0x9E37_79B9_7F4A_7C15);
    let (mut rejected, mut loaded) = (0, 0);
    let mut largest_decode = 0;
    for i in 0..3000 {
        let mutant = mutator.mutate(&bytes);
        let clock = Instant::now();
        let before = cgmr_testkit::allocated_bytes();
        let decoded = CgmrModel::from_bytes(&mutant);
        largest_decode = largest_decode.max(cgmr_testkit::allocated_bytes() - before);
        match decoded {
            Err(_) => rejected += 1,
            Ok(m) => {
                loaded += 1;
                let start = &starts[i % starts.len()];
                let r = m
                    .rollout(start, &config)
                    .unwrap_or_else(|e| panic!("mutant {i} loads but its rollout fails: {e}"));
                assert!(
                    r.trajectory.converged(),
                    "mutant {i} loads but its rollout ends {:?} at {:?}",
                    r.trajectory.outcome(),
                    r.trajectory.last()
                );
            }
        }
        assert!(
            clock.elapsed() < Duration::from_secs(10),
            "mutant {i} hangs"
        );
    }
    eprintln!(
        "{rejected} mutants rejected, {loaded} loaded and converged; largest decode allocated {largest_decode} bytes"
    );
    assert!(
        rejected > 100 && loaded > 100,
        "the mutants should exercise both paths"
    );
    assert!(largest_decode <= cgmr_gmm::io::SIZE_LIMIT + (1 << 20));
}

/// Issue 11 item 11: a validation failure in a file keeps its typed cause.
#[test]
fn validation_failures_in_a_file_keep_their_cause() {
    let model = model();
    let bytes = model.to_bytes().unwrap();
    let replace = |value: f64, with: f64| -> Vec<u8> {
        let (from, to) = (value.to_le_bytes(), with.to_le_bytes());
        let hits: Vec<usize> = (0..bytes.len() - 7)
            .filter(|&i| bytes[i..i + 8] == from)
            .collect();
        assert_eq!(hits.len(), 1, "{value} should occur once in the file");
        let mut out = bytes.clone();
        out[hits[0]..hits[0] + 8].copy_from_slice(&to);
        out
    };
    let alpha = model.area().alpha();
    assert!(matches!(
        CgmrModel::from_bytes(&replace(alpha, -0.5)),
        Err(SimError::Region(RegionError::InvalidAlpha { .. }))
    ));
    let gamma = model.activation().gamma;
    assert!(matches!(
        CgmrModel::from_bytes(&replace(gamma, f64::NAN)),
        Err(SimError::Core(CoreError::InvalidParameter {
            parameter: "gamma",
            ..
        }))
    ));
    let t_max = model.activation().t_max;
    assert!(matches!(
        CgmrModel::from_bytes(&replace(t_max, 1e300)),
        Err(SimError::OutOfRange { .. })
    ));
    let weight = model.gmr().weights()[0];
    assert!(matches!(
        CgmrModel::from_bytes(&replace(weight, weight + 0.5)),
        Err(SimError::Gmm(GmmError::WeightsNotNormalised { .. }))
    ));
    let rate = model.gains().config().rate();
    assert!(matches!(
        CgmrModel::from_bytes(&replace(rate, -1.0)),
        Err(SimError::Contraction(_))
    ));
}
