//! Demonstration area, target ball, and the classification of a state.

use cgmr_gmm::Gmr;
use serde::{Deserialize, Serialize};

use crate::RegionError;

/// Which of the paper's three regions a state is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Region {
    /// `D_r`: inside the demonstration area and outside the target ball; controller off.
    Demonstration,
    /// `B_r`: within the radius of the target; controller on.
    TargetBall,
    /// `C_r`: everywhere else; controller on.
    Contraction,
}

impl Region {
    /// The paper's `c(x)`: 0 in `D_r`, 1 in `B_r` and `C_r`.
    pub fn activation(self) -> f64 {
        match self {
            Region::Demonstration => 0.0,
            Region::TargetBall | Region::Contraction => 1.0,
        }
    }
}

/// The demonstration area `D_tot`: the set where some component's unweighted input density
/// reaches its threshold `delta^k` (paper equation (8), errata E6).
///
/// Serialised as its [`AreaParts`]; deserialising validates them as
/// [`DemonstrationArea::from_parts`] does.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "AreaParts", into = "AreaParts")]
pub struct DemonstrationArea {
    alpha: f64,
    /// `ln delta^k`, or `None` for a component that wins no training point (it must not
    /// enlarge the area).
    log_thresholds: Vec<Option<f64>>,
}

/// The stored parameters of a [`DemonstrationArea`], unvalidated: what a model file holds.
/// [`DemonstrationArea::from_parts`] (or `try_from`) checks them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AreaParts {
    /// `alpha` in `(0, 1]`.
    pub alpha: f64,
    /// `ln delta^k` per component; `None` for a component without training points.
    pub log_thresholds: Vec<Option<f64>>,
}

impl TryFrom<AreaParts> for DemonstrationArea {
    type Error = RegionError;
    fn try_from(parts: AreaParts) -> Result<Self, RegionError> {
        DemonstrationArea::from_parts(parts.alpha, parts.log_thresholds)
    }
}

impl From<DemonstrationArea> for AreaParts {
    fn from(area: DemonstrationArea) -> Self {
        AreaParts {
            alpha: area.alpha,
            log_thresholds: area.log_thresholds,
        }
    }
}

impl DemonstrationArea {
    /// Builds the area from the training positions (`n x m` row-major, `m` the GMR's input
    /// dimension) and `alpha` in `(0, 1]`.
    ///
    /// Each point goes to the component with the largest unweighted density
    /// `N(x | m_x^k, Sigma_xx^k)` (the lowest index on an exact tie); the threshold of
    /// component `k` is `ln alpha + min` of the log-densities of its points.
    ///
    /// # Errors
    /// [`RegionError::InvalidAlpha`], [`RegionError::NoTrainingPoints`],
    /// [`RegionError::LengthMismatch`] if `positions` is not a multiple of `m`,
    /// [`RegionError::NonFinite`].
    pub fn from_training(gmr: &Gmr, positions: &[f64], alpha: f64) -> Result<Self, RegionError> {
        if !(alpha > 0.0 && alpha <= 1.0) {
            return Err(RegionError::InvalidAlpha { alpha });
        }
        let m = gmr.input_dim();
        if positions.is_empty() {
            return Err(RegionError::NoTrainingPoints);
        }
        if !positions.len().is_multiple_of(m) {
            return Err(RegionError::LengthMismatch {
                what: "training positions (a multiple of the input dimension)",
                expected: positions.len() / m * m,
                actual: positions.len(),
            });
        }
        if let Some(index) = positions.iter().position(|v| !v.is_finite()) {
            return Err(RegionError::NonFinite {
                what: "training positions",
                index,
            });
        }
        let mut minima: Vec<Option<f64>> = vec![None; gmr.n_components()];
        let mut scratch = gmr.scratch();
        for x in positions.chunks_exact(m) {
            gmr.evaluate(x, &mut scratch);
            let (winner, best) = scratch.log_densities().iter().enumerate().fold(
                (0, f64::NEG_INFINITY),
                |(kb, vb), (k, &v)| {
                    if v > vb { (k, v) } else { (kb, vb) }
                },
            );
            let slot = &mut minima[winner];
            *slot = Some(slot.map_or(best, |current: f64| current.min(best)));
        }
        let ln_alpha = alpha.ln();
        let log_thresholds = minima
            .into_iter()
            .map(|m| m.map(|v| v + ln_alpha))
            .collect();
        Ok(DemonstrationArea {
            alpha,
            log_thresholds,
        })
    }

    /// An area from stored parameters (a model file's), validated.
    ///
    /// # Errors
    /// [`RegionError::InvalidAlpha`] unless `0 < alpha <= 1`;
    /// [`RegionError::InvalidThreshold`] for a NaN or infinite threshold.
    pub fn from_parts(alpha: f64, log_thresholds: Vec<Option<f64>>) -> Result<Self, RegionError> {
        if !(alpha > 0.0 && alpha <= 1.0) {
            return Err(RegionError::InvalidAlpha { alpha });
        }
        let bad = log_thresholds
            .iter()
            .enumerate()
            .find_map(|(component, t)| t.filter(|v| !v.is_finite()).map(|v| (component, v)));
        if let Some((component, value)) = bad {
            return Err(RegionError::InvalidThreshold { component, value });
        }
        Ok(DemonstrationArea {
            alpha,
            log_thresholds,
        })
    }

    /// The `alpha` the area was built with.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// `ln delta^k` per component; `None` for components that won no training point.
    pub fn log_thresholds(&self) -> &[Option<f64>] {
        &self.log_thresholds
    }

    /// Whether the point whose per-component unweighted input log-densities are
    /// `log_densities` (as [`cgmr_gmm::GmrScratch::log_densities`] holds them) is in `D_tot`.
    ///
    /// # Panics
    /// If `log_densities` does not have one entry per component.
    #[inline]
    #[track_caller]
    pub fn contains(&self, log_densities: &[f64]) -> bool {
        assert_eq!(
            log_densities.len(),
            self.log_thresholds.len(),
            "one log-density per component"
        );
        self.log_thresholds
            .iter()
            .zip(log_densities)
            .any(|(threshold, &l)| matches!(threshold, Some(t) if l >= *t))
    }
}

impl DemonstrationArea {
    /// The region of `x` for a given target ball, from its per-component unweighted input
    /// log-densities: `B_r` first (as the paper checks it first, and `D_r = D_tot \ B_r`),
    /// then `D_r`, else `C_r`. [`Regions::classify`] is this with the ball it holds.
    ///
    /// # Panics
    /// If a length does not match.
    #[inline]
    #[track_caller]
    pub fn classify(&self, x: &[f64], log_densities: &[f64], ball: &TargetBall) -> Region {
        if ball.contains(x) {
            Region::TargetBall
        } else if self.contains(log_densities) {
            Region::Demonstration
        } else {
            Region::Contraction
        }
    }
}

/// The ball `B_r` of radius `r` (Euclidean) around the target. Deserialising validates as
/// [`TargetBall::new`] does.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "BallParts", into = "BallParts")]
pub struct TargetBall {
    center: Vec<f64>,
    radius: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct BallParts {
    center: Vec<f64>,
    radius: f64,
}

impl TryFrom<BallParts> for TargetBall {
    type Error = RegionError;
    fn try_from(parts: BallParts) -> Result<Self, RegionError> {
        TargetBall::new(parts.center, parts.radius)
    }
}

impl From<TargetBall> for BallParts {
    fn from(ball: TargetBall) -> Self {
        BallParts {
            center: ball.center,
            radius: ball.radius,
        }
    }
}

impl TargetBall {
    /// A ball around `center`.
    ///
    /// # Errors
    /// [`RegionError::InvalidRadius`] for a negative or non-finite radius;
    /// [`RegionError::NonFinite`] for a non-finite centre.
    pub fn new(center: Vec<f64>, radius: f64) -> Result<Self, RegionError> {
        if !(radius >= 0.0 && radius.is_finite()) {
            return Err(RegionError::InvalidRadius { radius });
        }
        if let Some(index) = center.iter().position(|v| !v.is_finite()) {
            return Err(RegionError::NonFinite {
                what: "target",
                index,
            });
        }
        Ok(TargetBall { center, radius })
    }

    /// The paper's rule: the radius is `fraction` of the distance from `start` to `target`
    /// (0.15 in the paper's experiments).
    ///
    /// # Errors
    /// As [`TargetBall::new`], and [`RegionError::LengthMismatch`] if `start` and `target`
    /// differ in dimension.
    pub fn from_start(start: &[f64], target: Vec<f64>, fraction: f64) -> Result<Self, RegionError> {
        if start.len() != target.len() {
            return Err(RegionError::LengthMismatch {
                what: "start point",
                expected: target.len(),
                actual: start.len(),
            });
        }
        let distance = euclidean(start, &target);
        TargetBall::new(target, fraction * distance)
    }

    /// The target `x*`.
    pub fn center(&self) -> &[f64] {
        &self.center
    }

    /// Moves the ball to a new centre of the same dimension, keeping its radius; in place
    /// (no allocation), for a moving target.
    ///
    /// # Errors
    /// [`RegionError::LengthMismatch`] / [`RegionError::NonFinite`]; the ball is unchanged.
    pub fn move_to(&mut self, center: &[f64]) -> Result<(), RegionError> {
        if center.len() != self.center.len() {
            return Err(RegionError::LengthMismatch {
                what: "target",
                expected: self.center.len(),
                actual: center.len(),
            });
        }
        if let Some(index) = center.iter().position(|v| !v.is_finite()) {
            return Err(RegionError::NonFinite {
                what: "target",
                index,
            });
        }
        self.center.copy_from_slice(center);
        Ok(())
    }

    /// Sets the radius (finite, >= 0), keeping the centre.
    ///
    /// # Errors
    /// [`RegionError::InvalidRadius`]; the ball is unchanged.
    pub fn set_radius(&mut self, radius: f64) -> Result<(), RegionError> {
        if !(radius >= 0.0 && radius.is_finite()) {
            return Err(RegionError::InvalidRadius { radius });
        }
        self.radius = radius;
        Ok(())
    }

    /// The radius `r`.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Whether `||x - x*|| <= r`.
    ///
    /// # Panics
    /// If `x` does not have the target's dimension.
    #[inline]
    #[track_caller]
    pub fn contains(&self, x: &[f64]) -> bool {
        assert_eq!(x.len(), self.center.len(), "point has the wrong dimension");
        let sq: f64 = x
            .iter()
            .zip(&self.center)
            .map(|(a, b)| (a - b) * (a - b))
            .sum();
        sq <= self.radius * self.radius
    }
}

fn euclidean(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// The demonstration area and the target ball together: classifies states.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Regions {
    area: DemonstrationArea,
    ball: TargetBall,
}

impl Regions {
    /// Pairs an area with a ball.
    ///
    /// # Errors
    /// Never at present; the `Result` leaves room for checks between the two.
    pub fn new(area: DemonstrationArea, ball: TargetBall) -> Result<Self, RegionError> {
        Ok(Regions { area, ball })
    }

    /// The demonstration area.
    pub fn area(&self) -> &DemonstrationArea {
        &self.area
    }

    /// The target ball.
    pub fn ball(&self) -> &TargetBall {
        &self.ball
    }

    /// Classifies `x` given its per-component unweighted input log-densities: `B_r` first
    /// (as the paper checks it first, and `D_r = D_tot \ B_r`), then `D_r`, else `C_r`.
    ///
    /// # Panics
    /// If a length does not match.
    #[inline]
    #[track_caller]
    pub fn classify(&self, x: &[f64], log_densities: &[f64]) -> Region {
        self.area.classify(x, log_densities, &self.ball)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cgmr_gmm::GaussianMixture;

    fn identity4() -> Vec<f64> {
        let mut c = vec![0.0; 16];
        for i in 0..4 {
            c[i * 5] = 1.0;
        }
        c
    }

    /// Two components far apart in position; the second has a tiny weight.
    fn two_component_gmr() -> Gmr {
        let means = vec![0.0, 0.0, 1.0, 0.0, 10.0, 0.0, 1.0, 0.0];
        GaussianMixture::new(
            4,
            vec![0.99, 0.01],
            means,
            [identity4(), identity4()].concat(),
        )
        .unwrap()
        .regression(2)
        .unwrap()
    }

    #[test]
    fn thresholds_use_unweighted_densities() {
        let gmr = two_component_gmr();
        // A point at 6 is nearer to component 1 (mean 10) than to 0 (mean 0) in unweighted
        // density, although the weighted responsibilities favour neither strongly... E6 says
        // the unweighted density decides, so component 1 wins it.
        let area =
            DemonstrationArea::from_training(&gmr, &[0.0, 0.0, 1.0, 0.0, 6.0, 0.0], 1.0).unwrap();
        let t = area.log_thresholds();
        let log_n = |d2: f64| -(2.0 * std::f64::consts::PI).ln() - 0.5 * d2;
        assert!((t[0].unwrap() - log_n(1.0)).abs() < 1e-12);
        assert!((t[1].unwrap() - log_n(16.0)).abs() < 1e-12);
    }

    #[test]
    fn component_without_points_adds_nothing() {
        let gmr = two_component_gmr();
        let area = DemonstrationArea::from_training(&gmr, &[0.0, 0.0, 1.0, 0.0], 0.1).unwrap();
        assert!(area.log_thresholds()[1].is_none());
        let mut scratch = gmr.scratch();
        gmr.evaluate(&[10.0, 0.0], &mut scratch);
        // At component 1's mean, only component 1's density is high: not in the area.
        assert!(!area.contains(scratch.log_densities()));
    }

    #[test]
    fn every_training_point_is_inside() {
        let gmr = two_component_gmr();
        let points = [0.0, 0.0, 1.0, 0.5, 2.0, -1.0, 9.0, 0.0, 12.0, 1.0];
        let area = DemonstrationArea::from_training(&gmr, &points, 0.1).unwrap();
        let mut scratch = gmr.scratch();
        for x in points.chunks_exact(2) {
            gmr.evaluate(x, &mut scratch);
            assert!(area.contains(scratch.log_densities()));
        }
        // Far away, outside (and the log-densities are finite there).
        gmr.evaluate(&[1e6, -1e6], &mut scratch);
        assert!(!area.contains(scratch.log_densities()));
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let gmr = two_component_gmr();
        assert_eq!(
            DemonstrationArea::from_training(&gmr, &[0.0, 0.0], 0.0),
            Err(RegionError::InvalidAlpha { alpha: 0.0 })
        );
        assert!(matches!(
            DemonstrationArea::from_training(&gmr, &[0.0, 0.0], f64::NAN),
            Err(RegionError::InvalidAlpha { .. })
        ));
        assert_eq!(
            DemonstrationArea::from_training(&gmr, &[], 0.1),
            Err(RegionError::NoTrainingPoints)
        );
        assert!(matches!(
            DemonstrationArea::from_training(&gmr, &[0.0, 0.0, 1.0], 0.1),
            Err(RegionError::LengthMismatch { .. })
        ));
        assert_eq!(
            DemonstrationArea::from_training(&gmr, &[0.0, f64::INFINITY], 0.1),
            Err(RegionError::NonFinite {
                what: "training positions",
                index: 1
            })
        );
        assert_eq!(
            TargetBall::new(vec![0.0], -1.0),
            Err(RegionError::InvalidRadius { radius: -1.0 })
        );
        assert!(matches!(
            TargetBall::from_start(&[1.0], vec![0.0, 0.0], 0.15),
            Err(RegionError::LengthMismatch { .. })
        ));
    }

    #[test]
    fn ball_radius_from_start() {
        let ball = TargetBall::from_start(&[3.0, 4.0], vec![0.0, 0.0], 0.15).unwrap();
        assert!((ball.radius() - 0.75).abs() < 1e-15);
        assert!(ball.contains(&[0.75, 0.0]));
        assert!(!ball.contains(&[0.76, 0.0]));
    }

    #[test]
    fn deserialising_validates() {
        let gmr = two_component_gmr();
        let area = DemonstrationArea::from_training(&gmr, &[0.0, 0.0, 9.0, 0.0], 0.1).unwrap();
        let text = serde_json::to_string(&area).unwrap();
        assert_eq!(
            serde_json::from_str::<DemonstrationArea>(&text).unwrap(),
            area
        );
        for (bad, expected) in [
            (r#"{"alpha":0.0,"log_thresholds":[null]}"#, "alpha"),
            (r#"{"alpha":-0.5,"log_thresholds":[null]}"#, "alpha"),
            (r#"{"alpha":1.5,"log_thresholds":[null]}"#, "alpha"),
        ] {
            let error = serde_json::from_str::<DemonstrationArea>(bad).unwrap_err();
            assert!(error.to_string().contains(expected), "{bad}: {error}");
        }
        assert!(matches!(
            DemonstrationArea::from_parts(f64::NAN, vec![]),
            Err(RegionError::InvalidAlpha { .. })
        ));
        assert!(matches!(
            DemonstrationArea::from_parts(0.1, vec![Some(f64::NAN)]),
            Err(RegionError::InvalidThreshold { component: 0, .. })
        ));
        assert!(matches!(
            DemonstrationArea::from_parts(0.1, vec![None, Some(f64::NEG_INFINITY)]),
            Err(RegionError::InvalidThreshold { component: 1, .. })
        ));
        assert!(serde_json::from_str::<TargetBall>(r#"{"center":[0.0],"radius":-1.0}"#).is_err());
        assert!(serde_json::from_str::<TargetBall>(r#"{"center":[0.0],"radius":1.0}"#).is_ok());
    }

    #[test]
    fn a_ball_moves_in_place() {
        let mut ball = TargetBall::new(vec![0.0, 0.0], 1.0).unwrap();
        ball.move_to(&[3.0, 4.0]).unwrap();
        assert_eq!(ball.center(), &[3.0, 4.0]);
        assert!(ball.contains(&[3.5, 4.0]));
        assert!(ball.move_to(&[1.0]).is_err());
        assert!(ball.move_to(&[1.0, f64::NAN]).is_err());
        assert!(ball.set_radius(f64::INFINITY).is_err());
        assert_eq!(ball.center(), &[3.0, 4.0]);
        assert_eq!(ball.radius(), 1.0);
    }
}
