//! Joysticks through Linux evdev: the kernel's `input_event` records ([`events`]), a mapping
//! file with the ISO and SAE excavator patterns ([`mapping`]), and the bridge process
//! ([`run`]) for live devices (by name or path, with reconnects) and recorded streams.

pub mod events;
pub mod mapping;
pub mod run;
