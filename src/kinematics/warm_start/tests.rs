//! The warm start's unit tests: the predictions' exactness on polynomials, wrapped joints, restarts
//! and the Newton prediction's bend extrapolation.
use super::*;

/// A warm start whose history is the rows at path distances `s` (newest last) with
/// joints `q(s)`.
fn fed(prediction: Prediction, s: &[f64], q: impl Fn(f64) -> Joints) -> WarmStart {
    let mut w = WarmStart::new(prediction, q(s[0]));
    for (k, &si) in s.iter().enumerate() {
        let step = if k == 0 { 0.0 } else { si - s[k - 1] };
        w.push(q(si), Vector3::new(si, 0.0, 0.0), step);
    }
    w
}

fn quadratic(s: f64) -> Joints {
    Joints::from_fn(|i, _| 0.3 * i as f64 - 1.0 + (0.2 + 0.1 * i as f64) * s - 0.7 * s * s)
}

fn linear(s: f64) -> Joints {
    Joints::from_fn(|i, _| 0.5 - 0.2 * i as f64 + (0.3 - 0.1 * i as f64) * s)
}

#[test]
fn the_second_order_prediction_is_exact_on_a_quadratic_with_uneven_steps() {
    // Steps shrinking and growing, as a timing law's ramps make them.
    let s = [0.0, 0.01, 0.013, 0.0135];
    let w = fed(Prediction::SecondOrder, &s[..3], quadratic);
    let p = w.predict(&Vector3::new(s[3], 0.0, 0.0)).unwrap();
    assert!(
        (p - quadratic(s[3])).amax() < 1e-14,
        "{p} vs {}",
        quadratic(s[3])
    );
    let p = w.predict(&Vector3::new(0.02, 0.0, 0.0)).unwrap();
    assert!((p - quadratic(0.02)).amax() < 1e-13);
}

#[test]
fn the_first_order_prediction_scales_the_last_step_by_the_ratio_of_steps() {
    let w = fed(Prediction::FirstOrder, &[0.0, 0.01], linear);
    for next in [0.011, 0.02, 0.05] {
        let p = w.predict(&Vector3::new(next, 0.0, 0.0)).unwrap();
        assert!((p - linear(next)).amax() < 1e-14);
    }
    // With two rows only, the second order falls back to the first.
    let w = fed(Prediction::SecondOrder, &[0.0, 0.01], linear);
    let p = w.predict(&Vector3::new(0.03, 0.0, 0.0)).unwrap();
    assert!((p - linear(0.03)).amax() < 1e-14);
}

#[test]
fn no_prediction_without_two_rows_or_a_step() {
    assert!(fed(Prediction::SecondOrder, &[0.0], linear)
        .predict(&Vector3::new(0.01, 0.0, 0.0))
        .is_none());
    // Two rows at the same point: no step to scale by.
    assert!(fed(Prediction::SecondOrder, &[0.2, 0.2], linear)
        .predict(&Vector3::new(0.3, 0.0, 0.0))
        .is_none());
    assert!(fed(Prediction::Previous, &[0.0, 0.01, 0.02], linear)
        .predict(&Vector3::new(0.03, 0.0, 0.0))
        .is_none());
}

#[test]
fn a_joint_wrapped_by_a_whole_turn_between_rows_is_extrapolated_the_short_way() {
    // J6 runs up to just past 2 pi, where it is wrapped by a whole turn.
    let q = |v: f64| Joints::new(0.0, 0.0, 0.0, 0.0, 0.0, v);
    let at = |k: f64| TAU - 0.015 + 0.01 * k;
    let mut w = WarmStart::new(Prediction::SecondOrder, q(at(0.0)));
    w.push(q(at(0.0)), Vector3::new(0.0, 0.0, 0.0), 0.0);
    w.push(q(at(1.0)), Vector3::new(0.01, 0.0, 0.0), 0.01);
    w.push(q(at(2.0) - TAU), Vector3::new(0.02, 0.0, 0.0), 0.01);
    let p = w.predict(&Vector3::new(0.03, 0.0, 0.0)).unwrap();
    assert!((p[5] - (at(3.0) - TAU)).abs() < 1e-12, "{}", p[5]);
}

#[test]
fn the_bend_is_extrapolated_exactly_where_it_is_a_polynomial_of_its_degree() {
    // Uneven steps within a factor of two of each other: the cubic through four bends.
    let cubic = |s: f64| Joints::from_fn(|i, _| 0.1 * i as f64 + s - 2.0 * s * s + 3.0 * s * s * s);
    let mut w = WarmStart::new(Prediction::Newton, Joints::zeros());
    let steps = [0.011, 0.009, 0.012, 0.010];
    // bends[0] the newest, at 0; bends[k + 1] bend_steps[k] further back.
    let mut s = 0.0;
    for (k, &step) in steps.iter().enumerate() {
        w.bends[k] = cubic(s);
        w.bend_steps[k] = step;
        s -= step;
    }
    w.bends_len = BENDS;
    let got = w.extrapolated_bend(0.013);
    assert!(
        (got - cubic(0.013)).amax() < 1e-13,
        "{got} vs {}",
        cubic(0.013)
    );
    // A step more than twice the last: a lower degree (the ends of a ramp), no longer exact
    // for the cubic but still close.
    let got = w.extrapolated_bend(0.03);
    assert!((got - cubic(0.03)).amax() > 1e-9);
    assert!((got - cubic(0.03)).amax() < 1e-2);
    // With one bend, that one; with none, none.
    w.bends_len = 1;
    assert_eq!(w.extrapolated_bend(0.01), w.bends[0]);
    w.bends_len = 0;
    assert_eq!(w.extrapolated_bend(0.01), Joints::zeros());
}

#[test]
fn a_restart_forgets_the_rows_but_not_the_counts() {
    let mut w = fed(Prediction::SecondOrder, &[0.0, 0.01, 0.02], linear);
    w.predicted = 5;
    w.restart(linear(1.0));
    assert_eq!(w.joints(), &linear(1.0));
    assert!(w.predict(&Vector3::new(1.0, 0.0, 0.0)).is_none());
    assert_eq!(w.counts(), (5, 0));
    w.restart_after(linear(2.0), Vector3::new(2.0, 0.0, 0.0));
    assert_eq!((w.len, w.joints()), (1, &linear(2.0)));
}
