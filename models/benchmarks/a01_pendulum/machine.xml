<?xml version="1.0"?>
<!-- IFToMM multibody benchmark A01, simple pendulum (González, Dopico, Lugrís, Cuadrado,
     Multibody System Dynamics 16 (2006) 179-190; iftomm-multibody.org/benchmark):
     a 1 kg point mass on a massless 1 m bar, released at rest from the horizontal
     (P1 at x = +1 m), gravity 9.81 m/s² along −y, 2000 s. The point mass is a body of
     1 kg with a negligible inertia (1e-9 kg·m², 1e-9 of m L²). -->
<machine name="a01_pendulum">
  <solver timestep="0.001" integrator="rk4"/>
  <environment><gravity value="0 -9.81 0"/></environment>
  <body name="bob">
    <inertial mass="1" com="1 0 0" inertia="1e-9 1e-9 1e-9"/>
    <marker name="p1" xyz="1 0 0"/>
  </body>
  <joint name="pivot" type="revolute" parent="world" child="bob" axis="0 0 1" q0="0"/>
</machine>
