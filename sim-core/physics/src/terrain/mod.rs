//! Ground, tires and soil: what the machine stands on, rolls on and digs.
//!
//! - [`heightfield`]: the regular height grid shared by the ground, the tires and the soil bed
//! - [`lugre`]: LuGre friction with the Stribeck curve, harvester paper eqs. (32)-(35)
//! - [`tire`]: disc tires on the grid with longitudinal and lateral LuGre (Fig. 9)
//! - [`soil`]: soil parameters and the excavation resistance of a cutting edge (Reece's
//!   fundamental earthmoving equation with McKyes' wedge factors)
//! - [`bucket`]: bucket fill by swept volume, payload, dumping, delivery to the hopper, and
//!   the mass ledger
//!
//! The stages run inside [`crate::contact::step`], which owns their state.

pub mod bucket;
pub mod heightfield;
pub mod lugre;
pub mod soil;
pub mod tire;
