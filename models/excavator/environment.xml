<!-- The trenching site of the excavator paper's Fig. 6: firm ground the tracks stand on, a
     pit of sand (2000 kg/m³) in front of the machine, a hopper to the left as the dump
     target, and an electric pole beyond the hopper on the slew path, where over-slewing
     hits it. World frame: x forward from the carriage, z up, ground surface at z = 0. -->
<environment name="trench-site">
  <gravity value="0 0 -9.81"/>
  <marker name="carriage_start" xyz="0 0 0.395"/>

  <!-- The ground under and around the machine: a flat heightfield at z = 0, 40 m square. -->
  <terrain name="ground" nx="3" ny="3" dx="20" dy="20" origin="-20 -20" height="0"/>
  <visual name="ground" shape="box" size="40 40 0.02" xyz="0 0 -0.011" rgba="0.45 0.42 0.36 1"/>

  <!-- The hopper: an open box 2.4 x 2.4 x 1.0 m, its walls a triangle mesh. -->
  <collision name="hopper" shape="mesh" file="site/hopper.obj"/>
  <visual name="hopper" shape="mesh" file="site/hopper.obj" rgba="0.2 0.35 0.6 1"/>

  <!-- The electric pole: 0.3 m diameter, 9 m tall, 7.2 m from the slew axis at 80°: just
       beyond the hopper (about 48°) on the bucket's slew path. -->
  <collision name="pole" shape="cylinder" radius="0.15" length="9" xyz="1.25 7.09 4.5"/>
  <visual name="pole" shape="cylinder" radius="0.15" length="9" xyz="1.25 7.09 4.5" rgba="0.5 0.35 0.2 1"/>

  <!-- The sand pit: x 5-10 m, y -2-2 m, 0.1 m cells, surface at z = 0. Dry sand after
       the excavator paper (2000 kg/m³) with the friction angles of SoilParams::sand, the
       swell and repose of type dry_sand (README, "Soil types"). Another soil: change
       type (loam, clay, gravel) and drop the overrides. -->
  <soil name="sand" type="dry_sand" density="2000" friction_angle="0.6109" tool_friction_angle="0.384"
        max_depth="1.0" engage_speed="0.05"
        nx="51" ny="41" dx="0.1" dy="0.1" origin="5 -2" height="0">
    <hopper min="4.2 4.8 0.0" max="6.6 7.2 1.0"/>
  </soil>

  <contact>
    <!-- Steel track shoes on firm ground: K gives ~5 mm static sink with a quarter of the
         machine's weight on each of the four shoes; LuGre for stiction, so the machine
         stands and the upper structure slews against the tracks' grip. sigma0 and sigma1 at
         their defaults (1e4 1/m, 2 sqrt(sigma0/g) = 64 s/m): the step makes the contact
         forces implicit in the end velocity, so the physical bristle damping is stable also
         when the bucket in the soil pins the machine (docs/model-format.md, "Tracks"). -->
    <material name="track_ground" stiffness="1e7" damping="2e5" friction="lugre"
              mu_coulomb="0.6" mu_static="0.7" stribeck_velocity="0.05"/>
    <!-- Steel on steel or on the pole: stiff, damped about critically for the ~3 t that the
         boom, arm and bucket put behind an impact (a machine part does not bounce off a
         pole), Coulomb friction. -->
    <material name="steel" stiffness="5e7" damping="8e5" friction="coulomb" mu="0.3"/>
  </contact>
</environment>
