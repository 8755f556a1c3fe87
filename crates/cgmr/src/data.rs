//! Demonstrations: everything of `cgmr-data`, plus [`synthetic`] demonstrations.

pub use cgmr_data::*;

pub mod synthetic;
