<!-- Upper structure (revolving frame, engine, counterweight) and the cabin. -->
<component name="upper">
  <body name="upper">
    <inertial mass="5500" com="-0.8 0 0.5" inertia="3524.58 4785 6989.58"/>
    <marker name="boom_foot" xyz="0.3 0 0.9"/>
    <marker name="cabin_mount" xyz="0.4 0.8 0.6"/>
    <marker name="boom_cyl_left" xyz="1.2 0.4 0.25"/>
    <marker name="boom_cyl_right" xyz="1.2 -0.4 0.25"/>
    <!-- Drawn as the deck, hood, counterweight and boom foot of meshes/generate.py; its
         contact shape stays the box. -->
    <visual shape="mesh" file="upper.obj" xyz="-0.8 0 0.5" rgba="0.95 0.7 0.1 1"/>
    <collision shape="box" size="3.0 2.5 1.2" xyz="-0.8 0 0.5"/>
  </body>
  <body name="cabin">
    <inertial mass="500" com="0 0 0.8" inertia="148.333 148.333 83.3333"/>
    <marker name="operator_seat" xyz="0 0 0.6"/>
    <visual shape="mesh" file="cabin.obj" xyz="0 0 0.8" rgba="0.95 0.7 0.1 1"/>
    <visual shape="mesh" file="cabin_glass.obj" xyz="0 0 0.8" rgba="0.2 0.3 0.4 1"/>
  </body>
  <joint name="slew" type="revolute" parent="carriage.slew_ring" child="upper" axis="0 0 1"/>
  <joint name="cabin_mount" type="fixed" parent="upper.cabin_mount" child="cabin"/>
</component>
