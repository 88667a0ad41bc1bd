<!-- Bucket, small: breadth 0.6 m. The pin joint hangs it on the arm tip; the cut joint
     at the link pin closes the bucket linkage loop (arm, rocker, connector, bucket). -->
<component name="bucket">
  <body name="bucket">
    <inertial mass="520" com="0.6 0 -0.2" inertia="50.7 97.5 78"/>
    <marker name="link_pin" xyz="0.144943 0 0.372816"/>
    <marker name="cutting_edge" xyz="1.35 0 -0.55"/>
    <visual shape="box" size="1.2 0.6 0.9" xyz="0.7 0 -0.2" rgba="0.35 0.35 0.35 1"/>
    <collision shape="box" size="1.2 0.6 0.9" xyz="0.7 0 -0.2"/>
  </body>
  <joint name="bucket_pin" type="revolute" parent="arm.tip" child="bucket" axis="0 -1 0" q0="0">
    <limit lower="-2.0" upper="1.2" stiffness="1e7" damping="2e5"/>
  </joint>
  <!-- Spherical, not revolute: in this planar loop the revolute cut's two orientation
       equations are redundant (the tree joints keep the links parallel), so the three point
       equations close the loop with the same mobility at 3/5 of the cost. -->
  <joint name="link_pin" type="spherical" parent="connector.tip" child="bucket.link_pin" cut="true"/>
</component>
