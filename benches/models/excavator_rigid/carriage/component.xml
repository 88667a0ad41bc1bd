<!-- Undercarriage: frame and two crawler tracks. It floats on a free joint; until contact
     lands, spring-dampers at the four track corners stand in for the ground. -->
<component name="carriage">
  <body name="carriage">
    <inertial mass="8000" inertia="4593.33 13926.7 17666.7"/>
    <marker name="slew_ring" xyz="0 0 0.5"/>
    <marker name="track_left" xyz="0 1.0 0"/>
    <marker name="track_right" xyz="0 -1.0 0"/>
    <marker name="corner0" xyz="2.0 1.0 -0.4"/>
    <marker name="corner1" xyz="2.0 -1.0 -0.4"/>
    <marker name="corner2" xyz="-2.0 1.0 -0.4"/>
    <marker name="corner3" xyz="-2.0 -1.0 -0.4"/>
    <visual shape="box" size="2.8 2.0 0.7" rgba="0.25 0.25 0.25 1"/>
    <collision shape="box" size="4.5 2.6 0.8"/>
  </body>
  <body name="track_left">
    <inertial mass="1500" inertia="125 2611.25 2576.25"/>
    <visual shape="box" size="4.5 0.6 0.8" rgba="0.1 0.1 0.1 1"/>
  </body>
  <body name="track_right">
    <inertial mass="1500" inertia="125 2611.25 2576.25"/>
    <visual shape="box" size="4.5 0.6 0.8" rgba="0.1 0.1 0.1 1"/>
  </body>
  <joint name="float" type="free" parent="world.carriage_start" child="carriage"/>
  <joint name="track_left_mount" type="fixed" parent="carriage.track_left" child="track_left"/>
  <joint name="track_right_mount" type="fixed" parent="carriage.track_right" child="track_right"/>
  <spring_damper name="ground_z0" a="world.ground_z0" b="carriage.corner0" stiffness="5e6" damping="1.5e5"/>
  <spring_damper name="ground_x0" a="world.ground_x0" b="carriage.corner0" stiffness="2e6" damping="5e4"/>
  <spring_damper name="ground_y0" a="world.ground_y0" b="carriage.corner0" stiffness="2e6" damping="5e4"/>
  <spring_damper name="ground_z1" a="world.ground_z1" b="carriage.corner1" stiffness="5e6" damping="1.5e5"/>
  <spring_damper name="ground_x1" a="world.ground_x1" b="carriage.corner1" stiffness="2e6" damping="5e4"/>
  <spring_damper name="ground_y1" a="world.ground_y1" b="carriage.corner1" stiffness="2e6" damping="5e4"/>
  <spring_damper name="ground_z2" a="world.ground_z2" b="carriage.corner2" stiffness="5e6" damping="1.5e5"/>
  <spring_damper name="ground_x2" a="world.ground_x2" b="carriage.corner2" stiffness="2e6" damping="5e4"/>
  <spring_damper name="ground_y2" a="world.ground_y2" b="carriage.corner2" stiffness="2e6" damping="5e4"/>
  <spring_damper name="ground_z3" a="world.ground_z3" b="carriage.corner3" stiffness="5e6" damping="1.5e5"/>
  <spring_damper name="ground_x3" a="world.ground_x3" b="carriage.corner3" stiffness="2e6" damping="5e4"/>
  <spring_damper name="ground_y3" a="world.ground_y3" b="carriage.corner3" stiffness="2e6" damping="5e4"/>
</component>
