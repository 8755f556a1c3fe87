//! The target-dependent part of the control law and the one implementation of the
//! controlled velocity (6) with the E3 law.

use cgmr_contraction::GainSet;
use cgmr_gmm::Gmr;

/// Everything of the control law that depends on the target `x*`: `x*` itself,
/// `A^k x* + b^k` per component, and the packed per-component arrays of the 2-D and 3-D
/// hot path.
/// A model holds one; each [`crate::Controller`] holds its own copy, so that moving a
/// running controller's target touches nothing shared and allocates nothing.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Steering {
    target: Vec<f64>,
    /// `A^k x* + b^k`, `K x m`.
    offsets: Vec<f64>,
    /// Hot-path copy for `m = 2` and `m = 3`.
    packed: Packed,
}

/// The per-component arrays of [`Steering::combine`] in one place, for the dimensions it
/// has a fixed-size path for.
#[derive(Clone, Debug, PartialEq)]
enum Packed {
    Two(Vec<PackedComponent<2>>),
    Three(Vec<PackedComponent<3>>),
    /// Any other dimension: the general path reads the model's arrays.
    General,
}

/// One component's `A` (row by row), `b`, `diag U` and `A x* + b`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct PackedComponent<const M: usize> {
    slope: [[f64; M]; M],
    offset: [f64; M],
    gain: [f64; M],
    at_target: [f64; M],
}

impl<const M: usize> PackedComponent<M> {
    const ZERO: Self = PackedComponent {
        slope: [[0.0; M]; M],
        offset: [0.0; M],
        gain: [0.0; M],
        at_target: [0.0; M],
    };

    /// Component `k`'s arrays, with `A x* + b` from `at_target`.
    fn of(gmr: &Gmr, gains: &GainSet, k: usize, at_target: &[f64]) -> Self {
        let (a, b, u) = (gmr.slope(k), gmr.offset(k), gains.gains_of(k));
        let mut c = Self::ZERO;
        for r in 0..M {
            c.slope[r].copy_from_slice(&a[r * M..(r + 1) * M]);
        }
        c.offset.copy_from_slice(b);
        c.gain.copy_from_slice(u);
        c.at_target.copy_from_slice(at_target);
        c
    }
}

impl Steering {
    /// The arrays for `target` (of the GMR's input dimension, checked by the caller).
    pub(crate) fn new(gmr: &Gmr, gains: &GainSet, target: &[f64]) -> Self {
        let (m, k_count) = (gmr.input_dim(), gmr.n_components());
        let mut steering = Steering {
            target: target.to_vec(),
            offsets: vec![0.0; k_count * m],
            packed: match m {
                2 => Packed::Two(vec![PackedComponent::ZERO; k_count]),
                3 => Packed::Three(vec![PackedComponent::ZERO; k_count]),
                _ => Packed::General,
            },
        };
        steering.retarget(gmr, gains, target);
        steering
    }

    /// Recomputes the arrays for a new target in place (no allocation).
    ///
    /// # Panics
    /// If `target` does not have the model's dimension.
    #[track_caller]
    pub(crate) fn retarget(&mut self, gmr: &Gmr, gains: &GainSet, target: &[f64]) {
        let m = gmr.input_dim();
        self.target.copy_from_slice(target);
        for k in 0..gmr.n_components() {
            gmr.component_prediction(k, target, &mut self.offsets[k * m..(k + 1) * m]);
        }
        let offsets = &self.offsets;
        match &mut self.packed {
            Packed::Two(packed) => pack(packed, gmr, gains, offsets),
            Packed::Three(packed) => pack(packed, gmr, gains, offsets),
            Packed::General => {}
        }
    }

    /// The target `x*`.
    pub(crate) fn target(&self) -> &[f64] {
        &self.target
    }

    /// The controlled velocity for given responsibilities `h` (from evaluating the GMR at
    /// `x`) and activation `omega`:
    /// `sum_k h_k [A^k x + b^k + omega (U^k (x - x*) - (A^k x* + b^k))]`, into `out`.
    #[inline]
    pub(crate) fn combine(
        &self,
        gmr: &Gmr,
        gains: &GainSet,
        x: &[f64],
        omega: f64,
        responsibilities: &[f64],
        out: &mut [f64],
    ) {
        match &self.packed {
            Packed::Two(packed) => {
                combine_fixed(packed, &self.target, x, omega, responsibilities, out)
            }
            Packed::Three(packed) => {
                combine_fixed(packed, &self.target, x, omega, responsibilities, out)
            }
            Packed::General => self.combine_general(gmr, gains, x, omega, responsibilities, out),
        }
    }

    /// [`Steering::combine`] for any dimension, from the model's arrays.
    fn combine_general(
        &self,
        gmr: &Gmr,
        gains: &GainSet,
        x: &[f64],
        omega: f64,
        responsibilities: &[f64],
        out: &mut [f64],
    ) {
        let m = gmr.input_dim();
        out.fill(0.0);
        for (k, &h) in responsibilities.iter().enumerate() {
            if h == 0.0 {
                continue;
            }
            let a = gmr.slope(k);
            let b = gmr.offset(k);
            let u = gains.gains_of(k);
            let offset = &self.offsets[k * m..(k + 1) * m];
            for r in 0..m {
                let row = &a[r * m..(r + 1) * m];
                let ax: f64 = row.iter().zip(x).map(|(a, xi)| a * xi).sum();
                let control = u[r] * (x[r] - self.target[r]) - offset[r];
                out[r] += h * (ax + b[r] + omega * control);
            }
        }
    }
}

/// Every component's [`PackedComponent`], `A x* + b` from `offsets` (`K x M`).
fn pack<const M: usize>(
    packed: &mut [PackedComponent<M>],
    gmr: &Gmr,
    gains: &GainSet,
    offsets: &[f64],
) {
    for (k, c) in packed.iter_mut().enumerate() {
        *c = PackedComponent::of(gmr, gains, k, &offsets[k * M..(k + 1) * M]);
    }
}

/// [`Steering::combine`] for a fixed dimension `M`: the general path's operations in its
/// order, on the packed arrays.
#[inline]
fn combine_fixed<const M: usize>(
    packed: &[PackedComponent<M>],
    target: &[f64],
    x: &[f64],
    omega: f64,
    responsibilities: &[f64],
    out: &mut [f64],
) {
    let (mut point, mut error) = ([0.0; M], [0.0; M]);
    for j in 0..M {
        point[j] = x[j];
        error[j] = x[j] - target[j];
    }
    let mut y = [0.0; M];
    for (c, &h) in packed.iter().zip(responsibilities) {
        // Components beyond the GMR's cut have exactly 0 and, along a motion, the same
        // ones from tick to tick: a well-predicted skip.
        if h == 0.0 {
            continue;
        }
        for r in 0..M {
            let row = &c.slope[r];
            let mut ax = row[0] * point[0];
            for j in 1..M {
                ax += row[j] * point[j];
            }
            y[r] += h * (ax + c.offset[r] + omega * (c.gain[r] * error[r] - c.at_target[r]));
        }
    }
    out[..M].copy_from_slice(&y);
}

#[cfg(test)]
mod tests {
    use super::*;
    use cgmr_contraction::{GainConfig, compute_gains};
    use cgmr_gmm::GaussianMixture;
    use proptest::prelude::*;

    /// A Gmr over `m`-dimensional positions from `values` (means, covariance factors),
    /// with its gains.
    fn model(m: usize, k_count: usize, values: &[f64]) -> (Gmr, GainSet) {
        let d = 2 * m;
        let mut v = values.iter().cycle().copied();
        let weights = vec![1.0 / k_count as f64; k_count];
        let means: Vec<f64> = (0..k_count * d).map(|_| 10.0 * v.next().unwrap()).collect();
        let mut covariances = Vec::with_capacity(k_count * d * d);
        for _ in 0..k_count {
            // B B^T + I is symmetric positive definite.
            let b: Vec<f64> = (0..d * d).map(|_| v.next().unwrap()).collect();
            for i in 0..d {
                for j in 0..d {
                    let s: f64 = (0..d).map(|p| b[i * d + p] * b[j * d + p]).sum();
                    covariances.push(s + if i == j { 1.0 } else { 0.0 });
                }
            }
        }
        let mixture = GaussianMixture::new(d, weights, means, covariances).unwrap();
        let gmr = mixture.regression(m).unwrap();
        let slopes: Vec<f64> = (0..k_count).flat_map(|k| gmr.slope(k).to_vec()).collect();
        let config = GainConfig::builder(1.0).build().unwrap();
        let gains = compute_gains(&config, &slopes, m, k_count).unwrap();
        (gmr, gains)
    }

    proptest! {
        /// The packed 2-D and 3-D paths are the general path bit for bit, with the
        /// controller off, half on and on, and responsibilities with exact zeros.
        #[test]
        fn packed_paths_equal_the_general_path(
            m in 2usize..=3,
            k_count in 1usize..6,
            values in prop::collection::vec(-1.0f64..1.0, 8..40),
            x in prop::collection::vec(prop_oneof![Just(0.0), -50.0f64..50.0, -1e6f64..1e6], 3),
            omega in prop_oneof![Just(0.0), Just(1.0), 0.0f64..1.0],
            raw_h in prop::collection::vec(prop_oneof![Just(0.0), 0.0f64..1.0], 6),
        ) {
            let (gmr, gains) = model(m, k_count, &values);
            let target: Vec<f64> = values[..m].iter().map(|v| 5.0 * v).collect();
            let steering = Steering::new(&gmr, &gains, &target);
            prop_assert!(!matches!(steering.packed, Packed::General));
            let (x, h) = (&x[..m], &raw_h[..k_count]);
            let (mut fixed, mut general) = (vec![f64::NAN; m], vec![f64::NAN; m]);
            steering.combine(&gmr, &gains, x, omega, h, &mut fixed);
            steering.combine_general(&gmr, &gains, x, omega, h, &mut general);
            let bits = |v: &[f64]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&fixed), bits(&general), "{:?} against {:?}", fixed, general);
        }
    }
}
