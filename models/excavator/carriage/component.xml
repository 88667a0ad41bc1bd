<!-- Undercarriage: frame and two crawler tracks. It floats on a free joint and stands on
     the ground through the tracks' contact (pair "tracks" in machine.xml). -->
<component name="carriage">
  <body name="carriage">
    <inertial mass="8000" inertia="4593.33 13926.7 17666.7"/>
    <marker name="slew_ring" xyz="0 0 0.5"/>
    <marker name="track_left" xyz="0 1.0 0"/>
    <marker name="track_right" xyz="0 -1.0 0"/>
    <!-- Drawn as the car body of meshes/generate.py (frame, cross beams, slewing ring). -->
    <visual shape="mesh" file="carriage.obj" rgba="0.25 0.25 0.25 1"/>
    <collision shape="box" size="2.8 2.0 0.7"/>
  </body>
  <body name="track_left">
    <inertial mass="1500" inertia="125 2611.25 2576.25"/>
    <visual shape="mesh" file="track.obj" rgba="0.1 0.1 0.1 1"/>
    <visual shape="mesh" file="track_wheels.obj" rgba="0.35 0.35 0.35 1"/>
    <!-- Two collision shoes per track, front and rear: each carries its own friction, so
         the ground resists yaw (a slewing reaction) by the track's length as well. -->
    <collision name="front" shape="box" size="2.25 0.6 0.8" xyz="1.125 0 0"/>
    <collision name="rear" shape="box" size="2.25 0.6 0.8" xyz="-1.125 0 0"/>
  </body>
  <body name="track_right">
    <inertial mass="1500" inertia="125 2611.25 2576.25"/>
    <visual shape="mesh" file="track.obj" rgba="0.1 0.1 0.1 1"/>
    <visual shape="mesh" file="track_wheels.obj" rgba="0.35 0.35 0.35 1"/>
    <!-- Two collision shoes per track, front and rear: each carries its own friction, so
         the ground resists yaw (a slewing reaction) by the track's length as well. -->
    <collision name="front" shape="box" size="2.25 0.6 0.8" xyz="1.125 0 0"/>
    <collision name="rear" shape="box" size="2.25 0.6 0.8" xyz="-1.125 0 0"/>
  </body>
  <joint name="float" type="free" parent="world.carriage_start" child="carriage"/>
  <joint name="track_left_mount" type="fixed" parent="carriage.track_left" child="track_left"/>
  <joint name="track_right_mount" type="fixed" parent="carriage.track_right" child="track_right"/>
</component>
