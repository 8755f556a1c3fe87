//! One error type for programs that use several cgmr crates.

use cgmr_contraction::ContractionError;
use cgmr_core::{CoreError, SystemError};
use cgmr_data::DataError;
use cgmr_eval::EvalError;
use cgmr_gmm::GmmError;
use cgmr_region::RegionError;
use cgmr_sim::SimError;

/// Any error of the cgmr crates, so that `fn main() -> Result<(), cgmr::Error>` can `?`
/// everything.
///
/// Each crate's error converts into it with `From`. Errors that wrap another crate's
/// error are unwrapped on the way in, so a bad input is matched in one place whichever
/// crate found it: a start of the wrong dimension given to `CgmrModel::rollout` arrives
/// as [`Error::Core`], not inside [`Error::Sim`]; a CSV problem from learning arrives as
/// [`Error::Data`]. The boxed error of a [`cgmr_core::DynamicalSystem`] call is downcast
/// to the crate error it holds. The original error stays available as the variant's
/// value (and through [`std::error::Error::source`] of whatever wraps it).
///
/// A typed enum rather than `Box<dyn Error>`: a caller can match on what went wrong
/// (`Error::Data(DataError::Csv { line, .. })`) without downcasting, and the messages are
/// those of the crate that reported the problem.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A bad input: a dimension or length mismatch, a non-finite value, a setting out of
    /// range.
    #[error(transparent)]
    Core(CoreError),
    /// Demonstrations, CSV and MAT files, LASA.
    #[error(transparent)]
    Data(DataError),
    /// Mixtures, EM, model selection, regression, model files.
    #[error(transparent)]
    Gmm(GmmError),
    /// Matrix measures and gains.
    #[error(transparent)]
    Contraction(ContractionError),
    /// The demonstration area and the target ball.
    #[error(transparent)]
    Region(RegionError),
    /// The C-GMR model: learning, assembling, loading (what is not one of the above).
    #[error(transparent)]
    Sim(SimError),
    /// Metrics.
    #[error(transparent)]
    Eval(EvalError),
    /// The baselines (with the `baselines` feature).
    #[cfg(feature = "baselines")]
    #[error(transparent)]
    Baselines(cgmr_baselines::BaselineError),
    /// An I/O error of the caller's own code (the crates report theirs with the path).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// Another error returned through the boxed [`SystemError`] of a
    /// [`cgmr_core::DynamicalSystem`] implemented outside these crates.
    #[error(transparent)]
    Other(SystemError),
}

impl From<CoreError> for Error {
    fn from(e: CoreError) -> Self {
        Error::Core(e)
    }
}

impl From<DataError> for Error {
    fn from(e: DataError) -> Self {
        Error::Data(e)
    }
}

impl From<GmmError> for Error {
    fn from(e: GmmError) -> Self {
        Error::Gmm(e)
    }
}

impl From<ContractionError> for Error {
    fn from(e: ContractionError) -> Self {
        Error::Contraction(e)
    }
}

impl From<RegionError> for Error {
    fn from(e: RegionError) -> Self {
        Error::Region(e)
    }
}

impl From<EvalError> for Error {
    fn from(e: EvalError) -> Self {
        Error::Eval(e)
    }
}

#[cfg(feature = "baselines")]
impl From<cgmr_baselines::BaselineError> for Error {
    fn from(e: cgmr_baselines::BaselineError) -> Self {
        Error::Baselines(e)
    }
}

impl From<SimError> for Error {
    /// Unwraps the errors `SimError` carries from the crates below it.
    fn from(e: SimError) -> Self {
        match e {
            SimError::Core(e) => Error::Core(e),
            SimError::Data(e) => Error::Data(e),
            SimError::Gmm(e) => Error::Gmm(e),
            SimError::Contraction(e) => Error::Contraction(e),
            SimError::Region(e) => Error::Region(e),
            other => Error::Sim(other),
        }
    }
}

impl From<SystemError> for Error {
    /// Downcasts to the crate error inside the box; anything else stays [`Error::Other`].
    fn from(boxed: SystemError) -> Self {
        let boxed = match boxed.downcast::<SimError>() {
            Ok(e) => return Error::from(*e),
            Err(other) => other,
        };
        let boxed = match boxed.downcast::<CoreError>() {
            Ok(e) => return Error::Core(*e),
            Err(other) => other,
        };
        let boxed = match boxed.downcast::<EvalError>() {
            Ok(e) => return Error::Eval(*e),
            Err(other) => other,
        };
        let boxed = match boxed.downcast::<GmmError>() {
            Ok(e) => return Error::Gmm(*e),
            Err(other) => other,
        };
        #[cfg(feature = "baselines")]
        let boxed = match boxed.downcast::<cgmr_baselines::BaselineError>() {
            Ok(e) => return Error::Baselines(*e),
            Err(other) => other,
        };
        Error::Other(boxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cgmr_core::DynamicalSystem;

    fn dimension_error() -> CoreError {
        CoreError::DimensionMismatch {
            what: "start",
            expected: 2,
            actual: 3,
        }
    }

    #[test]
    fn wrapped_errors_arrive_unwrapped() {
        let from_sim = Error::from(SimError::Core(dimension_error()));
        assert!(matches!(
            from_sim,
            Error::Core(CoreError::DimensionMismatch { actual: 3, .. })
        ));
        assert_eq!(from_sim.to_string(), dimension_error().to_string());
        assert!(matches!(
            Error::from(SimError::NoDemonstrations),
            Error::Sim(SimError::NoDemonstrations)
        ));
        assert!(matches!(
            Error::from(SimError::Data(DataError::ZeroStep)),
            Error::Data(DataError::ZeroStep)
        ));
    }

    #[test]
    fn boxed_system_errors_are_downcast() {
        let boxed: SystemError = Box::new(SimError::Core(dimension_error()));
        assert!(matches!(Error::from(boxed), Error::Core(_)));
        let boxed: SystemError = Box::new(dimension_error());
        assert!(matches!(Error::from(boxed), Error::Core(_)));
        let boxed: SystemError = "something else".into();
        let error = Error::from(boxed);
        assert!(matches!(error, Error::Other(_)));
        assert_eq!(error.to_string(), "something else");
    }

    #[test]
    fn question_mark_works_across_crates() {
        fn run() -> Result<(), Error> {
            let demo = cgmr_data::Demonstration::from_positions(
                vec![0.0, 1.0],
                vec![1.0, 1.0, 0.0, 0.0],
                2,
            )?;
            let system = cgmr_core::FieldSystem::new(Still, vec![0.0, 0.0], 1.0)?;
            system.reproduce(&[1.0, 2.0, 3.0], &cgmr_core::RolloutConfig::default())?;
            let _ = demo;
            Ok(())
        }
        struct Still;
        impl cgmr_core::VectorField for Still {
            type Scratch = ();
            fn dim(&self) -> usize {
                2
            }
            fn scratch(&self) {}
            fn velocity(&self, _: &[f64], out: &mut [f64], _: &mut ()) {
                out.fill(0.0);
            }
        }
        assert!(matches!(
            run(),
            Err(Error::Core(CoreError::DimensionMismatch {
                what: "start",
                expected: 2,
                actual: 3
            }))
        ));
    }
}
