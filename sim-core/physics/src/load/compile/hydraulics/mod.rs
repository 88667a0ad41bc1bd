//! `<hydraulics>` into a [`Circuit`]: the graph of ports and `<connect>`s with its nets and
//! signal lines ([`nets`]), then each element with its links ([`elements`]).

mod elements;
mod nets;

use super::names::check_unique;
use crate::hydraulics::Circuit;
use crate::load::error::{ErrorKind, LoadError};
use crate::load::limits::MAX_HYDRAULIC_NODES;
use crate::load::spec::*;
use nalgebra::Vector3;

/// Resolves a marker reference to (model body, point in the body frame).
pub(super) type MarkerResolver<'a> =
    &'a dyn Fn(&str, &Source) -> Result<(usize, Vector3<f64>), LoadError>;
/// Resolves (joint, coordinate) to (dof, q index, q0).
pub(super) type CoordinateResolver<'a> =
    &'a dyn Fn(&str, usize, &Source) -> Result<(usize, usize, f64), LoadError>;

/// Resolves the `<hydraulics>` elements and `<connect>`s into a [`Circuit`]: one node per
/// group of connected ports, every port connected exactly once, kinds matching.
pub(super) fn compile_hydraulics(
    spec: &MachineSpec,
    marker: MarkerResolver<'_>,
    coordinate: CoordinateResolver<'_>,
) -> Result<Circuit, LoadError> {
    let hs = &spec.hydraulics;
    let fluid = hs.fluid.as_ref().map(|(f, _)| *f).unwrap_or_default();
    let h = spec.solver.timestep;
    if hs.elements.is_empty() && hs.connects.is_empty() {
        return Ok(Circuit {
            fluid,
            ..Circuit::default()
        });
    }
    if spec.solver.integrator != IntegratorKind::SemiImplicitEuler {
        let src = hs
            .source
            .clone()
            .unwrap_or_else(|| hs.elements[0].source.clone());
        return Err(src.error(ErrorKind::Invalid(
            "hydraulics need integrator=\"semi_implicit_euler\": the pressure step is coupled to the mechanism's velocity update (see hydraulics module doc)".into(),
        )));
    }
    check_unique(
        hs.elements.iter().map(|e| (e.name.as_str(), &e.source)),
        "hydraulic element",
    )?;
    let graph = nets::Graph::new(&hs.elements);
    let groups = nets::connect(&graph, &hs.connects)?;
    let (net_of_group, nets, free) = nets::oil_nets(&graph, &groups)?;
    if nets.len() > MAX_HYDRAULIC_NODES {
        let src = hs
            .source
            .clone()
            .unwrap_or_else(|| hs.elements[0].source.clone());
        return Err(src.error(ErrorKind::Invalid(format!(
            "{} hydraulic nodes: more than {MAX_HYDRAULIC_NODES} (the loader's limit)",
            nets.len()
        ))));
    }
    let (signal_of_group, signals) = nets::signal_lines(&graph, &groups)?;
    let mut builder = elements::Builder {
        circuit: Circuit {
            fluid,
            nets,
            free,
            signals,
            ..Circuit::default()
        },
        at: nets::Ends {
            graph: &graph,
            groups: &groups,
            net_of_group,
            signal_of_group,
        },
        h,
        marker,
        coordinate,
    };
    builder.elements()?;
    builder.oil_ports();
    let mut circuit = builder.circuit;
    circuit.finalize();
    Ok(circuit)
}
