//! The soil bed over `{prefix}/terrain`: the solver's side ([`TerrainTracker`]: which cells
//! changed since they were last published, and the rolling keyframe) and a client's side
//! ([`TerrainView`]: the whole bed assembled from the messages, and whether it is complete).
//!
//! (bed heights `h(i, j)`, last published copy) => ([`TerrainMsg`]s: changed cells, one
//! keyframe part or more) => (a client's copy of the bed)
//!
//! The tracker is built off the real-time thread with its copy of the bed allocated; each
//! tick ([`TerrainTracker::publish`], at a low rate, e.g. 10 Hz) compares the bed with the
//! copy, sends the cells that differ (at most [`MAX_CHANGE_MESSAGES`] messages a tick; the
//! rest stay different in the copy and go next tick), updates the copy for the cells it sent,
//! then sends the next keyframe part(s) of the copy. Nothing is allocated, nothing blocks
//! (the publisher has safe overflow). A client that applies every message it receives in order
//! holds, for every cell, the copy's value at the time of that cell's last message, and the
//! copy only ever changes through a change message: so once every cell has been covered (by a
//! keyframe part or a change) the client's bed is the published bed, whenever it joined.
//! A lost message (a gap in `seq`) makes the client wait for a whole keyframe again.

use crate::messages::{MAX_TERRAIN_CELLS, Message, TerrainKind, TerrainMsg};
use crate::services::{Ipc, IpcError, loan, send};
use iceoryx2::port::publisher::Publisher;

/// Change messages a tick at most: 8 x 512 = 4096 cells a tick (40 960 cells/s at 10 Hz).
pub const MAX_CHANGE_MESSAGES: usize = 8;
/// A whole keyframe should take at most this many ticks (1 s at 10 Hz) ...
pub const KEYFRAME_TICKS: usize = 10;
/// ... with at most this many keyframe parts a tick (larger beds take longer).
pub const MAX_KEYFRAME_PARTS_PER_TICK: usize = 16;
/// Ticks between two [`TerrainKind::NoBed`] messages of a model without a bed.
pub const NO_BED_EVERY: u64 = 10;

/// The grid the tracker follows: samples, spacing, origin (the bed's `HeightGrid` fields).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    pub nx: usize,
    pub ny: usize,
    pub dx: f64,
    pub dy: f64,
    pub origin: [f64; 2],
}

impl Grid {
    pub fn cells(&self) -> usize {
        self.nx * self.ny
    }

    /// Keyframe parts of a whole bed.
    pub fn parts(&self) -> usize {
        self.cells().div_ceil(MAX_TERRAIN_CELLS)
    }
}

/// What one [`TerrainTracker::publish`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TerrainTick {
    /// Messages sent.
    pub messages: u32,
    /// Cells sent as changes.
    pub changed: u32,
    /// Changed cells left for the next tick.
    pub pending: u32,
    /// Loans or sends that failed.
    pub failures: u32,
}

/// The solver's side: the bed as last published, and where the keyframe and the change scan
/// stand. One per loaded model (built with the model's data, off the real-time thread).
#[derive(Debug, Clone)]
pub struct TerrainTracker {
    generation: u64,
    grid: Option<Grid>,
    /// The heights as last published, `j nx + i`.
    published: Vec<f64>,
    /// Next keyframe part.
    part: usize,
    /// Where the next change scan starts (so a backlog is sent in turn, not always the
    /// first cells).
    scan: usize,
    changes_published: u64,
    ticks: u64,
}

impl TerrainTracker {
    /// A tracker for a bed of `grid` whose heights are now `h(i, j)` (they count as
    /// published: a keyframe carries them), or for a model without a bed (`grid` `None`).
    pub fn new(generation: u64, grid: Option<Grid>, h: impl Fn(usize, usize) -> f64) -> Self {
        let mut published = Vec::new();
        if let Some(g) = &grid {
            published.reserve_exact(g.cells());
            for j in 0..g.ny {
                for i in 0..g.nx {
                    published.push(h(i, j));
                }
            }
        }
        TerrainTracker {
            generation,
            grid,
            published,
            part: 0,
            scan: 0,
            changes_published: 0,
            ticks: 0,
        }
    }

    pub fn grid(&self) -> Option<&Grid> {
        self.grid.as_ref()
    }

    /// The heights as last published.
    pub fn published(&self) -> &[f64] {
        &self.published
    }

    /// Cell changes published so far.
    pub fn changes_published(&self) -> u64 {
        self.changes_published
    }

    fn header(&self, m: &mut TerrainMsg, seq: &mut u64, sim_time: f64, kind: TerrainKind) {
        *seq += 1;
        m.seq = *seq;
        m.sim_time = sim_time;
        m.generation = self.generation;
        m.kind = kind as u32;
        if let Some(g) = &self.grid {
            m.nx = g.nx as u32;
            m.ny = g.ny as u32;
            m.dx = g.dx;
            m.dy = g.dy;
            m.origin = g.origin;
            m.keyframe_parts = g.parts() as u32;
        }
    }

    /// One tick: the changed cells of the bed `h(i, j)` (same grid as at [`Self::new`]) and the
    /// next keyframe part(s), sent on `publisher`; `seq` is the publisher's sequence number.
    /// No allocation; never blocks.
    pub fn publish(
        &mut self,
        publisher: &Publisher<Ipc, TerrainMsg, ()>,
        seq: &mut u64,
        sim_time: f64,
        stamp: impl Fn() -> u64,
        h: impl Fn(usize, usize) -> f64,
    ) -> TerrainTick {
        let mut tick = TerrainTick::default();
        self.ticks += 1;
        let Some(g) = self.grid else {
            if (self.ticks - 1).is_multiple_of(NO_BED_EVERY) {
                match loan(publisher) {
                    Ok(mut s) => {
                        self.header(s.payload_mut(), seq, sim_time, TerrainKind::NoBed);
                        s.payload_mut().stamp_ns = stamp();
                        tick.messages += 1;
                        if send(s).is_err() {
                            tick.failures += 1;
                        }
                    }
                    Err(_) => tick.failures += 1,
                }
            }
            return tick;
        };
        let n = g.cells();
        // Changes: scan every cell once from `scan`, send what fits, count the rest.
        let mut sample = None;
        let mut messages = 0usize;
        let mut next_scan = None;
        for k in 0..n {
            let c = (self.scan + k) % n;
            let v = h(c % g.nx, c / g.nx);
            if v.to_bits() == self.published[c].to_bits() {
                continue;
            }
            if messages == MAX_CHANGE_MESSAGES && sample.is_none() {
                tick.pending += 1;
                next_scan.get_or_insert(c);
                continue;
            }
            if sample.is_none() {
                match loan(publisher) {
                    Ok(s) => sample = Some(s),
                    Err(_) => {
                        tick.failures += 1;
                        messages = MAX_CHANGE_MESSAGES;
                        tick.pending += 1;
                        next_scan.get_or_insert(c);
                        continue;
                    }
                }
            }
            let Some(s) = sample.as_mut() else { continue };
            let m = s.payload_mut();
            let i = m.count as usize;
            m.cell[i] = c as u32;
            m.height[i] = v;
            m.count += 1;
            self.published[c] = v;
            tick.changed += 1;
            if m.count as usize == MAX_TERRAIN_CELLS {
                self.finish_changes(sample.take(), seq, sim_time, &stamp, &mut tick, 0);
                messages += 1;
            }
        }
        // The last, partly filled message: `pending` is known now.
        let pending = tick.pending;
        self.finish_changes(sample.take(), seq, sim_time, &stamp, &mut tick, pending);
        self.scan = next_scan.unwrap_or(0);

        // Keyframe parts of the copy (now up to date but for `pending`).
        let parts = g.parts();
        let per_tick = parts
            .div_ceil(KEYFRAME_TICKS)
            .clamp(1, MAX_KEYFRAME_PARTS_PER_TICK);
        for _ in 0..per_tick {
            let part = self.part;
            self.part = (self.part + 1) % parts;
            match loan(publisher) {
                Ok(mut s) => {
                    let m = s.payload_mut();
                    self.header(m, seq, sim_time, TerrainKind::Keyframe);
                    m.keyframe_part = part as u32;
                    m.pending = pending;
                    m.changes_published = self.changes_published;
                    let first = part * MAX_TERRAIN_CELLS;
                    let last = (first + MAX_TERRAIN_CELLS).min(n);
                    for (k, c) in (first..last).enumerate() {
                        m.cell[k] = c as u32;
                        m.height[k] = self.published[c];
                    }
                    m.count = (last - first) as u32;
                    m.stamp_ns = stamp();
                    tick.messages += 1;
                    if send(s).is_err() {
                        tick.failures += 1;
                    }
                }
                Err(_) => tick.failures += 1,
            }
        }
        tick
    }

    fn finish_changes(
        &mut self,
        sample: Option<iceoryx2::sample_mut::SampleMut<Ipc, TerrainMsg, ()>>,
        seq: &mut u64,
        sim_time: f64,
        stamp: &impl Fn() -> u64,
        tick: &mut TerrainTick,
        pending: u32,
    ) {
        let Some(mut s) = sample else { return };
        let count = s.payload().count;
        self.changes_published += u64::from(count);
        let changes = self.changes_published;
        let m = s.payload_mut();
        self.header(m, seq, sim_time, TerrainKind::Changes);
        m.pending = pending;
        m.changes_published = changes;
        m.stamp_ns = stamp();
        tick.messages += 1;
        if send(s).is_err() {
            tick.failures += 1;
        }
    }
}

/// FNV-1a (64 bit) over the bits of the heights in cell order: equal beds, equal digests.
/// The solver prints it in its summary; a client compares its copy.
pub fn digest(heights: impl IntoIterator<Item = f64>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in heights {
        for b in v.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// What [`TerrainView::apply`] made of a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Applied {
    /// Cells set (keyframe part or changes).
    Cells,
    /// The solver's model has no bed.
    NoBed,
    /// Not of this layout, or malformed (counts or cells out of range): ignored.
    Ignored,
}

/// A client's copy of the bed, assembled from [`TerrainMsg`]s.
#[derive(Debug, Clone, Default)]
pub struct TerrainView {
    /// Generation of the bed held.
    pub generation: u64,
    pub grid: Option<Grid>,
    /// Heights, `j nx + i` (0 where not covered yet).
    pub heights: Vec<f64>,
    covered: Vec<bool>,
    covered_count: usize,
    /// The solver said its model has no bed.
    pub no_bed: bool,
    /// `seq` of the last message applied.
    pub last_seq: u64,
    /// Messages applied, and messages lost (gaps in `seq`).
    pub messages: u64,
    pub lost: u64,
    /// Messages ignored (another layout, malformed).
    pub ignored: u64,
    /// Incremented whenever a height changes: redraw when it moves.
    pub revision: u64,
    /// Simulation time and stamp of the last message.
    pub sim_time: f64,
    pub stamp_ns: u64,
    /// Change messages applied, and the cells they set.
    pub change_messages: u64,
    pub changed_cells: u64,
    /// The solver's count of changed cells not yet published, as of the last message.
    pub pending: u32,
    /// The view has been complete since this generation's bed began (it may be incomplete
    /// now after a lost message, its heights still the last known ones): worth drawing.
    pub complete_once: bool,
}

impl TerrainView {
    pub fn new() -> TerrainView {
        TerrainView::default()
    }

    /// Every cell has been set since the view (re)started: the copy is the published bed.
    pub fn complete(&self) -> bool {
        self.grid.is_some() && self.covered_count == self.heights.len()
    }

    /// Share of the cells set so far, 0..1.
    pub fn coverage(&self) -> f64 {
        if self.heights.is_empty() {
            0.0
        } else {
            self.covered_count as f64 / self.heights.len() as f64
        }
    }

    /// Height of sample `(i, j)`.
    pub fn at(&self, i: usize, j: usize) -> f64 {
        let nx = self.grid.map_or(0, |g| g.nx);
        self.heights[j * nx + i]
    }

    /// [`digest`] of the heights held.
    pub fn digest(&self) -> u64 {
        digest(self.heights.iter().copied())
    }

    fn restart(&mut self, grid: Grid, generation: u64) {
        self.grid = Some(grid);
        self.generation = generation;
        self.heights.clear();
        self.heights.resize(grid.cells(), 0.0);
        self.uncover();
        self.complete_once = false;
        self.revision += 1;
    }

    fn uncover(&mut self) {
        self.covered.clear();
        self.covered.resize(self.heights.len(), false);
        self.covered_count = 0;
    }

    /// Applies one message (in the order received).
    pub fn apply(&mut self, m: &TerrainMsg) -> Applied {
        let kind = TerrainKind::from_u32(m.kind);
        let (nx, ny) = (m.nx as usize, m.ny as usize);
        let count = m.count as usize;
        if !m.layout_matches()
            || kind.is_none()
            || count > MAX_TERRAIN_CELLS
            || m.cell[..count]
                .iter()
                .any(|&c| c as usize >= nx.saturating_mul(ny))
            || m.height[..count].iter().any(|h| !h.is_finite())
        {
            self.ignored += 1;
            return Applied::Ignored;
        }
        // A gap: messages were lost, the copy may miss changes until a whole keyframe.
        // A seq that goes back is a new solver (or publisher): start over too.
        if self.last_seq != 0 && m.seq != self.last_seq + 1 {
            if m.seq > self.last_seq {
                self.lost += m.seq - self.last_seq - 1;
            }
            self.uncover();
        }
        self.last_seq = m.seq;
        self.messages += 1;
        self.sim_time = m.sim_time;
        self.stamp_ns = m.stamp_ns;
        self.pending = m.pending;
        if kind == Some(TerrainKind::NoBed) || nx < 2 || ny < 2 {
            if !self.no_bed || self.grid.is_some() {
                self.revision += 1;
            }
            self.no_bed = true;
            self.complete_once = false;
            self.grid = None;
            self.heights.clear();
            self.uncover();
            self.generation = m.generation;
            return Applied::NoBed;
        }
        self.no_bed = false;
        let grid = Grid {
            nx,
            ny,
            dx: m.dx,
            dy: m.dy,
            origin: m.origin,
        };
        if self.grid != Some(grid) || self.generation != m.generation {
            self.restart(grid, m.generation);
        }
        let mut changed = false;
        for (&c, &h) in m.cell[..count].iter().zip(&m.height[..count]) {
            let c = c as usize;
            if self.heights[c].to_bits() != h.to_bits() {
                self.heights[c] = h;
                changed = true;
            }
            if !self.covered[c] {
                self.covered[c] = true;
                self.covered_count += 1;
            }
        }
        if self.covered_count == self.heights.len() && !self.complete_once {
            self.complete_once = true;
            self.revision += 1;
        }
        if kind == Some(TerrainKind::Changes) {
            self.change_messages += 1;
            self.changed_cells += count as u64;
        }
        if changed {
            self.revision += 1;
        }
        Applied::Cells
    }
}

/// Receives every terrain message waiting (not only the newest: each carries other cells)
/// and applies it to `view`; returns how many arrived. Never blocks.
pub fn receive_into(
    subscriber: &iceoryx2::port::subscriber::Subscriber<Ipc, TerrainMsg, ()>,
    view: &mut TerrainView,
) -> Result<usize, IpcError> {
    let mut n = 0;
    loop {
        match subscriber.receive() {
            Ok(Some(s)) => {
                view.apply(s.payload());
                n += 1;
            }
            Ok(None) => return Ok(n),
            Err(error) => {
                return Err(IpcError::Receive {
                    service: crate::ServiceKind::Terrain,
                    error,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(nx: usize, ny: usize) -> Grid {
        Grid {
            nx,
            ny,
            dx: 0.1,
            dy: 0.1,
            origin: [5.0, -2.0],
        }
    }

    fn msg(kind: TerrainKind, seq: u64, g: &Grid, cells: &[(u32, f64)]) -> TerrainMsg {
        let mut m = TerrainMsg::new();
        m.seq = seq;
        m.generation = 1;
        m.kind = kind as u32;
        m.nx = g.nx as u32;
        m.ny = g.ny as u32;
        m.dx = g.dx;
        m.dy = g.dy;
        m.origin = g.origin;
        for (k, (c, h)) in cells.iter().enumerate() {
            m.cell[k] = *c;
            m.height[k] = *h;
        }
        m.count = cells.len() as u32;
        m
    }

    #[test]
    fn a_view_is_complete_once_every_cell_is_covered_and_restarts_after_a_gap() {
        let g = grid(3, 2);
        let mut v = TerrainView::new();
        let all: Vec<(u32, f64)> = (0..6).map(|c| (c, c as f64 * 0.1)).collect();
        assert_eq!(
            v.apply(&msg(TerrainKind::Keyframe, 1, &g, &all[..4])),
            Applied::Cells
        );
        assert!(!v.complete());
        assert_eq!(
            v.apply(&msg(TerrainKind::Changes, 2, &g, &[(5, -0.3)])),
            Applied::Cells
        );
        assert!(!v.complete(), "cell 4 not seen yet");
        v.apply(&msg(TerrainKind::Keyframe, 3, &g, &all[4..5]));
        assert!(v.complete());
        assert_eq!(v.at(2, 1), -0.3);
        assert_eq!(v.changed_cells, 1);
        // Lost message 4: incomplete until every cell is seen again; heights kept.
        v.apply(&msg(TerrainKind::Keyframe, 5, &g, &all[..3]));
        assert_eq!(v.lost, 1);
        assert!(!v.complete());
        assert_eq!(v.at(2, 1), -0.3);
        v.apply(&msg(TerrainKind::Keyframe, 6, &g, &all[3..]));
        assert!(v.complete());
        assert_eq!(v.at(2, 1), 0.5);
        // Cells out of range or non-finite heights: ignored whole.
        let mut bad = msg(TerrainKind::Changes, 7, &g, &[(6, 0.0)]);
        assert_eq!(v.apply(&bad), Applied::Ignored);
        bad.cell[0] = 1;
        bad.height[0] = f64::NAN;
        assert_eq!(v.apply(&bad), Applied::Ignored);
        // A new generation is a new bed.
        let mut m = msg(TerrainKind::Keyframe, 8, &g, &all[..1]);
        m.generation = 2;
        v.apply(&m);
        assert_eq!(v.generation, 2);
        assert!(v.coverage() < 0.2);
        let mut none = TerrainMsg::new();
        none.seq = 9;
        assert_eq!(v.apply(&none), Applied::NoBed);
        assert!(v.no_bed && !v.complete());
    }

    #[test]
    fn digest_tells_beds_apart() {
        let a = digest([0.0, 0.1, -0.2]);
        assert_eq!(a, digest([0.0, 0.1, -0.2]));
        assert_ne!(a, digest([0.0, 0.1, -0.2000001]));
        assert_ne!(a, digest([0.1, 0.0, -0.2]));
    }

    /// Tracker -> iceoryx2 -> views in this process: an early view follows the changes
    /// (more than a tick holds, so some wait a tick), a late one gets the whole bed from the
    /// keyframes, and both end equal to the bed.
    #[test]
    fn tracker_and_views_agree_over_iceoryx2_with_a_backlog_and_a_late_joiner() {
        let prefix = format!("ipc_unit_terrain_{}", std::process::id());
        let node = crate::node("ipc_unit_terrain").expect("node");
        let service = crate::open_terrain(&node, &prefix).expect("service");
        let publisher = crate::publisher(&service).expect("publisher");
        let early = crate::subscriber(&service, None).expect("subscriber");
        let g = grid(101, 81); // 8181 cells: 16 keyframe parts, 2 a tick
        let mut bed: Vec<f64> = vec![0.0; g.cells()];
        let mut t = TerrainTracker::new(1, Some(g), |i, j| bed[j * 101 + i]);
        let mut seq = 0;
        let mut ev = TerrainView::new();
        let mut lv = TerrainView::new();
        let mut late = None;
        let mut ticks = Vec::new();
        for k in 0..40 {
            if k == 3 {
                // 5000 cells lowered at once: more than 8 x 512 a tick.
                for c in bed.iter_mut().take(5000) {
                    *c = -0.25;
                }
            }
            if k == 6 {
                late = Some(crate::subscriber(&service, None).expect("late subscriber"));
            }
            let tick = t.publish(
                &publisher,
                &mut seq,
                k as f64 * 0.1,
                || 1,
                |i, j| bed[j * 101 + i],
            );
            ticks.push(tick);
            receive_into(&early, &mut ev).expect("receive");
            if let Some(l) = &late {
                receive_into(l, &mut lv).expect("receive");
            }
        }
        assert_eq!(ticks[3].changed, 4096, "{:?}", ticks[3]);
        assert_eq!(ticks[3].pending, 5000 - 4096);
        assert_eq!(ticks[4].changed, 5000 - 4096);
        assert_eq!(ticks[4].pending, 0);
        assert!(ticks.iter().all(|t| t.failures == 0), "{ticks:?}");
        assert_eq!(ev.lost, 0);
        for v in [&ev, &lv] {
            assert!(v.complete(), "coverage {}", v.coverage());
            assert_eq!(v.digest(), digest(bed.iter().copied()));
        }
        assert_eq!(ev.changed_cells, 5000);
        assert_eq!(t.changes_published(), 5000);
        assert_eq!(t.published(), &bed[..]);
    }
}
