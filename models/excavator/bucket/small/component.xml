<!-- Bucket, small: breadth 0.45 m. The pin joint hangs it on the arm tip; the cut joint
     at the link pin closes the bucket linkage loop (arm, rocker, connector, bucket). -->
<component name="bucket">
  <body name="bucket">
    <inertial mass="431" com="0.6 0 -0.2" inertia="36.4 80.8 59.0"/>
    <marker name="link_pin" xyz="0.256 0 0.281"/>
    <marker name="cutting_edge" xyz="1.35 0 -0.55"/>
    <!-- Drawn as the shell, side plates and teeth of meshes/generate.py; its contact shape
         stays the box (the soil stage uses the <bucket> element). -->
    <visual shape="mesh" file="bucket.obj" xyz="0.7 0 -0.2" rgba="0.35 0.35 0.35 1"/>
    <collision shape="box" size="1.2 0.45 0.9" xyz="0.7 0 -0.2"/>
  </body>
  <joint name="bucket_pin" type="revolute" parent="arm.tip" child="bucket" axis="0 -1 0" q0="0">
    <limit lower="-2.05" upper="0.88" stiffness="1e7" damping="2e5"/>
  </joint>
  <!-- Spherical, not revolute: in this planar loop the revolute cut's two orientation
       equations are redundant (the tree joints keep the links parallel), so the three point
       equations close the loop with the same mobility at 3/5 of the cost. -->
  <joint name="link_pin" type="spherical" parent="connector.tip" child="bucket.link_pin" cut="true"/>
  <!-- The soil stage's view: cutting edge across the lip, blade from the edge into the
       bucket, mouth normal out of the opening; heaped capacity 0.315 m³ (SAE J296 heaped,
       0.7 m³ per metre of breadth, see README.md). -->
  <bucket body="bucket" edge_a="1.3 -0.225 -0.55" edge_b="1.3 0.225 -0.55" blade="-0.7 0 0.7"
          mouth="-0.3 0 -1" heaped_capacity="0.315" payload_com="0.7 0 -0.3" dump_angle="1.75"
          release_time="1.2"/>
</component>
