<!-- The crane: pedestal on the front frame, slewing column, main boom with the lift
     cylinder, outer boom with the fold cylinder acting through a rocker and a link,
     telescopic extension. Both cylinders are barrel and rod bodies: the barrel on a
     universal joint, the rod on a prismatic joint in it (the stroke), the rod eye on
     the boom (rocker) by a spherical cut joint. The hydraulic cylinders that drive
     them act between the same pins (hydraulics/). -->
<component name="crane">
  <!-- Crane pedestal (slewing ring housing), welded to the front frame. -->
  <body name="pedestal">
    <inertial mass="600" com="0 0 0.3" inertia="50 50 64"/>
    <marker name="slew" xyz="0 0 0.6"/>
    <visual shape="mesh" file="pedestal.obj" rgba="0.95 0.75 0.1 1"/>
  </body>
  <body name="column">
    <inertial mass="900" com="0.1 0 0.8" inertia="235.5 235.5 37.5"/>
    <marker name="boom_pin" xyz="0.25 0 1.5" rpy="0 -0.3490658504 0"/>
    <marker name="lift_base" xyz="0.45 0 0.25" rpy="0 -0.9289919954 0"/>
    <visual shape="mesh" file="column.obj" rgba="0.95 0.75 0.1 1"/>
  </body>
  <!-- Main boom, 4.6 m pin to pin, 20 degrees up at zero coordinates. -->
  <body name="boom">
    <inertial mass="1100" com="2.2 0 0.05" inertia="29.79166667 2130.5625 2123.229167"/>
    <marker name="tip" xyz="4.6 0 0" rpy="0 0.6108652382 0"/>
    <marker name="lift_eye" xyz="1.2 0 -0.3"/>
    <marker name="fold_base" xyz="2.5 0 0.45" rpy="0 -0.1651486774 0"/>
    <marker name="rocker_pivot" xyz="4.45 0 0.35" rpy="0 -1.249045772 0"/>
    <visual shape="mesh" file="boom.obj" rgba="0.95 0.75 0.1 1"/>
  </body>
  <body name="lift_barrel">
    <inertial mass="120" com="0.55 0 0" inertia="0.384 12.292 12.292"/>
    <visual shape="cylinder" radius="0.08" length="1.1" xyz="0.55 0 0" rpy="0 1.570796327 0" rgba="0.6 0.6 0.65 1"/>
  </body>
  <body name="lift_rod">
    <inertial mass="70" com="-0.55 0 0" inertia="0.070875 7.093770833 7.093770833"/>
    <marker name="guide" xyz="-1.720957899 0 0"/>
    <visual shape="cylinder" radius="0.045" length="1.1" xyz="-0.55 0 0" rpy="0 1.570796327 0" rgba="0.6 0.6 0.65 1"/>
  </body>
  <body name="fold_barrel">
    <inertial mass="90" com="0.6 0 0" inertia="0.2205 10.91025 10.91025"/>
    <visual shape="cylinder" radius="0.07" length="1.2" xyz="0.6 0 0" rpy="0 1.570796327 0" rgba="0.6 0.6 0.65 1"/>
  </body>
  <body name="fold_rod">
    <inertial mass="55" com="-0.6 0 0" inertia="0.044 6.622 6.622"/>
    <marker name="guide" xyz="-2.128966886 0 0"/>
    <visual shape="cylinder" radius="0.04" length="1.2" xyz="-0.6 0 0" rpy="0 1.570796327 0" rgba="0.6 0.6 0.65 1"/>
  </body>
  <body name="rocker">
    <inertial mass="60" com="0.2371708245 0 0" inertia="0.482 1.157 1.575"/>
    <marker name="tip" xyz="0.474341649 0 0"/>
    <visual shape="box" size="0.474341649 0.3 0.08" xyz="0.2371708245 0 0" rgba="0.2 0.2 0.2 1"/>
  </body>
  <!-- Outer boom, 35 degrees below the boom line at zero coordinates. -->
  <body name="outer_boom">
    <inertial mass="650" com="1.6 0 0" inertia="11.51041667 670.1770833 668.4166667"/>
    <marker name="link" xyz="0.45 0 0.3"/>
    <marker name="ext_guide" xyz="1.6 0 0"/>
    <marker name="tele_base" xyz="0.3 0 0.1"/>
    <visual shape="mesh" file="outer_boom.obj" rgba="0.95 0.75 0.1 1"/>
  </body>
  <!-- Telescopic extension, 0 to 1.5 m out. -->
  <body name="extension">
    <inertial mass="250" com="-0.9 0 0" inertia="2.310416667 84.63541667 84.34166667"/>
    <marker name="inner" xyz="-1.8 0 0"/>
    <marker name="hang" xyz="0 0 0" rpy="0 -0.2617993878 0"/>
    <marker name="tele_eye" xyz="-0.3 0 0.1"/>
    <visual shape="mesh" file="extension.obj" rgba="0.95 0.75 0.1 1"/>
  </body>
  <joint name="pedestal_mount" type="fixed" parent="front_frame.crane_base" child="pedestal"/>
  <joint name="slew" type="revolute" parent="pedestal.slew" child="column" axis="0 0 1">
    <spring stiffness="0" damping="2000"/>
  </joint>
  <joint name="boom_pin" type="revolute" parent="column.boom_pin" child="boom" axis="0 -1 0"/>
  <joint name="lift_mount" type="universal" parent="column.lift_base" child="lift_barrel" axis="0 1 0" axis2="0 0 1"/>
  <joint name="lift_cylinder" type="prismatic" parent="lift_barrel" child="lift_rod.guide" axis="1 0 0">
    <limit lower="-0.33" upper="0.48" stiffness="5e7" damping="1e6"/>
  </joint>
  <joint name="lift_eye" type="spherical" parent="lift_rod" child="boom.lift_eye" cut="true"/>
  <joint name="outer_pin" type="revolute" parent="boom.tip" child="outer_boom" axis="0 -1 0"/>
  <joint name="fold_mount" type="universal" parent="boom.fold_base" child="fold_barrel" axis="0 1 0" axis2="0 0 1"/>
  <joint name="fold_cylinder" type="prismatic" parent="fold_barrel" child="fold_rod.guide" axis="1 0 0">
    <limit lower="-0.47" upper="0.27" stiffness="3e7" damping="5e5"/>
  </joint>
  <joint name="rocker_pin" type="revolute" parent="boom.rocker_pivot" child="rocker" axis="0 -1 0"/>
  <joint name="fold_eye" type="spherical" parent="fold_rod" child="rocker.tip" cut="true"/>
  <joint name="fold_link" type="distance" parent="rocker.tip" child="outer_boom.link" cut="true"/>
  <joint name="telescope" type="prismatic" parent="outer_boom.ext_guide" child="extension.inner" axis="1 0 0" q0="0.5">
    <limit lower="-0.01" upper="1.51" stiffness="1e7" damping="2e5"/>
  </joint>
</component>
