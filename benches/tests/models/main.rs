//! The benchmark models, one test binary: the harvester-like model's counts and run, and
//! the MJCF export of the contact site loading in MuJoCo.

mod harvester_like_counts;
mod mujoco_contact_export;
