//! Seeded mutations of test inputs (no proptest, so each run makes the same mutants), and
//! the invariants a reader's result must have whatever the mutant.

use cgmr_data::Demonstration;

/// What every demonstration a reader returns guarantees: dimension `dim`, at least 2
/// samples, strictly increasing times, finite values.
pub fn assert_valid(demo: &Demonstration, dim: usize) {
    assert_eq!(demo.dim(), dim);
    assert!(demo.len() >= 2);
    assert!(demo.times().windows(2).all(|w| w[1] > w[0]));
    assert!(
        demo.positions()
            .iter()
            .chain(demo.velocities())
            .all(|x| x.is_finite())
    );
}

/// SplitMix64: small, fast, and its stream never changes.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// One byte-level mutation of `bytes` at or after `protect` (bytes before it stay):
/// overwrite, flip, truncate, delete, insert, duplicate, or write an interesting 32-bit
/// value at a 4-byte boundary (tags and lengths are aligned).
pub fn mutate_bytes(rng: &mut Rng, bytes: &mut Vec<u8>, protect: usize) {
    if bytes.len() <= protect {
        bytes.push(rng.next_u64() as u8);
        return;
    }
    let span = bytes.len() - protect;
    let at = protect + rng.below(span);
    match rng.below(8) {
        0 => bytes[at] = rng.next_u64() as u8,
        1 => bytes[at] ^= 1 << rng.below(8),
        2 => bytes.truncate(at),
        3 => {
            let end = (at + 1 + rng.below(64)).min(bytes.len());
            bytes.drain(at..end);
        }
        4 => {
            let inserted: Vec<u8> = (0..1 + rng.below(16))
                .map(|_| rng.next_u64() as u8)
                .collect();
            bytes.splice(at..at, inserted);
        }
        5 => {
            let end = (at + 1 + rng.below(256)).min(bytes.len());
            let copy = bytes[at..end].to_vec();
            let to = protect + rng.below(bytes.len() - protect);
            bytes.splice(to..to, copy);
        }
        _ => {
            let aligned = at - at % 4;
            if aligned + 4 <= bytes.len() {
                let len = bytes.len() as u32;
                let random = rng.next_u64() as u32;
                let value = *rng.pick(&[
                    0,
                    1,
                    2,
                    4,
                    5,
                    6,
                    7,
                    8,
                    9,
                    14,
                    15,
                    16,
                    0x0004_0001,
                    0x0001_0005,
                    0x7FFF_FFFF,
                    0x8000_0000,
                    0xFFFF_FFFF,
                    len.wrapping_sub(1),
                    len.wrapping_add(1),
                    random,
                ]);
                bytes[aligned..aligned + 4].copy_from_slice(&value.to_le_bytes());
            }
        }
    }
}
