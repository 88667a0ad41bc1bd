<!-- A six-wheel tree harvester after Baharudin, Rouvinen, Korkealaakso and Mikkola, "Real-time
     multibody application for tree harvester truck simulator" (2014): 25 bodies, 31 joint
     coordinates, 7 closed-loop constraint equations (README.md relates the counts to the
     paper's Table 1). Carrier on LuGre tires on uneven ground, crane with closed-loop lift
     and fold cylinders, head with two synchronized grip arms, driven by a load-sensing
     hydraulic circuit (the outer boom as the paper's Fig. 12). Channels 0 slew, 1 lift,
     2 fold, 3 telescope, 4 rotator, 5 tilt, 6 steering, 7 grip (+1 opens). Slot: log
     (spruce, or none for the machine alone). Written by generate.py. -->
<machine name="harvester">
  <solver timestep="0.001" integrator="semi_implicit_euler"/>
  <environment file="environment.xml"/>
  <component name="carrier" path="carrier"/>
  <component name="crane" path="crane"/>
  <component name="head" path="head"/>
  <component name="hydraulics" path="hydraulics"/>
  <slot name="log" default="spruce">
    <variant name="spruce" path="log/spruce"/>
    <variant name="none" path="log/none"/>
  </slot>
  <contact release_gap="0.02">
    <!-- Counted: the head hitting the ground (the paper's Fig. 16). -->
    <pair name="head-ground" a="head" b="world.ground" material="steel_ground" counter="head-ground"/>
    <!-- The grip arms' tips scrape the forest floor as they close under a log. -->
    <pair name="grips-ground" a="grip_left grip_right" b="world.ground" material="forest_floor"/>
  </contact>
</machine>
