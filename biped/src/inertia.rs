//! Point masses in the plane merged into one rigid body's inertial.

/// `(mass, centre, moment about the centre)` of point masses `(mass, position, own moment)`:
/// the masses add, the centre is their weighted mean, and each moment is carried to it with
/// the parallel-axis term. `None` when there is no mass.
pub(crate) fn merged(parts: &[(f64, [f64; 2], f64)]) -> Option<(f64, [f64; 2], f64)> {
    let total: f64 = parts.iter().map(|p| p.0).sum();
    if total <= 0.0 {
        return None;
    }
    let center = [0, 1].map(|k| parts.iter().map(|p| p.0 * p.1[k]).sum::<f64>() / total);
    let moment = parts.iter().map(|&(m, p, i)| i + m * ((p[0] - center[0]).powi(2) + (p[1] - center[1]).powi(2))).sum();
    Some((total, center, moment))
}
