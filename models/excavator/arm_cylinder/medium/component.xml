<!-- Arm cylinder, variant "medium" (the excavator paper's Table 1 cylinder): bore 0.19 m,
     rod 0.095 m. Every other property is the paper's Table 1 too (attachment 2150 mm,
     stroke 100-1600 mm, piston 150 mm, barrel 210 GPa, oil 1.3 GPa, coefficient 0.95,
     0.01 L/min leak at 130 MPa, end damper spring 8.2e7 N/m and damping 3e5 N s/m, no
     viscous damping). Its ports are connected in hydraulics/component.xml. -->
<component name="arm_cylinder">
  <hydraulics>
    <cylinder name="arm_cyl" a="boom.arm_cyl" b="arm.arm_cyl"
              piston_diameter="0.19" rod_diameter="0.095" piston_length="0.15"
              attachment_length="2.15" stroke_min="0.1" stroke_max="1.6"
              cylinder_bulk_modulus="210e9" oil_bulk_modulus="1.3e9" efficiency="0.95"
              leakage="1.6667e-7" leakage_pressure="130e6"
              end_stiffness="8.2e7" end_damping="3e5" viscous_damping="0">
      <friction velocities="0 0.1 1.0" coefficients="1 0.2 1"/>
    </cylinder>
  </hydraulics>
</component>
