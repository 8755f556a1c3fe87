//! k-means clustering, used only to initialise EM (scikit-learn's default `init_params="kmeans"`).
//!
//! The algorithm follows scikit-learn's `KMeans(n_init=1)`: greedy k-means++ seeding with
//! `2 + floor(ln K)` candidates per centre, then Lloyd iterations until the labels stop
//! changing or the total squared centre shift falls below `1e-4` times the mean per-feature
//! variance, at most 300 iterations; a cluster left empty is moved to the sample farthest
//! from its centre. The random draws cannot match NumPy's, so labels agree with
//! scikit-learn's only in distribution, not bit for bit.

use rand::Rng;

use crate::simd::Isa;

/// Lloyd iteration cap (scikit-learn's `max_iter=300`).
const MAX_LLOYD_ITERATIONS: usize = 300;
/// Relative centre-shift tolerance (scikit-learn's `tol=1e-4`).
const RELATIVE_TOLERANCE: f64 = 1e-4;

/// Buffers of one k-means run, reusable across calls of any `k <= capacity`.
#[derive(Debug, Default)]
pub(crate) struct KMeans {
    centres: Vec<f64>,
    new_centres: Vec<f64>,
    counts: Vec<usize>,
    closest_sq: Vec<f64>,
    /// Running sums of `closest_sq`, for drawing the seeding's candidates.
    cumulative: Vec<f64>,
    /// One row of distances per candidate of a seeding step.
    trial_sq: Vec<f64>,
    trial_candidates: Vec<usize>,
    trial_potentials: Vec<f64>,
    candidate_sq: Vec<f64>,
    best_sq: Vec<f64>,
    previous_labels: Vec<usize>,
    /// The data transposed, `d x n`, so that distances vectorise across the samples.
    columns: Vec<f64>,
    /// Which build runs (identical results whichever it is, see [`Isa`]).
    pub(crate) isa: Isa,
}

#[inline]
fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

impl KMeans {
    /// Clusters the `n x d` row-major `data` into `k` groups, writing each sample's cluster
    /// into `labels` (length `n`). Requires `1 <= k <= n`, validated finite data.
    pub(crate) fn cluster<R: Rng>(
        &mut self,
        data: &[f64],
        d: usize,
        k: usize,
        rng: &mut R,
        labels: &mut [usize],
    ) {
        match self.isa {
            Isa::Portable => self.cluster_body(data, d, k, rng, labels),
            // SAFETY: `Isa::Avx2` is only chosen when the CPU has AVX2 and FMA.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { self.cluster_avx2(data, d, k, rng, labels) },
        }
    }

    /// [`KMeans::cluster`] compiled with AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn cluster_avx2<R: Rng>(
        &mut self,
        data: &[f64],
        d: usize,
        k: usize,
        rng: &mut R,
        labels: &mut [usize],
    ) {
        self.cluster_body(data, d, k, rng, labels);
    }

    #[inline(always)]
    fn cluster_body<R: Rng>(
        &mut self,
        data: &[f64],
        d: usize,
        k: usize,
        rng: &mut R,
        labels: &mut [usize],
    ) {
        let n = data.len() / d;
        self.columns.resize(n * d, 0.0);
        crate::linalg::transpose_into(data, d, &mut self.columns);
        debug_assert!(k >= 1 && k <= n && labels.len() == n);
        self.centres.resize(k * d, 0.0);
        self.new_centres.resize(k * d, 0.0);
        self.counts.resize(k, 0);
        self.previous_labels.clear();
        self.previous_labels.resize(n, usize::MAX);
        self.seed_plus_plus(data, d, k, rng);

        let tolerance = RELATIVE_TOLERANCE * mean_feature_variance(data, d);
        for _ in 0..MAX_LLOYD_ITERATIONS {
            self.assign(d, k, labels);
            let relocated = self.update_centres(data, d, k, labels);
            let shift: f64 = self
                .centres
                .iter()
                .zip(&self.new_centres)
                .map(|(a, b)| (a - b) * (a - b))
                .sum();
            let unchanged = labels == self.previous_labels.as_slice();
            // The labels were assigned from `centres`; when no sample was moved and the new
            // centres are the old ones bit for bit, the closing assignment below would
            // reproduce them exactly: skip it.
            let settled = unchanged && !relocated && same_bits(&self.centres, &self.new_centres);
            std::mem::swap(&mut self.centres, &mut self.new_centres);
            if settled {
                return;
            }
            if unchanged || shift <= tolerance {
                break;
            }
            self.previous_labels.copy_from_slice(labels);
        }
        // Labels consistent with the final centres, as scikit-learn's closing E-step.
        self.assign(d, k, labels);
    }

    /// Greedy k-means++ (Arthur & Vassilvitskii; scikit-learn's variant with several
    /// candidates per step, keeping the one that lowers the potential most).
    ///
    /// The candidates of one step are drawn from the same distances, so they are drawn
    /// first (the random draws in the same order), from prefix sums made once, and their
    /// potentials are then summed side by side: the same sums in the same order as one
    /// candidate at a time, but independent chains of additions that overlap.
    #[inline(always)]
    fn seed_plus_plus<R: Rng>(&mut self, data: &[f64], d: usize, k: usize, rng: &mut R) {
        let n = data.len() / d;
        let trials = 2 + (k as f64).ln().floor() as usize;
        let first = rng.random_range(0..n);
        self.centres[..d].copy_from_slice(&data[first * d..(first + 1) * d]);
        let first_row = &data[first * d..(first + 1) * d];
        self.closest_sq.resize(n, 0.0);
        distances_to(&self.columns, n, first_row, &mut self.closest_sq);
        let mut potential: f64 = self.closest_sq.iter().sum();
        self.cumulative.resize(n, 0.0);
        // `trials <= 2 + ln(MAX_COMPONENTS)` and `n` is the data's: a bounded buffer.
        self.trial_sq.resize(trials * n, 0.0);
        self.trial_candidates.resize(trials, 0);
        self.trial_potentials.resize(trials, 0.0);

        for c in 1..k {
            let mut running = 0.0;
            for (sum, w) in self.cumulative.iter_mut().zip(&self.closest_sq) {
                running += w;
                *sum = running;
            }
            for (candidate, row_sq) in self
                .trial_candidates
                .iter_mut()
                .zip(self.trial_sq.chunks_exact_mut(n))
            {
                let target = rng.random::<f64>() * potential;
                *candidate = first_above(&self.cumulative, target);
                let row = &data[*candidate * d..(*candidate + 1) * d];
                distances_to(&self.columns, n, row, row_sq);
            }
            clip_and_sum(
                &mut self.trial_sq,
                &self.closest_sq,
                &mut self.trial_potentials,
            );
            // The first candidate with the lowest potential, as a strict `<` in draw order.
            let mut best = 0;
            for t in 1..trials {
                if self.trial_potentials[t] < self.trial_potentials[best] {
                    best = t;
                }
            }
            let chosen = self.trial_candidates[best];
            self.centres[c * d..(c + 1) * d].copy_from_slice(&data[chosen * d..(chosen + 1) * d]);
            self.closest_sq
                .copy_from_slice(&self.trial_sq[best * n..(best + 1) * n]);
            potential = self.trial_potentials[best];
        }
    }

    /// Nearest centre of every sample (ties go to the lower index), one centre at a time
    /// over all samples (in `candidate_sq`, the nearest distance so far in `best_sq`).
    #[inline(always)]
    fn assign(&mut self, d: usize, k: usize, labels: &mut [usize]) {
        let n = labels.len();
        self.best_sq.resize(n, 0.0);
        self.candidate_sq.resize(n, 0.0);
        self.best_sq.fill(f64::INFINITY);
        labels.fill(0);
        for c in 0..k {
            distances_to(
                &self.columns,
                n,
                &self.centres[c * d..(c + 1) * d],
                &mut self.candidate_sq,
            );
            for ((best, label), &dist) in self
                .best_sq
                .iter_mut()
                .zip(labels.iter_mut())
                .zip(&self.candidate_sq)
            {
                // Both stores unconditional: a blend, not a masked store.
                let closer = dist < *best;
                *best = if closer { dist } else { *best };
                *label = if closer { c } else { *label };
            }
        }
    }

    /// Means of the clusters into `new_centres`; an empty cluster takes the sample that is
    /// farthest from its current centre, which leaves its old cluster. Returns whether a
    /// cluster was empty (then `labels` may have changed and the means are not plain sums).
    fn update_centres(&mut self, data: &[f64], d: usize, k: usize, labels: &mut [usize]) -> bool {
        self.new_centres.iter_mut().for_each(|v| *v = 0.0);
        self.counts.iter_mut().for_each(|c| *c = 0);
        for (x, &label) in data.chunks_exact(d).zip(labels.iter()) {
            self.counts[label] += 1;
            for (s, v) in self.new_centres[label * d..(label + 1) * d]
                .iter_mut()
                .zip(x)
            {
                *s += v;
            }
        }
        let relocated = self.counts[..k].contains(&0);
        for c in 0..k {
            if self.counts[c] > 0 {
                continue;
            }
            // Farthest sample among clusters that can spare one.
            let mut farthest: Option<(usize, f64)> = None;
            for (i, x) in data.chunks_exact(d).enumerate() {
                let label = labels[i];
                if self.counts[label] < 2 {
                    continue;
                }
                let dist = squared_distance(x, &self.centres[label * d..(label + 1) * d]);
                if farthest.is_none_or(|(_, f)| dist > f) {
                    farthest = Some((i, dist));
                }
            }
            let Some((i, _)) = farthest else { continue };
            let old = labels[i];
            let x = &data[i * d..(i + 1) * d];
            for (j, &v) in x.iter().enumerate() {
                self.new_centres[old * d + j] -= v;
                self.new_centres[c * d + j] = v;
            }
            self.counts[old] -= 1;
            self.counts[c] = 1;
            labels[i] = c;
        }
        for c in 0..k {
            if self.counts[c] == 0 {
                // Only possible with fewer distinct spare samples than clusters: keep the centre.
                self.new_centres[c * d..(c + 1) * d]
                    .copy_from_slice(&self.centres[c * d..(c + 1) * d]);
                continue;
            }
            let inv = 1.0 / self.counts[c] as f64;
            self.new_centres[c * d..(c + 1) * d]
                .iter_mut()
                .for_each(|v| *v *= inv);
        }
        relocated
    }
}

/// Whether `a` and `b` hold the same values bit for bit (`0.0` and `-0.0` differ).
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// `|x_i - point|^2` for every sample `i` of the `d x n` `columns` into `out`, summed over
/// the coordinates in order, as [`squared_distance`] does (its first term, `>= +0`, is the
/// same whether the sum starts from `+0` or `-0`), but vectorised across the samples.
#[inline(always)]
fn distances_to(columns: &[f64], n: usize, point: &[f64], out: &mut [f64]) {
    let out = &mut out[..n];
    for (j, &p) in point.iter().enumerate() {
        let column = &columns[j * n..(j + 1) * n];
        if j == 0 {
            for (o, x) in out.iter_mut().zip(column) {
                let t = x - p;
                *o = t * t;
            }
        } else {
            for (o, x) in out.iter_mut().zip(column) {
                let t = x - p;
                *o += t * t;
            }
        }
    }
}

/// Index of the first sample whose cumulative weight exceeds `target` (the last one if
/// rounding leaves `target` at the total, or if `target` is NaN), given the running sums
/// of non-negative weights: they never decrease, so "exceeds" holds from some index on and
/// a binary search finds it.
fn first_above(cumulative: &[f64], target: f64) -> usize {
    // `!gt`: a NaN target is never exceeded.
    let i = cumulative.partition_point(|&sum| !sum.gt(&target));
    i.min(cumulative.len() - 1)
}

/// For each row of `rows` (one row of `closest.len()` distances per candidate), the
/// elementwise minimum with `closest` in place, and the row's sum in order into `sums`.
/// Four rows at a time: four independent chains of additions.
fn clip_and_sum(rows: &mut [f64], closest: &[f64], sums: &mut [f64]) {
    let n = closest.len();
    for (rows, sums) in rows.chunks_mut(4 * n).zip(sums.chunks_mut(4)) {
        match sums.len() {
            4 => clip_and_sum_lockstep::<4>(rows, closest, sums),
            3 => clip_and_sum_lockstep::<3>(rows, closest, sums),
            2 => clip_and_sum_lockstep::<2>(rows, closest, sums),
            _ => clip_and_sum_lockstep::<1>(rows, closest, sums),
        }
    }
}

#[inline(always)]
fn clip_and_sum_lockstep<const T: usize>(rows: &mut [f64], closest: &[f64], sums: &mut [f64]) {
    let n = closest.len();
    let rows = &mut rows[..T * n];
    let mut acc = [0.0; T];
    for (i, &c) in closest.iter().enumerate() {
        for t in 0..T {
            let v = rows[t * n + i].min(c);
            rows[t * n + i] = v;
            acc[t] += v;
        }
    }
    sums[..T].copy_from_slice(&acc);
}

/// Mean over the features of each feature's (population) variance.
fn mean_feature_variance(data: &[f64], d: usize) -> f64 {
    let n = (data.len() / d) as f64;
    let mut total = 0.0;
    for j in 0..d {
        let mean = data.iter().skip(j).step_by(d).sum::<f64>() / n;
        total += data
            .iter()
            .skip(j)
            .step_by(d)
            .map(|v| (v - mean) * (v - mean))
            .sum::<f64>()
            / n;
    }
    total / d as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn separates_three_blobs() {
        // Three tight blobs of 20 points in 2-D, interleaved in the data order.
        let centres = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]];
        let mut data = Vec::new();
        for i in 0..60 {
            let c = centres[i % 3];
            let jitter = (i as f64 * 0.37).sin() * 0.1;
            data.extend_from_slice(&[c[0] + jitter, c[1] - jitter]);
        }
        let mut labels = vec![0; 60];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        KMeans::default().cluster(&data, 2, 3, &mut rng, &mut labels);
        for i in 0..60 {
            assert_eq!(labels[i], labels[i % 3], "sample {i}");
        }
        assert_ne!(labels[0], labels[1]);
        assert_ne!(labels[1], labels[2]);
        assert_ne!(labels[0], labels[2]);
    }

    #[test]
    fn identical_samples_do_not_break() {
        let data = vec![2.5; 10 * 3];
        let mut labels = vec![0; 10];
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        KMeans::default().cluster(&data, 3, 4, &mut rng, &mut labels);
        assert!(labels.iter().all(|&l| l < 4));
    }

    #[test]
    fn one_cluster_per_sample() {
        let data = [0.0, 1.0, 5.0, 9.0];
        let mut labels = vec![0; 4];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        KMeans::default().cluster(&data, 1, 4, &mut rng, &mut labels);
        let mut sorted = labels.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, vec![0, 1, 2, 3]);
    }

    proptest! {
        /// The labels `cluster` returns are those its final centres assign, also when it
        /// skips the closing assignment. Coordinates from a few small integers make ties,
        /// duplicate samples and empty clusters (relocations) common.
        #[test]
        fn labels_are_those_of_the_final_centres(
            (d, k, data) in (1usize..=3, 1usize..=8).prop_flat_map(|(d, k)| {
                (Just(d), Just(k), proptest::collection::vec(0u8..4, d * k..=d * 40))
            }),
            seed in any::<u64>(),
        ) {
            let data: Vec<f64> = data.iter().map(|&v| f64::from(v)).collect();
            let n = data.len() / d;
            let data = &data[..n * d];
            let mut kmeans = KMeans::default();
            let mut labels = vec![0; n];
            kmeans.cluster(data, d, k, &mut ChaCha8Rng::seed_from_u64(seed), &mut labels);
            let mut reassigned = vec![0; n];
            kmeans.assign(d, k, &mut reassigned);
            prop_assert_eq!(labels, reassigned);
        }
    }

    /// The seeding one candidate at a time, each drawn by a linear scan of the running sum:
    /// what `seed_plus_plus` must reproduce bit for bit.
    fn seed_one_at_a_time(data: &[f64], d: usize, k: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let n = data.len() / d;
        let row = |i: usize| &data[i * d..(i + 1) * d];
        let distances =
            |p: &[f64]| -> Vec<f64> { (0..n).map(|i| squared_distance(row(i), p)).collect() };
        let trials = 2 + (k as f64).ln().floor() as usize;
        let first = rng.random_range(0..n);
        let mut centres = row(first).to_vec();
        let mut closest = distances(row(first));
        let mut potential: f64 = closest.iter().sum();
        for _ in 1..k {
            let mut best: Option<(usize, f64, Vec<f64>)> = None;
            for _ in 0..trials {
                let target = rng.random::<f64>() * potential;
                let mut running = 0.0;
                let candidate = closest
                    .iter()
                    .position(|w| {
                        running += w;
                        running > target
                    })
                    .unwrap_or(n - 1);
                let mut clipped = distances(row(candidate));
                let mut sum = 0.0;
                for (v, c) in clipped.iter_mut().zip(&closest) {
                    *v = v.min(*c);
                    sum += *v;
                }
                if best.as_ref().is_none_or(|(_, p, _)| sum < *p) {
                    best = Some((candidate, sum, clipped));
                }
            }
            let (chosen, sum, clipped) = best.unwrap();
            centres.extend_from_slice(row(chosen));
            closest = clipped;
            potential = sum;
        }
        centres
    }

    proptest! {
        /// The seeding equals the one-candidate-at-a-time version bit for bit, on data with
        /// ties and duplicates (small integers) or spread over many magnitudes.
        #[test]
        fn seeding_equals_one_candidate_at_a_time(
            (d, k, data) in (1usize..=4, 1usize..=16).prop_flat_map(|(d, k)| {
                let value = prop_oneof![
                    (0u8..4).prop_map(f64::from),
                    (-1e3f64..1e3),
                    (-30i32..30).prop_map(|e| 10f64.powi(e)),
                ];
                (Just(d), Just(k), proptest::collection::vec(value, d * k..=d * 60))
            }),
            seed in any::<u64>(),
        ) {
            let n = data.len() / d;
            let data = &data[..n * d];
            let mut columns = vec![0.0; n * d];
            crate::linalg::transpose_into(data, d, &mut columns);
            let mut fast = KMeans {
                columns,
                centres: vec![0.0; k * d],
                ..KMeans::default()
            };
            fast.seed_plus_plus(data, d, k, &mut ChaCha8Rng::seed_from_u64(seed));
            let expected = seed_one_at_a_time(data, d, k, &mut ChaCha8Rng::seed_from_u64(seed));
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&fast.centres), bits(&expected));
        }
    }

    #[test]
    fn cumulative_sampling_skips_zero_weights() {
        let sums = |w: &[f64]| {
            let mut running = 0.0;
            w.iter()
                .map(|v| {
                    running += v;
                    running
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(first_above(&sums(&[0.0, 0.0, 1.0, 1.0]), 0.0), 2);
        assert_eq!(first_above(&sums(&[1.0, 1.0]), 1.5), 1);
        assert_eq!(first_above(&sums(&[1.0, 1.0]), 2.0), 1);
        assert_eq!(first_above(&sums(&[1.0, 1.0]), f64::NAN), 1);
        assert_eq!(first_above(&sums(&[f64::INFINITY, 1.0]), 5.0), 0);
    }
}
