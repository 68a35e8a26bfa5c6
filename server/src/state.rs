//! What every request shares: the configuration, the robots and the workers.

use crate::Config;
use crate::catalogue::{Catalogue, Entry};
use crate::error::ApiError;
use crate::work::Pool;

/// The server's shared state.
#[derive(Debug)]
pub(crate) struct AppState {
    pub(crate) config: Config,
    pub(crate) catalogue: Catalogue,
    pub(crate) pool: Pool,
    /// The `Host` header values accepted (lower case).
    pub(crate) hosts: Vec<String>,
}

impl AppState {
    /// The robot `name`, else a 404 listing those there are.
    pub(crate) fn entry(&self, name: &str) -> Result<&Entry, ApiError> {
        self.catalogue.get(name).ok_or_else(|| ApiError::NotFound(format!("no model `{name}` (there are: {})", self.catalogue.names())))
    }
}
