//! Fields for tests (this crate's and downstream ones'); hidden from the documentation.

use crate::VectorField;

/// `xdot = -x` in 2-D.
pub struct Decay;

impl VectorField for Decay {
    type Scratch = ();
    fn dim(&self) -> usize {
        2
    }
    fn scratch(&self) {}
    fn velocity(&self, x: &[f64], out: &mut [f64], _: &mut ()) {
        out[0] = -x[0];
        out[1] = -x[1];
    }
}
