//! `gain_into` allocates nothing once its workspace exists (one test in this binary, so the
//! counting allocator sees only it; the count is per thread).

use cgmr_contraction::{
    GainConfig, GainRule, Measure, MeasureWorkspace, SquareMatrix, Weights, gain_into,
};
use cgmr_testkit::allocations;

#[global_allocator]
static GLOBAL: cgmr_testkit::CountingAllocator = cgmr_testkit::CountingAllocator;

#[test]
fn gain_into_does_not_allocate() {
    let before = allocations();
    let probe = std::hint::black_box(vec![1_u8; 16]);
    assert!(
        allocations() > before,
        "the counting allocator must see allocations"
    );
    drop(probe);
    for dim in [1_usize, 2, 5] {
        let matrices: Vec<f64> = (0..10 * dim * dim)
            .map(|i| ((i * 37 % 11) as f64 - 5.0) * if i % 3 == 0 { 1e12 } else { 1.0 })
            .collect();
        let weights = Weights::new((1..=dim).map(|i| i as f64).collect()).unwrap();
        let configs: Vec<GainConfig> = [
            (Measure::L1, GainRule::Minimal),
            (Measure::LInf, GainRule::Paper { p: 2.0 }),
            (Measure::L2, GainRule::Minimal),
            (Measure::WeightedLInf(weights), GainRule::Minimal),
        ]
        .into_iter()
        .map(|(measure, rule)| {
            GainConfig::builder(1.0)
                .measure(measure)
                .rule(rule)
                .build()
                .unwrap()
        })
        .collect();
        let mut gains = vec![0.0; dim];
        let mut workspace = MeasureWorkspace::new(dim);
        for config in &configs {
            let before = allocations();
            for data in matrices.chunks_exact(dim * dim) {
                let a = SquareMatrix::new(dim, data).unwrap();
                let measure = gain_into(config, a, &mut gains, &mut workspace).unwrap();
                assert!(measure <= -1.0);
            }
            assert_eq!(
                allocations() - before,
                0,
                "{} gains for {dim} x {dim} allocated",
                config.measure()
            );
        }
    }
}
