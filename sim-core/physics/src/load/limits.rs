//! What the loader accepts at most: file sizes, element and item counts, and the numeric
//! ranges of the quantities that could otherwise make the step panic, hang or allocate
//! without bound (issue 18). Every limit is checked before anything is allocated or
//! stepped, so that every model that loads can be stepped; `docs/model-format.md` ("Limits")
//! and `docs/limits-and-trust.md` list them with the reasons.
//!
//! The bounds are far above what a real machine needs (the excavator and the harvester of
//! `models/` are 10-1000 times below each of them) and far below what would exhaust the
//! memory of the build machine or the numerics of the step.

/// Largest XML file (machine, environment, component), bytes: 64 MiB.
pub const MAX_XML_BYTES: u64 = 64 << 20;
/// Largest sum of the XML files of one machine, bytes: 256 MiB.
pub const MAX_MACHINE_XML_BYTES: u64 = 256 << 20;
/// Most XML files one machine reads (the machine file, its environment, its components).
pub const MAX_XML_FILES: usize = 1024;
/// Largest mesh file (OBJ, glTF, GLB) and glTF buffer file, bytes: 256 MiB.
pub const MAX_MESH_BYTES: u64 = 256 << 20;
/// Largest terrain or soil height file, bytes: 64 MiB.
pub const MAX_HEIGHT_FILE_BYTES: u64 = 64 << 20;

/// Most elements in one XML file.
pub const MAX_ELEMENTS: usize = 1_000_000;
/// Most attributes on one element.
pub const MAX_ATTRIBUTES: usize = 64;
/// Most attributes in one XML file.
pub const MAX_FILE_ATTRIBUTES: usize = 4_000_000;
/// Deepest element nesting (keeps a hostile file from exhausting the stack when the element
/// tree is dropped).
pub const MAX_DEPTH: usize = 64;
/// Longest element or attribute name, characters.
pub const MAX_NAME_LEN: usize = 64;

/// Most bodies (the world not counted).
pub const MAX_BODIES: usize = 1024;
/// Most joint coordinates (`nq`) and most degrees of freedom (`nv`): `Data` holds
/// `nv × nv` matrices.
pub const MAX_COORDINATES: usize = 2048;
/// Most constraint rows (cut-joint equations and drivers): `Data` holds `nc × nv`.
pub const MAX_CONSTRAINT_ROWS: usize = 2048;
/// Most joints (tree and cut).
pub const MAX_JOINTS: usize = 4096;
/// Most markers, the world's and every body's together.
pub const MAX_MARKERS: usize = 1_000_000;
/// Most visual and collision geometries together.
pub const MAX_GEOMETRIES: usize = 65_536;
/// Most collision geometries (each is a parry shape and a broad-phase entry).
pub const MAX_COLLISIONS: usize = 4096;
/// Most force elements (spring-dampers, forces, torques, servos, drivers).
pub const MAX_FORCE_ELEMENTS: usize = 100_000;
/// Most hydraulic elements (the circuit holds dense `nodes × nodes` matrices); at most four
/// times as many `<connect>`s.
pub const MAX_HYDRAULIC_ELEMENTS: usize = 1024;
/// Most hydraulic nodes (oil nets) of the compiled circuit.
pub const MAX_HYDRAULIC_NODES: usize = 1024;
/// Most contact materials and most `<pair>` elements.
pub const MAX_CONTACT_ITEMS: usize = 4096;
/// Most geometry pairs that the `<pair>`s expand to (every one is tested every step).
pub const MAX_CONTACT_PAIRS: usize = 4096;
/// Most slots, and most variants in a slot.
pub const MAX_SLOTS: usize = 256;
/// Most numbers in one attribute list (heights, schedules, engine maps).
pub const MAX_LIST_LEN: usize = 4_000_000;

/// Most cells of a terrain or soil grid, `nx · ny` (checked with `checked_mul` before
/// anything is allocated).
pub const MAX_GRID_CELLS: usize = 4_000_000;

/// Smallest grid spacing `dx`, `dy`, m: 1 mm.
pub const MIN_GRID_SPACING: f64 = 1e-3;

/// Largest length, m: shape sizes, positions of markers, geometry and joints, grid extents
/// and heights, mesh vertices after scaling. 10 km: a site, not a planet; far beyond it the
/// collision library's tolerances fail (issue 18: a 1e300 m box panicked it).
pub const MAX_LENGTH: f64 = 1e4;
/// Smallest shape size (box extent, radius, length), m: 1 µm.
pub const MIN_SIZE: f64 = 1e-6;
/// Mesh scale factors lie in `[MIN_SCALE, MAX_SCALE]`.
pub const MIN_SCALE: f64 = 1e-6;
pub const MAX_SCALE: f64 = 1e6;

/// The solver time step lies in `[MIN_TIMESTEP, MAX_TIMESTEP]`, s. Below 1 µs the clock
/// `t + h` stops advancing long before a run ends (issue 18: 1e-300 froze the live solver
/// in time and hung an offline run); above 0.1 s nothing of a machine is resolved.
pub const MIN_TIMESTEP: f64 = 1e-6;
pub const MAX_TIMESTEP: f64 = 0.1;
/// Most position-projection iterations per step (each is a factorization).
pub const MAX_PROJECTION_ITERATIONS: usize = 100;

/// Body mass lies in `[MIN_MASS, MAX_MASS]`, kg.
pub const MIN_MASS: f64 = 1e-6;
pub const MAX_MASS: f64 = 1e8;
/// Largest principal moment of inertia, kg·m².
pub const MAX_INERTIA: f64 = 1e10;
