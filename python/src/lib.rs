//! `biped._native`: the compiled half of the `biped` Python package. The package's Python half
//! (`python/biped/`) wraps these functions in classes with numpy arrays and docstrings; what is
//! computed here is the `biped` library's, with the same keys as the command line's `--json`.

mod arrays;
mod design;
mod errors;
mod robot;
mod robustness;
mod simulate;

use pyo3::prelude::*;

/// The compiled functions of the `biped` package.
#[pymodule]
fn _native(module: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(module)?;
    module.add_class::<robot::Robot>()?;
    module.add_function(wrap_pyfunction!(design::design, module)?)?;
    module.add_function(wrap_pyfunction!(design::analyze, module)?)?;
    module.add_function(wrap_pyfunction!(design::passive, module)?)?;
    module.add_function(wrap_pyfunction!(design::check_gait, module)?)?;
    module.add_function(wrap_pyfunction!(simulate::simulate, module)?)?;
    module.add_function(wrap_pyfunction!(simulate::walk_many, module)?)?;
    module.add_function(wrap_pyfunction!(simulate::walk_plants, module)?)?;
    module.add_function(wrap_pyfunction!(robustness::basin, module)?)?;
    module.add_function(wrap_pyfunction!(robustness::push, module)?)?;
    module.add_function(wrap_pyfunction!(robustness::first_passages, module)?)?;
    module.add_function(wrap_pyfunction!(robustness::estimate_passage, module)?)?;
    module.add_function(wrap_pyfunction!(robustness::trial_seed, module)?)?;
    module.add("cores", std::thread::available_parallelism().map_or(1, usize::from))?;
    Ok(())
}
