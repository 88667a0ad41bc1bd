//! The `sim` binary's processes as a library: [`app`] (the real-time solver, the main job,
//! scripted input, offline runs, the control service), [`record`] (MCAP recording and
//! replay) and [`study`] (design studies over component variants).

#![allow(clippy::result_large_err)]

pub mod app;
pub mod cli;
#[cfg(test)]
mod layering;
pub mod record;
pub mod study;
