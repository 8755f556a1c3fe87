//! Demonstrations: everything of `cgmr-data` (CSV, LASA, [`synthetic`] demonstrations).

pub use cgmr_data::*;
