//! The circuit's graph: every connectable end (a component's port or a node element), the
//! `<connect>`s joining them (a port once, kinds matching, one tank pressure per node), and
//! the groups they form: oil nets (free ones first, then tanks), LS signal lines and shafts.

use crate::hydraulics::{Net, Signal};
use crate::load::error::{ErrorKind, LoadError};
use crate::load::spec::*;
use std::collections::HashMap;

/// A connectable end of the circuit: a component's port or a node element.
#[derive(Debug, Clone, Copy)]
pub(super) struct Vertex {
    pub(super) element: usize,
    /// Index into the element's ports; `None` for a node element.
    pub(super) port: Option<usize>,
    pub(super) kind: PortKind,
}

/// Every connectable end of the circuit's elements.
pub(super) struct Graph<'a> {
    pub(super) elements: &'a [HydraulicElementSpec],
    /// Each element's ports: name and kind.
    pub(super) ports: Vec<Vec<(&'static str, PortKind)>>,
    pub(super) vertices: Vec<Vertex>,
    /// Each element's first vertex.
    pub(super) first_vertex: Vec<usize>,
    by_name: HashMap<&'a str, usize>,
}

impl<'a> Graph<'a> {
    pub(super) fn new(elements: &'a [HydraulicElementSpec]) -> Graph<'a> {
        let ports: Vec<Vec<(&'static str, PortKind)>> =
            elements.iter().map(|e| e.kind.ports()).collect();
        let mut vertices = Vec::new();
        let mut first_vertex = Vec::with_capacity(elements.len());
        for (i, e) in elements.iter().enumerate() {
            first_vertex.push(vertices.len());
            match e.kind.node_kind() {
                Some(kind) => vertices.push(Vertex {
                    element: i,
                    port: None,
                    kind,
                }),
                None => {
                    for (p, (_, kind)) in ports[i].iter().enumerate() {
                        vertices.push(Vertex {
                            element: i,
                            port: Some(p),
                            kind: *kind,
                        });
                    }
                }
            }
        }
        let by_name: HashMap<&str, usize> = elements
            .iter()
            .enumerate()
            .map(|(i, e)| (e.name.as_str(), i))
            .collect();
        Graph {
            elements,
            ports,
            vertices,
            first_vertex,
            by_name,
        }
    }

    /// `element` for a node element, `element.port` for a port.
    pub(super) fn label(&self, v: &Vertex) -> String {
        let name = &self.elements[v.element].name;
        match v.port {
            None => name.clone(),
            Some(p) => format!("{}.{}", name, self.ports[v.element][p].0),
        }
    }

    /// A `<connect>` end (`element` or `element.port`) to its vertex.
    fn resolve(&self, r: &str, src: &Source) -> Result<usize, LoadError> {
        let (elements, ports, first_vertex) = (self.elements, &self.ports, &self.first_vertex);
        let (name, port) = match r.split_once('.') {
            Some((n, p)) => (n, Some(p)),
            None => (r, None),
        };
        let Some(&i) = self.by_name.get(name) else {
            return Err(src.error(ErrorKind::UnknownName {
                what: "hydraulic element",
                name: name.to_string(),
                known: elements.iter().map(|e| e.name.clone()).collect(),
            }));
        };
        let e = &elements[i];
        match (e.kind.node_kind(), port) {
            (Some(_), None) => Ok(first_vertex[i]),
            (Some(_), Some(p)) => Err(src.error(ErrorKind::Invalid(format!(
                "'{name}' is a {} and has no ports: connect it by its name alone, not '{name}.{p}'",
                e.kind.element()
            )))),
            (None, None) => Err(src.error(ErrorKind::Invalid(format!(
                "'{name}' is a {}: name one of its ports ({})",
                e.kind.element(),
                ports[i]
                    .iter()
                    .map(|(p, _)| format!("{name}.{p}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )))),
            (None, Some(p)) => match ports[i].iter().position(|(n, _)| *n == p) {
                Some(k) => Ok(first_vertex[i] + k),
                None => Err(src.error(ErrorKind::UnknownName {
                    what: "port",
                    name: r.to_string(),
                    known: ports[i]
                        .iter()
                        .map(|(n, _)| format!("{name}.{n}"))
                        .collect(),
                })),
            },
        }
    }
}

fn find_root(parent: &mut [usize], mut v: usize) -> usize {
    while parent[v] != v {
        parent[v] = parent[parent[v]];
        v = parent[v];
    }
    v
}

/// The vertices grouped by the `<connect>`s.
pub(super) struct Groups<'a> {
    /// Each vertex's group.
    pub(super) group_of: Vec<usize>,
    /// Each group's vertices; groups in order of first appearance.
    pub(super) members: Vec<Vec<usize>>,
    /// Each vertex's first `<connect>`.
    first_connect: Vec<Option<&'a Source>>,
}

impl Groups<'_> {
    /// Where a group was connected, for its errors.
    fn source(&self, graph: &Graph<'_>, g: usize) -> Source {
        let members = &self.members[g];
        members
            .iter()
            .find_map(|&v| self.first_connect[v])
            .cloned()
            .unwrap_or_else(|| {
                graph.elements[graph.vertices[members[0]].element]
                    .source
                    .clone()
            })
    }
}

/// Joins the vertices that the `<connect>`s name: a port takes one connection, kinds must
/// match, no node joins two tank pressures, and every vertex is connected.
pub(super) fn connect<'s>(
    graph: &Graph<'_>,
    connects: &'s [ConnectSpec],
) -> Result<Groups<'s>, LoadError> {
    let (elements, vertices) = (graph.elements, &graph.vertices);
    let label = |v: &Vertex| graph.label(v);
    let resolve = |r: &str, src: &Source| graph.resolve(r, src);
    let nvx = vertices.len();
    let mut parent: Vec<usize> = (0..nvx).collect();
    let mut first_connect: Vec<Option<&Source>> = vec![None; nvx];
    // The tank (pressure, element) each group holds, to catch two joined at once.
    let mut tank_of: Vec<Option<(f64, usize)>> = vertices
        .iter()
        .map(|v| match elements[v.element].kind {
            HydraulicKind::Tank(p) => Some((p, v.element)),
            _ => None,
        })
        .collect();
    for conn in connects {
        let va = resolve(&conn.from, &conn.source)?;
        let vb = resolve(&conn.to, &conn.source)?;
        if va == vb {
            return Err(conn.source.error(ErrorKind::Invalid(format!(
                "'{}' is connected to itself",
                conn.from
            ))));
        }
        for v in [va, vb] {
            if vertices[v].port.is_some()
                && let Some(first) = first_connect[v]
            {
                return Err(conn.source.error(ErrorKind::Invalid(format!(
                    "port '{}' is connected twice (first at {}); a port takes exactly one connection, join more through a <volume> or <hose>",
                    label(&vertices[v]),
                    first.at()
                ))));
            }
            if first_connect[v].is_none() {
                first_connect[v] = Some(&conn.source);
            }
        }
        let (ka, kb) = (vertices[va].kind, vertices[vb].kind);
        if ka != kb {
            return Err(conn.source.error(ErrorKind::Invalid(format!(
                "cannot connect {} port '{}' to {} port '{}'",
                ka.name(),
                label(&vertices[va]),
                kb.name(),
                label(&vertices[vb])
            ))));
        }
        let (ra, rb) = (find_root(&mut parent, va), find_root(&mut parent, vb));
        if ra != rb {
            if let (Some((pa, ea)), Some((pb, eb))) = (tank_of[ra], tank_of[rb])
                && pa != pb
            {
                return Err(conn.source.error(ErrorKind::Invalid(format!(
                    "this joins tanks '{}' ({pa} Pa) and '{}' ({pb} Pa) into one node",
                    elements[ea].name, elements[eb].name
                ))));
            }
            parent[rb] = ra;
            tank_of[ra] = tank_of[ra].or(tank_of[rb]);
        }
    }
    for (v, vx) in vertices.iter().enumerate() {
        if first_connect[v].is_none() {
            let e = &elements[vx.element];
            let what = match vx.port {
                Some(_) => format!("port '{}' is not connected", label(vx)),
                None => format!("{} '{}' is connected to nothing", e.kind.element(), e.name),
            };
            return Err(e.source.error(ErrorKind::Invalid(what)));
        }
    }
    // Groups of connected vertices, in order of first appearance.
    let mut group_of = vec![usize::MAX; nvx];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for v in 0..nvx {
        let r = find_root(&mut parent, v);
        if group_of[r] == usize::MAX {
            group_of[r] = groups.len();
            groups.push(Vec::new());
        }
        group_of[v] = group_of[r];
        groups[group_of[r]].push(v);
    }
    Ok(Groups {
        group_of,
        members: groups,
        first_connect,
    })
}

/// Oil groups become nets: free ones first, then tanks. Returns each group's net, the nets
/// and how many of them are free.
pub(super) fn oil_nets(
    graph: &Graph<'_>,
    groups: &Groups<'_>,
) -> Result<(Vec<usize>, Vec<Net>, usize), LoadError> {
    let (elements, vertices) = (graph.elements, &graph.vertices);
    let label = |v: &Vertex| graph.label(v);
    let group_source = |g: usize| groups.source(graph, g);
    let groups = &groups.members;
    let mut net_of_group = vec![usize::MAX; groups.len()];
    let mut free_nets: Vec<(usize, Net)> = Vec::new();
    let mut tank_nets: Vec<(usize, Net)> = Vec::new();
    for (g, members) in groups.iter().enumerate() {
        if vertices[members[0]].kind != PortKind::Oil {
            continue;
        }
        let mut net = Net {
            name: members
                .iter()
                .map(|v| label(&vertices[*v]))
                .collect::<Vec<_>>()
                .join(" + "),
            volume: 0.0,
            wall_compliance: 0.0,
            initial_pressure: 0.0,
            tank: None,
        };
        let mut tank: Option<(f64, &str)> = None;
        let mut initial: Option<(f64, &str)> = None;
        let mut chamber = false;
        for &v in members {
            let e = &elements[vertices[v].element];
            match &e.kind {
                HydraulicKind::Tank(p) => match tank {
                    Some((q, other)) if q != *p => {
                        return Err(group_source(g).error(ErrorKind::Invalid(format!(
                            "tanks '{other}' ({q} Pa) and '{}' ({p} Pa) are connected to each other",
                            e.name
                        ))));
                    }
                    _ => tank = Some((*p, &e.name)),
                },
                HydraulicKind::Volume(vol) => {
                    net.volume += vol.volume;
                    net.wall_compliance += vol.wall_compliance();
                    if let Some(p) = vol.initial_pressure {
                        match initial {
                            Some((q, other)) if q != p => {
                                return Err(e.source.error(ErrorKind::Invalid(format!(
                                    "initial_pressure {p} differs from {q} of '{other}', which is in the same node"
                                ))));
                            }
                            _ => initial = Some((p, &e.name)),
                        }
                    }
                }
                HydraulicKind::Cylinder { .. } => chamber = true,
                HydraulicKind::Motor { params, .. } => net.volume += params.port_volume,
                _ => {}
            }
        }
        net.initial_pressure = initial.map_or(0.0, |(p, _)| p);
        match tank {
            Some((p, _)) => {
                net.tank = Some(p);
                tank_nets.push((g, net));
            }
            None => {
                if net.volume <= 0.0 && !chamber {
                    return Err(group_source(g).error(ErrorKind::Invalid(format!(
                        "the oil node joining {} has no volume: connect a <volume> or <hose> to it",
                        net.name
                    ))));
                }
                free_nets.push((g, net));
            }
        }
    }
    let free = free_nets.len();
    let mut nets = Vec::with_capacity(free + tank_nets.len());
    for (g, net) in free_nets.into_iter().chain(tank_nets) {
        net_of_group[g] = nets.len();
        nets.push(net);
    }
    Ok((net_of_group, nets, free))
}

/// Signal lines and shafts: one engine at most, an LS line between a valve and a
/// load-sensing pump, a shaft on the engine. Returns each group's signal line and the lines.
pub(super) fn signal_lines(
    graph: &Graph<'_>,
    groups: &Groups<'_>,
) -> Result<(Vec<usize>, Vec<Signal>), LoadError> {
    let (elements, vertices) = (graph.elements, &graph.vertices);
    let label = |v: &Vertex| graph.label(v);
    let group_source = |g: usize| groups.source(graph, g);
    let groups = &groups.members;
    let mut signal_of_group = vec![usize::MAX; groups.len()];
    let mut signals = Vec::new();
    let engines: Vec<usize> = (0..elements.len())
        .filter(|&i| matches!(elements[i].kind, HydraulicKind::Engine(_)))
        .collect();
    if let Some(&second) = engines.get(1) {
        return Err(elements[second].source.error(ErrorKind::Invalid(format!(
            "a second engine '{}' (first '{}'): a machine has one engine",
            elements[second].name, elements[engines[0]].name
        ))));
    }
    for (g, members) in groups.iter().enumerate() {
        let kind = vertices[members[0]].kind;
        let count = |k: &str| {
            members
                .iter()
                .filter(|&&v| elements[vertices[v].element].kind.element() == k)
                .count()
        };
        match kind {
            PortKind::Signal => {
                if count("valve") == 0 || count("pump") == 0 {
                    return Err(group_source(g).error(ErrorKind::Invalid(format!(
                        "the LS signal joining {} needs at least one valve with ls=\"true\" and one load-sensing pump",
                        members.iter().map(|v| label(&vertices[*v])).collect::<Vec<_>>().join(", ")
                    ))));
                }
                let name = members
                    .iter()
                    .find(|&&v| vertices[v].port.is_none())
                    .map_or_else(|| label(&vertices[members[0]]), |v| label(&vertices[*v]));
                signal_of_group[g] = signals.len();
                signals.push(Signal {
                    name,
                    sources: Vec::new(),
                });
            }
            PortKind::Shaft => {
                if count("engine") == 0 {
                    return Err(group_source(g).error(ErrorKind::Invalid(format!(
                        "the shaft of {} is connected to no engine",
                        members
                            .iter()
                            .map(|v| label(&vertices[*v]))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))));
                }
            }
            PortKind::Oil => {}
        }
    }
    Ok((signal_of_group, signals))
}

/// Where each element's ports ended up: the net or signal line of each group.
pub(super) struct Ends<'a> {
    pub(super) graph: &'a Graph<'a>,
    pub(super) groups: &'a Groups<'a>,
    pub(super) net_of_group: Vec<usize>,
    pub(super) signal_of_group: Vec<usize>,
}

impl Ends<'_> {
    /// The index of element `i`'s port `name` (0 if it has none of that name).
    fn port(&self, i: usize, name: &str) -> usize {
        self.graph.ports[i]
            .iter()
            .position(|(n, _)| *n == name)
            .unwrap_or(0)
    }

    fn net_at(&self, e: usize, port: usize) -> usize {
        self.net_of_group[self.groups.group_of[self.graph.first_vertex[e] + port]]
    }

    fn signal_at(&self, e: usize, port: usize) -> usize {
        self.signal_of_group[self.groups.group_of[self.graph.first_vertex[e] + port]]
    }

    /// The net on element `i`'s port `name`.
    pub(super) fn net(&self, i: usize, name: &str) -> usize {
        self.net_at(i, self.port(i, name))
    }

    /// The signal line on element `i`'s port `name`.
    pub(super) fn signal(&self, i: usize, name: &str) -> usize {
        self.signal_at(i, self.port(i, name))
    }

    /// The net of node element `i`.
    pub(super) fn node_net(&self, i: usize) -> usize {
        self.net_of_group[self.groups.group_of[self.graph.first_vertex[i]]]
    }

    /// The signal line of node element `i`.
    pub(super) fn node_signal(&self, i: usize) -> usize {
        self.signal_of_group[self.groups.group_of[self.graph.first_vertex[i]]]
    }
}
