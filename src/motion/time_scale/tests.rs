//! The time scale's profiles, stops and bounds, stepped and checked.

use super::*;

fn bounds() -> ScaleBounds {
    ScaleBounds {
        max_rate: 2.0,
        max_accel: 8.0,
    }
}

/// Steps at `dt` until settled, checking the bounds by differences of the rate.
fn run(ts: &mut TimeScale, dt: f64, steps: usize) -> f64 {
    let mut covered = 0.0;
    let mut prev_rate = ts.rate();
    for _ in 0..steps {
        let s = ts.step(dt);
        covered += s.plan_advance;
        assert!((0.0..=1.0).contains(&s.scale));
        assert!(s.rate.abs() <= ts.bounds().max_rate * (1.0 + 1e-12));
        assert!((s.rate - prev_rate).abs() / dt <= ts.bounds().max_accel * (1.0 + 1e-9));
        prev_rate = s.rate;
    }
    covered
}

#[test]
fn a_stop_covering_a_distance_lands_on_it_within_the_bounds_from_any_state() {
    let mut climbing = TimeScale::new(bounds(), 0.2);
    climbing.set_target(1.0);
    climbing.step(0.1);
    let mut braking = TimeScale::new(bounds(), 1.0);
    braking.set_target(0.0);
    braking.step(0.05);
    for (start, reach) in [
        (TimeScale::new(bounds(), 1.0), f64::INFINITY),
        (TimeScale::new(bounds(), 0.4), f64::INFINITY),
        (climbing, 0.05),
        (braking, 0.01),
    ] {
        let full = start.braking_distance();
        for extra in [1e-6, 0.01, 0.3, 2.0, 25.0] {
            let want = full + extra;
            let mut ts = start.stop_covering(want);
            assert!(ts.bounds().max_rate <= bounds().max_rate);
            assert!(ts.bounds().max_accel <= bounds().max_accel);
            // Within the full bounds (a rate above the slowed one comes down to it).
            let (dt, mut covered, mut prev_rate) = (0.004, 0.0, ts.rate());
            for _ in 0..200_000 {
                let s = ts.step(dt);
                covered += s.plan_advance;
                assert!((0.0..=1.0).contains(&s.scale));
                assert!(s.rate.abs() <= bounds().max_rate * (1.0 + 1e-12));
                assert!((s.rate - prev_rate).abs() / dt <= bounds().max_accel * (1.0 + 1e-9));
                prev_rate = s.rate;
            }
            assert!(ts.settled() && ts.scale() == 0.0, "{ts:?}");
            // Exactly where a gentler stop can go; never past it.
            if extra <= reach {
                assert!(
                    (covered - want).abs() < 1e-9 * want.max(1.0),
                    "from {start:?} + {extra}: covered {covered}, wanted {want}"
                );
            }
            assert!(covered <= want + 1e-9, "{start:?} + {extra}: {covered}");
        }
        // Less than the full bounds can stop in: the plain stop.
        let mut plain = start;
        plain.set_target(0.0);
        assert_eq!(start.stop_covering(full * 0.5), plain);
    }
}

#[test]
fn a_stop_from_full_scale_takes_the_predicted_distance_and_time() {
    let mut ts = TimeScale::new(bounds(), 1.0);
    let (distance, time) = (ts.braking_distance(), ts.braking_time());
    // Rate ramps 0 -> -2 in 0.25 s, cruises, ramps back: 1 = 2 (T - 0.25) -> T = 0.75 s.
    assert!((time - 0.75).abs() < 1e-12, "{time}");
    ts.set_target(0.0);
    let covered = run(&mut ts, 0.001, 1000);
    assert!(ts.settled() && ts.scale() == 0.0);
    assert!((covered - distance).abs() < 1e-9, "{covered} vs {distance}");
    // Symmetric profile: the area is half the time at full scale.
    assert!((distance - 0.375).abs() < 1e-9, "{distance}");
}

#[test]
fn short_moves_never_reach_the_rate_bound_and_land_exactly() {
    let mut ts = TimeScale::new(bounds(), 0.3);
    ts.set_target(0.35);
    run(&mut ts, 0.004, 200);
    assert_eq!((ts.scale(), ts.rate()), (0.35, 0.0));
    // 0.05 with 8 /s^2: peak rate sqrt(0.4) < 2, time 2 sqrt(0.05 / 8).
    let mut ts = TimeScale::new(bounds(), 0.3);
    ts.set_target(0.35);
    let mut steps = 0;
    while !ts.settled() {
        ts.step(0.0001);
        steps += 1;
    }
    let expected = 2.0 * (0.05f64 / 8.0).sqrt();
    assert!(((steps as f64) * 0.0001 - expected).abs() < 2e-4);
}

#[test]
fn a_target_changed_midway_reverses_within_the_bounds() {
    let mut ts = TimeScale::new(bounds(), 1.0);
    ts.set_target(0.0);
    run(&mut ts, 0.004, 50);
    assert!(ts.rate() < 0.0 && ts.scale() < 1.0 && ts.scale() > 0.0);
    ts.set_target(1.0);
    run(&mut ts, 0.004, 500);
    assert_eq!((ts.scale(), ts.rate()), (1.0, 0.0));
    ts.set_target(0.3);
    run(&mut ts, 0.008, 500);
    assert_eq!(ts.scale(), 0.3);
    // A braking distance from a moving state is what stepping to rest covers.
    ts.set_target(1.0);
    run(&mut ts, 0.004, 20);
    let predicted = ts.braking_distance();
    ts.set_target(0.0);
    let covered = run(&mut ts, 0.0005, 4000);
    assert!(
        (covered - predicted).abs() < 1e-6,
        "{covered} vs {predicted}"
    );
    ts.set_target(f64::NAN);
    assert_eq!(ts.target(), 0.0);
}

#[test]
fn at_rest_the_plan_advances_at_the_scale() {
    let mut ts = TimeScale::new(bounds(), 0.5);
    let s = ts.step(0.04);
    assert_eq!((s.plan_advance, s.scale, s.rate), (0.02, 0.5, 0.0));
    assert_eq!(TimeScale::new(bounds(), 0.0).braking_distance(), 0.0);
}

/// The commanded motion of a sine plan, scaled from 1 to 0 and back, measured by its own
/// derivatives (chain rule at a fine step), stays within the limits the bounds were made for.
#[test]
fn bounds_for_a_plan_keep_the_scaled_motion_within_the_limits() {
    let (w, amp) = (3.0, 0.2);
    let plan = PlanMaxima {
        speed: Joints::repeat(amp * w),
        accel: Joints::repeat(amp * w * w),
        jerk: Joints::repeat(amp * w * w * w),
    };
    let limits = JointLimits {
        speed: Joints::repeat(1.0),
        accel: Joints::repeat(3.0),
        jerk: Joints::repeat(20.0),
    };
    let b = ScaleBounds::for_plan(&limits, &plan, 1.0).unwrap();
    assert!(b.max_rate > 0.0 && b.max_accel > 0.0);
    for (j, v) in plan.speed.iter().enumerate() {
        assert!(plan.accel[j] + v * b.max_rate <= 3.0 + 1e-12);
        assert!(plan.jerk[j] + 3.0 * plan.accel[j] * b.max_rate + v * b.max_accel <= 20.0 + 1e-9);
    }
    let mut ts = TimeScale::new(b, 1.0);
    let dt = 1e-4;
    let (mut tau, mut t) = (0.0, 0.0);
    let (mut prev_rate, mut worst) = (0.0, [0.0f64; 3]);
    while t < 3.0 {
        ts.set_target(if t < 1.0 { 0.0 } else { 1.0 });
        let step = ts.step(dt);
        let s2 = (step.rate - prev_rate) / dt;
        prev_rate = step.rate;
        tau += step.plan_advance;
        t += dt;
        let (s, s1) = (step.scale, step.rate);
        let (q1, q2, q3) = (
            amp * w * (w * tau).cos(),
            -amp * w * w * (w * tau).sin(),
            -amp * w * w * w * (w * tau).cos(),
        );
        worst[0] = worst[0].max((q1 * s).abs());
        worst[1] = worst[1].max((q2 * s * s + q1 * s1).abs() / 3.0);
        worst[2] = worst[2].max((q3 * s * s * s + 3.0 * q2 * s * s1 + q1 * s2).abs() / 20.0);
    }
    assert!(worst.iter().all(|&r| r <= 1.0 + 1e-9), "{worst:?}");
    // And the bounds are not idle: the stop uses a good part of the headroom.
    assert!(worst[1] > 0.3 || worst[2] > 0.3, "{worst:?}");
}

#[test]
fn a_plan_without_headroom_is_refused_naming_the_joint() {
    let plan = PlanMaxima {
        speed: Joints::repeat(0.1),
        accel: Joints::from([0.1, 0.1, 0.1, 5.0, 0.1, 0.1]),
        jerk: Joints::repeat(0.1),
    };
    let limits = JointLimits {
        speed: Joints::repeat(1.0),
        accel: Joints::repeat(3.0),
        jerk: Joints::repeat(20.0),
    };
    let e = ScaleBounds::for_plan(&limits, &plan, 1.0).unwrap_err();
    assert!(
        matches!(
            e,
            BoundsError::NoHeadroom {
                joint: 4,
                what: "acceleration",
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(
        ScaleBounds::for_plan(&limits, &plan, 0.0),
        Err(BoundsError::BadInput)
    );
}
