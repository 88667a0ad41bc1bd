//! Each hydraulic element into the [`Circuit`], in the order written: restrictors as links,
//! volumes and tanks on their nets, valves (with a link per metering path), pumps, the
//! engine, cylinders and motors (resolved to bodies and dofs), leakage as links.

use super::nets::Ends;
use super::{CoordinateResolver, MarkerResolver};
use crate::hydraulics::{self as hy, Circuit, Element, Link, LinkLaw};
use crate::load::error::{ErrorKind, LoadError};
use crate::load::spec::*;

/// The law of a two-terminal element (orifice, relief, check valve).
fn two_terminal(kind: &HydraulicKind) -> Option<LinkLaw> {
    match kind {
        HydraulicKind::Orifice(o) => Some(LinkLaw::Orifice(*o)),
        HydraulicKind::Relief(r) => Some(LinkLaw::Relief(*r)),
        HydraulicKind::Check(c) => Some(LinkLaw::Check(*c)),
        _ => None,
    }
}

/// The circuit being built and what its elements resolve against.
pub(super) struct Builder<'a> {
    pub(super) circuit: Circuit,
    pub(super) at: Ends<'a>,
    /// The timestep, s.
    pub(super) h: f64,
    pub(super) marker: MarkerResolver<'a>,
    pub(super) coordinate: CoordinateResolver<'a>,
}

impl Builder<'_> {
    /// Every element, in the order written.
    pub(super) fn elements(&mut self) -> Result<(), LoadError> {
        let elements = self.at.graph.elements;
        for (i, e) in elements.iter().enumerate() {
            if let Some(law) = two_terminal(&e.kind) {
                self.link(i, e, law);
                continue;
            }
            let (kind, index) = match &e.kind {
                HydraulicKind::Volume(v) => {
                    self.circuit.volumes.push((v.clone(), self.at.node_net(i)));
                    ("volume", self.circuit.volumes.len() - 1)
                }
                HydraulicKind::Tank(p) => {
                    self.circuit.tanks.push((
                        hy::Tank {
                            name: e.name.clone(),
                            pressure: *p,
                        },
                        self.at.node_net(i),
                    ));
                    ("tank", self.circuit.tanks.len() - 1)
                }
                HydraulicKind::Signal => ("signal", self.at.node_signal(i)),
                HydraulicKind::Valve(params) => ("valve", self.valve(i, e, params)),
                HydraulicKind::Orifice(_) | HydraulicKind::Relief(_) | HydraulicKind::Check(_) => {
                    continue;
                }
                HydraulicKind::Counterbalance(params) => {
                    let (circuit, at) = (&mut self.circuit, &self.at);
                    let law = LinkLaw::Counterbalance {
                        params: *params,
                        pilot: at.net(i, "pilot"),
                    };
                    circuit.links.push(Link::new(
                        e.name.clone(),
                        at.net(i, "load"),
                        at.net(i, "valve"),
                        law,
                        &circuit.valves,
                    ));
                    ("counterbalance", circuit.links.len() - 1)
                }
                HydraulicKind::Pump(params) => ("pump", self.pump(i, e, params)),
                HydraulicKind::Engine(params) => ("engine", self.engine(e, params)),
                HydraulicKind::Cylinder { a, b, params } => {
                    ("cylinder", self.cylinder(i, e, a, b, params)?)
                }
                HydraulicKind::Motor {
                    joint,
                    coordinate: k,
                    params,
                } => ("motor", self.motor(i, e, joint, *k, params)?),
            };
            self.circuit.elements.push(Element {
                name: e.name.clone(),
                kind,
                index,
            });
        }
        Ok(())
    }

    /// A two-terminal element: one link from `in` to `out`.
    fn link(&mut self, i: usize, e: &HydraulicElementSpec, law: LinkLaw) {
        let (circuit, at) = (&mut self.circuit, &self.at);
        circuit.links.push(Link::new(
            e.name.clone(),
            at.net(i, "in"),
            at.net(i, "out"),
            law,
            &circuit.valves,
        ));
        circuit.elements.push(Element {
            name: e.name.clone(),
            kind: e.kind.element(),
            index: circuit.links.len() - 1,
        });
    }

    /// A valve and a link per metering path; a load-sensing valve feeds its LS line.
    fn valve(&mut self, i: usize, e: &HydraulicElementSpec, params: &hy::valve::Params) -> usize {
        let (circuit, at) = (&mut self.circuit, &self.at);
        let h = self.h;
        let mut pending_valve_links: Vec<(String, usize, usize, LinkLaw)> = Vec::new();
        let v = circuit.valves.len();
        let valve = hy::Valve {
            name: e.name.clone(),
            params: *params,
            p: at.net(i, "P"),
            t: at.net(i, "T"),
            a: at.net(i, "A"),
            b: at.net(i, "B"),
            spool_decay: (-h / params.tau).exp(),
        };
        for &path in params.paths() {
            use hy::valve::Path;
            let (a, b) = match path {
                Path::PA => (valve.p, valve.a),
                Path::PB => (valve.p, valve.b),
                Path::AT => (valve.a, valve.t),
                Path::BT => (valve.b, valve.t),
                Path::PT => (valve.p, valve.t),
            };
            pending_valve_links.push((
                format!("{}.{path:?}", e.name),
                a,
                b,
                LinkLaw::Valve { valve: v, path },
            ));
        }
        if params.load_sensing {
            let s = at.signal(i, "LS");
            circuit.signals[s].sources.push(v);
        }
        circuit.valves.push(valve);
        for (name, a, b, law) in pending_valve_links.drain(..) {
            circuit
                .links
                .push(Link::new(name, a, b, law, &circuit.valves));
        }
        v
    }

    /// A pump (on its LS line if load-sensing) and its leakage link.
    fn pump(&mut self, i: usize, e: &HydraulicElementSpec, params: &hy::pump::Params) -> usize {
        let (circuit, at) = (&mut self.circuit, &self.at);
        let (inlet, outlet) = (at.net(i, "in"), at.net(i, "out"));
        let signal = match params.control {
            hy::pump::Control::LoadSensing { .. } => Some(at.signal(i, "LS")),
            hy::pump::Control::Fixed => None,
        };
        if params.leakage > 0.0 {
            circuit.links.push(Link::new(
                format!("{}.leak", e.name),
                outlet,
                inlet,
                LinkLaw::Leak {
                    coefficient: params.leakage,
                },
                &circuit.valves,
            ));
        }
        circuit.pumps.push(hy::Pump {
            name: e.name.clone(),
            params: *params,
            inlet,
            outlet,
            signal,
        });
        circuit.pumps.len() - 1
    }

    /// The engine (one per machine).
    fn engine(&mut self, e: &HydraulicElementSpec, params: &hy::engine::Params) -> usize {
        self.circuit.engine = Some(hy::Engine {
            name: e.name.clone(),
            params: params.clone(),
        });
        0
    }

    /// A cylinder between two markers on different bodies, and its leakage link.
    fn cylinder(
        &mut self,
        i: usize,
        e: &HydraulicElementSpec,
        a: &str,
        b: &str,
        params: &hy::cylinder::Params,
    ) -> Result<usize, LoadError> {
        let (circuit, at) = (&mut self.circuit, &self.at);
        let marker = self.marker;
        let (body_a, point_a) = marker(a, &e.source)?;
        let (body_b, point_b) = marker(b, &e.source)?;
        if body_a == body_b {
            return Err(e.source.error(ErrorKind::Invalid(format!(
                "cylinder '{}' has both ends on the same body",
                e.name
            ))));
        }
        let cyl = hy::Cylinder {
            name: e.name.clone(),
            params: params.clone(),
            body_a,
            point_a,
            body_b,
            point_b,
            a: at.net(i, "A"),
            b: at.net(i, "B"),
            dofs_a: Vec::new(),
            dofs_b: Vec::new(),
        };
        let leak = params.leakage_coefficient();
        if leak > 0.0 {
            circuit.links.push(Link::new(
                format!("{}.leak", e.name),
                cyl.a,
                cyl.b,
                LinkLaw::Leak { coefficient: leak },
                &circuit.valves,
            ));
        }
        circuit.cylinders.push(cyl);
        Ok(circuit.cylinders.len() - 1)
    }

    /// A motor on a tree joint's scalar coordinate, and its leakage link.
    fn motor(
        &mut self,
        i: usize,
        e: &HydraulicElementSpec,
        joint: &str,
        k: usize,
        params: &hy::motor::Params,
    ) -> Result<usize, LoadError> {
        let (circuit, at) = (&mut self.circuit, &self.at);
        let coordinate = self.coordinate;
        let (dof, q_index, _) = coordinate(joint, k, &e.source)?;
        let m = hy::Motor {
            name: e.name.clone(),
            params: *params,
            dof,
            q_index,
            a: at.net(i, "A"),
            b: at.net(i, "B"),
        };
        if params.leakage > 0.0 {
            circuit.links.push(Link::new(
                format!("{}.leak", e.name),
                m.a,
                m.b,
                LinkLaw::Leak {
                    coefficient: params.leakage,
                },
                &circuit.valves,
            ));
        }
        circuit.motors.push(m);
        Ok(circuit.motors.len() - 1)
    }

    /// The oil ports, each with its net.
    pub(super) fn oil_ports(&mut self) {
        let (circuit, at) = (&mut self.circuit, &self.at);
        for (v, vx) in at.graph.vertices.iter().enumerate() {
            if vx.kind == PortKind::Oil {
                circuit
                    .ports
                    .push((at.graph.label(vx), at.net_of_group[at.groups.group_of[v]]));
            }
        }
    }
}
