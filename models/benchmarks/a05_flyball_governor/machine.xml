<?xml version="1.0"?>
<!-- IFToMM multibody benchmark A05, stiff flyball governor (González et al., Multibody
     System Dynamics 16 (2006) 179-190; iftomm-multibody.org/benchmark): shaft and rods
     1 × 0.01 × 0.01 m, slider a 0.1 m cube, density 3000 kg/m³ (0.3 kg and 3 kg), two 5 kg
     point masses at the rod tips, the coupler rods replaced by spring-dampers
     (k = 8e5 N/m, c = 4e4 N·s/m, rest length 0.5 m) from the slider's sides (±0.05 m) to the
     rod centres; the shaft spins at 2π rad/s, the slider at s = 0.5 m, the rods 30° below
     the horizontal, hinged at (±0.05, 0, 1) m; gravity along −z; 10 s. The spring-damper
     (c/m ~ 1e4 1/s) is explicit in this solver, so the step is 1e-4 s. -->
<machine name="a05_flyball_governor">
  <solver timestep="0.0001" integrator="rk4"/>
  <environment><gravity value="0 0 -9.81"/></environment>
  <body name="shaft">
    <inertial mass="0.3" com="0 0 0.5" inertia="0.0250025 0.0250025 5e-6"/>
    <marker name="base"/>
    <marker name="hinge1" xyz="0.05 0 1"/>
    <marker name="hinge2" xyz="-0.05 0 1"/>
  </body>
  <joint name="spin" type="revolute" parent="world" child="shaft" axis="0 0 1" v0="6.283185307179586"/>
  <body name="slider">
    <inertial mass="3" inertia="0.005 0.005 0.005"/>
    <marker name="side1" xyz="0.05 0 0"/>
    <marker name="side2" xyz="-0.05 0 0"/>
  </body>
  <joint name="s" type="prismatic" parent="shaft.base" child="slider" axis="0 0 1" q0="0.5"/>
  <body name="rod1">
    <inertial mass="0.3" com="0.5 0 0" inertia="5e-6 0.0250025 0.0250025"/>
    <marker name="mid" xyz="0.5 0 0"/>
    <marker name="tip" xyz="1 0 0"/>
  </body>
  <joint name="beta1" type="revolute" parent="shaft.hinge1" child="rod1" axis="0 1 0" q0="0.5235987755982988"/>
  <body name="ball1"><inertial mass="5" inertia="1e-9 1e-9 1e-9"/></body>
  <joint name="ball1_weld" type="fixed" parent="rod1.tip" child="ball1"/>
  <body name="rod2">
    <inertial mass="0.3" com="-0.5 0 0" inertia="5e-6 0.0250025 0.0250025"/>
    <marker name="mid" xyz="-0.5 0 0"/>
    <marker name="tip" xyz="-1 0 0"/>
  </body>
  <joint name="beta2" type="revolute" parent="shaft.hinge2" child="rod2" axis="0 -1 0" q0="0.5235987755982988"/>
  <body name="ball2"><inertial mass="5" inertia="1e-9 1e-9 1e-9"/></body>
  <joint name="ball2_weld" type="fixed" parent="rod2.tip" child="ball2"/>
  <spring_damper name="coupler1" a="slider.side1" b="rod1.mid" stiffness="8e5" damping="4e4" rest_length="0.5"/>
  <spring_damper name="coupler2" a="slider.side2" b="rod2.mid" stiffness="8e5" damping="4e4" rest_length="0.5"/>
</machine>
