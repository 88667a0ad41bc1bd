<environment name="trench-site">
  <gravity value="0 0 -9.81"/>
  <marker name="carriage_start" xyz="0 0 0.5"/>
  <marker name="ground_z0" xyz="2.0 1.0 -0.9"/>
  <marker name="ground_x0" xyz="1.0 1.0 0.1"/>
  <marker name="ground_y0" xyz="2.0 0.0 0.1"/>
  <marker name="ground_z1" xyz="2.0 -1.0 -0.9"/>
  <marker name="ground_x1" xyz="1.0 -1.0 0.1"/>
  <marker name="ground_y1" xyz="2.0 0.0 0.1"/>
  <marker name="ground_z2" xyz="-2.0 1.0 -0.9"/>
  <marker name="ground_x2" xyz="-1.0 1.0 0.1"/>
  <marker name="ground_y2" xyz="-2.0 0.0 0.1"/>
  <marker name="ground_z3" xyz="-2.0 -1.0 -0.9"/>
  <marker name="ground_x3" xyz="-1.0 -1.0 0.1"/>
  <marker name="ground_y3" xyz="-2.0 0.0 0.1"/>
</environment>
