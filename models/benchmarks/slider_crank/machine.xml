<?xml version="1.0"?>
<!-- Slider-crank, crank r = 0.2 m driven at 2π rad/s from θ = 0, connecting rod l = 0.5 m,
     slider on the line through the crank pivot; closed-form slider position
     x = r cos θ + sqrt(l² − r² sin² θ) (R. L. Norton, Design of Machinery, 5th ed., §4.13).
     Planar in x-z, joint axes along −y; the crank pin closes the loop with a revolute cut. -->
<machine name="slider_crank">
  <solver timestep="0.001" integrator="rk4"/>
  <body name="crank"><inertial mass="1" com="0.1 0 0" inertia="1e-3 3.4e-3 3.4e-3"/><marker name="tip" xyz="0.2 0 0"/></body>
  <body name="rod"><inertial mass="1" com="0.25 0 0" inertia="1e-3 2.1e-2 2.1e-2"/><marker name="tip" xyz="0.5 0 0"/></body>
  <body name="slider"><inertial mass="1" inertia="1e-3 1e-3 1e-3"/></body>
  <joint name="crank_pin" type="revolute" parent="world" child="crank" axis="0 -1 0" q0="0"/>
  <joint name="slide" type="prismatic" parent="world" child="slider" axis="1 0 0" q0="0.7"/>
  <joint name="wrist_pin" type="revolute" parent="slider" child="rod" axis="0 -1 0" q0="3.141592653589793"/>
  <joint name="crank_pin_closure" type="revolute" parent="crank.tip" child="rod.tip" axis="0 -1 0" cut="true"/>
  <driver name="motor" joint="crank_pin" speed="6.283185307179586"/>
</machine>
