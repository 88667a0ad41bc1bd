//! Directional control valves: a 4/3 valve built from restrictors P→A, P→B, A→T, B→T
//! (harvester Fig. 3), each eq. (19) with the opening `U` of its metering edge, and the spool
//! as the first-order lag of harvester eq. (20) / excavator eq. (13), `U̇ = (U_ref − U)/τ`,
//! driven by the operator's command channel.
//!
//! The lag is advanced exactly for a command held over the step,
//! `U ← U_ref + (U − U_ref) e^{−h/τ}`, which is stable for any `τ` and `h`.
//!
//! Spools ([`Centre`]): closed centre (every port blocked in neutral), open centre (P, A
//! and B all open to T in neutral, the ISO "open centre") and tandem centre (P open to T,
//! A and B blocked: the open-centre mobile valve whose neutral passes the pump flow to
//! tank). The centre passages close linearly as the spool moves to full stroke.
//!
//! A pressure-compensated proportional valve (harvester Fig. 12) has a compensator that
//! holds the drop across the meter-in edge (P→A or P→B) at its margin, so the flow is set
//! by the spool alone above the margin ([`super::restrictor::compensated_chord`]); the
//! compensator's check blocks flow back from the load. A valve with load sensing
//! (`ls="true"`) reports the pressure of its loaded work port on its LS signal port, for a
//! load-sensing pump ([`super::pump`]).
//!
//! Flow sharing (`compensation="post"`, the LUDV principle: load-independent flow
//! distribution): the compensator sits downstream of the meter-in edge and every section's
//! compensator is loaded by the highest load pressure `p_LS,max` of the signal line, so the
//! drop across every meter-in edge is the same `Δp_m = p_P − p_LS,max` and
//! `Q_i = Cv_i U_i √Δp_m`. With the pump saturated (`Σ Q_i` above its flow `Q_p`) `Δp_m`
//! falls until `Σ Q_i = Q_p`: every section gets `Q_p Cv_i U_i / Σ_j Cv_j U_j`, the same
//! fraction of its demand, and none stalls. A pre-compensated block instead holds each
//! section's own margin; when the pump saturates, the highest-load section's edge is the one
//! whose drop falls below the margin, and it alone is starved. In the pressure solve a
//! post-compensated meter-in edge is a flow from P to A (or B) driven by `p_P − p_LS,max`,
//! with the LS net chosen at the start of the step like the pump's.

/// What a spool connects in neutral.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Centre {
    Closed,
    Open,
    Tandem,
}

impl Centre {
    pub const NAMES: &'static [&'static str] = &["closed_centre", "open_centre", "tandem_centre"];

    pub fn from_name(s: &str) -> Option<Centre> {
        Some(match s {
            "closed_centre" => Centre::Closed,
            "open_centre" => Centre::Open,
            "tandem_centre" => Centre::Tandem,
            _ => return None,
        })
    }
}

/// One metering edge of a 4/3 valve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Path {
    PA,
    PB,
    AT,
    BT,
    /// The centre passage of open- and tandem-centre spools.
    PT,
}

/// What the XML gives for a 4/3 valve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Command channel whose value is `U_ref` (in [−1, 1]: +1 opens P→A and B→T fully).
    pub channel: usize,
    /// `τ` of eq. (20), s.
    pub tau: f64,
    pub centre: Centre,
    /// `Cv` of P→A, P→B, A→T, B→T at full opening, m³/(s·√Pa).
    pub cv_pa: f64,
    pub cv_pb: f64,
    pub cv_at: f64,
    pub cv_bt: f64,
    /// `Cv` of the centre passages (open and tandem centre), m³/(s·√Pa).
    pub cv_centre: f64,
    /// Spool overlap as a fraction of the stroke: the edges open past it.
    pub deadband: f64,
    /// Compensator margin, Pa: `Some` makes the valve pressure compensated.
    pub compensator_margin: Option<f64>,
    /// A post-compensated (flow-sharing, LUDV-type) section: its compensator sits after the
    /// metering edge and is loaded by the highest LS pressure of its signal line, so the
    /// drop across the meter-in edge is `p_P − p_LS,max` for every section of the block
    /// (see the module doc). `false`: pre-compensated (the margin across its own edge).
    pub post_compensated: bool,
    /// The valve has an LS signal port.
    pub load_sensing: bool,
    /// Measured or designed opening curves of the metering edges P→A, P→B, A→T, B→T (in
    /// that order): `Some` replaces the linear edge past the deadband for that path.
    pub edges: [Option<EdgeCurve>; 4],
}

/// Most points of an [`EdgeCurve`].
pub const MAX_EDGE_POINTS: usize = 8;

/// A metering edge's opening (a fraction of the path's full-stroke `Cv`) against the spool
/// stroke on the side that opens it, piecewise linear: overlap (zero opening up to the
/// first rise), metering notches (a shallow first slope), the full port. Constant outside
/// its points. Built by [`EdgeCurve::new`], which checks it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeCurve {
    n: usize,
    stroke: [f64; MAX_EDGE_POINTS],
    opening: [f64; MAX_EDGE_POINTS],
}

impl EdgeCurve {
    /// A curve through `(stroke[i], opening[i])`: 2 to [`MAX_EDGE_POINTS`] points, strokes
    /// strictly increasing in [0, 1], openings non-decreasing in [0, 1].
    pub fn new(stroke: &[f64], opening: &[f64]) -> Result<EdgeCurve, String> {
        let n = stroke.len();
        if n != opening.len() {
            return Err(format!(
                "{n} strokes but {} openings: give one opening per stroke",
                opening.len()
            ));
        }
        if !(2..=MAX_EDGE_POINTS).contains(&n) {
            return Err(format!(
                "{n} points: an edge curve has 2 to {MAX_EDGE_POINTS}"
            ));
        }
        for i in 0..n {
            if !(0.0..=1.0).contains(&stroke[i]) || !(0.0..=1.0).contains(&opening[i]) {
                return Err(format!(
                    "point {} ({}, {}): strokes and openings must be in [0, 1]",
                    i + 1,
                    stroke[i],
                    opening[i]
                ));
            }
            if i > 0 && stroke[i] <= stroke[i - 1] {
                return Err(format!(
                    "stroke {} ({}) does not increase on the one before ({})",
                    i + 1,
                    stroke[i],
                    stroke[i - 1]
                ));
            }
            if i > 0 && opening[i] < opening[i - 1] {
                return Err(format!(
                    "opening {} ({}) falls below the one before ({}): an edge only opens as the spool strokes",
                    i + 1,
                    opening[i],
                    opening[i - 1]
                ));
            }
        }
        let mut c = EdgeCurve {
            n,
            stroke: [0.0; MAX_EDGE_POINTS],
            opening: [0.0; MAX_EDGE_POINTS],
        };
        c.stroke[..n].copy_from_slice(stroke);
        c.opening[..n].copy_from_slice(opening);
        Ok(c)
    }

    /// The opening at stroke `s` (any real; constant beyond the end points).
    #[inline]
    pub fn at(&self, s: f64) -> f64 {
        let (x, y) = (&self.stroke[..self.n], &self.opening[..self.n]);
        if s <= x[0] {
            return y[0];
        }
        for i in 1..self.n {
            if s <= x[i] {
                let t = (s - x[i - 1]) / (x[i] - x[i - 1]);
                return y[i - 1] + t * (y[i] - y[i - 1]);
            }
        }
        y[self.n - 1]
    }
}

/// A compiled 4/3 valve: parameters and the nodes its ports are connected to.
#[derive(Debug, Clone, PartialEq)]
pub struct Valve {
    pub name: String,
    pub params: Params,
    /// Nodes of ports P, T, A, B.
    pub p: usize,
    pub t: usize,
    pub a: usize,
    pub b: usize,
    /// `e^{−h/τ}` for the model's step.
    pub spool_decay: f64,
}

impl Params {
    /// Edge opening in [0, 1] for a spool position `u` in [−1, 1]: 0 up to the deadband,
    /// then linear to 1 at full stroke.
    #[inline]
    fn edge(&self, u: f64) -> f64 {
        ((u - self.deadband) / (1.0 - self.deadband)).clamp(0.0, 1.0)
    }

    /// Opening in [0, 1] of metering edge `k` (P→A, P→B, A→T, B→T) at the stroke `s` on
    /// its opening side: its curve if it has one, else the linear edge past the deadband.
    #[inline]
    fn edge_of(&self, k: usize, s: f64) -> f64 {
        match &self.edges[k] {
            Some(c) => c.at(s),
            None => self.edge(s),
        }
    }

    /// `Cv · U` of a path at spool position `u`.
    #[inline]
    pub fn opening(&self, path: Path, u: f64) -> f64 {
        let centre = (1.0 - u.abs()).max(0.0);
        match path {
            Path::PA => self.cv_pa * self.edge_of(0, u),
            Path::PB => self.cv_pb * self.edge_of(1, -u),
            Path::AT => match self.centre {
                Centre::Open => self.cv_at * self.edge_of(2, -u).max(centre),
                _ => self.cv_at * self.edge_of(2, -u),
            },
            Path::BT => match self.centre {
                Centre::Open => self.cv_bt * self.edge_of(3, u).max(centre),
                _ => self.cv_bt * self.edge_of(3, u),
            },
            Path::PT => match self.centre {
                Centre::Closed => 0.0,
                _ => self.cv_centre * centre,
            },
        }
    }

    /// `Cv · U` of every path at spool position `u`, indexed by `Path as usize`.
    #[inline]
    pub fn openings(&self, u: f64) -> [f64; 5] {
        let inv = 1.0 / (1.0 - self.deadband);
        let pos = ((u - self.deadband) * inv).clamp(0.0, 1.0);
        let neg = ((-u - self.deadband) * inv).clamp(0.0, 1.0);
        let curve =
            |k: usize, s: f64, linear: f64| self.edges[k].as_ref().map_or(linear, |c| c.at(s));
        let (pa, pb) = (curve(0, u, pos), curve(1, -u, neg));
        let (at_edge, bt_edge) = (curve(2, -u, neg), curve(3, u, pos));
        let centre = (1.0 - u.abs()).max(0.0);
        let (at, bt, pt) = match self.centre {
            Centre::Closed => (at_edge, bt_edge, 0.0),
            Centre::Open => (at_edge.max(centre), bt_edge.max(centre), centre),
            Centre::Tandem => (at_edge, bt_edge, centre),
        };
        [
            self.cv_pa * pa,
            self.cv_pb * pb,
            self.cv_at * at,
            self.cv_bt * bt,
            self.cv_centre * pt,
        ]
    }

    /// The work port fed from P at spool position `u` (`Some(true)` for A), if any edge
    /// from P to a work port is open: the port whose pressure the LS signal carries.
    #[inline]
    pub fn loaded_port(&self, u: f64) -> Option<bool> {
        if self.edge_of(0, u) > 0.0 {
            Some(true)
        } else if self.edge_of(1, -u) > 0.0 {
            Some(false)
        } else {
            None
        }
    }

    /// The paths this spool has.
    pub fn paths(&self) -> &'static [Path] {
        match self.centre {
            Centre::Closed => &[Path::PA, Path::PB, Path::AT, Path::BT],
            _ => &[Path::PA, Path::PB, Path::AT, Path::BT, Path::PT],
        }
    }
}

impl Valve {
    /// Eq. (20) over one step of length `h` with the command held: exact.
    #[inline]
    pub fn advance_spool(&self, u: f64, command: f64) -> f64 {
        command + (u - command) * self.spool_decay
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(centre: Centre) -> Params {
        Params {
            channel: 0,
            tau: 0.05,
            centre,
            cv_pa: 1.0,
            cv_pb: 2.0,
            cv_at: 3.0,
            cv_bt: 4.0,
            cv_centre: 5.0,
            deadband: 0.1,
            compensator_margin: None,
            post_compensated: false,
            load_sensing: false,
            edges: [None; 4],
        }
    }

    /// A curve whose first rise is the deadband and which then rises linearly to 1 is the
    /// linear edge: same openings at every spool position, on every path.
    #[test]
    fn an_edge_curve_through_the_deadband_and_full_stroke_is_the_linear_edge() {
        let linear = params(Centre::Closed);
        let mut curved = linear;
        let c = EdgeCurve::new(&[0.1, 1.0], &[0.0, 1.0]).unwrap();
        curved.edges = [Some(c); 4];
        for i in -100..=100 {
            let u = f64::from(i) / 100.0;
            let (a, b) = (linear.openings(u), curved.openings(u));
            for k in 0..5 {
                assert!(
                    (a[k] - b[k]).abs() < 1e-12,
                    "u {u}, path {k}: {} vs {}",
                    a[k],
                    b[k]
                );
            }
            assert_eq!(linear.loaded_port(u), curved.loaded_port(u));
        }
    }

    /// A metering notch: 10 % overlap, then 5 % of the port's Cv over the next 20 % of the
    /// stroke (the notch), then the full port by the end. Openings at and between the
    /// points are the straight lines through them; the other paths keep the linear edge.
    #[test]
    fn a_metering_notch_opens_at_its_own_slope_then_the_port() {
        let mut p = params(Centre::Closed);
        p.edges[0] = Some(EdgeCurve::new(&[0.1, 0.3, 1.0], &[0.0, 0.05, 1.0]).unwrap());
        let pa = |u: f64| p.opening(Path::PA, u) / p.cv_pa;
        for (u, want) in [
            (0.0, 0.0),
            (0.1, 0.0),
            (0.2, 0.025),
            (0.3, 0.05),
            (0.65, 0.525),
            (1.0, 1.0),
            (-0.5, 0.0),
        ] {
            assert!(
                (pa(u) - want).abs() < 1e-12,
                "P→A at {u}: {} (want {want})",
                pa(u)
            );
            assert!((p.openings(u)[Path::PA as usize] / p.cv_pa - want).abs() < 1e-12);
        }
        // B→T opens with the same spool side and keeps the linear edge.
        let bt = p.opening(Path::BT, 0.55) / p.cv_bt;
        assert!((bt - 0.5).abs() < 1e-12, "B→T {bt}");
        // The LS signal follows the curve: the notch's first opening loads port A.
        assert_eq!(p.loaded_port(0.11), Some(true));
        assert_eq!(p.loaded_port(0.09), None);
    }

    #[test]
    fn edge_curves_that_are_not_an_opening_are_refused() {
        for (x, y, says) in [
            (&[0.0, 0.5][..], &[0.0][..], "one opening per stroke"),
            (&[0.5][..], &[0.0][..], "2 to 8"),
            (
                &[0.0, 0.5, 0.4][..],
                &[0.0, 0.5, 1.0][..],
                "does not increase",
            ),
            (&[0.0, 0.5][..], &[0.5, 0.2][..], "falls below"),
            (&[0.0, 1.5][..], &[0.0, 1.0][..], "in [0, 1]"),
            (&[0.0; 9][..], &[0.0; 9][..], "2 to 8"),
        ] {
            let e = EdgeCurve::new(x, y).unwrap_err();
            assert!(e.contains(says), "{e}");
        }
    }

    #[test]
    fn closed_centre_blocks_every_port_in_neutral_and_meters_past_the_deadband() {
        let p = params(Centre::Closed);
        for path in p.paths() {
            assert_eq!(p.opening(*path, 0.0), 0.0);
            assert_eq!(p.opening(*path, 0.05), 0.0);
        }
        assert!((p.opening(Path::PA, 0.55) - 0.5).abs() < 1e-12);
        assert!((p.opening(Path::BT, 1.0) - 4.0).abs() < 1e-12);
        assert!((p.opening(Path::PB, -1.0) - 2.0).abs() < 1e-12);
        assert_eq!(p.opening(Path::PA, -1.0), 0.0);
        assert_eq!(p.loaded_port(0.5), Some(true));
        assert_eq!(p.loaded_port(-0.5), Some(false));
        assert_eq!(p.loaded_port(0.0), None);
    }

    #[test]
    fn open_and_tandem_centres_pass_p_to_t_in_neutral() {
        let open = params(Centre::Open);
        assert!((open.opening(Path::PT, 0.0) - 5.0).abs() < 1e-12);
        assert!((open.opening(Path::AT, 0.0) - 3.0).abs() < 1e-12);
        assert_eq!(open.opening(Path::PT, 1.0), 0.0);
        let tandem = params(Centre::Tandem);
        assert!((tandem.opening(Path::PT, 0.0) - 5.0).abs() < 1e-12);
        assert_eq!(tandem.opening(Path::AT, 0.0), 0.0);
    }

    #[test]
    fn all_openings_at_once_match_each_path() {
        for centre in [Centre::Closed, Centre::Open, Centre::Tandem] {
            let p = params(centre);
            for k in -20..=20 {
                let u = k as f64 / 20.0;
                let all = p.openings(u);
                for path in [Path::PA, Path::PB, Path::AT, Path::BT, Path::PT] {
                    assert!((all[path as usize] - p.opening(path, u)).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn spool_lag_is_exact_for_a_held_command() {
        let tau: f64 = 0.05;
        let h = 1e-3;
        let v = Valve {
            name: "v".into(),
            params: params(Centre::Closed),
            p: 0,
            t: 0,
            a: 0,
            b: 0,
            spool_decay: (-h / tau).exp(),
        };
        let mut u = 0.0;
        for _ in 0..50 {
            u = v.advance_spool(u, 1.0);
        }
        assert!((u - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
    }
}
