//! Truncated and corrupted copies of real LASA files, built in memory (never on disk).

mod common;

use cgmr_data::lasa;
use cgmr_data::mat5;

/// Every outcome must be an error or a fully validated motion; a panic fails the test.
fn check(bytes: &[u8], what: &str) -> bool {
    match lasa::parse_motion("corrupt", bytes) {
        Ok(motion) => {
            // Validated by construction; check the invariants a consumer relies on anyway.
            assert!(!motion.demos.is_empty(), "{what}");
            assert!(motion.dt.is_finite() && motion.dt > 0.0, "{what}");
            for demo in &motion.demos {
                assert!(
                    demo.positions()
                        .iter()
                        .chain(demo.velocities())
                        .all(|x| x.is_finite()),
                    "{what}"
                );
            }
            true
        }
        Err(error) => {
            assert!(!error.to_string().is_empty());
            false
        }
    }
}

#[test]
fn truncated_lasa_files_are_errors() {
    let Some(dir) = cgmr_testkit::lasa_dir("truncated_lasa_files_are_errors") else {
        return;
    };
    for name in ["Angle", "heee"] {
        let bytes = std::fs::read(dir.join(format!("{name}.mat"))).unwrap();
        let uncompressed = common::uncompressed_copy(&bytes);
        for original in [&bytes, &uncompressed] {
            let mut cuts: Vec<usize> = (0..original.len()).step_by(997).collect();
            cuts.extend([
                127,
                128,
                129,
                135,
                136,
                180,
                original.len() - 8,
                original.len() - 1,
            ]);
            for cut in cuts {
                assert!(
                    !check(&original[..cut], &format!("{name} cut at {cut}")),
                    "{name} truncated at {cut} of {} was accepted",
                    original.len()
                );
            }
        }
    }
}

#[test]
fn byte_flips_give_errors_or_valid_motions() {
    let Some(dir) = cgmr_testkit::lasa_dir("byte_flips_give_errors_or_valid_motions") else {
        return;
    };
    let bytes = std::fs::read(dir.join("Angle.mat")).unwrap();
    let mut rejected = 0;
    let mut flips = 0;
    for at in (0..bytes.len()).step_by(997) {
        let mut copy = bytes.clone();
        copy[at] ^= 0x5A;
        flips += 1;
        if !check(&copy, &format!("compressed flip at {at}")) {
            rejected += 1;
        }
    }
    // Inside compressed elements the zlib checksum catches nearly every flip.
    assert!(
        rejected * 10 >= flips * 9,
        "{rejected} of {flips} compressed flips rejected"
    );

    // Uncompressed, flips reach the parser itself: dense in the structural first bytes
    // and in the tags between fields, sparse in the numbers.
    let plain = common::uncompressed_copy(&bytes);
    let mut offsets: Vec<usize> = (0..2048).collect();
    offsets.extend((2048..plain.len()).step_by(997));
    for at in offsets {
        for mask in [0x01, 0x80, 0xFF] {
            let mut copy = plain.clone();
            copy[at] ^= mask;
            check(&copy, &format!("uncompressed flip {mask:#x} at {at}"));
        }
    }
}

#[test]
fn a_lasa_file_with_an_inflated_length_claim_is_refused() {
    let Some(dir) = cgmr_testkit::lasa_dir("a_lasa_file_with_an_inflated_length_claim") else {
        return;
    };
    let bytes = std::fs::read(dir.join("Line.mat")).unwrap();
    // The second top-level element follows the compressed `dt` (no padding); claim
    // 4 GiB for it.
    let dt_bytes = u32::from_le_bytes([bytes[132], bytes[133], bytes[134], bytes[135]]) as usize;
    let second = 128 + 8 + dt_bytes;
    let mut copy = bytes.clone();
    copy[second + 4..second + 8].copy_from_slice(&u32::MAX.to_le_bytes());
    match mat5::parse(&copy) {
        Err(cgmr_data::DataError::Mat {
            offset,
            inflated_offset: None,
            problem: cgmr_data::MatProblem::Truncated { .. },
            ..
        }) => assert_eq!(offset, second as u64),
        other => panic!("{other:?}"),
    }
}
