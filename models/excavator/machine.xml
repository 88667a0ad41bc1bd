<!-- A 20-tonne class crawler excavator, multibody part: 10 bodies, the bucket linkage
     closed by a cut joint. Values and their sources: README.md beside this file. -->
<machine name="excavator">
  <solver timestep="0.001" integrator="semi_implicit_euler"/>
  <environment file="environment.xml"/>
  <component name="carriage" path="carriage"/>
  <component name="upper" path="upper"/>
  <component name="boom" path="boom"/>
  <component name="arm" path="arm"/>
  <slot name="bucket" default="medium">
    <variant name="small" path="bucket/small"/>
    <variant name="medium" path="bucket/medium"/>
    <variant name="large" path="bucket/large"/>
  </slot>
  <!-- Ideal velocity servos on the joints, command channels 0-3, until the hydraulics
       issue drives the joints with cylinders. -->
  <servo name="slew_drive" joint="slew" channel="0" max_speed="0.8" gain="4e5" max_effort="1.5e5"/>
  <servo name="boom_drive" joint="boom_pin" channel="1" max_speed="0.4" gain="3e6" max_effort="6e5"/>
  <servo name="arm_drive" joint="arm_pin" channel="2" max_speed="0.6" gain="1e6" max_effort="2.5e5"/>
  <servo name="bucket_drive" joint="bucket_pin" channel="3" max_speed="1.0" gain="2e5" max_effort="6e4"/>
  <!-- Contact pairs: only these are tested. The tracks stand on the ground; the counted
       pairs are the excavator paper's collision scores (bucket-hopper, and boom, arm or
       bucket against the pole). -->
  <contact release_gap="0.01">
    <pair name="tracks" a="track_left track_right" b="world.ground" material="track_ground"/>
    <pair name="bucket-hopper" a="bucket" b="world.hopper" material="steel" counter="bucket-hopper"/>
    <pair name="arm-hopper" a="arm boom" b="world.hopper" material="steel" counter="hopper"/>
    <pair name="pole" a="boom arm bucket upper" b="world.pole" material="steel" counter="pole"/>
  </contact>
</machine>
