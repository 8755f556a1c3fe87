//! The one memory budget every allocation of a parse is charged to.

use super::element::Fail;
use super::{BUDGET_BASE_BYTES, BUDGET_PER_INPUT_BYTE, MAX_DECODED_BYTES};
use crate::error::MatProblem;

/// The memory a parse of `input_bytes` bytes may allocate: inflated data and every part
/// of the decoded values (array slots, dimensions, names, numbers).
///
/// `min(MAX_DECODED_BYTES, BUDGET_PER_INPUT_BYTE * input_bytes + BUDGET_BASE_BYTES)`.
pub fn memory_budget(input_bytes: usize) -> u64 {
    (input_bytes as u64)
        .saturating_mul(BUDGET_PER_INPUT_BYTE)
        .saturating_add(BUDGET_BASE_BYTES)
        .min(MAX_DECODED_BYTES)
}

/// What one parse has allocated so far, against its limit. Charges happen before the
/// allocation they pay for, so a refused charge means nothing was allocated for it.
pub(super) struct Budget {
    limit: u64,
    used: u64,
}

impl Budget {
    pub(super) fn for_input(input_bytes: usize) -> Self {
        Self {
            limit: memory_budget(input_bytes),
            used: 0,
        }
    }

    /// Bytes still available.
    pub(super) fn remaining(&self) -> u64 {
        self.limit - self.used
    }

    pub(super) fn exceeded(&self) -> MatProblem {
        MatProblem::OverBudget { limit: self.limit }
    }

    /// Charges `count` items of `item_bytes` each; a problem at `at` if that would exceed
    /// the limit (the product is computed without overflow).
    pub(super) fn charge(&mut self, count: u64, item_bytes: usize, at: usize) -> Result<(), Fail> {
        let bytes = count.saturating_mul(item_bytes as u64);
        if bytes > self.remaining() {
            return Err(Fail {
                at,
                problem: self.exceeded(),
            });
        }
        self.used += bytes;
        Ok(())
    }
}
