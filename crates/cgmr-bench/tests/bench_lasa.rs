//! A tiny LASA benchmark (2 motions, 1 run, no figures) through the harness API, when the
//! dataset is present.

use cgmr_bench::{BenchConfig, BenchReport, Method};

fn all_finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

#[test]
fn tiny_bench_is_complete_and_the_c_gmr_rows_converge() {
    let Some(dir) = cgmr_testkit::lasa_dir("tiny_bench_is_complete_and_the_c_gmr_rows_converge")
    else {
        return;
    };
    let motions = ["Angle", "Sshape"];
    let config = BenchConfig::builder()
        .motions(&motions)
        .runs(1)
        .grid(3)
        .build()
        .unwrap();
    let data = config.load_motions(&dir).unwrap();
    let output = config.run(&data, &|| {}).unwrap();
    let report = &output.report;
    assert!(output.figures.is_empty());

    // Every method x motion x demo has a finite value of every metric.
    for method in Method::AVAILABLE {
        for motion in motions {
            for demo in 0..3 {
                let hits: Vec<_> = report
                    .reproductions
                    .iter()
                    .filter(|r| r.method == method.name() && r.motion == motion && r.demo == demo)
                    .collect();
                assert_eq!(hits.len(), 1, "{method} {motion} demo {demo}");
                let r = hits[0];
                assert!(
                    all_finite(&[
                        r.area,
                        r.sea,
                        r.dtwd,
                        r.dtwd_per_pair,
                        r.final_distance,
                        r.duration
                    ]),
                    "{r:?}"
                );
                assert!(r.area >= 0.0 && r.sea >= 0.0 && r.dtwd >= 0.0);
                assert!(r.dtwd_per_pair > 0.0 && r.dtwd_per_pair <= r.dtwd);
                if method.guarantees_convergence() {
                    assert!(r.converged, "{r:?}");
                }
            }
            let run: Vec<_> = report
                .runs
                .iter()
                .filter(|r| r.method == method.name() && r.motion == motion)
                .collect();
            assert_eq!(run.len(), 1);
            assert!(run[0].velocity_error.is_finite() && run[0].velocity_error > 0.0);
            assert!(run[0].training_time_s.is_finite() && run[0].training_time_s > 0.0);
            assert!((1..=15).contains(&run[0].n_components));
            let check: Vec<_> = report
                .convergence
                .iter()
                .filter(|c| c.method == method.name() && c.motion == motion)
                .collect();
            assert_eq!(check.len(), 1);
            assert_eq!(check[0].check.starts, 9);
            if method.guarantees_convergence() {
                assert_eq!(check[0].check.converged, 9, "{:?}", check[0]);
            }
        }
    }
    assert_eq!(report.methods.len(), Method::AVAILABLE.len());
    assert_eq!(report.per_motion.len(), 2 * Method::AVAILABLE.len());
    for row in report.methods.iter().chain(&report.per_motion) {
        for s in [
            row.area,
            row.sea,
            row.dtwd,
            row.dtwd_per_pair,
            row.velocity_error,
            row.training_time_s,
            row.final_distance,
            row.duration,
        ] {
            assert!(
                all_finite(&[s.median, s.q10, s.q90, s.min, s.max]),
                "{row:?}"
            );
        }
    }

    // The JSON reads back (floats up to the last digit of the text form) and the
    // Markdown has a row per method.
    let json = serde_json::to_string(report).unwrap();
    let back: BenchReport = serde_json::from_str(&json).unwrap();
    assert_eq!(back.reproductions.len(), report.reproductions.len());
    assert_eq!(back.settings, report.settings);
    assert!(
        back.reproductions
            .iter()
            .zip(&report.reproductions)
            .all(|(a, b)| {
                a.motion == b.motion
                    && a.converged == b.converged
                    && (a.area - b.area).abs() <= 1e-12 * b.area
            })
    );
    let md = report.to_markdown();
    for method in Method::AVAILABLE {
        assert!(md.contains(&format!("| {} |", method.name())), "{md}");
    }
}

#[test]
fn missing_motion_file_names_the_file() {
    let Some(dir) = cgmr_testkit::lasa_dir("missing_motion_file_names_the_file") else {
        return;
    };
    let empty = std::env::temp_dir().join(format!("cgmr-bench-empty-{}", std::process::id()));
    std::fs::create_dir_all(&empty).unwrap();
    let config = BenchConfig::builder().motions(&["Angle"]).build().unwrap();
    let err = config.load_motions(&empty).unwrap_err().to_string();
    assert!(err.contains("Angle"), "{err}");
    std::fs::remove_dir_all(&empty).unwrap();
    // And the real folder loads.
    assert_eq!(config.load_motions(&dir).unwrap().len(), 1);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let Some(dir) = cgmr_testkit::lasa_dir("results_do_not_depend_on_the_thread_count") else {
        return;
    };
    let config = BenchConfig::builder()
        .motions(&["Angle"])
        .runs(2)
        .grid(3)
        .build()
        .unwrap();
    let data = config.load_motions(&dir).unwrap();
    let run_on = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| config.run(&data, &|| {}).unwrap())
    };
    let (one, two) = (run_on(1), run_on(2));
    assert_eq!(one.report.timing.threads, 1);
    assert_eq!(two.report.timing.threads, 2);
    // Compared as JSON text, so a difference shows as a short first mismatch.
    let text =
        |o: &cgmr_bench::BenchOutput| serde_json::to_string(&o.report.without_timings()).unwrap();
    let (a, b) = (text(&one), text(&two));
    let first_difference = a.bytes().zip(b.bytes()).position(|(x, y)| x != y);
    assert!(a == b, "reports differ from byte {first_difference:?}");
}
