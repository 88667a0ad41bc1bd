//! First pass: each XML file into spec items, checking every element and attribute.
//!
//! Nothing here resolves names across files; that is [`super::compile`]'s job. Every
//! rejection carries the file, line, column and element path.
//!
//! One file per element family: `machine` (the machine and component files, solver,
//! environment, slots), `body`, `joint`, `force`, `hydraulics` and `contact`,
//! all reading through `El` (`attr`).

mod attr;
mod body;
mod contact;
mod force;
mod hydraulics;
mod joint;
mod machine;

pub(crate) use attr::El;
pub use machine::{read_machine, read_machine_str};
