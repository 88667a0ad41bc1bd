//! The visualization process: a native window that subscribes to the solver's state over
//! iceoryx2 and shows the machine, the numbers and the choices.
//!
//! What this crate owns:
//! - [`link`]: subscribers on `{prefix}/state`, `{prefix}/diagnostics` and
//!   `{prefix}/command` (newest sample only, never blocking: a slow frame loses only the
//!   viewer's own history), and the control client on its own thread;
//! - [`shapes`] and [`scene`]: every body's `<visual>` shapes (boxes, spheres, cylinders,
//!   capsules, OBJ meshes) placed by `body_position` / `body_quaternion`, the hydraulic
//!   cylinders between their pins, the payload as a heap on the bucket, a ground backdrop,
//!   an orbit camera and the operator's-seat camera, and a colour-coded picking mode;
//! - [`terrain`]: the soil bed of `{prefix}/terrain` as a shaded heightfield (the sand pit,
//!   the trench, the spoil heap), a hole in the site's ground slab over it, and the HUD's
//!   word on it;
//! - [`status`]: the HUD numbers (sim time, real-time factor, cycle time, payload, delivered
//!   mass, fuel, collisions, safety, step time, overruns); [`plots`]: the scrolling
//!   histories; [`ui`]: the egui panels;
//! - [`configurator`]: the variant groups of the model (excavator paper, Fig. 5), applied
//!   through `{prefix}/control`;
//! - [`app`]: the window loop and `--screenshot` (one frame off-screen, same drawing code);
//!   [`ViewerError`] says why either failed.
//!
//! # Why three-d
//!
//! three-d 0.18.2 (OpenGL through glow, a winit window, egui 0.29 through egui_glow) with
//! egui_plot 0.29, the version that matches three-d's egui. On this build machine it is the
//! lighter of the two stacks that render under Xvfb with Mesa (llvmpipe): wgpu 30 with
//! egui-wgpu brings naga and the Vulkan/GL backends of wgpu on top of the same winit and
//! egui (and wgpu 31 does not resolve here); eframe would bring winit 0.30, accesskit and
//! image for what three-d's `Window` and `GUI` already give. three-d also has the scene
//! renderer itself (meshes, physically based materials, lights, an orbit control) and an
//! off-screen context (`headless` feature) for `--screenshot`, so the window and the
//! screenshot share every line of drawing code. Its cost is an old winit (0.28, and 0.27 for
//! the headless context): acceptable for a viewer, and the crate is pinned with `=0.18.2`.
//!
//! Both the window and the off-screen context need a display server: without `DISPLAY` or
//! `WAYLAND_DISPLAY` the viewer says so and exits instead of letting winit panic.

pub mod app;
pub mod cli;
pub mod configurator;
pub mod error;
pub mod link;
pub mod plots;
pub mod scene;
pub mod shapes;
pub mod status;
pub mod terrain;
pub mod ui;
pub mod viewer;

pub use error::ViewerError;
