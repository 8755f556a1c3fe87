//! The vector-field abstraction every learned motion shares.

/// An autonomous velocity field `xdot = f(x)` on `R^m`.
///
/// `velocity` is the hot path: it must not allocate; per-call working memory lives in
/// `Scratch`, made once by [`VectorField::scratch`].
pub trait VectorField {
    /// Working memory for one evaluation.
    type Scratch;

    /// The state dimension `m`.
    fn dim(&self) -> usize;

    /// Fresh working memory.
    fn scratch(&self) -> Self::Scratch;

    /// Writes `f(x)` into `out` (both of length `dim()`).
    ///
    /// # Panics
    /// Implementations may panic if a slice length differs from `dim()`.
    fn velocity(&self, x: &[f64], out: &mut [f64], scratch: &mut Self::Scratch);
}

impl<F: VectorField + ?Sized> VectorField for &F {
    type Scratch = F::Scratch;
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn scratch(&self) -> F::Scratch {
        (**self).scratch()
    }
    #[inline]
    fn velocity(&self, x: &[f64], out: &mut [f64], scratch: &mut F::Scratch) {
        (**self).velocity(x, out, scratch);
    }
}
