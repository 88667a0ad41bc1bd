//! Hydraulics tests, one binary: the validation rig, the load errors, the excavator's
//! circuit and the documented example of docs/model-format.md.

mod doc;
mod errors;
mod excavator;
mod faults;
mod power;
mod validation;
mod valves;
