//! Unit tests of path.

use super::*;

#[test]
fn each_corner_appears_once_per_turn_in_order() {
    let path = BlockPath {
        points_per_edge: 10,
        turns: 2,
        ..BlockPath::default()
    };
    assert_eq!(path.rows(), 80);
    let corners: Vec<u64> = (0..path.rows())
        .filter(|&r| path.place(r).index_in_edge == 0)
        .collect();
    assert_eq!(corners, vec![0, 10, 20, 30, 40, 50, 60, 70]);
    let c1 = path.target(0).position;
    assert!((c1 - Vector3::new(-0.125, 1.125, c1.z)).norm() < 1e-15);
    assert_eq!(path.target(0).position, path.target(40).position);
    let c2 = path.target(10).position;
    assert!((c2 - Vector3::new(-0.125, 0.875, c1.z)).norm() < 1e-15);
    let last = path.target(39).position;
    // Edge 3 runs from corner 3 (+0.125, 1.125) back to corner 0 (-0.125, 1.125).
    assert!((last.x - (-0.125 + 0.025)).abs() < 1e-12 && (last.y - 1.125).abs() < 1e-12);
}

#[test]
fn tool_axis_points_at_the_centre() {
    let path = BlockPath::default();
    let t = path.target(57);
    let c = Vector3::from(path.centre);
    let to_centre = (c - t.position).normalize();
    assert!((t.rotation.column(2) - to_centre).norm() < 1e-12);
    assert!((t.rotation.transpose() * t.rotation - Matrix3::identity()).norm() < 1e-12);
    assert!((t.rotation.determinant() - 1.0).abs() < 1e-12);
    assert!(((t.position - c).norm() - path.radius).abs() < 1e-12);
}

#[test]
fn the_smooth_law_rests_at_the_corners_and_cruises_between() {
    for ramp in [0.01, 0.1, 0.25, 0.5] {
        assert_eq!(smooth_arc_law(0.0, ramp), [0.0, 0.0, 0.0, 0.0]);
        let end = smooth_arc_law(1.0, ramp);
        assert!((end[0] - 1.0).abs() < 1e-15 && end[1].abs() < 1e-15 && end[2].abs() < 1e-12);
        // Continuous at the ramp ends, and each derivative is that of the one before.
        for x in [ramp, 1.0 - ramp] {
            let (a, b) = (
                smooth_arc_law(x - 1e-12, ramp),
                smooth_arc_law(x + 1e-12, ramp),
            );
            for d in 0..3 {
                assert!((a[d] - b[d]).abs() < 1e-8 / ramp, "ramp {ramp} x {x} d{d}");
            }
        }
        let h = 1e-7;
        for x in [0.3 * ramp, 0.5, 1.0 - 0.6 * ramp] {
            let (m, c, p) = (
                smooth_arc_law(x - h, ramp),
                smooth_arc_law(x, ramp),
                smooth_arc_law(x + h, ramp),
            );
            for d in 0..3 {
                let fd = (p[d] - m[d]) / (2.0 * h);
                assert!(
                    (fd - c[d + 1]).abs() < 1e-4 * (1.0 + c[d + 1].abs()) / (ramp * ramp),
                    "ramp {ramp} x {x} d{d}: {fd} vs {}",
                    c[d + 1]
                );
            }
        }
        assert_eq!(smooth_arc_law(0.5, ramp)[1], 1.0 / (1.0 - ramp));
    }
}

#[test]
fn edges_are_arcs_and_the_smooth_spacing_keeps_corners_and_the_surface() {
    let path = BlockPath {
        points_per_edge: 20,
        turns: 1,
        spacing: Spacing::Smooth { ramp_fraction: 0.2 },
        ..BlockPath::default()
    };
    path.validate().unwrap();
    let uniform = BlockPath {
        spacing: Spacing::Uniform,
        ..path
    };
    for e in 0..4u32 {
        let arc = path.edge_arc(e);
        // 0.125 from the centre in one coordinate: rho = sqrt(0.25^2 - 0.125^2).
        assert!((arc.rho - (0.0625f64 - 0.015625).sqrt()).abs() < 1e-15);
        assert!((arc.length() - arc.rho * 2.0 * (0.125 / arc.rho).asin()).abs() < 1e-15);
        let row = (e * 20) as u64;
        assert_eq!(path.target(row), uniform.target(row), "corner {e} is exact");
        for k in 0..20u64 {
            let p = path.target(row + k).position;
            let c = Vector3::from(path.centre);
            assert!(((p - c).norm() - path.radius).abs() < 1e-15);
            let corner = path.corner_xy(e);
            let fixed = 1 - arc.moving;
            assert!(
                (p[fixed] - corner[fixed]).abs() < 1e-15,
                "row {} leaves its edge",
                row + k
            );
        }
        // Equal arc steps in the cruise: the mid-edge steps have one length.
        let step =
            |k: u64| (path.target(row + k + 1).position - path.target(row + k).position).norm();
        assert!((step(8) - step(11)).abs() < 1e-12);
        assert!(step(0) < 0.05 * step(10), "at rest at the corner");
    }
}

#[test]
fn impossible_paths_are_rejected_with_the_key() {
    let cases = [
        BlockPath {
            radius: -0.25,
            ..Default::default()
        },
        BlockPath {
            radius: f64::NAN,
            ..Default::default()
        },
        BlockPath {
            half_width: 0.2,
            ..Default::default()
        },
        BlockPath {
            points_per_edge: 0,
            ..Default::default()
        },
        BlockPath {
            turns: 0,
            ..Default::default()
        },
        BlockPath {
            spin_reference: [0.0, 0.0, 0.0],
            ..Default::default()
        },
    ];
    let keys = [
        PathKey::Radius,
        PathKey::Radius,
        PathKey::HalfWidth,
        PathKey::PointsPerEdge,
        PathKey::Turns,
        PathKey::SpinReference,
    ];
    for (case, key) in cases.iter().zip(keys) {
        let err = case.validate().unwrap_err();
        assert_eq!(err.key, key, "{err}");
        assert!(err.to_string().starts_with(key.dotted()), "{err}");
    }
    BlockPath::default().validate().unwrap();
}
