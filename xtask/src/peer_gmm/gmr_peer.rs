//! GMR prediction, ours against the Python `gmr` package and a plain NumPy version, from
//! identical mixture parameters on identical points.

use cgmr_gmm::{EmConfig, Gmr};
use serde::{Deserialize, Serialize};

use super::PeerError;
use super::timing::{Sample, timed};

/// The mixture both sides predict from and the points they predict at.
pub(super) struct GmrSetup {
    pub(super) gmr: Gmr,
    /// `n x 2` row-major.
    pub(super) points: Vec<f64>,
}

/// Fits our EM with `k` components on `rows` (`[x1, x2, v1, v2]`, data units) and draws
/// `n_points` inputs uniformly in the positions' bounding box widened by 10% on each side.
pub(super) fn setup(
    name: &str,
    rows: &[[f64; 4]],
    k: usize,
    seed: u64,
    n_points: usize,
) -> Result<GmrSetup, PeerError> {
    let fit_error = |source| PeerError::Fit {
        name: name.to_owned(),
        source,
    };
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let config = EmConfig::builder(k)
        .scaling(cgmr_gmm::Scaling::None)
        .seed(seed)
        .build()
        .map_err(fit_error)?;
    let (mixture, _) = config.fit(4, &flat).map_err(fit_error)?;
    let gmr = mixture.regression(2).map_err(PeerError::Gmr)?;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for r in rows {
        for i in 0..2 {
            lo[i] = lo[i].min(r[i]);
            hi[i] = hi[i].max(r[i]);
        }
    }
    let mut state = seed ^ 0x5eed_9e37_79b9_7f4a;
    let mut points = Vec::with_capacity(2 * n_points);
    for _ in 0..n_points {
        for i in 0..2 {
            let w = hi[i] - lo[i];
            points.push(lo[i] - 0.1 * w + 1.2 * w * unit(&mut state));
        }
    }
    Ok(GmrSetup { gmr, points })
}

/// A uniform draw in `[0, 1)` (splitmix64).
fn unit(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Our batch prediction of every point of `x` (`Gmr::predict_batch`: four points across
/// the SIMD lanes), timed.
pub(super) fn our_batch(gmr: &Gmr, x: &[f64], out: &mut [f64]) -> Result<Sample, PeerError> {
    let (result, sample) = timed(|| gmr.predict_batch(x, out));
    result.map_err(PeerError::Gmr)?;
    std::hint::black_box(&out);
    Ok(sample)
}

/// One `Gmr::predict` call per point of `x`, as a control loop makes them, timed over the
/// loop.
pub(super) fn our_single(gmr: &Gmr, x: &[f64], out: &mut [f64]) -> Sample {
    let mut scratch = gmr.scratch();
    let (m, o) = (gmr.input_dim(), gmr.output_dim());
    let ((), sample) = timed(|| {
        for (xi, yi) in x.chunks_exact(m).zip(out.chunks_exact_mut(o)) {
            gmr.predict(std::hint::black_box(xi), yi, &mut scratch);
        }
    });
    std::hint::black_box(&out);
    sample
}

/// The mixture's parameters, as `peer_server.py` takes them.
#[derive(Serialize)]
pub(super) struct ModelRequest {
    op: &'static str,
    weights: Vec<f64>,
    means: Vec<Vec<f64>>,
    covariances: Vec<Vec<Vec<f64>>>,
    input_dim: usize,
}

impl ModelRequest {
    pub(super) fn of(gmr: &Gmr) -> Self {
        let mixture = gmr.mixture();
        let d = mixture.dim();
        let means = mixture
            .means()
            .chunks_exact(d)
            .map(<[f64]>::to_vec)
            .collect();
        let covariances = mixture
            .covariances()
            .chunks_exact(d * d)
            .map(|c| c.chunks_exact(d).map(<[f64]>::to_vec).collect())
            .collect();
        ModelRequest {
            op: "gmr_model",
            weights: mixture.weights().to_vec(),
            means,
            covariances,
            input_dim: gmr.input_dim(),
        }
    }
}

#[derive(Serialize)]
pub(super) struct PointsRequest<'a> {
    pub(super) op: &'static str,
    pub(super) x: Vec<&'a [f64]>,
}

#[derive(Deserialize)]
pub(super) struct Ack {}

#[derive(Serialize)]
pub(super) struct PredictRequest {
    pub(super) op: &'static str,
    #[serde(rename = "impl")]
    pub(super) implementation: &'static str,
    pub(super) mode: &'static str,
    pub(super) count: usize,
    pub(super) return_outputs: bool,
}

#[derive(Deserialize)]
pub(super) struct PredictReply {
    pub(super) wall_s: f64,
    pub(super) cpu_s: f64,
    pub(super) calls: usize,
    pub(super) y: Option<Vec<Vec<f64>>>,
}

/// How far a peer's predictions are from ours.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(super) struct Agreement {
    /// Points compared.
    pub(super) points: usize,
    /// `max |ours - theirs|` over all outputs.
    pub(super) max_abs: f64,
    /// `max_abs / max |ours|`: the difference relative to the outputs' scale.
    pub(super) relative: f64,
    /// Outputs that are NaN or infinite on either side.
    pub(super) non_finite: usize,
}

/// The relative difference at or below which two predictions agree.
pub(super) const AGREEMENT: f64 = 1e-9;

impl Agreement {
    pub(super) fn holds(&self) -> bool {
        self.non_finite == 0 && self.relative <= AGREEMENT
    }
}

/// Compares our `ours` (`n x o` row-major) with a peer's rows.
///
/// # Errors
/// A one-line message if the shapes differ.
pub(super) fn agreement(ours: &[f64], theirs: &[Vec<f64>], o: usize) -> Result<Agreement, String> {
    if o == 0 || ours.len() != theirs.len() * o {
        return Err(format!(
            "{} rows against our {} points",
            theirs.len(),
            ours.len() / o.max(1)
        ));
    }
    let (mut max_abs, mut scale, mut non_finite) = (0.0f64, 0.0f64, 0);
    for (a, row) in ours.chunks_exact(o).zip(theirs) {
        if row.len() != o {
            return Err(format!("a row of {} outputs, expected {o}", row.len()));
        }
        for (x, y) in a.iter().zip(row) {
            if !x.is_finite() || !y.is_finite() {
                non_finite += 1;
                continue;
            }
            max_abs = max_abs.max((x - y).abs());
            scale = scale.max(x.abs());
        }
    }
    let relative = if scale > 0.0 {
        max_abs / scale
    } else if max_abs == 0.0 {
        0.0
    } else {
        f64::INFINITY
    };
    Ok(Agreement {
        points: theirs.len(),
        max_abs,
        relative,
        non_finite,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agreement_check() {
        let ours = [1.0, -2.0, 0.5, 4.0];
        let same = agreement(&ours, &[vec![1.0, -2.0], vec![0.5, 4.0]], 2).unwrap();
        assert_eq!(same.max_abs, 0.0);
        assert!(same.holds());
        let close = agreement(&ours, &[vec![1.0, -2.0], vec![0.5, 4.0 + 4e-10]], 2).unwrap();
        assert!(
            (close.relative - 1e-10).abs() < 1e-15 && close.holds(),
            "{close:?}"
        );
        let far = agreement(&ours, &[vec![1.0, -2.0 + 1e-6], vec![0.5, 4.0]], 2).unwrap();
        assert!(!far.holds());
        let nan = agreement(&ours, &[vec![f64::NAN, -2.0], vec![0.5, 4.0]], 2).unwrap();
        assert_eq!(nan.non_finite, 1);
        assert!(!nan.holds());
        assert!(agreement(&ours, &[vec![1.0, -2.0]], 2).is_err());
        assert!(agreement(&ours, &[vec![1.0], vec![0.5, 4.0]], 2).is_err());
    }

    #[test]
    fn uniform_draws() {
        let mut s = 1;
        let draws: Vec<f64> = (0..1000).map(|_| unit(&mut s)).collect();
        assert!(draws.iter().all(|u| (0.0..1.0).contains(u)));
        let mean = draws.iter().sum::<f64>() / 1000.0;
        assert!((mean - 0.5).abs() < 0.05, "{mean}");
    }

    #[test]
    fn model_request_shapes() {
        let mixture = cgmr_gmm::GaussianMixture::new(
            4,
            vec![0.25, 0.75],
            vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0],
            [
                1.0, 0.0, 0.2, 0.0, 0.0, 1.0, 0.0, 0.2, 0.2, 0.0, 1.0, 0.0, 0.0, 0.2, 0.0, 1.0,
            ]
            .repeat(2),
        )
        .unwrap();
        let gmr = mixture.regression(2).unwrap();
        let request = ModelRequest::of(&gmr);
        assert_eq!(request.means.len(), 2);
        assert_eq!(request.means[1], vec![1.0; 4]);
        assert_eq!(request.covariances[0].len(), 4);
        assert_eq!(request.covariances[0][0][2], 0.2);
        assert_eq!(request.input_dim, 2);
    }
}

#[cfg(test)]
mod python_tests {
    use super::*;
    use crate::lasa_dir::workspace_root;
    use crate::peer_gmm::python::PythonServer;

    /// The NumPy GMR of `peer_server.py` against ours, when the virtual environment that
    /// `cargo xtask peers` makes is there (the test installs nothing).
    #[test]
    fn numpy_gmr_agrees_with_ours() {
        let python = workspace_root().join("target/peer-venv/bin/python3");
        let has_numpy = python.exists()
            && std::process::Command::new(&python)
                .args(["-c", "import numpy"])
                .status()
                .is_ok_and(|s| s.success());
        if !has_numpy {
            eprintln!(
                "skipped: no NumPy in {}; `cargo xtask peers` makes it",
                python.display()
            );
            return;
        }
        let mixture = cgmr_gmm::GaussianMixture::new(
            4,
            vec![0.3, 0.7],
            vec![0.0, 0.0, 1.0, -1.0, 3.0, 1.0, -2.0, 0.5],
            [
                [
                    1.0, 0.3, 0.2, 0.0, 0.3, 2.0, 0.1, 0.4, 0.2, 0.1, 1.0, 0.0, 0.0, 0.4, 0.0, 1.0,
                ],
                [
                    0.5, 0.0, 0.1, 0.1, 0.0, 0.5, 0.0, 0.2, 0.1, 0.0, 1.0, 0.3, 0.1, 0.2, 0.3, 1.0,
                ],
            ]
            .concat(),
        )
        .unwrap();
        let gmr = mixture.regression(2).unwrap();
        let x: Vec<f64> = (0..200).map(|i| (i as f64 * 0.37).sin() * 4.0).collect();
        let mut ours = vec![0.0; x.len()];
        our_batch(&gmr, &x, &mut ours).unwrap();
        let mut server = PythonServer::start(&python, 1).unwrap();
        server.request::<Ack>(&ModelRequest::of(&gmr)).unwrap();
        server
            .request::<Ack>(&PointsRequest {
                op: "gmr_points",
                x: x.chunks_exact(2).collect(),
            })
            .unwrap();
        for mode in ["batch", "single"] {
            let reply: PredictReply = server
                .request(&PredictRequest {
                    op: "predict",
                    implementation: "numpy",
                    mode,
                    count: 100,
                    return_outputs: true,
                })
                .unwrap();
            let a = agreement(&ours, &reply.y.unwrap(), 2).unwrap();
            assert!(a.holds(), "{mode}: {a:?}");
        }
        // An unknown implementation is a one-line error from the server.
        let bad = server.request::<PredictReply>(&PredictRequest {
            op: "predict",
            implementation: "nope",
            mode: "batch",
            count: 1,
            return_outputs: false,
        });
        assert!(bad.is_err());
    }
}
