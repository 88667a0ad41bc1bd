//! The soil bed in the scene: a shaded heightfield mesh of the bed the solver publishes on
//! `{prefix}/terrain` (the sand pit, the trench, the spoil heap), coloured by how far each
//! sample lies below or above the bed at the start, with skirts down its sides; a hole cut
//! in the site's ground slab where the bed lies, so a trench below ground level shows; and
//! the HUD's word on the terrain (absent, none in this model, partial, live, stale).
//!
//! (`TerrainView` heights, the model's starting bed) => (a mesh with vertex colours)

use crate::shapes::TriMesh;
use sim_ipc::terrain::{Grid, TerrainView};
use std::time::Duration;

/// Colour of undisturbed sand (dry quartz sand, light yellow-brown), linear 0..1.
pub const SAND: [f32; 3] = [0.86, 0.74, 0.50];
/// Colour of the trench floor at [`DEPTH_FULL`] and below (freshly cut, darker sand).
pub const CUT: [f32; 3] = [0.45, 0.33, 0.20];
/// Colour of spoil at [`DEPTH_FULL`] above the start (loose, reddish).
pub const SPOIL: [f32; 3] = [0.80, 0.52, 0.30];
/// Depth below (height above) the starting bed at which the cut (spoil) colour is full, m.
pub const DEPTH_FULL: f64 = 0.5;
/// Skirts reach this far below the lowest sample, m.
pub const SKIRT: f64 = 0.3;
/// No terrain message for this long while the solver runs: the terrain is stale.
pub const STALE_AFTER: Duration = Duration::from_millis(1500);

/// The bed at the start, from the model (the reference the colours are relative to).
#[derive(Debug, Clone, PartialEq)]
pub struct StartBed {
    pub grid: Grid,
    /// `j nx + i`.
    pub heights: Vec<f64>,
}

impl StartBed {
    pub fn of_model(model: &sim_physics::model::Model) -> Option<StartBed> {
        let bed = &model.contact.soil.as_ref()?.bed;
        let heights = (0..bed.ny)
            .flat_map(|j| (0..bed.nx).map(move |i| (i, j)))
            .map(|(i, j)| bed.at(i, j))
            .collect();
        Some(StartBed {
            grid: Grid {
                nx: bed.nx,
                ny: bed.ny,
                dx: bed.dx,
                dy: bed.dy,
                origin: bed.origin,
            },
            heights,
        })
    }

    /// World x, y extent: `[x0, y0, x1, y1]`.
    pub fn footprint(&self) -> [f64; 4] {
        let g = &self.grid;
        [
            g.origin[0],
            g.origin[1],
            g.origin[0] + (g.nx - 1) as f64 * g.dx,
            g.origin[1] + (g.ny - 1) as f64 * g.dy,
        ]
    }

    pub fn max_height(&self) -> f64 {
        self.heights
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

fn mix(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t)
}

/// The colour of a sample `dz` above (positive) or below (negative) the start.
pub fn colour(dz: f64) -> [f32; 3] {
    let t = (dz.abs() / DEPTH_FULL).min(1.0) as f32;
    if dz < -1e-3 {
        // A visible step as soon as a cell is cut, then darker with depth.
        mix(SAND, CUT, 0.25 + 0.75 * t)
    } else if dz > 1e-3 {
        mix(SAND, SPOIL, 0.25 + 0.75 * t)
    } else {
        SAND
    }
}

/// The samples along one side of the grid, `(i, j)`, in order.
type Edge = Vec<(usize, usize)>;

/// The mesh of the bed held in `view`: one vertex per sample with the normal of the
/// surface there (central differences), two triangles per cell, skirts on the four sides
/// down to [`SKIRT`] below the lowest sample; colours per vertex relative to `start` when it
/// has the same grid (else all sand). `None` until the view has had the whole bed.
pub fn mesh(view: &TerrainView, start: Option<&StartBed>) -> Option<(TriMesh, Vec<[f32; 3]>)> {
    let g = view.grid?;
    if !view.complete_once || g.nx < 2 || g.ny < 2 {
        return None;
    }
    let (nx, ny) = (g.nx, g.ny);
    let h = |i: usize, j: usize| view.heights[j * nx + i];
    let start = start.filter(|s| s.grid == g);
    let mut m = TriMesh::default();
    let mut colours = Vec::new();
    let xy = |i: usize, j: usize| {
        [
            (g.origin[0] + i as f64 * g.dx) as f32,
            (g.origin[1] + j as f64 * g.dy) as f32,
        ]
    };
    for j in 0..ny {
        for i in 0..nx {
            let (il, ir) = (i.saturating_sub(1), (i + 1).min(nx - 1));
            let (jl, jr) = (j.saturating_sub(1), (j + 1).min(ny - 1));
            let dhdx = (h(ir, j) - h(il, j)) / ((ir - il) as f64 * g.dx);
            let dhdy = (h(i, jr) - h(i, jl)) / ((jr - jl) as f64 * g.dy);
            let n = nalgebra::Vector3::new(-dhdx, -dhdy, 1.0).normalize();
            let [x, y] = xy(i, j);
            m.positions.push([x, y, h(i, j) as f32]);
            m.normals.push([n.x as f32, n.y as f32, n.z as f32]);
            let dz = start.map_or(0.0, |s| h(i, j) - s.heights[j * nx + i]);
            colours.push(colour(dz));
        }
    }
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let a = (j * nx + i) as u32;
            let (b, c, d) = (a + 1, a + nx as u32, a + nx as u32 + 1);
            m.indices.extend_from_slice(&[a, b, d, a, d, c]);
        }
    }
    // Skirts: the edge samples down to the bottom, facing outwards.
    let bottom = view.heights.iter().copied().fold(f64::INFINITY, f64::min) - SKIRT;
    let sides: [(Edge, [f32; 3]); 4] = [
        ((0..nx).map(|i| (i, 0)).collect(), [0.0, -1.0, 0.0]),
        ((0..ny).map(|j| (nx - 1, j)).collect(), [1.0, 0.0, 0.0]),
        (
            (0..nx).rev().map(|i| (i, ny - 1)).collect(),
            [0.0, 1.0, 0.0],
        ),
        ((0..ny).rev().map(|j| (0, j)).collect(), [-1.0, 0.0, 0.0]),
    ];
    for (edge, n) in sides {
        let first = m.positions.len() as u32;
        for &(i, j) in &edge {
            let [x, y] = xy(i, j);
            m.positions.push([x, y, h(i, j) as f32]);
            m.positions.push([x, y, bottom as f32]);
            m.normals.push(n);
            m.normals.push(n);
            colours.push(CUT);
            colours.push(CUT);
        }
        for k in 0..edge.len() as u32 - 1 {
            let (top0, bot0, top1, bot1) = (
                first + 2 * k,
                first + 2 * k + 1,
                first + 2 * k + 2,
                first + 2 * k + 3,
            );
            // Counter-clockwise seen from outside, walking the rim counter-clockwise from
            // above.
            m.indices
                .extend_from_slice(&[top0, bot0, bot1, top0, bot1, top1]);
        }
    }
    Some((m, colours))
}

/// A box `[x0, y0, x1, y1]` minus the rectangle `hole` (clipped to it): up to four boxes
/// (front, back, left, right strips) that tile the rest.
pub fn frame_around(outer: [f64; 4], hole: [f64; 4]) -> Vec<[f64; 4]> {
    let [x0, y0, x1, y1] = outer;
    let hx0 = hole[0].clamp(x0, x1);
    let hx1 = hole[2].clamp(x0, x1);
    let hy0 = hole[1].clamp(y0, y1);
    let hy1 = hole[3].clamp(y0, y1);
    let candidates = [
        [x0, y0, x1, hy0],   // below the hole (all x)
        [x0, hy1, x1, y1],   // above the hole (all x)
        [x0, hy0, hx0, hy1], // left of the hole
        [hx1, hy0, x1, hy1], // right of the hole
    ];
    candidates
        .into_iter()
        .filter(|r| r[2] - r[0] > 1e-6 && r[3] - r[1] > 1e-6)
        .collect()
}

/// What the HUD says about the terrain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TerrainStatus {
    /// No terrain message yet (an older solver, or none running).
    Absent,
    /// The solver's model has no soil bed.
    NoBed,
    /// Part of the bed received (share 0..1), waiting for the rest of a keyframe.
    Partial(f64),
    /// The whole bed, messages arriving.
    Live,
    /// No terrain message for this long: the bed shown is the last one received.
    Stale { since_s: f64 },
}

impl TerrainStatus {
    /// The status of `view`, whose last message came `age` ago (`None`: never).
    pub fn of(view: &TerrainView, age: Option<Duration>) -> TerrainStatus {
        let Some(age) = age else {
            return TerrainStatus::Absent;
        };
        if age > STALE_AFTER {
            return TerrainStatus::Stale {
                since_s: age.as_secs_f64(),
            };
        }
        if view.no_bed {
            TerrainStatus::NoBed
        } else if view.complete() {
            TerrainStatus::Live
        } else {
            TerrainStatus::Partial(view.coverage())
        }
    }

    /// The HUD's words, and whether they are an alarm (stale or absent).
    pub fn words(&self, view: &TerrainView) -> (String, bool) {
        match *self {
            TerrainStatus::Absent => ("no terrain received".to_owned(), true),
            TerrainStatus::NoBed => ("none in this model".to_owned(), false),
            TerrainStatus::Partial(c) => (format!("receiving the bed ({:.0} %)", 100.0 * c), false),
            TerrainStatus::Live => {
                let g = view.grid.unwrap_or(Grid {
                    nx: 0,
                    ny: 0,
                    dx: 0.0,
                    dy: 0.0,
                    origin: [0.0; 2],
                });
                let lowest = view.heights.iter().copied().fold(f64::INFINITY, f64::min);
                (
                    format!("{} x {} cells, lowest {lowest:.2} m", g.nx, g.ny),
                    false,
                )
            }
            TerrainStatus::Stale { since_s } => {
                (format!("STALE: no update for {since_s:.1} s"), true)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_ipc::{Message, TerrainKind, TerrainMsg};

    fn view_of(nx: usize, ny: usize, h: impl Fn(usize, usize) -> f64) -> TerrainView {
        let mut m = TerrainMsg::new();
        m.seq = 1;
        m.generation = 1;
        m.kind = TerrainKind::Keyframe as u32;
        m.nx = nx as u32;
        m.ny = ny as u32;
        m.dx = 0.1;
        m.dy = 0.1;
        m.origin = [5.0, -2.0];
        for c in 0..nx * ny {
            m.cell[c] = c as u32;
            m.height[c] = h(c % nx, c / nx);
        }
        m.count = (nx * ny) as u32;
        let mut v = TerrainView::new();
        v.apply(&m);
        v
    }

    #[test]
    fn the_mesh_follows_the_heights_and_colours_the_cut() {
        let v = view_of(4, 3, |i, j| if (i, j) == (1, 1) { -0.5 } else { 0.0 });
        let start = StartBed {
            grid: v.grid.unwrap(),
            heights: vec![0.0; 12],
        };
        let (m, c) = mesh(&v, Some(&start)).expect("a complete bed");
        // 12 samples + skirts (2 per edge sample: 4 + 3 + 4 + 3 edge samples).
        assert_eq!(m.positions.len(), 12 + 2 * 14);
        assert_eq!(c.len(), m.positions.len());
        assert_eq!(m.indices.len(), 6 * 3 * 2 + 6 * (3 + 2 + 3 + 2));
        let k = 4 + 1; // (1, 1)
        assert!((m.positions[k][2] + 0.5).abs() < 1e-6);
        assert!((m.positions[k][0] - 5.1).abs() < 1e-6);
        assert_eq!(c[0], SAND);
        assert_eq!(c[k], colour(-0.5));
        let full = colour(-0.5);
        assert!((0..3).all(|k| (full[k] - CUT[k]).abs() < 1e-6), "{full:?}");
        // The neighbour's normal leans away from the hole: (2, 1) has dh/dx > 0.
        assert!(m.normals[4 + 2][0] < 0.0, "{:?}", m.normals[6]);
        assert!(m.indices.iter().all(|&i| (i as usize) < m.positions.len()));
        // Nothing to draw before the whole bed came.
        assert!(mesh(&TerrainView::new(), None).is_none());
    }

    #[test]
    fn the_frame_around_a_hole_tiles_the_rest() {
        let outer = [-20.0, -20.0, 20.0, 20.0];
        let hole = [5.0, -2.0, 10.0, 2.0];
        let f = frame_around(outer, hole);
        assert_eq!(f.len(), 4);
        let area = |r: &[f64; 4]| (r[2] - r[0]) * (r[3] - r[1]);
        let total: f64 = f.iter().map(area).sum();
        assert!((total - (1600.0 - 20.0)).abs() < 1e-9, "{total}");
        for r in &f {
            let inside = r[0] < 10.0 && r[2] > 5.0 && r[1] < 2.0 && r[3] > -2.0;
            assert!(!inside, "{r:?} overlaps the hole");
        }
    }

    #[test]
    fn the_status_says_absent_partial_live_and_stale() {
        let v = view_of(3, 2, |_, _| 0.0);
        let ms = |n| Some(Duration::from_millis(n));
        assert_eq!(
            TerrainStatus::of(&TerrainView::new(), None),
            TerrainStatus::Absent
        );
        assert!(TerrainStatus::Absent.words(&v).1, "absent is an alarm");
        assert_eq!(TerrainStatus::of(&v, ms(50)), TerrainStatus::Live);
        let s = TerrainStatus::of(&v, ms(3000));
        assert!(matches!(s, TerrainStatus::Stale { .. }));
        let (w, alarm) = s.words(&v);
        assert!(alarm && w.starts_with("STALE"), "{w}");
        assert_eq!(
            TerrainStatus::Live.words(&v).0,
            "3 x 2 cells, lowest 0.00 m"
        );
    }
}
