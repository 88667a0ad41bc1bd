<!-- The harvester head: a hanger link that swings freely (damped) under the crane tip, the
     rotator, and the head tilted by its cylinder (hydraulics/). Two grip arms close
     around a log; a synchronizing link (a massless rod: distance cut) makes them close
     together, and the rotary grip actuator turns the left one. Grip angle 0 is closed
     around a 0.34 m log, positive opens. -->
<component name="head">
  <body name="hanger">
    <inertial mass="40" com="0 0 -0.175" inertia="0.6166666667 0.4833333333 0.2833333333"/>
    <marker name="bottom" xyz="0 0 -0.35"/>
    <visual shape="box" size="0.15 0.25 0.35" xyz="0 0 -0.175" rgba="0.2 0.2 0.2 1"/>
  </body>
  <body name="rotator">
    <inertial mass="80" com="0 0 -0.15" inertia="0.888 0.888 0.576"/>
    <marker name="tilt_pin" xyz="0 0 -0.3"/>
    <marker name="tilt_base" xyz="0.25 0 -0.05"/>
    <visual shape="cylinder" radius="0.12" length="0.3" xyz="0 0 -0.15" rpy="0 0 0" rgba="0.2 0.2 0.2 1"/>
  </body>
  <!-- Harvester head (feed rollers, knives, saw), 0.9 t without its grip arms. -->
  <body name="head">
    <inertial mass="900" com="0.05 0 -0.45" inertia="168.75 168.75 121.5"/>
    <marker name="tilt_eye" xyz="0.3 0 -0.15"/>
    <marker name="grip_left" xyz="0 0.3 -0.95"/>
    <marker name="grip_right" xyz="0 -0.3 -0.95"/>
    <visual shape="mesh" file="head.obj" rgba="0.85 0.3 0.1 1"/>
    <collision name="body" shape="box" size="0.9 0.9 1.2" xyz="0.05 0 -0.45"/>
  </body>
  <body name="grip_left">
    <inertial mass="70" com="0 -0.08 -0.32" inertia="2.625 2.464583333 0.8895833333"/>
    <marker name="sync" xyz="0 0.04613 0.11366"/>
    <visual shape="box" size="0.25 0.1 0.55" xyz="0 0 -0.275" rgba="0.2 0.2 0.2 1"/>
    <visual shape="box" size="0.25 0.28 0.1" xyz="0 -0.14 -0.55" rgba="0.2 0.2 0.2 1"/>
    <collision name="upper" shape="capsule" radius="0.05" length="0.45" xyz="0 0 -0.275"/>
    <collision name="hook" shape="capsule" radius="0.05" length="0.28" xyz="0 -0.14 -0.55" rpy="1.570796327 0 0"/>
  </body>
  <body name="grip_right">
    <inertial mass="70" com="0 0.08 -0.32" inertia="2.625 2.464583333 0.8895833333"/>
    <marker name="sync" xyz="0 0.10926 -0.05572"/>
    <visual shape="box" size="0.25 0.1 0.55" xyz="0 0 -0.275" rgba="0.2 0.2 0.2 1"/>
    <visual shape="box" size="0.25 0.28 0.1" xyz="0 0.14 -0.55" rgba="0.2 0.2 0.2 1"/>
    <collision name="upper" shape="capsule" radius="0.05" length="0.45" xyz="0 0 -0.275"/>
    <collision name="hook" shape="capsule" radius="0.05" length="0.28" xyz="0 0.14 -0.55" rpy="1.570796327 0 0"/>
  </body>
  <joint name="hanger_pin" type="revolute" parent="extension.hang" child="hanger" axis="0 1 0">
    <spring stiffness="0" damping="2e4"/>
  </joint>
  <joint name="rotator" type="revolute" parent="hanger.bottom" child="rotator" axis="0 0 1">
    <spring stiffness="0" damping="300"/>
  </joint>
  <joint name="tilt" type="revolute" parent="rotator.tilt_pin" child="head" axis="0 1 0">
    <limit lower="-0.62" upper="0.52" stiffness="1e6" damping="2e4"/>
  </joint>
  <joint name="grip_left" type="revolute" parent="head.grip_left" child="grip_left" axis="1 0 0" q0="1.5">
    <limit lower="-0.08" upper="1.62" stiffness="2e5" damping="2e3"/>
  </joint>
  <joint name="grip_right" type="revolute" parent="head.grip_right" child="grip_right" axis="-1 0 0" q0="1.502893623">
    <limit lower="-0.18" upper="1.72" stiffness="2e5" damping="2e3"/>
  </joint>
  <joint name="grip_sync" type="distance" parent="grip_left.sync" child="grip_right.sync" cut="true" length="0.5633398397"/>
</component>
