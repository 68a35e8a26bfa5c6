//! Parsing of numeric command-line values and JSON layout of matrices.

use nalgebra::SMatrix;

/// A comma-separated list of numbers, as in `--q=-0.35,0.7,3.5`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Numbers(pub(crate) Vec<f64>);

/// Parses a [`Numbers`] list.
pub(crate) fn parse_list(text: &str) -> Result<Numbers, String> {
    text.split(',').map(|s| s.trim().parse::<f64>().map_err(|_| format!("`{s}` is not a number"))).collect::<Result<_, _>>().map(Numbers)
}

/// `name=value`, as in `--param m=5`.
pub(crate) fn parse_assignment(text: &str) -> Result<(String, f64), String> {
    let (name, value) = text.split_once('=').ok_or_else(|| format!("`{text}` is not of the form name=value"))?;
    let value = value.trim().parse::<f64>().map_err(|_| format!("`{value}` is not a number"))?;
    Ok((name.trim().to_owned(), value))
}

/// A matrix as a list of rows (the JSON convention of every command).
pub(crate) fn rows<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Vec<Vec<f64>> {
    (0..R).map(|i| (0..C).map(|j| m[(i, j)]).collect()).collect()
}

/// `--slope`: the ground's slope in rad, positive downhill, within
/// [`biped_runtime::ground::MAX_SLOPE`].
pub(crate) fn parse_slope(text: &str) -> Result<f64, String> {
    let slope: f64 = text.trim().parse().map_err(|_| format!("`{text}` is not a number of radians"))?;
    biped_runtime::ground::check_slope(slope).map_err(|e| e.to_string())
}
