//! The UDP packets of the motion bridge.
//!
//! `pose` (this project's format), 128 bytes, little-endian:
//!
//! | offset | type | field |
//! | --- | --- | --- |
//! | 0 | u32 | magic `0x31504D53` (bytes `S M P 1`) |
//! | 4 | u16 | version (1) |
//! | 6 | u16 | platform state (0 parked, 1 engaging, 2 engaged, 3 disengaging, 4 neutral: state stale or faulted) |
//! | 8 | u64 | seq (1, 2, ...) |
//! | 16 | u64 | `CLOCK_MONOTONIC` ns when sent |
//! | 24 | f64[6] | pose: surge, sway, heave (m), roll, pitch, yaw (rad), relative to neutral |
//! | 72 | f64[6] | actuator (leg) lengths, m, legs 1-6 |
//! | 120 | u32 | limit flags (1 length, 2 velocity, 4 acceleration, 8 acceleration exceeded) |
//! | 124 | u32 | `seq` of the solver state the cue comes from (low 32 bits) |
//!
//! `moog_dof`: the channel order of the Moog DOF-mode command, 28 bytes, big-endian
//! (network order): f32 roll, pitch (rad), heave, surge (m), yaw (rad), sway (m), then a u32
//! control word. The control word values are set in the config
//! (`[output.moog] control_word_*`): take them from the platform's interface manual.

use super::Pose;

pub const POSE_MAGIC: u32 = 0x3150_4D53;
pub const POSE_VERSION: u16 = 1;
pub const POSE_LEN: usize = 128;
pub const MOOG_LEN: usize = 28;

/// One output sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionSample {
    pub state: u16,
    pub seq: u64,
    pub stamp_ns: u64,
    pub pose: Pose,
    pub lengths: [f64; 6],
    pub flags: u32,
    pub state_seq: u64,
}

pub fn encode_pose(s: &MotionSample) -> [u8; POSE_LEN] {
    let mut b = [0u8; POSE_LEN];
    b[0..4].copy_from_slice(&POSE_MAGIC.to_le_bytes());
    b[4..6].copy_from_slice(&POSE_VERSION.to_le_bytes());
    b[6..8].copy_from_slice(&s.state.to_le_bytes());
    b[8..16].copy_from_slice(&s.seq.to_le_bytes());
    b[16..24].copy_from_slice(&s.stamp_ns.to_le_bytes());
    for (i, v) in s.pose.as_array().iter().enumerate() {
        b[24 + 8 * i..32 + 8 * i].copy_from_slice(&v.to_le_bytes());
    }
    for (i, v) in s.lengths.iter().enumerate() {
        b[72 + 8 * i..80 + 8 * i].copy_from_slice(&v.to_le_bytes());
    }
    b[120..124].copy_from_slice(&s.flags.to_le_bytes());
    b[124..128].copy_from_slice(&(s.state_seq as u32).to_le_bytes());
    b
}

/// Decodes a pose packet; `None` when the size, magic or version differ.
pub fn decode_pose(b: &[u8]) -> Option<MotionSample> {
    if b.len() != POSE_LEN {
        return None;
    }
    let u32_at = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    let u64_at = |o: usize| {
        let mut x = [0u8; 8];
        x.copy_from_slice(&b[o..o + 8]);
        u64::from_le_bytes(x)
    };
    let f64_at = |o: usize| f64::from_bits(u64_at(o));
    if u32_at(0) != POSE_MAGIC || u16::from_le_bytes([b[4], b[5]]) != POSE_VERSION {
        return None;
    }
    Some(MotionSample {
        state: u16::from_le_bytes([b[6], b[7]]),
        seq: u64_at(8),
        stamp_ns: u64_at(16),
        pose: Pose::from_array(std::array::from_fn(|i| f64_at(24 + 8 * i))),
        lengths: std::array::from_fn(|i| f64_at(72 + 8 * i)),
        flags: u32_at(120),
        state_seq: u64::from(u32_at(124)),
    })
}

/// The Moog DOF-mode layout: roll, pitch, heave, surge, yaw, sway, control word.
pub fn encode_moog_dof(pose: &Pose, control_word: u32) -> [u8; MOOG_LEN] {
    let mut b = [0u8; MOOG_LEN];
    let order = [
        pose.roll, pose.pitch, pose.heave, pose.surge, pose.yaw, pose.sway,
    ];
    for (i, v) in order.iter().enumerate() {
        b[4 * i..4 * i + 4].copy_from_slice(&(*v as f32).to_be_bytes());
    }
    b[24..28].copy_from_slice(&control_word.to_be_bytes());
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_packets_round_trip_and_foreign_bytes_are_refused() {
        let s = MotionSample {
            state: 2,
            seq: 7,
            stamp_ns: 123,
            pose: Pose {
                surge: 0.1,
                sway: -0.2,
                heave: 0.03,
                roll: 0.01,
                pitch: -0.02,
                yaw: 0.5,
            },
            lengths: [1.0, 1.1, 1.2, 1.3, 1.4, 1.5],
            flags: 3,
            state_seq: 99,
        };
        let b = encode_pose(&s);
        assert_eq!(decode_pose(&b), Some(s));
        assert_eq!(decode_pose(&b[..100]), None);
        let mut bad = b;
        bad[0] ^= 1;
        assert_eq!(decode_pose(&bad), None);
        let m = encode_moog_dof(&s.pose, 0xAB);
        assert_eq!(
            f32::from_be_bytes([m[8], m[9], m[10], m[11]]),
            0.03f32,
            "heave third"
        );
        assert_eq!(
            f32::from_be_bytes([m[20], m[21], m[22], m[23]]),
            -0.2f32,
            "sway sixth"
        );
        assert_eq!(u32::from_be_bytes([m[24], m[25], m[26], m[27]]), 0xAB);
    }
}
