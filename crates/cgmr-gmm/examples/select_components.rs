//! Model selection on a synthetic motion: fits K = 1..=10 by EM, prints the scores, keeps
//! the BIC-best model and writes it to a model file.
//!
//! Run with `cargo run -p cgmr-gmm --example select_components [-- OUTPUT.cgmr]`.

use cgmr_gmm::{Criterion, EmConfig, GaussianMixture, GmmError, select_components};

/// Rows `[x1, x2, v1, v2]` along a spiral converging to the origin, 3 demonstrations of
/// 100 samples each, slightly shifted from one another.
fn synthetic_motion() -> Vec<f64> {
    let mut rows = Vec::with_capacity(300 * 4);
    for demo in 0..3 {
        let shift = demo as f64 - 1.0;
        for i in 0..100 {
            let s = i as f64 / 99.0;
            let (angle, radius) = (4.0 * s, 30.0 * (1.0 - s) + shift);
            let (x, y) = (radius * angle.cos(), radius * angle.sin());
            // d/ds of (r cos a, r sin a) with dr/ds = -30, da/ds = 4, over a 4 s motion.
            let vx = (-30.0 * angle.cos() - 4.0 * radius * angle.sin()) / 4.0;
            let vy = (-30.0 * angle.sin() + 4.0 * radius * angle.cos()) / 4.0;
            rows.extend_from_slice(&[x, y, vx, vy]);
        }
    }
    rows
}

fn main() -> Result<(), GmmError> {
    let data = synthetic_motion();
    let template = EmConfig::builder(1).build()?;
    let selection = select_components(1..=10, &template, 4, &data, Criterion::Bic)?;
    println!("   K   mean ll        BIC        AIC  iterations converged");
    for s in &selection.scores {
        println!(
            "{:>4} {:>9.4} {:>10.1} {:>10.1} {:>11} {}",
            s.n_components, s.mean_log_likelihood, s.bic, s.aic, s.iterations, s.converged
        );
    }
    println!("BIC chooses K = {}", selection.best_n_components);

    let path = std::env::args()
        .nth(1)
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("cgmr-example-mixture.cgmr"));
    selection.best_model.save(&path)?;
    let back = GaussianMixture::load(&path)?;
    assert_eq!(back, selection.best_model);
    println!("saved and reloaded {}", path.display());
    Ok(())
}
