//! The parallel sweep is the serial one, exactly, whatever the number of threads.

mod common;

use cgmr_gmm::{EmConfig, ModelSelection, Scaling, SelectionConfig};

/// Everything a sweep returns, to the bit: `{:?}` prints every `f64` in its shortest
/// round-trip form (and the sign of a zero), so equal strings mean equal bits.
fn fingerprint(selection: &ModelSelection) -> String {
    format!("{selection:?}")
}

fn sweep(
    parallel: bool,
    threads: usize,
    patience: Option<usize>,
    em: &EmConfig,
    dim: usize,
    data: &[f64],
    ks: std::ops::RangeInclusive<usize>,
) -> Result<ModelSelection, cgmr_gmm::GmmError> {
    let config = SelectionConfig::builder()
        .components(ks)
        .patience(patience)
        .parallel(parallel)
        .build()
        .unwrap();
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| config.select(em, dim, data))
}

#[test]
fn parallel_sweeps_equal_the_serial_sweep_bit_for_bit() {
    let cases = [
        (2, common::three_in_2d().sample(301, 3)),
        (4, common::four_in_4d().sample(250, 4)),
    ];
    for (dim, data) in &cases {
        for em in [
            EmConfig::builder(1).build().unwrap(),
            EmConfig::builder(1)
                .n_init(2)
                .seed(5)
                .scaling(Scaling::None)
                .build()
                .unwrap(),
        ] {
            for patience in [None, Some(1), Some(3)] {
                let serial = sweep(false, 1, patience, &em, *dim, data, 1..=9).unwrap();
                let expected = fingerprint(&serial);
                for threads in [1, 2, 3, 5] {
                    let parallel = sweep(true, threads, patience, &em, *dim, data, 1..=9).unwrap();
                    assert_eq!(
                        parallel.best_n_components, serial.best_n_components,
                        "d = {dim}, patience {patience:?}, {threads} threads"
                    );
                    assert_eq!(parallel.scores, serial.scores);
                    assert_eq!(parallel.best_model, serial.best_model);
                    assert_eq!(parallel.best_report, serial.best_report);
                    assert_eq!(
                        fingerprint(&parallel),
                        expected,
                        "d = {dim}, patience {patience:?}, {threads} threads"
                    );
                }
            }
        }
    }
}

#[test]
fn parallel_sweeps_fail_like_the_serial_sweep() {
    // Identical samples without regularisation: every K fails; the serial sweep reports
    // the first, and so must the parallel one, though it fitted the others too.
    let data = vec![2.0; 40];
    let em = EmConfig::builder(1)
        .reg_covar(0.0)
        .scaling(Scaling::None)
        .build()
        .unwrap();
    let serial = sweep(false, 1, None, &em, 2, &data, 1..=4).unwrap_err();
    for threads in [1, 2, 4] {
        let parallel = sweep(true, threads, None, &em, 2, &data, 1..=4).unwrap_err();
        assert_eq!(format!("{parallel:?}"), format!("{serial:?}"));
    }
}

#[test]
fn parallel_progress_comes_in_increasing_k() {
    let data = common::three_in_2d().sample(200, 9);
    let em = EmConfig::builder(1).build().unwrap();
    let config = SelectionConfig::builder()
        .components(1..=6)
        .parallel(true)
        .build()
        .unwrap();
    let mut seen = Vec::new();
    let observed = config
        .select_with_progress(&em, 2, &data, &mut |s| seen.push(s.clone()))
        .unwrap();
    assert_eq!(seen, observed.scores);
    assert!(config.parallel());
}
