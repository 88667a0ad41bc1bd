<?xml version="1.0"?>
<!-- IFToMM multibody benchmark A04, Bricard mechanism (González et al., Multibody System
     Dynamics 16 (2006) 179-190; iftomm-multibody.org/benchmark; the geometry as in the
     library's OpenSim implementation, RehabEngGroup/MBSbenchmarksInOpenSim): five uniform
     rods of 1 m and 1 kg with a 0.1 m square section and six revolute joints at P0 (0,0,0),
     P1 (1,0,0), P2 (1,−1,0), P3 (1,−1,1), P4 (0,−1,1), P5 (0,0,1) with axes y, z, x, y, z, x;
     gravity along −y; released at rest; 10 s. Grübler's count gives 0 degrees of freedom,
     the geometry 1: the revolute cut joint at P5 has 5 equations of which 4 are
     independent (the redundant constraint), which the penalty formulation accepts. Every
     body frame sits at its joint point, aligned with the world at q = 0. -->
<machine name="a04_bricard">
  <solver timestep="0.001" integrator="rk4"/>
  <environment>
    <gravity value="0 -9.81 0"/>
    <marker name="p5" xyz="0 0 1"/>
  </environment>
  <body name="rod1"><inertial mass="1" com="0.5 0 0" inertia="0.0016666666666666668 0.08416666666666667 0.08416666666666667"/><marker name="tip" xyz="1 0 0"/></body>
  <joint name="j1" type="revolute" parent="world" child="rod1" axis="0 1 0"/>
  <body name="rod2"><inertial mass="1" com="0 -0.5 0" inertia="0.08416666666666667 0.0016666666666666668 0.08416666666666667"/><marker name="tip" xyz="0 -1 0"/></body>
  <joint name="j2" type="revolute" parent="rod1.tip" child="rod2" axis="0 0 1"/>
  <body name="rod3"><inertial mass="1" com="0 0 0.5" inertia="0.08416666666666667 0.08416666666666667 0.0016666666666666668"/><marker name="tip" xyz="0 0 1"/></body>
  <joint name="j3" type="revolute" parent="rod2.tip" child="rod3" axis="1 0 0"/>
  <body name="rod4"><inertial mass="1" com="-0.5 0 0" inertia="0.0016666666666666668 0.08416666666666667 0.08416666666666667"/><marker name="tip" xyz="-1 0 0"/></body>
  <joint name="j4" type="revolute" parent="rod3.tip" child="rod4" axis="0 1 0"/>
  <body name="rod5"><inertial mass="1" com="0 0.5 0" inertia="0.08416666666666667 0.0016666666666666668 0.08416666666666667"/><marker name="tip" xyz="0 1 0"/></body>
  <joint name="j5" type="revolute" parent="rod4.tip" child="rod5" axis="0 0 1"/>
  <joint name="j6" type="revolute" parent="world.p5" child="rod5.tip" axis="1 0 0" cut="true"/>
</machine>
