//! The library's errors as Python exceptions: bad input is a `ValueError` (a missing file an
//! `OSError`); an outcome that is an error (a design that fails, an analysis that cannot be
//! done, a simulation with nothing to start from) is one of biped's own exceptions. The message
//! is the command line's.

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyFileNotFoundError, PyOSError, PyValueError};
use pyo3::prelude::*;

create_exception!(biped, BipedError, PyException, "An outcome of biped that is an error (the base of biped's own exceptions).");
create_exception!(
    biped,
    DesignError,
    BipedError,
    "A gait design failed: the optimizer did not converge, or no gains make the gait stable."
);
create_exception!(biped, AnalysisError, BipedError, "A gait or a passive walker could not be analyzed.");
create_exception!(biped, SimulationError, BipedError, "A simulation had nothing to start from (a gait with no periodic orbit, say).");

/// The exception for `error`.
pub(crate) fn to_py(error: biped::Error) -> PyErr {
    use biped::Error as E;
    let message = error.to_string();
    match error {
        E::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
        E::Io { .. } => PyOSError::new_err(message),
        E::Design(_) => DesignError::new_err(message),
        E::Analysis(_) | E::Derivative(_) | E::Passive(_) => AnalysisError::new_err(message),
        E::FixedPoint(_) => SimulationError::new_err(message),
        _ => PyValueError::new_err(message),
    }
}

/// A `ValueError` with `message`.
pub(crate) fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// Registers the exceptions in `module`.
pub(crate) fn register(module: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = module.py();
    module.add("BipedError", py.get_type::<BipedError>())?;
    module.add("DesignError", py.get_type::<DesignError>())?;
    module.add("AnalysisError", py.get_type::<AnalysisError>())?;
    module.add("SimulationError", py.get_type::<SimulationError>())?;
    Ok(())
}
