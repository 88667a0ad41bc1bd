<!-- A 4 m spruce log, 0.34 m diameter, fresh (850 kg/m³): 309 kg.
     It lies on the ground in a shallow trough at slew 90 degrees; the crane cycle picks it
     up, swings it and puts it down. It is not part of the machine (the paper's 25 bodies). -->
<component name="log">
  <body name="log">
    <inertial mass="308.6928941" inertia="4.46061232 413.8208317 413.8208317"/>
    <visual shape="cylinder" radius="0.17" length="4" rpy="0 1.570796327 0" rgba="0.55 0.4 0.25 1"/>
    <!-- A capsule as long as the log: rounded ends, and the cheapest exact contact. -->
    <collision name="wood" shape="capsule" radius="0.17" length="3.66" rpy="0 1.570796327 0"/>
  </body>
  <joint name="log_float" type="free" parent="world.log_start" child="log"/>
  <contact>
    <pair name="log-ground" a="log" b="world.ground" material="wood_ground"/>
    <pair name="grip-log" a="grip_left grip_right" b="log" material="steel_wood"/>
    <pair name="head-log" a="head" b="log" material="steel_wood"/>
  </contact>
</component>
