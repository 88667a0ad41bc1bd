//! The viewer's tests, one binary: screenshots checked against the state and an
//! independent camera projection, the variant configurator reloading the solver, a viewer
//! restarted next to a running solver, the main job starting and stopping the viewer, and the
//! trench in the soil bed; the plots' names and legends, the per-machine HUD and the run's
//! last frame.
//! Each starts its own Xvfb display, or prints why it skips without one.

mod configurator;
mod hud;
mod main_job;
mod restart;
mod screenshot;
mod support;
mod terrain;
