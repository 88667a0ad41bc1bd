<!-- The rigid-body part of models/excavator, kept for the multibody benchmarks and the
     peer comparisons (MuJoCo, Pinocchio): the same 10 bodies and bucket linkage loop,
     ideal velocity servos on the joints instead of the hydraulics, spring-dampers at the
     track corners instead of the ground contact, no soil. Values: models/excavator. -->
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
</machine>
