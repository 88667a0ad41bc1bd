<?xml version="1.0"?>
<!-- Planar four-bar (Grashof crank-rocker): crank a = 0.2, coupler b = 0.6, rocker c = 0.5,
     ground d = 0.7 m, crank driven at 2π rad/s from θ2 = 0.3 rad; closed-form rocker angle
     θ4 from the loop-closure (Freudenstein) equation, open branch (R. L. Norton, Design of
     Machinery, 5th ed., §4.5). Planar in x-z, joint axes along −y; the coupler-rocker pin
     is the revolute cut joint. Angles measured from +x towards +z. -->
<machine name="four_bar">
  <solver timestep="0.001" integrator="rk4"/>
  <environment><marker name="D" xyz="0.7 0 0"/></environment>
  <body name="crank"><inertial mass="1.0" com="0.1 0 0" inertia="3.333333333333334e-05 0.003333333333333334 0.003333333333333334"/><marker name="tip" xyz="0.2 0 0"/></body>
  <body name="coupler"><inertial mass="1.0" com="0.3 0 0" inertia="0.0003 0.03 0.03"/><marker name="tip" xyz="0.6 0 0"/></body>
  <body name="rocker"><inertial mass="1.0" com="0.25 0 0" inertia="0.00020833333333333332 0.020833333333333332 0.020833333333333332"/><marker name="tip" xyz="0.5 0 0"/></body>
  <joint name="crank_pin" type="revolute" parent="world" child="crank" axis="0 -1 0" q0="0.3"/>
  <joint name="coupler_pin" type="revolute" parent="crank.tip" child="coupler" axis="0 -1 0" q0="0.504316883301201"/>
  <joint name="rocker_pin" type="revolute" parent="world.D" child="rocker" axis="0 -1 0" q0="1.757418946797716"/>
  <joint name="closing_pin" type="revolute" parent="coupler.tip" child="rocker.tip" axis="0 -1 0" cut="true"/>
  <driver name="motor" joint="crank_pin" speed="6.283185307179586"/>
</machine>
