//! The MAT reader on files built in memory by the test writer: no LASA needed.

mod common;

use cgmr_data::lasa;
use cgmr_data::mat5::{self, MAX_DECODED_BYTES, MAX_DEPTH, MatValue, memory_budget};
use cgmr_data::{DataError, LasaItem, LasaProblem, MatProblem};
use common::*;
use proptest::prelude::*;

/// The problem of a MAT error, and where it is.
fn mat_problem(bytes: &[u8]) -> (u64, Option<u64>, MatProblem) {
    match mat5::parse(bytes) {
        Err(DataError::Mat {
            offset,
            inflated_offset,
            problem,
            ..
        }) => (offset, inflated_offset, problem),
        other => panic!("expected a MAT error, got {other:?}"),
    }
}

fn with_header(body: &[u8]) -> Vec<u8> {
    let mut bytes = header();
    bytes.extend_from_slice(body);
    bytes
}

fn sample_struct() -> MatValue {
    MatValue::Struct {
        dims: vec![1, 2],
        fields: vec![
            (
                "a".into(),
                vec![double(&[1, 1], vec![1.5]), double(&[0, 0], vec![])],
            ),
            (
                "long_field_name".into(),
                vec![
                    double(&[2, 2], vec![1.0, -2.0, 3.0, 4.0]),
                    MatValue::Cell {
                        dims: vec![1, 1],
                        items: vec![double(&[1, 3], vec![0.0, -0.0, 1e-310])],
                    },
                ],
            ),
        ],
    }
}

#[test]
fn round_trips_doubles_cells_and_structs_compressed_or_not() {
    let variables = [
        ("x", double(&[1, 3], vec![1.0, f64::MAX, f64::MIN_POSITIVE])),
        ("nested", sample_struct()),
        (
            "cells",
            MatValue::Cell {
                dims: vec![2, 1],
                items: vec![sample_struct(), double(&[1, 1], vec![7.0])],
            },
        ),
    ];
    for compress in [false, true] {
        let file = mat5::parse(&file(&variables, compress)).unwrap();
        assert_eq!(file.variables().len(), 3);
        for (name, value) in &variables {
            assert_eq!(file.get(name), Some(value), "{name} compress={compress}");
        }
        assert_eq!(
            file.get("nested").unwrap().field("long_field_name", 0),
            Some(&double(&[2, 2], vec![1.0, -2.0, 3.0, 4.0]))
        );
    }
}

#[test]
fn integer_storage_of_doubles_is_converted() {
    let cases: [(u32, Vec<u8>, Vec<f64>); 4] = [
        (MI_UINT8, vec![0, 255], vec![0.0, 255.0]),
        (MI_INT8, vec![0x80, 1], vec![-128.0, 1.0]),
        (
            MI_INT16,
            [-300i16, 7].iter().flat_map(|v| v.to_le_bytes()).collect(),
            vec![-300.0, 7.0],
        ),
        (
            MI_INT32,
            [i32::MIN, 1].iter().flat_map(|v| v.to_le_bytes()).collect(),
            vec![f64::from(i32::MIN), 1.0],
        ),
    ];
    for (data_type, bytes, expected) in cases {
        let m = matrix_of(&[
            flags(6, 0),
            dims_element(&[1, 2]),
            name_element("v"),
            element(data_type, &bytes),
        ]);
        let file = mat5::parse(&with_header(&m)).unwrap();
        assert_eq!(
            file.get("v").unwrap().as_double(),
            Some(expected.as_slice())
        );
    }
    // Packed (small element) data works too.
    let m = matrix_of(&[
        flags(6, 0),
        dims_element(&[1, 1]),
        name_element("s"),
        small(MI_UINT8, &[9]),
    ]);
    assert_eq!(
        mat5::parse(&with_header(&m))
            .unwrap()
            .get("s")
            .unwrap()
            .as_double(),
        Some(&[9.0][..])
    );
}

#[test]
fn header_problems() {
    assert!(matches!(
        mat_problem(b"MATLAB"),
        (
            0,
            None,
            MatProblem::Truncated {
                needed: 128,
                available: 6
            }
        )
    ));
    let mut h = header();
    h[0] = b'X';
    assert!(matches!(mat_problem(&h), (0, None, MatProblem::NotMatFile)));
    let mut h = header();
    h[126..128].copy_from_slice(b"MI");
    assert!(matches!(
        mat_problem(&h),
        (126, None, MatProblem::BigEndian)
    ));
    let mut h = header();
    h[126..128].copy_from_slice(b"XY");
    assert!(matches!(
        mat_problem(&h),
        (
            126,
            None,
            MatProblem::BadEndianIndicator {
                bytes: [b'X', b'Y']
            }
        )
    ));
    let mut h = header();
    h[124..126].copy_from_slice(&0x0200u16.to_le_bytes());
    assert!(matches!(
        mat_problem(&h),
        (
            124,
            None,
            MatProblem::UnsupportedVersion { version: 0x0200 }
        )
    ));
    // A header alone is a valid, empty file.
    assert!(mat5::parse(&header()).unwrap().variables().is_empty());
}

#[test]
fn hostile_lengths_are_rejected_without_allocating() {
    // A top-level element claiming 4 GiB.
    let mut body = MI_MATRIX.to_le_bytes().to_vec();
    body.extend_from_slice(&u32::MAX.to_le_bytes());
    body.extend_from_slice(&[0; 16]);
    assert!(matches!(
        mat_problem(&with_header(&body)),
        (128, None, MatProblem::Truncated { needed, available: 24 }) if needed == 8 + u64::from(u32::MAX)
    ));
    // The same claim for a compressed element.
    body[..4].copy_from_slice(&MI_COMPRESSED.to_le_bytes());
    assert!(matches!(
        mat_problem(&with_header(&body)),
        (128, None, MatProblem::Truncated { .. })
    ));
    // Inside a compressed element: a matrix claiming 4 GiB.
    let mut inner = MI_MATRIX.to_le_bytes().to_vec();
    inner.extend_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
    inner.extend_from_slice(&[0; 8]);
    assert!(matches!(
        mat_problem(&with_header(&compressed(&inner))),
        (128, Some(0), MatProblem::Truncated { .. })
    ));
    // A trailing partial tag.
    assert!(matches!(
        mat_problem(&with_header(&[1, 2, 3])),
        (
            128,
            None,
            MatProblem::Truncated {
                needed: 8,
                available: 3
            }
        )
    ));
    // A small element claiming more than 4 bytes.
    let mut tag = (MI_INT8 | 5 << 16).to_le_bytes().to_vec();
    tag.extend_from_slice(&[0; 4]);
    let m = matrix_of(&[flags(6, 0), dims_element(&[1, 1]), tag]);
    assert!(matches!(
        mat_problem(&with_header(&m)),
        (_, None, MatProblem::BadSmallElement { bytes: 5 })
    ));
}

#[test]
fn a_zip_bomb_stops_at_the_memory_budget() {
    let zeros = vec![0u8; (MAX_DECODED_BYTES / 4) as usize];
    let bytes = with_header(&compressed(&zeros));
    drop(zeros);
    assert!(
        bytes.len() < 1 << 20,
        "the bomb should be small: {}",
        bytes.len()
    );
    let budget = memory_budget(bytes.len());
    assert!(budget < 64 << 20, "{budget}");
    assert_eq!(
        mat_problem(&bytes),
        (128, None, MatProblem::OverBudget { limit: budget })
    );
}

#[test]
fn corrupt_zlib_and_nested_compression() {
    let mut bytes = with_header(&compressed(&matrix("x", &double(&[1, 1], vec![1.0]))));
    let last = bytes.len() - 1;
    bytes[last] ^= 0xFF; // breaks the Adler-32 checksum
    assert!(matches!(
        mat_problem(&bytes),
        (128, None, MatProblem::BadCompression)
    ));
    let nested = compressed(&compressed(&matrix("x", &double(&[1, 1], vec![1.0]))));
    assert!(matches!(
        mat_problem(&with_header(&nested)),
        (128, Some(0), MatProblem::NestedCompression)
    ));
}

#[test]
fn deep_nesting_stops_at_the_depth_limit() {
    let mut m = matrix("", &double(&[1, 1], vec![1.0]));
    for _ in 0..1000 {
        m = matrix_of(&[flags(1, 0), dims_element(&[1, 1]), name_element(""), m]);
    }
    assert!(matches!(
        mat_problem(&with_header(&m)),
        (_, None, MatProblem::TooDeep { limit: MAX_DEPTH })
    ));
    // Exactly at the limit is fine.
    let mut m = matrix("", &double(&[1, 1], vec![1.0]));
    for _ in 0..MAX_DEPTH {
        m = matrix_of(&[flags(1, 0), dims_element(&[1, 1]), name_element(""), m]);
    }
    assert!(mat5::parse(&with_header(&m)).is_ok());
}

#[test]
fn huge_dimensions_fail_on_the_missing_input() {
    let cell = matrix_of(&[
        flags(1, 0),
        dims_element(&[i32::MAX, i32::MAX]),
        name_element("c"),
    ]);
    assert!(matches!(
        mat_problem(&with_header(&cell)),
        (_, None, MatProblem::Truncated { .. })
    ));
    let data = matrix_of(&[
        flags(6, 0),
        dims_element(&[i32::MAX, 2]),
        name_element("d"),
        element(MI_DOUBLE, &[0; 16]),
    ]);
    assert!(matches!(
        mat_problem(&with_header(&data)),
        (_, None, MatProblem::ValueCountMismatch { found: 2, .. })
    ));
    let overflow = matrix_of(&[flags(6, 0), dims_element(&[i32::MAX; 4]), name_element("o")]);
    assert!(matches!(
        mat_problem(&with_header(&overflow)),
        (_, None, MatProblem::BadDimensions)
    ));
    let negative = matrix_of(&[flags(6, 0), dims_element(&[-1, 2]), name_element("n")]);
    assert!(matches!(
        mat_problem(&with_header(&negative)),
        (_, None, MatProblem::BadDimensions)
    ));
    let one_dim = matrix_of(&[flags(6, 0), dims_element(&[3]), name_element("n")]);
    assert!(matches!(
        mat_problem(&with_header(&one_dim)),
        (_, None, MatProblem::BadDimensions)
    ));
    // A huge struct array without fields holds nothing and must not loop over its elements.
    let fieldless = matrix_of(&[
        flags(2, 0),
        dims_element(&[i32::MAX, i32::MAX]),
        name_element("f"),
        small(MI_INT32, &1i32.to_le_bytes()),
        element(MI_INT8, &[]),
    ]);
    let file = mat5::parse(&with_header(&fieldless)).unwrap();
    assert!(matches!(file.get("f"), Some(MatValue::Struct { fields, .. }) if fields.is_empty()));
}

#[test]
fn values_beyond_the_budget_are_refused_in_total() {
    // Two compressed arrays of one-byte integers: each decodes to 8 bytes per value, and
    // together (not each alone) they exceed the budget of this small file.
    let values = 96 << 10;
    let m = |name| {
        compressed(&matrix_of(&[
            flags(6, 0),
            dims_element(&[1, values as i32]),
            name_element(name),
            element(MI_UINT8, &vec![1; values]),
        ]))
    };
    let one = with_header(&m("a"));
    assert!(mat5::parse(&one).is_ok());
    let two = with_header(&[m("a"), m("b")].concat());
    let budget = memory_budget(two.len());
    assert!(
        (8 * values as u64) < budget && (16 * values as u64) > budget,
        "{budget}"
    );
    assert!(matches!(
        mat_problem(&two),
        (_, Some(_), MatProblem::OverBudget { limit }) if limit == budget
    ));
}

#[test]
fn unsupported_and_malformed_arrays() {
    let char_array = matrix_of(&[
        flags(4, 0),
        dims_element(&[1, 2]),
        name_element("c"),
        element(4, &[65, 0, 66, 0]),
    ]);
    assert!(matches!(
        mat_problem(&with_header(&char_array)),
        (_, None, MatProblem::UnsupportedClass { class: 4 })
    ));
    let complex = matrix_of(&[
        flags(6, 0x08),
        dims_element(&[1, 1]),
        name_element("z"),
        element(MI_DOUBLE, &[0; 8]),
    ]);
    assert!(matches!(
        mat_problem(&with_header(&complex)),
        (_, None, MatProblem::ComplexUnsupported)
    ));
    let wrong_flags = matrix_of(&[element(MI_INT32, &[6, 0, 0, 0, 0, 0, 0, 0])]);
    assert!(matches!(
        mat_problem(&with_header(&wrong_flags)),
        (
            136,
            None,
            MatProblem::UnexpectedDataType {
                found: MI_INT32,
                ..
            }
        )
    ));
    let ragged = matrix_of(&[
        flags(6, 0),
        dims_element(&[1, 1]),
        name_element("r"),
        element(MI_DOUBLE, &[0; 7]),
    ]);
    assert!(matches!(
        mat_problem(&with_header(&ragged)),
        (
            _,
            None,
            MatProblem::RaggedData {
                bytes: 7,
                element_size: 8
            }
        )
    ));
    let text_data = matrix_of(&[
        flags(6, 0),
        dims_element(&[1, 1]),
        name_element("t"),
        element(16, &[0; 8]),
    ]);
    assert!(matches!(
        mat_problem(&with_header(&text_data)),
        (_, None, MatProblem::UnexpectedDataType { found: 16, .. })
    ));
    let trailing = matrix_of(&[
        flags(6, 0),
        dims_element(&[1, 1]),
        name_element("t"),
        element(MI_DOUBLE, &[0; 8]),
        element(MI_DOUBLE, &[0; 8]),
    ]);
    assert!(matches!(
        mat_problem(&with_header(&trailing)),
        (_, None, MatProblem::TrailingBytes { bytes: 16 })
    ));
    let bad_name = matrix_of(&[
        flags(6, 0),
        dims_element(&[1, 1]),
        element(MI_INT8, &[0xFF, 0xFE]),
        element(MI_DOUBLE, &[0; 8]),
    ]);
    assert!(matches!(
        mat_problem(&with_header(&bad_name)),
        (_, None, MatProblem::BadName)
    ));
    let top_level_double = element(MI_DOUBLE, &[0; 8]);
    assert!(matches!(
        mat_problem(&with_header(&top_level_double)),
        (
            128,
            None,
            MatProblem::UnexpectedDataType {
                found: MI_DOUBLE,
                ..
            }
        )
    ));
    let struct_with = |length: i32, names: &[u8]| {
        with_header(&matrix_of(&[
            flags(2, 0),
            dims_element(&[1, 1]),
            name_element("s"),
            small(MI_INT32, &length.to_le_bytes()),
            element(MI_INT8, names),
        ]))
    };
    for (length, names) in [
        (0, &b""[..]),
        (-4, b""),
        (4, b"abc"),
        (2, b"a\0a\0"),
        (2, b"\0\0"),
        (2, b"\xFF\0"),
    ] {
        assert!(
            matches!(
                mat_problem(&struct_with(length, names)),
                (_, None, MatProblem::BadFieldNames)
            ),
            "{length} {names:?}"
        );
    }
    // A struct whose field values are missing.
    assert!(matches!(
        mat_problem(&struct_with(2, b"a\0")),
        (_, None, MatProblem::Truncated { .. })
    ));
    // A cell holding something that is not a matrix.
    let cell = matrix_of(&[
        flags(1, 0),
        dims_element(&[1, 1]),
        name_element("c"),
        element(MI_DOUBLE, &[0; 8]),
    ]);
    assert!(matches!(
        mat_problem(&with_header(&cell)),
        (
            _,
            None,
            MatProblem::UnexpectedDataType {
                found: MI_DOUBLE,
                ..
            }
        )
    ));
}

#[test]
fn error_messages_name_the_file_and_offset() {
    let path = std::env::temp_dir().join(format!("cgmr-data-bad-{}.mat", std::process::id()));
    let mut bytes = header();
    bytes[126..128].copy_from_slice(b"MI");
    std::fs::write(&path, &bytes).unwrap();
    let error = mat5::read(&path).unwrap_err();
    let lasa_error = lasa::load_file(&path).unwrap_err();
    std::fs::remove_file(&path).unwrap();
    let message = error.to_string();
    assert!(message.contains(&path.display().to_string()), "{message}");
    assert!(
        message.contains("byte 126") && message.contains("big-endian"),
        "{message}"
    );
    assert!(matches!(lasa_error, DataError::Mat { path: Some(p), .. } if p == path));
}

/// `demos` synthetic demonstrations, 2-D, 5 samples each at dt = 0.5.
fn synthetic_demos(demos: usize) -> Vec<cgmr_data::Demonstration> {
    cgmr_data::synthetic::SyntheticConfig::builder()
        .demos(demos)
        .samples(5)
        .dt(0.5)
        .build()
        .unwrap()
        .generate()
        .unwrap()
}

/// The LASA-layout structs of [`synthetic_demos`], built field by field.
fn synthetic_lasa(demos: usize) -> Vec<MatValue> {
    synthetic_demos(demos)
        .iter()
        .map(|d| lasa_demo(d.times(), d.positions(), d.velocities(), 2))
        .collect()
}

fn lasa_bytes(dt: MatValue, items: Vec<MatValue>) -> Vec<u8> {
    let demos = MatValue::Cell {
        dims: vec![1, items.len()],
        items,
    };
    file(&[("dt", dt), ("demos", demos)], true)
}

fn layout_problem(bytes: &[u8]) -> (LasaItem, LasaProblem) {
    match lasa::parse_motion("x", bytes) {
        Err(DataError::LasaLayout { item, problem, .. }) => (item, problem),
        other => panic!("expected a layout error, got {other:?}"),
    }
}

#[test]
fn lasa_layout_from_synthetic_files() {
    let dt = || double(&[1, 1], vec![0.5]);
    let motion = lasa::parse_motion("Synthetic", &lasa_bytes(dt(), synthetic_lasa(3))).unwrap();
    assert_eq!(
        (motion.name.as_str(), motion.dt, motion.demos.len()),
        ("Synthetic", 0.5, 3)
    );
    assert_eq!(motion.demos, synthetic_demos(3));

    let only_demos = file(
        &[(
            "demos",
            MatValue::Cell {
                dims: vec![1, 0],
                items: vec![],
            },
        )],
        false,
    );
    assert_eq!(
        layout_problem(&only_demos),
        (LasaItem::Variable("dt"), LasaProblem::Missing)
    );
    let only_dt = file(&[("dt", dt())], false);
    assert_eq!(
        layout_problem(&only_dt),
        (LasaItem::Variable("demos"), LasaProblem::Missing)
    );
    assert!(matches!(
        layout_problem(&lasa_bytes(double(&[1, 1], vec![-1.0]), synthetic_lasa(1))),
        (LasaItem::Variable("dt"), LasaProblem::WrongKind { .. })
    ));
    assert!(matches!(
        layout_problem(&lasa_bytes(
            double(&[1, 2], vec![1.0, 2.0]),
            synthetic_lasa(1)
        )),
        (LasaItem::Variable("dt"), LasaProblem::WrongShape { .. })
    ));
    assert!(matches!(
        layout_problem(&lasa_bytes(dt(), vec![])),
        (LasaItem::Variable("demos"), LasaProblem::WrongShape { .. })
    ));
    let mut items = synthetic_lasa(2);
    items[1] = double(&[1, 1], vec![1.0]);
    assert!(matches!(
        layout_problem(&lasa_bytes(dt(), items)),
        (LasaItem::Demo { index: 1 }, LasaProblem::WrongKind { .. })
    ));
    let mut items = synthetic_lasa(1);
    if let MatValue::Struct { fields, .. } = &mut items[0] {
        fields.retain(|(name, _)| name != "vel");
    }
    assert_eq!(
        layout_problem(&lasa_bytes(dt(), items)),
        (
            LasaItem::DemoField {
                index: 0,
                field: "vel"
            },
            LasaProblem::Missing
        )
    );
    let mut items = synthetic_lasa(1);
    if let MatValue::Struct { fields, .. } = &mut items[0] {
        fields[0].1[0] = double(&[5, 2], vec![0.0; 10]); // pos transposed
    }
    assert!(matches!(
        layout_problem(&lasa_bytes(dt(), items)),
        (
            LasaItem::DemoField {
                index: 0,
                field: "pos"
            },
            LasaProblem::WrongShape { .. }
        )
    ));
    // A non-increasing time stamp is a validation error naming the demonstration.
    let mut items = synthetic_lasa(2);
    if let MatValue::Struct { fields, .. } = &mut items[1] {
        fields[1].1[0] = double(&[1, 5], vec![0.0, 1.0, 1.0, 2.0, 3.0]);
    }
    assert!(matches!(
        lasa::parse_motion("x", &lasa_bytes(dt(), items)),
        Err(DataError::LasaDemonstration { index: 1, source, .. })
            if matches!(*source, DataError::TimeNotIncreasing { sample: 2 })
    ));
}

fn finite_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(-0.0),
        Just(1.0),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
        Just(5e-324),
        -1e6..1e6f64,
        any::<f64>().prop_filter("finite", |x| x.is_finite()),
    ]
}

fn mat_value() -> impl Strategy<Value = MatValue> {
    let leaf = (0usize..4, 0usize..4).prop_flat_map(|(r, c)| {
        proptest::collection::vec(finite_value(), r * c).prop_map(move |data| double(&[r, c], data))
    });
    leaf.prop_recursive(4, 32, 4, |inner| {
        prop_oneof![
            proptest::collection::vec(inner.clone(), 0..4).prop_map(|items| MatValue::Cell {
                dims: vec![1, items.len()],
                items,
            }),
            (proptest::collection::vec(inner, 1..3), 1usize..3).prop_map(|(values, n)| {
                MatValue::Struct {
                    dims: vec![1, n],
                    fields: values
                        .into_iter()
                        .enumerate()
                        .map(|(k, v)| (format!("f{k}"), vec![v; n]))
                        .collect(),
                }
            }),
        ]
    })
}

proptest! {
    #[test]
    fn writer_and_reader_agree(value in mat_value(), compress in any::<bool>()) {
        let bytes = file(&[("v", value.clone())], compress);
        let file = mat5::parse(&bytes).unwrap();
        prop_assert_eq!(file.get("v"), Some(&value));
    }

    #[test]
    fn mutated_files_never_panic(
        value in mat_value(),
        edits in proptest::collection::vec((any::<proptest::sample::Index>(), any::<u8>()), 1..8),
    ) {
        let mut bytes = file(&[("v", value)], false);
        for (index, byte) in edits {
            let at = 128 + index.index(bytes.len() - 128);
            bytes[at] = byte;
        }
        // Ok or a typed error; either way no panic, which is what this checks.
        let _ = mat5::parse(&bytes);
    }

    #[test]
    fn every_truncation_is_an_error(value in mat_value(), cut in any::<proptest::sample::Index>()) {
        let bytes = file(&[("v", value)], false);
        let keep = cut.index(bytes.len());
        // Only the bare header (no variables) is a complete file shorter than the whole.
        prop_assert!(keep == 128 || mat5::parse(&bytes[..keep]).is_err(), "cut at {}", keep);
    }
}
