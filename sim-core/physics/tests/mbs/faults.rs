//! Bad numbers never propagate: a blow-up is caught and faulted with the last finite state
//! kept, and bad command values are counted and replaced before they reach physics.

use sim_physics::sim::{Command, Data, FaultKind, step};
use sim_testkit::fixtures::model;

/// A light body on a spring far too stiff for h = 1 ms: explicit integration diverges.
const UNSTABLE: &str = r#"<machine name="unstable">
  <body name="bob"><inertial mass="0.01" com="0 0 -0.5" inertia="1e-4 1e-4 1e-4"/>
    <marker name="end" xyz="0 0 -0.5"/></body>
  <joint name="swing" type="revolute" parent="world" child="bob" axis="0 1 0" q0="0.1"/>
  <environment><marker name="anchor" xyz="0.5 0 -0.5"/></environment>
  <spring_damper name="too_stiff" a="world.anchor" b="bob.end" stiffness="1e9" rest_length="0.3"/>
</machine>"#;

#[test]
fn numerical_blow_up_is_faulted_with_the_last_finite_state_kept() {
    let model = model(UNSTABLE);
    let mut data = Data::new(&model);
    let cmd = Command::default();
    let mut steps = 0;
    while data.fault.is_none() && steps < 10_000 {
        step(&model, &mut data, &cmd);
        steps += 1;
    }
    let fault = data.fault.expect("the unstable model faults");
    assert!(matches!(
        fault.kind,
        FaultKind::Runaway(0) | FaultKind::NonFiniteVelocity(0) | FaultKind::NonFinitePosition(0)
    ));
    assert!(data.q().iter().chain(data.v()).all(|x| x.is_finite()));
    assert!(
        data.body_pos
            .iter()
            .all(|p| p.iter().all(|x| x.is_finite()))
    );
    let msg = data.fault_message(&model).expect("a message");
    assert!(msg.contains("joint 'swing'"), "{msg}");
    let q = data.q().to_vec();
    step(&model, &mut data, &cmd);
    assert_eq!(data.q(), &q[..], "a faulted state does not move");
    assert_eq!(data.warnings.steps_while_faulted, 1);
    data.reset(&model);
    assert!(data.fault.is_none() && data.time == 0.0);
}

#[test]
fn non_finite_and_out_of_range_commands_are_counted_and_never_reach_physics() {
    let model = model(
        r#"<machine name="servoed">
      <body name="arm"><inertial mass="2" com="0.5 0 0" inertia="0.01 0.2 0.2"/></body>
      <joint name="hinge" type="revolute" parent="world" child="arm" axis="0 0 1"/>
      <servo name="drive" joint="hinge" channel="0" max_speed="1" gain="50" max_effort="100"/>
    </machine>"#,
    );
    let mut data = Data::new(&model);
    let mut cmd = Command::default();
    for (i, bad) in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -7.0]
        .into_iter()
        .enumerate()
    {
        cmd.channels[0] = bad;
        cmd.throttle = if i % 2 == 0 { f64::NAN } else { 2.0 };
        for _ in 0..200 {
            step(&model, &mut data, &cmd);
        }
        assert!(data.fault.is_none());
        assert!(data.v()[0].abs() <= 1.0 + 1e-6, "speed {}", data.v()[0]);
    }
    assert_eq!(data.warnings.command_nonfinite, 3 * 200 + 3 * 200);
    assert_eq!(data.warnings.command_clamped, 2 * 200 + 2 * 200);
    // Clamped to -1: the servo holds full reverse speed; NaN went to neutral.
    assert!((data.v()[0] + 1.0).abs() < 0.05, "speed {}", data.v()[0]);
}
