<!-- A 20-tonne class crawler excavator on the trenching site of the excavator paper: 10
     bodies with the bucket linkage closed by a cut joint, driven by a load-sensing
     hydraulic circuit (boom, arm and bucket cylinders, slew motor, valve block, pump,
     relief valve, diesel engine), standing on its tracks and digging sand. Command
     channels 0 slew, 1 boom, 2 arm, 3 bucket (+1 turns the joint the positive way), the
     throttle sets the engine speed. Slots: arm_cylinder (medium = the paper's Table 1) and
     bucket. -->
<machine name="excavator">
  <solver timestep="0.001" integrator="semi_implicit_euler"/>
  <environment file="environment.xml"/>
  <component name="carriage" path="carriage"/>
  <component name="upper" path="upper"/>
  <component name="boom" path="boom"/>
  <component name="arm" path="arm"/>
  <component name="hydraulics" path="hydraulics"/>
  <slot name="arm_cylinder" default="medium">
    <variant name="small" path="arm_cylinder/small"/>
    <variant name="medium" path="arm_cylinder/medium"/>
    <variant name="large" path="arm_cylinder/large"/>
  </slot>
  <slot name="bucket" default="medium">
    <variant name="small" path="bucket/small"/>
    <variant name="medium" path="bucket/medium"/>
    <variant name="large" path="bucket/large"/>
  </slot>
  <!-- Contact pairs: only these are tested. The tracks stand on the ground; the counted
       pairs are the excavator paper's collision scores (bucket-hopper, and boom, arm or
       bucket against the pole). A contact ends when the parts are 5 cm apart: a machine
       part rocking against the pole after an impact is one collision, as an observer
       would count it. -->
  <contact release_gap="0.05">
    <pair name="tracks" a="track_left track_right" b="world.ground" material="track_ground"/>
    <pair name="bucket-hopper" a="bucket" b="world.hopper" material="steel" counter="bucket-hopper"/>
    <pair name="arm-hopper" a="arm boom" b="world.hopper" material="steel" counter="hopper"/>
    <pair name="pole" a="boom arm bucket upper" b="world.pole" material="steel" counter="pole"/>
  </contact>
</machine>
