//! The loader on all 30 original LASA files (read from outside the repository).

mod common;

use cgmr_data::lasa::{self, MOTIONS};
use cgmr_data::{DataError, Demonstration};

#[test]
fn all_30_motions_have_the_documented_layout() {
    let Some(dir) = cgmr_testkit::lasa_dir("all_30_motions_have_the_documented_layout") else {
        return;
    };
    let mut worst_velocity_error: f64 = 0.0;
    for name in MOTIONS {
        let motion = lasa::load_motion(&dir, name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(motion.name, name);
        assert_eq!(motion.demos.len(), 7, "{name}");
        let mut steps = Vec::new();
        for (k, demo) in motion.demos.iter().enumerate() {
            assert_eq!((demo.len(), demo.dim()), (1000, 2), "{name} demo {k}");
            assert!(
                demo.times().windows(2).all(|w| w[1] > w[0]),
                "{name} demo {k}"
            );
            assert_eq!(demo.times()[0], 0.0, "{name} demo {k}");
            // Exactly the target in every original file, not merely close.
            assert_eq!(demo.end(), &[0.0, 0.0], "{name} demo {k}");
            // `vel` is the forward difference of `pos` over each step, last column 0.
            let recomputed =
                Demonstration::from_positions(demo.times().to_vec(), demo.positions().to_vec(), 2)
                    .unwrap();
            assert_eq!(demo.velocity(999), &[0.0, 0.0], "{name} demo {k}");
            for (stored, difference) in demo.velocities().iter().zip(recomputed.velocities()) {
                let error = (stored - difference).abs() / difference.abs().max(1.0);
                worst_velocity_error = worst_velocity_error.max(error);
                assert!(error <= 1e-11, "{name} demo {k}: {stored} vs {difference}");
            }
            steps.push(demo.duration() / 999.0);
        }
        // The file's dt is the average step across its demonstrations.
        let mean = steps.iter().sum::<f64>() / steps.len() as f64;
        assert!(
            (motion.dt - mean).abs() <= 1e-9 * mean,
            "{name}: dt {} vs mean step {mean}",
            motion.dt
        );
    }
    eprintln!("LASA: worst relative velocity error {worst_velocity_error:e}");
}

#[test]
fn load_file_names_the_motion_after_the_file_and_subsamples_to_101() {
    let Some(dir) = cgmr_testkit::lasa_dir("load_file_names_the_motion_after_the_file") else {
        return;
    };
    let motion = cgmr_data::load_file(dir.join("Multi_Models_2.mat")).unwrap();
    assert_eq!(motion.name, "Multi_Models_2");
    let sub = motion.demos[0].subsample(10).unwrap();
    assert_eq!(sub.len(), 101);
    assert_eq!(sub.times()[99], motion.demos[0].times()[990]);
    assert_eq!(sub.position(99), motion.demos[0].position(990));
    assert_eq!(sub.end(), motion.demos[0].end());
}

#[test]
fn same_bytes_from_memory_give_the_same_motion() {
    let Some(dir) = cgmr_testkit::lasa_dir("same_bytes_from_memory_give_the_same_motion") else {
        return;
    };
    let bytes = std::fs::read(dir.join("Sine.mat")).unwrap();
    let from_memory = lasa::parse_motion("Sine", &bytes).unwrap();
    let from_disk = lasa::load_motion(&dir, "Sine").unwrap();
    assert_eq!(from_memory, from_disk);
    // And the uncompressed re-encoding decodes to the same values.
    let again = lasa::parse_motion("Sine", &common::uncompressed_copy(&bytes)).unwrap();
    assert_eq!(again, from_disk);
}

#[test]
fn a_missing_file_in_a_real_directory_is_an_io_error_naming_it() {
    let Some(dir) = cgmr_testkit::lasa_dir("a_missing_file_in_a_real_directory") else {
        return;
    };
    match cgmr_data::load_file(dir.join("Circle.mat")) {
        Err(DataError::Io { path: Some(p), .. }) => assert!(p.ends_with("Circle.mat")),
        other => panic!("{other:?}"),
    }
}
