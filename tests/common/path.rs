//! The tests' own geometry (the default path's edge curves, a rotation's angle), written apart
//! from the library's so that a test judging poses does not judge the library with itself.

use deburr::job::BlockPath;

/// The distance from `p` to the nearest of the path's four edge curves (each a circle: the
/// sphere cut by the plane of one side of the square), m.
pub fn distance_to_path(path: &BlockPath, p: &nalgebra::Vector3<f64>) -> f64 {
    let [cx, cy, cz] = path.centre;
    let h = path.half_width;
    let rc = (path.radius * path.radius - h * h).sqrt();
    let mut best = f64::INFINITY;
    for (axis, side) in [(0, -h), (0, h), (1, -h), (1, h)] {
        let (normal, a, b) = if axis == 0 {
            (p.x - (cx + side), p.y - cy, p.z - cz)
        } else {
            (p.y - (cy + side), p.x - cx, p.z - cz)
        };
        let in_plane = (a * a + b * b).sqrt() - rc;
        best = best.min((normal * normal + in_plane * in_plane).sqrt());
    }
    best
}

/// The angle of a rotation matrix, from both its sine and its cosine (the cosine alone,
/// `acos((trace - 1) / 2)`, is NaN when rounding puts the trace of a near-identity above 3).
pub fn rotation_angle(m: &nalgebra::Matrix3<f64>) -> f64 {
    let sin = 0.5
        * nalgebra::Vector3::new(
            m[(2, 1)] - m[(1, 2)],
            m[(0, 2)] - m[(2, 0)],
            m[(1, 0)] - m[(0, 1)],
        )
        .norm();
    sin.atan2((m.trace() - 1.0) / 2.0)
}
