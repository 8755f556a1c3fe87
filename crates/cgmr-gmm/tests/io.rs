//! Model files: round trips, and every class of corruption comes back as a typed error.

use cgmr_gmm::io::{self, FORMAT_VERSION, HEADER_LEN, MAGIC, SIZE_LIMIT};
use cgmr_gmm::{GaussianMixture, GmmError, MixtureParameters, ModelKind};

fn small_model() -> GaussianMixture {
    GaussianMixture::new(
        2,
        vec![0.25, 0.75],
        vec![1.5, -2.0, 4.0, 0.5],
        vec![2.0, 0.3, 0.3, 1.0, 0.5, 0.0, 0.0, 0.25],
    )
    .unwrap()
}

#[test]
fn round_trip_through_bytes_and_files() {
    let model = small_model();
    let bytes = model.to_bytes().unwrap();
    assert_eq!(&bytes[..8], &MAGIC);
    assert_eq!(GaussianMixture::from_bytes(&bytes).unwrap(), model);
    let via_generic: GaussianMixture = io::decode_model(&bytes).unwrap();
    assert_eq!(via_generic, model);
    let raw: MixtureParameters = io::from_bytes(&bytes, ModelKind::MIXTURE).unwrap();
    assert_eq!(raw, model.to_parameters());

    let dir = std::env::temp_dir().join(format!("cgmr-gmm-io-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("m.cgmr");
    io::save(&path, &model, ModelKind::MIXTURE).unwrap();
    let back: GaussianMixture = io::load_model(&path).unwrap();
    assert_eq!(back, model);
    let missing = GaussianMixture::load(dir.join("absent.cgmr")).unwrap_err();
    assert!(matches!(missing, GmmError::Io { ref path, .. } if path.ends_with("absent.cgmr")));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn truncation_at_every_offset_is_an_error() {
    let bytes = small_model().to_bytes().unwrap();
    for len in 0..bytes.len() {
        let err = GaussianMixture::from_bytes(&bytes[..len]).unwrap_err();
        if len < HEADER_LEN {
            assert!(
                matches!(err, GmmError::Truncated { length, header: HEADER_LEN } if length == len),
                "{len}: {err:?}"
            );
        } else {
            assert!(matches!(err, GmmError::Decode { .. }), "{len}: {err:?}");
        }
    }
}

#[test]
fn flipped_magic_is_rejected() {
    let good = small_model().to_bytes().unwrap();
    for i in 0..MAGIC.len() {
        let mut bytes = good.clone();
        bytes[i] ^= 0x20;
        assert!(matches!(
            GaussianMixture::from_bytes(&bytes),
            Err(GmmError::BadMagic)
        ));
    }
    assert!(matches!(
        GaussianMixture::from_bytes(b"PK\x03\x04"),
        Err(GmmError::BadMagic)
    ));
}

#[test]
fn future_version_is_rejected() {
    let mut bytes = small_model().to_bytes().unwrap();
    bytes[8..10].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    assert!(matches!(
        GaussianMixture::from_bytes(&bytes),
        Err(GmmError::UnsupportedVersion { found, supported: FORMAT_VERSION }) if found == FORMAT_VERSION + 1
    ));
}

#[test]
fn wrong_kind_is_rejected() {
    let model = small_model();
    let bytes = io::to_bytes(&model, ModelKind(*b"CGMR")).unwrap();
    let err = GaussianMixture::from_bytes(&bytes).unwrap_err();
    assert!(matches!(
        err,
        GmmError::WrongKind { found: ModelKind(f), expected: ModelKind::MIXTURE } if &f == b"CGMR"
    ));
    assert!(err.to_string().contains("\"CGMR\""), "{err}");
}

#[test]
fn trailing_bytes_are_rejected() {
    let mut bytes = small_model().to_bytes().unwrap();
    bytes.push(0);
    assert!(matches!(
        GaussianMixture::from_bytes(&bytes),
        Err(GmmError::TrailingBytes { count: 1 })
    ));
}

#[test]
fn huge_length_prefix_is_rejected_without_allocating_it() {
    // dim = 2, then a weights vector claiming u64::MAX / 2 elements (varint tag 253 + u64).
    let mut bytes = Vec::from(MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(b"GMM_");
    bytes.push(2);
    bytes.push(253);
    bytes.extend_from_slice(&(u64::MAX / 2).to_le_bytes());
    bytes.extend_from_slice(&[0; 16]);
    let err = GaussianMixture::from_bytes(&bytes).unwrap_err();
    assert!(matches!(err, GmmError::Decode { .. }), "{err:?}");
}

#[test]
fn oversized_input_is_rejected_before_decoding() {
    let bytes = vec![0u8; SIZE_LIMIT + 1];
    assert!(matches!(
        GaussianMixture::from_bytes(&bytes),
        Err(GmmError::TooLarge { size, limit }) if size == SIZE_LIMIT as u64 + 1 && limit == SIZE_LIMIT as u64
    ));
}

/// Offset of the first occurrence of `value`'s little-endian bytes in `bytes`.
fn find_f64(bytes: &[u8], value: f64) -> usize {
    let pattern = value.to_le_bytes();
    bytes
        .windows(8)
        .position(|w| w == pattern)
        .expect("value is in the payload")
}

#[test]
fn nan_or_indefinite_parameters_in_the_payload_fail_revalidation() {
    let good = small_model().to_bytes().unwrap();
    let mut bytes = good.clone();
    let at = find_f64(&bytes, 4.0); // a mean
    bytes[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    // The validation error itself, typed (issue 11 item 11), not a decoder message.
    assert!(matches!(
        GaussianMixture::from_bytes(&bytes),
        Err(GmmError::NonFinite {
            what: "means",
            index: 2
        })
    ));
    let mut bytes = good;
    let at = find_f64(&bytes, 0.25); // weight 0 (0.25 also appears later as a variance)
    bytes[at..at + 8].copy_from_slice(&(-0.25f64).to_le_bytes());
    assert!(matches!(
        GaussianMixture::from_bytes(&bytes),
        Err(GmmError::InvalidWeight { component: 0, value }) if value == -0.25
    ));
}

#[test]
fn every_single_bit_flip_is_handled() {
    // Never a panic; whatever decodes is a valid model: normalised weights and finite
    // responsibilities. (A flip in a mean's exponent can move it to ~1e154, where
    // quadratic forms overflow; densities are the mixture module's business.)
    let good = small_model().to_bytes().unwrap();
    let mut decoded = 0;
    for i in 0..good.len() {
        for bit in 0..8 {
            let mut bytes = good.clone();
            bytes[i] ^= 1 << bit;
            if let Ok(model) = GaussianMixture::from_bytes(&bytes) {
                decoded += 1;
                let sum: f64 = model.weights().iter().sum();
                // Kept as is within 4 K eps of 1, else renormalised to within K eps.
                assert!((sum - 1.0).abs() <= 4.0 * model.n_components() as f64 * f64::EPSILON);
                let mut h = vec![0.0; model.n_components()];
                model.responsibilities(&[0.0, 0.0], &mut h);
                assert!(h.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
            }
        }
    }
    // Flips in the low mantissa bits of means still decode: the test did look at models.
    assert!(decoded > 0);
}

/// Issue 11 item 1: `dim = 2^63` and `K = 2` make `K d` and `K d^2` wrap to 0 in 64 bits,
/// so empty means and covariances passed the length checks and indexing panicked.
const WRAPPING_SIZES_HEX: &str =
    "43474d524d4f444c0100474d4d5ffd000000000000008002000000000000e03f000000000000e03f0000";

fn hex(text: &str) -> Vec<u8> {
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&text[i..i + 2], 16).unwrap())
        .collect()
}

fn corpus(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/corpus")
        .join(name)
}

#[test]
fn wrapping_size_products_are_a_typed_error() {
    let bytes = hex(WRAPPING_SIZES_HEX);
    assert_eq!(bytes.len(), 42);
    assert_eq!(
        std::fs::read(corpus("gmm-dim-times-k-wraps.cgmr")).unwrap(),
        bytes
    );
    let expected = |r: Result<GaussianMixture, GmmError>| matches!(r, Err(GmmError::TooManyDimensions { dim, max: cgmr_gmm::MAX_DIM }) if dim == 1 << 63);
    assert!(expected(GaussianMixture::from_bytes(&bytes)));
    assert!(expected(GaussianMixture::load(corpus(
        "gmm-dim-times-k-wraps.cgmr"
    ))));
    assert!(expected(io::decode_model(&bytes)));
    // The constructor itself, with the decoded fields.
    assert!(expected(GaussianMixture::new(
        1 << 63,
        vec![0.5, 0.5],
        vec![],
        vec![]
    )));
}

/// A mixture with `k` components in dimension `d`: unit covariances, spread means.
fn wide_model(d: usize, k: usize) -> MixtureParameters {
    let mut covariances = vec![0.0; k * d * d];
    for c in 0..k {
        for i in 0..d {
            covariances[c * d * d + i * d + i] = 1.0;
        }
    }
    MixtureParameters {
        dim: d,
        weights: vec![1.0 / k as f64; k],
        means: (0..k * d).map(|i| i as f64).collect(),
        covariances,
    }
}

#[test]
fn dimension_and_component_caps_hold_on_load() {
    use cgmr_gmm::{MAX_COMPONENTS, MAX_DIM};
    // At the caps, a model loads.
    let at_dim = io::to_bytes(&wide_model(MAX_DIM, 2), ModelKind::MIXTURE).unwrap();
    assert!(GaussianMixture::from_bytes(&at_dim).is_ok());
    let at_k = io::to_bytes(&wide_model(2, MAX_COMPONENTS), ModelKind::MIXTURE).unwrap();
    assert!(GaussianMixture::from_bytes(&at_k).is_ok());
    // One past either is refused before any factorisation.
    let over_dim = io::to_bytes(&wide_model(MAX_DIM + 1, 1), ModelKind::MIXTURE).unwrap();
    assert!(matches!(
        GaussianMixture::from_bytes(&over_dim),
        Err(GmmError::TooManyDimensions { dim, max }) if dim == MAX_DIM + 1 && max == MAX_DIM
    ));
    let over_k = io::to_bytes(&wide_model(1, MAX_COMPONENTS + 1), ModelKind::MIXTURE).unwrap();
    assert!(matches!(
        GaussianMixture::from_bytes(&over_k),
        Err(GmmError::TooManyComponents { components, max })
            if components == MAX_COMPONENTS + 1 && max == MAX_COMPONENTS
    ));
}

#[test]
fn every_corpus_file_is_a_typed_error() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus");
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "cgmr") {
            seen += 1;
            assert!(GaussianMixture::load(&path).is_err(), "{}", path.display());
        }
    }
    assert!(seen >= 1);
}
