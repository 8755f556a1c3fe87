//! C-GMR on the LASA Handwriting Dataset (read at run time; never committed): every
//! reproduction and every grid start reaches the target, while the plain GMR stalls at
//! spurious attractors; and the stall handling of errata E7 against the paper's rule.
//!
//! Without the data the test says so on stderr and returns, except under CI (env `CI`),
//! where missing data is a failure.

use cgmr_core::{Outcome, RolloutConfig, VectorField, rollout};
use cgmr_data::Demonstration;
use cgmr_data::lasa::{SINGLE_PATTERN, load_motion};
use cgmr_sim::{CgmrConfig, CgmrModel, GmrField};
use cgmr_testkit::lasa_dir;

fn learn(demos: &[Demonstration], stall: Option<f64>) -> CgmrModel {
    let config = CgmrConfig::builder()
        .subsample(10)
        .seed(0)
        .stall_detection(stall)
        .build()
        .unwrap();
    config.learn(demos).unwrap().0
}

/// The bounding box of all demonstration positions, scaled by `factor` about its centre.
fn grid(demos: &[Demonstration], factor: f64, n: usize) -> Vec<[f64; 2]> {
    let (lo, hi) = cgmr_data::bounding_box(demos).unwrap();
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let half = [
        (hi[0] - lo[0]) / 2.0 * factor,
        (hi[1] - lo[1]) / 2.0 * factor,
    ];
    let mut points = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let u = -1.0 + 2.0 * i as f64 / (n - 1) as f64;
            let v = -1.0 + 2.0 * j as f64 / (n - 1) as f64;
            points.push([centre[0] + u * half[0], centre[1] + v * half[1]]);
        }
    }
    points
}

#[test]
fn every_lasa_rollout_reaches_the_target_and_gmr_stalls() {
    let Some(dir) = lasa_dir("every_lasa_rollout_reaches_the_target_and_gmr_stalls") else {
        return;
    };
    let config = RolloutConfig::default();
    let gmr_config = RolloutConfig::builder().max_time(20.0).build().unwrap();
    let mut spurious_total = 0;
    let mut grid_total = 0;
    for name in SINGLE_PATTERN {
        let motion = load_motion(&dir, name).unwrap();
        let demos = &motion.demos[..3];
        let model = learn(demos, None);
        for (i, demo) in demos.iter().enumerate() {
            let r = model.rollout(demo.start(), &config).unwrap();
            assert_eq!(
                r.trajectory.outcome(),
                Outcome::Converged,
                "{name}: reproduction of demo {i} ended at {:?}",
                r.trajectory.last()
            );
        }
        let field = GmrField::new(model.gmr().clone()).unwrap();
        let mut scratch = field.scratch();
        let mut velocity = [0.0; 2];
        let mut spurious = 0;
        for start in grid(demos, 3.0, 20) {
            let r = model.rollout(&start, &config).unwrap();
            assert!(
                r.trajectory.converged(),
                "{name}: grid start {start:?} ended at {:?} ({:?})",
                r.trajectory.last(),
                r.trajectory.outcome()
            );
            let plain = rollout(&field, &start, model.target(), &gmr_config).unwrap();
            if !plain.converged() {
                field.velocity(plain.last(), &mut velocity, &mut scratch);
                if velocity.iter().map(|v| v * v).sum::<f64>().sqrt() < 1.0 {
                    spurious += 1;
                }
            }
            grid_total += 1;
        }
        eprintln!(
            "{name:>16}: plain GMR stops at a spurious attractor from {spurious:3} of 400 grid starts"
        );
        spurious_total += spurious;
    }
    eprintln!(
        "plain GMR: {spurious_total} of {grid_total} grid starts end at a spurious attractor (< 1 mm/s, 20 s cap)"
    );
    assert!(
        spurious_total > 0,
        "the plain GMR should show spurious attractors on LASA (paper Fig. 1)"
    );
}

/// Errata E7: the paper waits for t_max at a stall inside D_r; stall handling switches the
/// controller on at once. Both reach the target; the numbers are printed for docs/method.md.
#[test]
fn stall_handling_against_the_paper_rule() {
    let Some(dir) = lasa_dir("stall_handling_against_the_paper_rule") else {
        return;
    };
    let config = RolloutConfig::default();
    let (mut paper_time, mut stall_time, mut stalls, mut waits, mut count) = (0.0, 0.0, 0, 0, 0);
    for name in SINGLE_PATTERN {
        let motion = load_motion(&dir, name).unwrap();
        let demos = &motion.demos[..3];
        let paper = learn(demos, None);
        let ours = learn(demos, Some(0.05));
        for demo in demos {
            let a = paper.rollout(demo.start(), &config).unwrap();
            let b = ours.rollout(demo.start(), &config).unwrap();
            assert!(
                a.trajectory.converged() && b.trajectory.converged(),
                "{name}"
            );
            if a.trajectory.duration() > paper.activation().t_max {
                waits += 1;
            }
            stalls += usize::from(b.stalled);
            paper_time += a.trajectory.duration();
            stall_time += b.trajectory.duration();
            count += 1;
        }
    }
    eprintln!(
        "E7 over {count} LASA reproductions: paper rule mean duration {:.2} s ({waits} waited for t_max); \
         with stall handling {:.2} s ({stalls} stalls switched early)",
        paper_time / count as f64,
        stall_time / count as f64
    );
    assert!(stall_time <= paper_time * (1.0 + 1e-9) + 1e-9 || stalls == 0);
}

/// Paper section 3.4 / Fig. 9: Sshape from starts anywhere, and moved to x* = [-25, 25].
#[test]
fn sshape_generalises_to_new_starts_and_a_new_target() {
    let Some(dir) = lasa_dir("sshape_generalises_to_new_starts_and_a_new_target") else {
        return;
    };
    let motion = load_motion(&dir, "Sshape").unwrap();
    let demos = &motion.demos[..3];
    let model = learn(demos, None);
    let moved = model.with_target(vec![-25.0, 25.0]).unwrap();
    let config = RolloutConfig::default();
    let starts: Vec<[f64; 2]> = demos
        .iter()
        .map(|d| [d.start()[0], d.start()[1]])
        .chain(grid(demos, 1.5, 5))
        .collect();
    for start in &starts {
        for m in [&model, &moved] {
            let r = m.rollout(start, &config).unwrap();
            assert!(
                r.trajectory.converged(),
                "from {start:?} to {:?}",
                m.target()
            );
            let end = r.trajectory.last();
            let miss = ((end[0] - m.target()[0]).powi(2) + (end[1] - m.target()[1]).powi(2)).sqrt();
            assert!(miss <= r.trajectory.tolerance());
        }
    }
}
