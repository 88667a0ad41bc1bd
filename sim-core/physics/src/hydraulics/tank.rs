//! Tanks: nodes at a constant pressure. A tank takes any number of connections; flows into
//! it are counted as oil returned ([`super::OilBalance::returned`]) or leaked, flows drawn
//! out of it by pumps as oil pumped. A tank at a high pressure is an ideal pressure supply.

/// `<tank>`: a node at a constant pressure.
#[derive(Debug, Clone, PartialEq)]
pub struct Tank {
    pub name: String,
    /// Gauge pressure, Pa.
    pub pressure: f64,
}
