<!-- Mono boom, 5.7 m pin to pin. Joint angles turn from the boom line towards up (axis -y). -->
<component name="boom">
  <body name="boom">
    <inertial mass="1800" com="2.6 0 0.3" inertia="100 4873.5 4873.5"/>
    <marker name="tip" xyz="5.7 0 0"/>
    <marker name="boom_cyl_left" xyz="2.2 0.4 -0.35"/>
    <marker name="boom_cyl_right" xyz="2.2 -0.4 -0.35"/>
    <marker name="arm_cyl" xyz="2.27 0 0.74"/>
    <!-- Drawn as the bent boom of meshes/generate.py; its contact shape stays the box. -->
    <visual shape="mesh" file="boom.obj" xyz="2.85 0 0.2" rgba="0.95 0.7 0.1 1"/>
    <collision shape="box" size="5.7 0.6 0.6" xyz="2.85 0 0.2"/>
  </body>
  <joint name="boom_pin" type="revolute" parent="upper.boom_foot" child="boom" axis="0 -1 0" q0="0.6">
    <limit lower="-0.5" upper="1.2" stiffness="5e7" damping="1e6"/>
  </joint>
</component>
