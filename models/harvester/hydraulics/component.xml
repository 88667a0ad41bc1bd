<!-- The crane hydraulics. The outer boom (fold) circuit is the harvester paper's Fig. 12:
     pump, pressure-compensated proportional directional valve, relief valve, cylinder; the
     other functions repeat the same building blocks from one load-sensing pump on the
     diesel engine. Channels: 0 slew, 1 lift (main boom), 2 fold (outer boom), 3 telescope,
     4 rotator, 5 tilt, 6 steering, 7 grip; +1 turns its joint the positive way (grip:
     opens). Every work line has a port relief and a make-up check from the tank.
     Written by generate.py. -->
<component name="hydraulics">
  <hydraulics>
    <fluid bulk_modulus="1.6e9" laminar_pressure="1e5" min_pressure="-1e5"/>
    <engine name="diesel" inertia="2.0" idle_speed="90" rated_speed="199"
            governor_gain="200" governor_integral_gain="2000" fuel_density="832">
      <torque_curve speeds="90 120 150 180 199 220" torques="600 800 900 880 800 0"/>
      <fuel_map speeds="90 130 170 199 220" torques="0 150 350 550 750 900"
                bsfc_g_per_kwh="900 330 245 225 230 240
                                950 320 235 215 218 228
                                1000 325 232 210 212 222
                                1080 340 240 214 215 225
                                1150 360 252 224 224 232"/>
    </engine>
    <tank name="tank" pressure="0"/>
    <signal name="ls_line"/>
    <pump name="pump" type="load_sensing" displacement="1.4e-5" ratio="1" margin="2e6"
          tau="0.05" max_pressure="24e6" leakage="1e-12" efficiency="0.92"/>
    <hose name="supply" volume="1e-3" wall_bulk_modulus="2e9"/>
    <relief name="relief" setting="26e6" rated_flow="5e-3" override="1e6"/>
    <connect from="pump.shaft" to="diesel"/>
    <connect from="pump.in" to="tank"/>
    <connect from="pump.out" to="supply"/>
    <connect from="pump.LS" to="ls_line"/>
    <connect from="relief.in" to="supply"/>
    <connect from="relief.out" to="tank"/>
    <valve name="valve_slew" channel="0" tau="0.05" compensated="true" margin="2e6" ls="true"
           cv_pa="8e-07" cv_pb="8e-07" cv_at="1.6e-06" cv_bt="1.6e-06"/>
    <connect from="valve_slew.P" to="supply"/>
    <connect from="valve_slew.T" to="tank"/>
    <connect from="valve_slew.LS" to="ls_line"/>
    <valve name="valve_lift" channel="1" tau="0.05" compensated="true" margin="2e6" ls="true"
           cv_pa="1.6e-06" cv_pb="1.6e-06" cv_at="3.2e-06" cv_bt="3.2e-06"/>
    <connect from="valve_lift.P" to="supply"/>
    <connect from="valve_lift.T" to="tank"/>
    <connect from="valve_lift.LS" to="ls_line"/>
    <valve name="valve_fold" channel="2" tau="0.05" compensated="true" margin="2e6" ls="true"
           cv_pa="1.2e-06" cv_pb="1.2e-06" cv_at="2.4e-06" cv_bt="2.4e-06"/>
    <connect from="valve_fold.P" to="supply"/>
    <connect from="valve_fold.T" to="tank"/>
    <connect from="valve_fold.LS" to="ls_line"/>
    <valve name="valve_telescope" channel="3" tau="0.05" compensated="true" margin="2e6" ls="true"
           cv_pa="8e-07" cv_pb="8e-07" cv_at="1.6e-06" cv_bt="1.6e-06"/>
    <connect from="valve_telescope.P" to="supply"/>
    <connect from="valve_telescope.T" to="tank"/>
    <connect from="valve_telescope.LS" to="ls_line"/>
    <valve name="valve_rotator" channel="4" tau="0.05" compensated="true" margin="2e6" ls="true"
           cv_pa="1.5e-08" cv_pb="1.5e-08" cv_at="3e-08" cv_bt="3e-08"/>
    <connect from="valve_rotator.P" to="supply"/>
    <connect from="valve_rotator.T" to="tank"/>
    <connect from="valve_rotator.LS" to="ls_line"/>
    <valve name="valve_tilt" channel="5" tau="0.05" compensated="true" margin="2e6" ls="true"
           cv_pa="4e-07" cv_pb="4e-07" cv_at="8e-07" cv_bt="8e-07"/>
    <connect from="valve_tilt.P" to="supply"/>
    <connect from="valve_tilt.T" to="tank"/>
    <connect from="valve_tilt.LS" to="ls_line"/>
    <valve name="valve_steer" channel="6" tau="0.05" compensated="true" margin="2e6" ls="true"
           cv_pa="6e-07" cv_pb="6e-07" cv_at="1.2e-06" cv_bt="1.2e-06"/>
    <connect from="valve_steer.P" to="supply"/>
    <connect from="valve_steer.T" to="tank"/>
    <connect from="valve_steer.LS" to="ls_line"/>
    <valve name="valve_grip" channel="7" tau="0.05" compensated="true" margin="2e6" ls="true"
           cv_pa="3.9e-07" cv_pb="3.9e-07" cv_at="7.8e-07" cv_bt="7.8e-07"/>
    <connect from="valve_grip.P" to="supply"/>
    <connect from="valve_grip.T" to="tank"/>
    <connect from="valve_grip.LS" to="ls_line"/>
    <!-- Slew: motor 125 cm³/rev through a 100:1 gear and slewing ring. -->
    <motor name="slew_motor" joint="slew" displacement="2e-5" ratio="100" efficiency="0.95"
           leakage="2e-13" viscous_damping="0.05" port_volume="1e-4"/>
    <hose name="slew_a" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="9800000"/>
    <connect from="valve_slew.A" to="slew_a"/>
    <connect from="slew_motor.A" to="slew_a"/>
    <relief name="slew_relief_a" setting="20000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="slew_relief_a.in" to="slew_a"/>
    <connect from="slew_relief_a.out" to="tank"/>
    <check name="slew_makeup_a" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="slew_makeup_a.in" to="tank"/>
    <connect from="slew_makeup_a.out" to="slew_a"/>
    <hose name="slew_b" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="9300000"/>
    <connect from="valve_slew.B" to="slew_b"/>
    <connect from="slew_motor.B" to="slew_b"/>
    <relief name="slew_relief_b" setting="20000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="slew_relief_b.in" to="slew_b"/>
    <connect from="slew_relief_b.out" to="tank"/>
    <check name="slew_makeup_b" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="slew_makeup_b.in" to="tank"/>
    <connect from="slew_makeup_b.out" to="slew_b"/>
    <!-- Lift (main boom): lever 0.909 m about the boom pin. -->
    <cylinder name="lift_cyl" a="column.lift_base" b="boom.lift_eye"
              piston_diameter="0.16" rod_diameter="0.09" piston_length="0.08"
              attachment_length="1.370957899" stroke_min="0.03" stroke_max="0.82"
              efficiency="0.95" leakage="1e-7" leakage_pressure="30e6"
              end_stiffness="5e7" end_damping="3e5" viscous_damping="2000"/>
    <hose name="lift_a" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="11600000"/>
    <connect from="valve_lift.A" to="lift_a"/>
    <connect from="lift_cyl.A" to="lift_a"/>
    <relief name="lift_relief_a" setting="27000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="lift_relief_a.in" to="lift_a"/>
    <connect from="lift_relief_a.out" to="tank"/>
    <check name="lift_makeup_a" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="lift_makeup_a.in" to="tank"/>
    <connect from="lift_makeup_a.out" to="lift_a"/>
    <hose name="lift_b" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="3900000"/>
    <connect from="valve_lift.B" to="lift_b"/>
    <connect from="lift_cyl.B" to="lift_b"/>
    <relief name="lift_relief_b" setting="27000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="lift_relief_b.in" to="lift_b"/>
    <connect from="lift_relief_b.out" to="tank"/>
    <check name="lift_makeup_b" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="lift_makeup_b.in" to="tank"/>
    <connect from="lift_makeup_b.out" to="lift_b"/>
    <!-- Fold (outer boom), the paper's Fig. 12 circuit; d(length)/d(angle) = -0.497 m/rad. -->
    <cylinder name="fold_cyl" a="boom.fold_base" b="rocker.tip"
              piston_diameter="0.14" rod_diameter="0.08" piston_length="0.08"
              attachment_length="1.638966886" stroke_min="0.03" stroke_max="0.75"
              efficiency="0.95" leakage="1e-7" leakage_pressure="30e6"
              end_stiffness="5e7" end_damping="3e5" viscous_damping="2000"/>
    <hose name="fold_a" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="16400000"/>
    <connect from="valve_fold.A" to="fold_a"/>
    <connect from="fold_cyl.B" to="fold_a"/>
    <relief name="fold_relief_a" setting="27000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="fold_relief_a.in" to="fold_a"/>
    <connect from="fold_relief_a.out" to="tank"/>
    <check name="fold_makeup_a" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="fold_makeup_a.in" to="tank"/>
    <connect from="fold_makeup_a.out" to="fold_a"/>
    <hose name="fold_b" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="3800000"/>
    <connect from="valve_fold.B" to="fold_b"/>
    <connect from="fold_cyl.A" to="fold_b"/>
    <relief name="fold_relief_b" setting="27000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="fold_relief_b.in" to="fold_b"/>
    <connect from="fold_relief_b.out" to="tank"/>
    <check name="fold_makeup_b" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="fold_makeup_b.in" to="tank"/>
    <connect from="fold_makeup_b.out" to="fold_b"/>
    <!-- Telescope: cylinder inside the outer boom, stroke = extension + 0.03 m. -->
    <cylinder name="telescope_cyl" a="outer_boom.tele_base" b="extension.tele_eye"
              piston_diameter="0.08" rod_diameter="0.05" piston_length="0.06"
              attachment_length="2.77" stroke_min="0.02" stroke_max="1.54"
              efficiency="0.95" end_stiffness="2e7" end_damping="1e5" viscous_damping="2000"/>
    <hose name="telescope_a" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="600000"/>
    <connect from="valve_telescope.A" to="telescope_a"/>
    <connect from="telescope_cyl.A" to="telescope_a"/>
    <relief name="telescope_relief_a" setting="30000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="telescope_relief_a.in" to="telescope_a"/>
    <connect from="telescope_relief_a.out" to="tank"/>
    <check name="telescope_makeup_a" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="telescope_makeup_a.in" to="tank"/>
    <connect from="telescope_makeup_a.out" to="telescope_a"/>
    <hose name="telescope_b" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="2000000"/>
    <connect from="valve_telescope.B" to="telescope_b"/>
    <connect from="telescope_cyl.B" to="telescope_b"/>
    <relief name="telescope_relief_b" setting="30000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="telescope_relief_b.in" to="telescope_b"/>
    <connect from="telescope_relief_b.out" to="tank"/>
    <check name="telescope_makeup_b" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="telescope_makeup_b.in" to="tank"/>
    <connect from="telescope_makeup_b.out" to="telescope_b"/>
    <!-- Rotator: 12.5 cm³/rev motor, 10:1 gear. -->
    <motor name="rotator_motor" joint="rotator" displacement="2e-6" ratio="10" efficiency="0.9"
           leakage="1e-13" viscous_damping="0.02" port_volume="5e-5"/>
    <hose name="rotator_a" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="400000"/>
    <connect from="valve_rotator.A" to="rotator_a"/>
    <connect from="rotator_motor.A" to="rotator_a"/>
    <relief name="rotator_relief_a" setting="18000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="rotator_relief_a.in" to="rotator_a"/>
    <connect from="rotator_relief_a.out" to="tank"/>
    <check name="rotator_makeup_a" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="rotator_makeup_a.in" to="tank"/>
    <connect from="rotator_makeup_a.out" to="rotator_a"/>
    <hose name="rotator_b" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="200000"/>
    <connect from="valve_rotator.B" to="rotator_b"/>
    <connect from="rotator_motor.B" to="rotator_b"/>
    <relief name="rotator_relief_b" setting="18000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="rotator_relief_b.in" to="rotator_b"/>
    <connect from="rotator_relief_b.out" to="tank"/>
    <check name="rotator_makeup_b" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="rotator_makeup_b.in" to="tank"/>
    <connect from="rotator_makeup_b.out" to="rotator_b"/>
    <!-- Tilt: d(length)/d(angle) = 0.279 m/rad. -->
    <cylinder name="tilt_cyl" a="rotator.tilt_base" b="head.tilt_eye"
              piston_diameter="0.1" rod_diameter="0.06" piston_length="0.05"
              attachment_length="0.1803526092" stroke_min="0.02" stroke_max="0.3783742145"
              efficiency="0.95" end_stiffness="2e7" end_damping="1e5" viscous_damping="1000"/>
    <hose name="tilt_a" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="400000"/>
    <connect from="valve_tilt.A" to="tilt_a"/>
    <connect from="tilt_cyl.A" to="tilt_a"/>
    <relief name="tilt_relief_a" setting="30000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="tilt_relief_a.in" to="tilt_a"/>
    <connect from="tilt_relief_a.out" to="tank"/>
    <check name="tilt_makeup_a" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="tilt_makeup_a.in" to="tank"/>
    <connect from="tilt_makeup_a.out" to="tilt_a"/>
    <hose name="tilt_b" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="800000"/>
    <connect from="valve_tilt.B" to="tilt_b"/>
    <connect from="tilt_cyl.B" to="tilt_b"/>
    <relief name="tilt_relief_b" setting="30000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="tilt_relief_b.in" to="tilt_b"/>
    <connect from="tilt_relief_b.out" to="tank"/>
    <check name="tilt_makeup_b" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="tilt_makeup_b.in" to="tank"/>
    <connect from="tilt_makeup_b.out" to="tilt_b"/>
    <!-- Steering: two cylinders across the articulation, crossed. -->
    <cylinder name="steer_left" a="rear_frame.steer_left" b="front_frame.steer_left"
              piston_diameter="0.09" rod_diameter="0.05" piston_length="0.05"
              attachment_length="1.229393514" stroke_min="0.02" stroke_max="0.9029547379"
              efficiency="0.95" end_stiffness="2e7" end_damping="1e5"/>
    <cylinder name="steer_right" a="rear_frame.steer_right" b="front_frame.steer_right"
              piston_diameter="0.09" rod_diameter="0.05" piston_length="0.05"
              attachment_length="1.229393514" stroke_min="0.02" stroke_max="0.9029547379"
              efficiency="0.95" end_stiffness="2e7" end_damping="1e5"/>
    <hose name="steer_a" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="1900000"/>
    <connect from="valve_steer.A" to="steer_a"/>
    <connect from="steer_left.B" to="steer_a"/>
    <connect from="steer_right.A" to="steer_a"/>
    <relief name="steer_relief_a" setting="30000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="steer_relief_a.in" to="steer_a"/>
    <connect from="steer_relief_a.out" to="tank"/>
    <check name="steer_makeup_a" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="steer_makeup_a.in" to="tank"/>
    <connect from="steer_makeup_a.out" to="steer_a"/>
    <hose name="steer_b" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="2200000"/>
    <connect from="valve_steer.B" to="steer_b"/>
    <connect from="steer_left.A" to="steer_b"/>
    <connect from="steer_right.B" to="steer_b"/>
    <relief name="steer_relief_b" setting="30000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="steer_relief_b.in" to="steer_b"/>
    <connect from="steer_relief_b.out" to="tank"/>
    <check name="steer_makeup_b" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="steer_makeup_b.in" to="tank"/>
    <connect from="steer_makeup_b.out" to="steer_b"/>
    <!-- Grip: rotary actuator on the left grip arm, the right one follows by the link. -->
    <motor name="grip_motor" joint="grip_left" displacement="3.6e-4" ratio="1" efficiency="0.9"
           leakage="1e-13" viscous_damping="150" port_volume="1e-4"/>
    <hose name="grip_a" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="4200000"/>
    <connect from="valve_grip.A" to="grip_a"/>
    <connect from="grip_motor.A" to="grip_a"/>
    <relief name="grip_relief_a" setting="21000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="grip_relief_a.in" to="grip_a"/>
    <connect from="grip_relief_a.out" to="tank"/>
    <check name="grip_makeup_a" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="grip_makeup_a.in" to="tank"/>
    <connect from="grip_makeup_a.out" to="grip_a"/>
    <hose name="grip_b" volume="8e-4" wall_bulk_modulus="2e9" initial_pressure="2300000"/>
    <connect from="valve_grip.B" to="grip_b"/>
    <connect from="grip_motor.B" to="grip_b"/>
    <relief name="grip_relief_b" setting="21000000" rated_flow="1.5e-3" override="1e6"/>
    <connect from="grip_relief_b.in" to="grip_b"/>
    <connect from="grip_relief_b.out" to="tank"/>
    <check name="grip_makeup_b" cv="2e-5" cracking_pressure="2e4"/>
    <connect from="grip_makeup_b.in" to="tank"/>
    <connect from="grip_makeup_b.out" to="grip_b"/>
  </hydraulics>
</component>
