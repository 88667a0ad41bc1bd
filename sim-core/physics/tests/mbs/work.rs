//! The work–energy balance of the diagnostics (issue 17 item 6): `ΔE` against the work of
//! the non-conservative forces, `Data::work`.

use sim_physics::sim::Data;
use sim_testkit::fixtures::{model, run};

/// A rod pendulum (1 kg, 0.5 m) with a damped joint spring, a damped spring-damper to the
/// world and a constant horizontal load at its tip, released from 1 rad.
fn damped_loaded_pendulum(integrator: &str) -> String {
    format!(
        r#"<machine name="work">
      <solver timestep="0.001" integrator="{integrator}"/>
      <environment><marker name="anchor" xyz="0.4 0 0"/></environment>
      <body name="rod"><inertial mass="1" com="0 0 -0.25" inertia="0.0208333 0.0208333 1e-4"/>
        <marker name="tip" xyz="0 0 -0.5"/></body>
      <joint name="pivot" type="revolute" parent="world" child="rod" axis="0 1 0" q0="1">
        <spring stiffness="2" damping="0.3"/>
      </joint>
      <spring_damper name="strut" a="world.anchor" b="rod.tip" stiffness="20" damping="1.5"/>
      <force name="push" marker="rod.tip" value="3 0 0" frame="world"/>
    </machine>"#
    )
}

#[test]
fn the_work_of_dampers_and_loads_accounts_for_the_change_of_energy() {
    for (integrator, bound) in [("rk4", 1e-5), ("semi_implicit_euler", 1e-3)] {
        let m = model(&damped_loaded_pendulum(integrator));
        let mut d = Data::new(&m);
        let e0 = d.energy();
        assert_eq!(d.work.energy_start, e0);
        run(&m, &mut d, 5.0, |_, _| {});
        let de = d.energy() - e0;
        let w = d.work;
        let residual = w.residual(d.energy());
        println!(
            "{integrator}: ΔE {de:.6} J, applied work {:.6} J, actuators {:.1e}, contact {:.1e}, residual {residual:.3e} J",
            w.applied, w.actuators, w.contact
        );
        // The dampers take energy out and the load puts some in: both sizeable.
        assert!(w.applied.abs() > 0.1, "applied work {:e} J", w.applied);
        assert_eq!(w.actuators, 0.0);
        assert_eq!(w.contact, 0.0);
        // Measured over 5 s at 1 ms: ΔE = −1.605977 J; RK4 residual 4.0e-6 J (2.5e-6 of the
        // work: the trapezoid rule's O(h²)), semi-implicit Euler −3.7e-4 J (2.3e-4: its
        // first-order energy error). Bounds 1e-5 and 1e-3 of the work.
        assert!(
            residual.abs() < bound * w.applied.abs(),
            "{integrator}: residual {residual:e} J of {:e} J",
            w.applied
        );
    }
}

#[test]
fn without_non_conservative_forces_the_work_is_zero_and_the_residual_is_the_energy_drift() {
    let m = model(
        r#"<machine name="pendulum"><solver integrator="rk4"/>
      <body name="bob"><inertial mass="2" com="0 0 -0.8" inertia="0.01 0.01 0.01"/></body>
      <joint name="pivot" type="revolute" parent="world" child="bob" axis="0 1 0" q0="1.2"/>
    </machine>"#,
    );
    let mut d = Data::new(&m);
    let e0 = d.energy();
    run(&m, &mut d, 3.0, |_, _| {});
    assert_eq!(d.work.applied, 0.0);
    assert_eq!(d.work.residual(d.energy()), d.energy() - e0);
    assert!(d.work.residual(d.energy()).abs() < 1e-8);
}
