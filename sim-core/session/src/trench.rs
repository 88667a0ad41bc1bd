//! The open-loop trenching lever timeline of `models/excavator`: (t) => Command. The
//! scripted client's `--open-loop` cycle and the study's `trench` cycle.

use sim_physics::step::Command;

/// Length of one trenching cycle, s.
pub const TRENCH_CYCLE_S: f64 = 12.3;
/// Ramp time at each end of a phase, s.
const RAMP_S: f64 = 0.3;

/// (start s, end s, [slew, boom, arm, bucket]): one cycle of digging a trench in the sand
/// pit in front of the machine and dumping into the hopper to its left (the site of
/// `models/excavator`). Each channel's values add up to about zero over the cycle, so the
/// cycle returns near its start; the drives' force limits under load make that approximate.
const PHASES: [(f64, f64, [f64; 4]); 8] = [
    // Penetrate: boom down, arm in.
    (0.0, 2.1, [0.0, -0.6, 0.8, 0.0]),
    // Fill: curl the bucket (towards the machine: negative on the bucket pin), arm in.
    (2.1, 4.2, [0.0, 0.0, 0.3, -0.9]),
    // Lift out of the pit.
    (4.2, 5.0, [0.0, 1.0, 0.0, 0.0]),
    // Swing to the hopper, still lifting.
    (5.0, 6.8, [0.7, 0.7, 0.0, 0.0]),
    // Dump: open the bucket.
    (6.8, 8.2, [0.0, 0.0, 0.0, 0.9]),
    // Clear the hopper's rim.
    (8.2, 8.7, [0.0, 0.6, 0.0, 0.0]),
    // Swing back clear of the hopper.
    (8.7, 10.5, [-0.7, 0.0, 0.0, 0.0]),
    // Boom down, arm out, back to the start.
    (10.5, 12.3, [0.0, -0.5, -1.0, 0.3]),
];

/// The trenching command at `t` seconds into the script (channels 0-3: slew, boom, arm,
/// bucket; throttle 0.8), with smooth ramps between phases.
pub fn trench_command(t: f64) -> Command {
    let mut c = Command {
        throttle: 0.8,
        ..Command::default()
    };
    let phase_t = t.rem_euclid(TRENCH_CYCLE_S);
    for &(start, end, values) in &PHASES {
        if phase_t >= start && phase_t < end {
            let ramp = ((phase_t - start) / RAMP_S)
                .min((end - phase_t) / RAMP_S)
                .clamp(0.0, 1.0);
            for (ch, v) in c.channels.iter_mut().zip(values) {
                *ch = v * ramp;
            }
        }
    }
    c
}
