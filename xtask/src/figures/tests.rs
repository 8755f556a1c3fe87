//! End-to-end figure tests: synthetic and LASA models drawn to SVG files.

use std::path::{Path, PathBuf};

use cgmr_core::{RolloutConfig, Trajectory};
use cgmr_data::Demonstration;
use cgmr_data::synthetic::SyntheticConfig;
use cgmr_eval::Summary;
use cgmr_sim::{CgmrConfig, CgmrModel};

use super::*;

/// A fresh directory for one test's files (left in place for inspection).
fn out_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join("cgmr-xtask-figures").join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `count` made-up curved approaches to the origin (the generator's defaults otherwise).
fn synthetic_demos(count: usize) -> Vec<Demonstration> {
    SyntheticConfig::builder()
        .demos(count)
        .build()
        .unwrap()
        .generate()
        .unwrap()
}

fn learn(demos: &[Demonstration]) -> CgmrModel {
    let config = CgmrConfig::builder().components(1..=3).build().unwrap();
    config.learn(demos).unwrap().0
}

fn reproduce(model: &CgmrModel, demos: &[Demonstration]) -> Vec<Trajectory> {
    demos
        .iter()
        .map(|d| {
            model
                .rollout(d.start(), &RolloutConfig::default())
                .unwrap()
                .trajectory
        })
        .collect()
}

/// The file is an SVG document of at least `min_bytes`; returns its text.
fn assert_svg(path: &Path, min_bytes: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.trim_start().starts_with("<svg"),
        "{} is not an SVG",
        path.display()
    );
    assert!(
        text.trim_end().ends_with("</svg>"),
        "{} is truncated",
        path.display()
    );
    assert!(
        text.len() >= min_bytes,
        "{} has only {} bytes",
        path.display(),
        text.len()
    );
    text
}

fn row(method: &str, values: &[f64]) -> QuantileRow {
    QuantileRow {
        method: method.to_owned(),
        summary: Summary::from_values(values).unwrap(),
    }
}

#[test]
fn renders_all_three_figures_from_a_synthetic_model() {
    let dir = out_dir("synthetic");
    let demos = synthetic_demos(3);
    let model = learn(&demos);
    let reproductions = reproduce(&model, &demos);
    let single = &demos[..1];
    let panels = [
        Fig4Panel {
            name: "Synthetic",
            demos: &demos,
            model: &model,
            reproductions: &reproductions,
        },
        // A single demonstration and no reproduction draw too.
        Fig4Panel {
            name: "Single",
            demos: single,
            model: &model,
            reproductions: &[],
        },
    ];
    let fig4_path = dir.join("fig4.svg");
    fig4(&fig4_path, "C-GMR", &panels).unwrap();
    let svg = assert_svg(&fig4_path, 20_000);
    assert!(svg.contains("Synthetic") && svg.contains("Single"));
    assert!(svg.contains("<rect") && svg.contains("<polyline"));
    // Region fills and reproductions are present.
    assert!(svg.contains("#CCE0F5") || svg.to_lowercase().contains("#cce0f5"));
    assert!(svg.to_lowercase().contains("#d7191c"));

    let rows = [
        row("C-GMR", &[0.5, 0.7, 0.9, 1.4]),
        row("SEDS", &[0.0, 0.0, 0.0, 1.0, 3.0]),
        row("GMR", &[2.0]),
    ];
    for (name, log) in [("bars_log.svg", true), ("bars_linear.svg", false)] {
        let path = dir.join(name);
        quantile_bars(&path, "Area error", "area (mm^2)", &rows, log).unwrap();
        let svg = assert_svg(&path, 2_000);
        assert!(svg.contains("C-GMR") && svg.contains("SEDS") && svg.contains("Area error"));
        assert_eq!(svg.contains("axis floor"), log, "{name}: clamping caption");
    }

    let (a, b) = (dir.join("fig9a.svg"), dir.join("fig9b.svg"));
    fig9(&a, &b, &demos, &model, [-5.0, 5.0]).unwrap();
    let svg_a = assert_svg(&a, 10_000);
    assert!(svg_a.contains("stroke-dasharray") || svg_a.contains("stayed in"));
    assert_svg(&b, 10_000);
    eprintln!("synthetic figures in {}", dir.display());
}

#[test]
fn bad_inputs_are_errors() {
    let dir = out_dir("errors");
    let path = dir.join("x.svg");
    assert!(matches!(
        fig4(&path, "C-GMR", &[]),
        Err(FigureError::Empty { .. })
    ));
    assert!(matches!(
        quantile_bars(&path, "t", "y", &[], true),
        Err(FigureError::Empty { .. })
    ));
    let demos = synthetic_demos(2);
    let model = learn(&demos);
    let no_demos = [Fig4Panel {
        name: "Empty",
        demos: &[],
        model: &model,
        reproductions: &[],
    }];
    match fig4(&path, "C-GMR", &no_demos) {
        Err(FigureError::NoDemonstrations { panel }) => assert_eq!(panel, "Empty"),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        fig9(&path, &path, &[], &model, [0.0, 0.0]),
        Err(FigureError::Empty { .. })
    ));
    match fig9(&path, &path, &demos, &model, [f64::NAN, 0.0]) {
        Err(FigureError::Simulation { panel, .. }) => assert_eq!(panel, "b"),
        other => panic!("{other:?}"),
    }
    let flat = Demonstration::from_positions(vec![0.0, 1.0], vec![1.0, 2.0, 3.0, 0.0, 0.0, 0.0], 3)
        .unwrap();
    assert!(matches!(
        fig9(&path, &path, &[flat], &model, [0.0, 0.0]),
        Err(FigureError::NotPlanar { dim: 3, .. })
    ));
    // An unwritable path is a drawing error naming the file.
    let missing = dir.join("no-such-dir").join("x.svg");
    match quantile_bars(&missing, "t", "y", &[row("a", &[1.0])], false) {
        Err(FigureError::Draw { path, .. }) => assert_eq!(path, missing),
        other => panic!("{other:?}"),
    }
}

#[test]
fn renders_lasa_figures() {
    let Some(lasa) = cgmr_testkit::lasa_dir("renders_lasa_figures") else {
        return;
    };
    let dir = out_dir("lasa");
    let config = CgmrConfig::builder().components(1..=8).build().unwrap();
    let motions: Vec<_> = ["Sshape", "Angle", "GShape", "Worm"]
        .iter()
        .map(|name| {
            let motion = cgmr_data::load_motion(&lasa, name).unwrap();
            let (model, _) = config.learn(&motion.demos).unwrap();
            let reproductions = reproduce(&model, &motion.demos);
            (motion, model, reproductions)
        })
        .collect();
    let panels: Vec<Fig4Panel<'_>> = motions
        .iter()
        .map(|(motion, model, reproductions)| Fig4Panel {
            name: &motion.name,
            demos: &motion.demos,
            model,
            reproductions,
        })
        .collect();
    let path = dir.join("fig4.svg");
    fig4(&path, "C-GMR", &panels).unwrap();
    assert_svg(&path, 50_000);
    let (sshape, model, _) = &motions[0];
    let (a, b) = (dir.join("fig9a.svg"), dir.join("fig9b.svg"));
    fig9(&a, &b, &sshape.demos, model, [-25.0, 25.0]).unwrap();
    assert_svg(&a, 10_000);
    assert_svg(&b, 10_000);
    eprintln!("LASA figures in {}", dir.display());
}
