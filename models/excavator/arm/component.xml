<!-- Arm (stick) 2.9 m, with the bucket linkage's rocker and connecting link. -->
<component name="arm">
  <body name="arm">
    <inertial mass="900" com="1.2 0 0.1" inertia="40 630.75 630.75"/>
    <marker name="tip" xyz="2.9 0 0"/>
    <marker name="rocker_pivot" xyz="2.66 0 0.1"/>
    <marker name="arm_cyl" xyz="-0.457 0 -0.143"/>
    <marker name="bucket_cyl" xyz="0.71 0 0.7"/>
    <!-- Drawn as the tapered arm of meshes/generate.py; its contact shape stays the box. -->
    <visual shape="mesh" file="arm.obj" xyz="1.45 0 0.05" rgba="0.95 0.7 0.1 1"/>
    <collision shape="box" size="2.9 0.4 0.45" xyz="1.45 0 0.05"/>
  </body>
  <body name="rocker">
    <inertial mass="60" com="0.32 0 0" inertia="0.1 2.05 2.05"/>
    <marker name="tip" xyz="0.64 0 0"/>
    <visual shape="box" size="0.64 0.3 0.08" xyz="0.32 0 0" rgba="0.3 0.3 0.3 1"/>
  </body>
  <body name="connector">
    <inertial mass="90" com="0.375 0 0" inertia="0.15 4.22 4.22"/>
    <marker name="tip" xyz="0.75 0 0"/>
    <visual shape="box" size="0.75 0.35 0.08" xyz="0.375 0 0" rgba="0.3 0.3 0.3 1"/>
  </body>
  <joint name="arm_pin" type="revolute" parent="boom.tip" child="arm" axis="0 -1 0" q0="-2.0">
    <limit lower="-2.65" upper="-1.0" stiffness="3e7" damping="5e5"/>
  </joint>
  <joint name="rocker_pin" type="revolute" parent="arm.rocker_pivot" child="rocker" axis="0 -1 0" q0="1.733351"/>
  <joint name="connector_pin" type="revolute" parent="rocker.tip" child="connector" axis="0 -1 0" q0="-2.377791"/>
</component>
