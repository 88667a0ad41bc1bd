<!-- A forest stand: uneven ground (a 24 m square heightfield, 0.5 m cells) and one log lying
     in a shallow trough at slew 90 degrees, 5.4 m out from the crane. World frame: x
     forward from the machine, y left, z up. Written by generate.py. -->
<environment name="forest-stand">
  <gravity value="0 0 -9.81"/>
  <marker name="start" xyz="-1.5 0 1.027344998"/>
  <marker name="log_start" xyz="1 7.6 0.1099440354" rpy="0 0 1.570796327"/>
  <terrain name="ground" nx="49" ny="49" dx="0.5" dy="0.5" origin="-12 -12" file="site/ground.txt"/>
  <contact>
    <!-- Wood on forest soil and steel on wood: LuGre, so a log at rest stays put and a
         gripped one does not creep out of the arms. The bristles are soft (sigma0 per unit
         normal force, 1/m) and lightly damped: a 70 kg grip arm squeezing a log with 20 kN
         sees a tangential stiffness sigma0 F_n = 1e7 N/m, well inside the step's explicit
         limit (the defaults, 1e4 and 2 sqrt(sigma0/g), are for tracks under a machine). -->
    <material name="wood_ground" stiffness="3e6" damping="4e4" friction="lugre"
              mu_coulomb="0.5" mu_static="0.6" sigma0="2000" sigma1="2" stribeck_velocity="0.05"/>
    <material name="steel_wood" stiffness="4e6" damping="2e4" friction="lugre"
              mu_coulomb="0.5" mu_static="0.6" sigma0="500" sigma1="1" stribeck_velocity="0.05"/>
    <material name="steel_ground" stiffness="1e7" damping="2e5" friction="coulomb" mu="0.5"/>
    <!-- Litter and topsoil give way under a grip arm's tip: soft, well damped. -->
    <material name="forest_floor" stiffness="3e5" damping="1e4" friction="coulomb" mu="0.5"/>
  </contact>
</environment>
