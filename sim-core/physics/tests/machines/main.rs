//! Whole-machine tests, one binary: the excavator's variants and the harvester, driven by
//! sim-session's operator.

mod boom_holding;
mod excavator_variants;
mod harvester;
mod projection_cost;
mod snapshot;
mod trench_cycles;
