//! The whole session, learn -> inspect -> rollout -> plot -> eval, on demonstrations the
//! test writes: 2-D and 3-D, targets away from the origin.

mod common;

use cgmr::core::distance;
use common::{Scratch, cgmr, learn, read_table, write_demos};

/// Runs the session in `dim` dimensions, with `learn_options` added to `learn`, and checks
/// each command's output.
fn session(name: &str, target: &[f64], start: &[f64], learn_options: &[&str], max_k: u64) {
    let scratch = Scratch::new(name);
    let (demos, model) = (scratch.path("demos.csv"), scratch.path("model.cgmr"));
    let dim = target.len();
    write_demos(&demos, target, 40.0, 150, 0.02);

    // learn: the report, the model file.
    let out = learn(&demos, &model, learn_options).ok();
    assert!(
        out.contains(&format!("read 3 demonstrations ({dim}-D, 450 samples)")),
        "{out}"
    );
    assert!(
        out.contains("model selection by BIC on 450 training samples"),
        "{out}"
    );
    assert!(out.contains("chosen K = "), "{out}");
    assert!(out.contains("certified contraction rate"), "{out}");
    assert!(model.is_file());

    // inspect, as text and JSON.
    let text = cgmr(&["inspect".as_ref(), model.as_os_str()]).ok();
    assert!(
        text.contains(&format!("C-GMR model, {dim}-D, K = ")),
        "{text}"
    );
    assert!(text.contains("activation: gamma"), "{text}");
    assert!(text.contains("demonstration area (alpha = 0.1)"), "{text}");
    let json: serde_json::Value = serde_json::from_str(
        &cgmr(&["inspect".as_ref(), model.as_os_str(), "--json".as_ref()]).ok(),
    )
    .unwrap();
    assert_eq!(json["dim"], dim);
    let k = json["n_components"].as_u64().unwrap();
    assert!((1..=max_k).contains(&k));
    assert_eq!(json["components"].as_array().unwrap().len() as u64, k);
    assert!(json["certified_rate"].as_f64().unwrap() > 0.0);
    let stored: Vec<f64> = serde_json::from_value(json["target"].clone()).unwrap();
    // The target is the mean of three last points that are the target exactly.
    assert!(distance(&stored, target) <= 1e-12 * distance(target, &vec![0.0; dim]));

    // rollout to a file: the header, omega in [0, 1], regions named, arrival.
    let trajectory = scratch.path("trajectory.csv");
    let start_arg = start
        .iter()
        .map(f64::to_string)
        .collect::<Vec<_>>()
        .join(",");
    let run = cgmr(&[
        "rollout".as_ref(),
        model.as_os_str(),
        "--start".as_ref(),
        start_arg.as_ref(),
        "-o".as_ref(),
        trajectory.as_os_str(),
    ]);
    assert!(run.stderr.contains("Converged"), "{}", run.stderr);
    run.ok();
    let (header, rows) = read_table(&std::fs::read_to_string(&trajectory).unwrap());
    let mut expected = vec!["t".to_owned()];
    expected.extend((1..=dim).map(|c| format!("x{c}")));
    expected.extend(["omega".to_owned(), "region".to_owned()]);
    assert_eq!(header, expected);
    assert!(rows.len() > 10);
    for row in &rows {
        let omega: f64 = row[dim + 1].parse().unwrap();
        assert!((0.0..=1.0).contains(&omega), "{omega}");
        assert!(["D_r", "B_r", "C_r"].contains(&row[dim + 2].as_str()));
    }
    let first: Vec<f64> = rows[0][1..=dim]
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(first, start);
    let last: Vec<f64> = rows[rows.len() - 1][1..=dim]
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    // Arrival is 1% of the start's distance (the default tolerance).
    assert!(distance(&last, target) <= 0.01 * distance(start, target) * (1.0 + 1e-9));

    // rollout to standard output, steered to another target.
    let moved: Vec<f64> = target.iter().map(|v| v + 5.0).collect();
    let moved_arg = moved
        .iter()
        .map(f64::to_string)
        .collect::<Vec<_>>()
        .join(",");
    let out = cgmr(&[
        "rollout".as_ref(),
        model.as_os_str(),
        "--start".as_ref(),
        start_arg.as_ref(),
        "--target".as_ref(),
        moved_arg.as_ref(),
        "--dt".as_ref(),
        "0.01".as_ref(),
        "--integrator".as_ref(),
        "rk4".as_ref(),
    ])
    .ok();
    let (_, rows) = read_table(&out);
    let last: Vec<f64> = rows[rows.len() - 1][1..=dim]
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(distance(&last, &moved) <= 0.01 * distance(start, &moved) * (1.0 + 1e-9));
    let t1: f64 = rows[1][0].parse().unwrap();
    assert_eq!(t1, 0.01);

    // plot: an SVG with one panel per plane.
    let svg = scratch.path("field.svg");
    cgmr(&[
        "plot".as_ref(),
        model.as_os_str(),
        "--demos".as_ref(),
        demos.as_os_str(),
        "-o".as_ref(),
        svg.as_os_str(),
    ])
    .ok();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg"), "{}", &text[..100.min(text.len())]);
    // In 3-D the field is drawn on three slices through the target; in 2-D on the plane.
    let slices = if dim == 2 { 0 } else { 3 };
    assert_eq!(text.matches("slice through the target").count(), slices);
    assert!(text.contains("x1 - x2"));
    assert!(text.matches("<polyline").count() > 20);

    // eval: every reproduction and every grid start converges.
    let out = cgmr(&["eval".as_ref(), model.as_os_str(), demos.as_os_str()]).ok();
    let grid = if dim == 2 { 100 } else { 125 };
    assert!(
        out.contains(&format!("grid: {grid}/{grid} starts converged")),
        "{out}"
    );
    let json: serde_json::Value = serde_json::from_str(
        &cgmr(&[
            "eval".as_ref(),
            model.as_os_str(),
            demos.as_os_str(),
            "--json".as_ref(),
        ])
        .ok(),
    )
    .unwrap();
    let rows = json["demos"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for row in rows {
        assert_eq!(row["converged"], true);
        for metric in ["area", "dtwd", "sea", "velocity_error"] {
            let v = row[metric].as_f64().unwrap();
            assert!(v.is_finite() && v >= 0.0, "{metric} = {v}");
        }
    }
    assert_eq!(json["grid"]["converged"], grid);
    assert_eq!(json["grid"]["starts"], grid);
}

/// The README's session (its demonstrations are `cargo run -p cgmr --example
/// synthetic_csv -- 2`), with the default component range.
#[test]
fn planar_session() {
    session("planar", &[30.0, -20.0], &[-10.0, 35.0], &[], 15);
}

#[test]
fn spatial_session() {
    session(
        "spatial",
        &[5.0, 5.0, 10.0],
        &[60.0, -10.0, 30.0],
        &["--components", "1..6"],
        6,
    );
}
