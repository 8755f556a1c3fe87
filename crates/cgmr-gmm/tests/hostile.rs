//! Hostile sizes and files (issue 11): with a counting allocator, EM refuses a `K` larger
//! than the data before allocating anything sized by `K`, and seeded mutants of a model
//! file give a typed error or a valid model within a time and an allocation bound.

use std::time::{Duration, Instant};

use cgmr_gmm::{
    Criterion, EmConfig, GaussianMixture, GmmError, Init, MixtureParameters, ModelKind,
    SelectionConfig, io, select_components,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[global_allocator]
static GLOBAL: cgmr_testkit::CountingAllocator = cgmr_testkit::CountingAllocator;

/// 450 samples in 4-D (the size of one LASA motion's BIC sweep in the issue).
fn samples() -> Vec<f64> {
    (0..450 * 4)
        .map(|i| (i as f64 * 0.37).sin() * 10.0)
        .collect()
}

#[test]
fn em_checks_k_against_the_data_before_allocating() {
    let data = samples();
    for k in [100_000, 1usize << 40, usize::MAX] {
        let (result, peak) = cgmr_testkit::peak_bytes_during(|| {
            let config = EmConfig::builder(k).build()?;
            config.fit(4, &data)
        });
        assert!(
            matches!(result, Err(GmmError::TooFewSamples { samples: 450, components }) if components == k),
            "K = {k}: {result:?}"
        );
        // Today's workspace for K = 100,000 alone is 373 MB; nothing sized by K may exist.
        assert!(peak < 64 * 1024, "K = {k}: {peak} bytes");

        let template = EmConfig::builder(1).build().unwrap();
        let (result, peak) = cgmr_testkit::peak_bytes_during(|| {
            select_components(1..=k, &template, 4, &data, Criterion::Bic)
        });
        assert!(
            matches!(result, Err(GmmError::TooFewSamples { samples: 450, components }) if components == k),
            "K = {k}: {result:?}"
        );
        assert!(peak < 64 * 1024, "selection up to K = {k}: {peak} bytes");
    }
}

#[test]
fn segment_lengths_whose_sum_wraps_are_refused() {
    let data = samples();
    let lengths = vec![usize::MAX, 451];
    let result = EmConfig::builder(2)
        .init(Init::TimeSegments { lengths })
        .build()
        .and_then(|c| c.fit(4, &data));
    assert!(
        matches!(result, Err(GmmError::SegmentLengthsOverflow)),
        "{result:?}"
    );
    let selection = SelectionConfig::builder()
        .components(1..=2)
        .build()
        .unwrap();
    let template = EmConfig::builder(1).init(Init::TimeSegments {
        lengths: vec![usize::MAX, 451],
    });
    assert!(matches!(
        template
            .build()
            .and_then(|em| selection.select(&em, 4, &data)),
        Err(GmmError::SegmentLengthsOverflow)
    ));
}

/// A small valid mixture file: K = 3 in 3-D.
fn seed_file() -> Vec<u8> {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (k, d) = (3, 3);
    let mut covariances = Vec::new();
    for _ in 0..k {
        let a: Vec<f64> = (0..d * d).map(|_| rng.random_range(-1.0..1.0)).collect();
        for i in 0..d {
            for j in 0..d {
                let s: f64 = (0..d).map(|p| a[i * d + p] * a[j * d + p]).sum();
                covariances.push(s + if i == j { 0.5 } else { 0.0 });
            }
        }
    }
    let parameters = MixtureParameters {
        dim: d,
        weights: vec![0.2, 0.3, 0.5],
        means: (0..k * d).map(|_| rng.random_range(-5.0..5.0)).collect(),
        covariances,
    };
    io::to_bytes(&parameters, ModelKind::MIXTURE).unwrap()
}

/// One mutant: bit flips, random or extreme bytes, truncation, insertion or deletion.
fn mutate(good: &[u8], rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut bytes = good.to_vec();
    for _ in 0..rng.random_range(1..=4) {
        let at = rng.random_range(0..bytes.len().max(1));
        match rng.random_range(0..7) {
            0 => bytes[at] ^= 1 << rng.random_range(0..8),
            1 => bytes[at] = rng.random(),
            2 => bytes[at] = [0x00, 0xff, 0xfb, 0xfc, 0xfd, 0x80, 0x7f][rng.random_range(0..7)],
            3 => bytes.truncate(at),
            4 => bytes.insert(at, rng.random()),
            5 if at < bytes.len() => {
                bytes.remove(at);
            }
            _ => {
                // A varint length prefix claiming a huge size (tag 253: a u64 follows).
                let tail = bytes.split_off(at.min(bytes.len()));
                bytes.push(253);
                bytes.extend_from_slice(&rng.random::<u64>().to_le_bytes());
                bytes.extend_from_slice(&tail);
            }
        }
        if bytes.is_empty() {
            break;
        }
    }
    bytes
}

#[test]
fn mutated_model_files_are_typed_errors_or_valid_models() {
    let good = seed_file();
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let (mut decoded, mut refused) = (0, 0);
    for _ in 0..4000 {
        let bytes = mutate(&good, &mut rng);
        let started = Instant::now();
        let (result, peak) =
            cgmr_testkit::peak_bytes_during(|| GaussianMixture::from_bytes(&bytes));
        let elapsed = started.elapsed();
        // A hang detector, not a timing assert: a decode takes ~10 us, this is 10,000x that.
        assert!(
            elapsed < Duration::from_millis(100),
            "{elapsed:?} for {bytes:02x?}"
        );
        // serde preallocates at most 1 MiB per sequence and grows with what is read; the
        // decoded model itself is bounded by the file: far below 4 MiB for these inputs.
        assert!(peak < 4 << 20, "{peak} bytes for {bytes:02x?}");
        match result {
            Ok(model) => {
                decoded += 1;
                let k = model.n_components();
                let sum: f64 = model.weights().iter().sum();
                assert!((sum - 1.0).abs() <= 4.0 * k as f64 * f64::EPSILON);
                let mut h = vec![0.0; k];
                model.responsibilities(&vec![0.0; model.dim()], &mut h);
                assert!(h.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
                // The round trip of whatever loads is exact.
                let again = GaussianMixture::from_bytes(&model.to_bytes().unwrap()).unwrap();
                assert_eq!(again, model);
            }
            Err(error) => {
                refused += 1;
                // Typed by construction; its message must render.
                assert!(!error.to_string().is_empty());
            }
        }
    }
    // Both outcomes happened: the test looked at models and at refusals.
    assert!(
        decoded > 100 && refused > 100,
        "{decoded} decoded, {refused} refused"
    );
}
