//! Model files: the stored parameters, decoded raw and then validated by
//! [`CgmrModel::new`], so that every validation failure keeps its typed cause.

use std::path::Path;

use cgmr_contraction::GainConfigBuilder;
use cgmr_gmm::io::{self, ModelKind};
use cgmr_gmm::{Gmr, GmrParameters};
use cgmr_region::{AreaParts, DemonstrationArea};
use serde::{Deserialize, Serialize};

use super::{Activation, CgmrModel};
use crate::{Scales, SimError};

/// The kind tag of C-GMR model files (see [`cgmr_gmm::io`]).
pub const MODEL_KIND: ModelKind = ModelKind(*b"CGMR");

/// What a model file stores: parameters only, all unvalidated (the mixture, the gain
/// settings, the area), validated with typed errors by [`ModelParameters::validate`]; the
/// gains and every derived quantity are recomputed.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct ModelParameters {
    gmr: GmrParameters,
    gain_config: GainConfigBuilder,
    area: AreaParts,
    target: Vec<f64>,
    activation: Activation,
    scales: Scales,
}

impl ModelParameters {
    /// The model these parameters describe, or the typed reason they describe none.
    fn validate(self) -> Result<CgmrModel, SimError> {
        let gmr = Gmr::from_parameters(self.gmr)?;
        let gain_config = self.gain_config.build()?;
        let area = DemonstrationArea::try_from(self.area)?;
        CgmrModel::new(
            gmr,
            &gain_config,
            area,
            self.target,
            self.activation,
            self.scales,
        )
    }
}

impl TryFrom<ModelParameters> for CgmrModel {
    type Error = SimError;
    fn try_from(p: ModelParameters) -> Result<Self, SimError> {
        p.validate()
    }
}

impl From<CgmrModel> for ModelParameters {
    fn from(m: CgmrModel) -> Self {
        ModelParameters {
            gain_config: GainConfigBuilder::from(m.gains.config().clone()),
            target: m.target().to_vec(),
            area: m.area.into(),
            gmr: m.gmr.into(),
            activation: m.activation,
            scales: m.scales,
        }
    }
}

impl CgmrModel {
    /// Encodes the model in the project's model-file format (see [`cgmr_gmm::io`]).
    ///
    /// # Errors
    /// [`SimError::Gmm`] if encoding fails or exceeds the size limit.
    pub fn to_bytes(&self) -> Result<Vec<u8>, SimError> {
        Ok(io::to_bytes(
            &ModelParameters::from(self.clone()),
            MODEL_KIND,
        )?)
    }

    /// Decodes and revalidates a model; a corrupt or hostile file gives an error.
    ///
    /// # Errors
    /// [`SimError::Gmm`] for a bad header, size, payload or trailing bytes, or a mixture
    /// that fails its own validation (its typed cause, e.g.
    /// `GmmError::WeightsNotNormalised`); every other inconsistency with its own typed
    /// cause, as [`CgmrModel::new`] reports it ([`SimError::Contraction`],
    /// [`SimError::Region`], [`SimError::Core`], [`SimError::OutOfRange`], ...).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, SimError> {
        io::from_bytes::<ModelParameters>(bytes, MODEL_KIND)?.validate()
    }

    /// Saves the model to a file.
    ///
    /// # Errors
    /// As [`CgmrModel::to_bytes`], and I/O errors.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), SimError> {
        Ok(io::save(
            path,
            &ModelParameters::from(self.clone()),
            MODEL_KIND,
        )?)
    }

    /// Loads a model from a file (at most [`io::SIZE_LIMIT`] bytes are read).
    ///
    /// # Errors
    /// As [`CgmrModel::from_bytes`], and I/O errors.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SimError> {
        io::load::<ModelParameters>(path, MODEL_KIND)?.validate()
    }
}
