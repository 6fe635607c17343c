//! Stage 1 — charts: connected triangles of one material whose normals lie within an angle of the
//! chart's direction, each projected orthogonally onto the plane perpendicular to it.
//!
//! Step 1 welds vertices by position (simulation output is often unwelded), with a tolerance of
//! [`WELD_TOLERANCE`] times the scene's diagonal. Step 2 finds the triangles across each welded
//! edge. Step 3 grows charts from seeds, largest remaining triangle first, admitting a neighbour
//! whose normal is within the angle of the running area-weighted mean normal. Step 4 checks each
//! grown chart against its final direction and against folds (two triangles whose projections
//! overlap, as in a spiral staircase); offending triangles are removed, the chart keeps the
//! connected part around its seed, and what it lost seeds later charts. Step 5 picks, within the
//! plane, the axes of the smallest bounding rectangle (rotating calipers on the convex hull), which
//! packs better than arbitrary axes.
//!
//! The work stays near-linear in the triangles whatever the geometry (coincident copies,
//! non-manifold fans, long slivers): a fan wider than `FAN_ALL_PAIRS` on one edge is chained
//! rather than fully connected; a member's fold tests stop at its first overlap, and a chart
//! takes at most `FOLD_TESTS_PER_MEMBER` per member (past them the untested members count as
//! folding, and seed later charts); a triangle released `MAX_RELEASES` times is only seeded,
//! never grown into again; step 4 gives up after `MAX_TRIM_ROUNDS` rounds, leaving the seed
//! alone. None of these bounds is reached by an ordinary scene (the samples' charts are
//! unchanged by them).
//!
//! A chart too large for one atlas is cut into tiles in its plane ([`tile`]): rectangles of the
//! chart's rectangle, each a chart of its own. A triangle crossing a tile border belongs to every
//! tile it overlaps; each tile's texture covers only its rectangle, and the writers clip such
//! triangles at the border ([`clip_to_rect`]), which is exact because plane coordinates are
//! linear in position.
//!
//! Guarantees of [`build`]: every triangle belongs to exactly one chart; every member's normal is within the
//! angle of its chart's direction; no two members' projections overlap; a chart's plane
//! coordinates are linear in position ([`Projection::plane`]), so any re-triangulation inside a
//! chart maps exactly.
//!
//! With [`ChartMethod::Xatlas`], xatlas makes the charts instead ([`crate::xatlas_charts`]):
//! every triangle still belongs to exactly one chart, of one material, but a chart's coordinates
//! are xatlas's parametrisation, linear per member triangle only ([`Chart::uvs`]); the normal
//! bound and the plane ([`Projection::plane`] is then only the mean direction's plane, which no
//! stage reads for such a chart) do not hold. Stages read a chart's coordinates through
//! [`projected`].

use std::collections::HashMap;

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::scene::{MaterialId, Scene};

/// Vertices closer than this times the scene's bounding-box diagonal are welded.
pub const WELD_TOLERANCE: f64 = 1e-6;
/// Default of [`ChartSettings::normal_angle_deg`].
pub const DEFAULT_NORMAL_ANGLE_DEG: f64 = 45.0;

/// Who makes the charts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ChartMethod {
    /// Ours: grown by normal angle, projected onto a plane each.
    #[default]
    Planar,
    /// xatlas's segmentation and per-chart parametrisation (`ComputeCharts`).
    Xatlas,
}

/// Options of stage 1.
#[derive(Clone, Debug, PartialEq)]
pub struct ChartSettings {
    /// Largest angle between a member's normal and its chart's direction, degrees (planar
    /// charts only). Default: 45.
    pub normal_angle_deg: f64,
    /// Who makes the charts. Default: planar.
    pub method: ChartMethod,
}

impl Default for ChartSettings {
    fn default() -> Self {
        ChartSettings {
            normal_angle_deg: DEFAULT_NORMAL_ANGLE_DEG,
            method: ChartMethod::Planar,
        }
    }
}

/// Index into the chart list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ChartId(pub u32);

/// An orthogonal projection onto a plane: `plane(p) = ((p − origin)·u, (p − origin)·v)`, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// A point of the plane, in scene-local coordinates.
    pub origin: DVec3,
    /// Unit axes of the plane; `u × v = normal`.
    pub u: DVec3,
    pub v: DVec3,
    /// The chart's direction (unit).
    pub normal: DVec3,
}

impl Projection {
    pub fn plane(&self, p: DVec3) -> DVec2 {
        let d = p - self.origin;
        DVec2::new(d.dot(self.u), d.dot(self.v))
    }
}

/// An axis-aligned rectangle in a chart's plane, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub min: DVec2,
    pub max: DVec2,
}

impl Rect {
    pub fn size(&self) -> DVec2 {
        self.max - self.min
    }
}

/// One chart.
#[derive(Clone, Debug)]
pub struct Chart {
    pub id: ChartId,
    pub material: MaterialId,
    /// Scene triangle indices.
    pub triangles: Vec<u32>,
    pub projection: Projection,
    /// Bounding rectangle of the projected triangles; its `min` is at the plane origin.
    pub rect: Rect,
    /// Surface area of the members (within `rect`, for a tile), m².
    pub area: f64,
    /// The stage-1 chart this is a tile of; its own id when it was not tiled.
    pub source: ChartId,
    /// For a tile, its column and row in its chart's tile grid.
    pub tile: Option<(u32, u32)>,
    /// Chart coordinates of each member's corners (same order as `triangles`), metres, for a
    /// chart not made by projection (xatlas's); `None`: `projection.plane` of the corners.
    pub uvs: Option<Vec<[DVec2; 3]>>,
}

/// Stage 1: all charts of a scene.
pub fn build(
    scene: &Scene,
    settings: &ChartSettings,
    observer: &dyn crate::Observer,
) -> Vec<Chart> {
    if settings.method == ChartMethod::Xatlas {
        return crate::xatlas_charts::build(scene, observer);
    }
    let geometry = Geometry::new(scene);
    // Progress in two parts, each about half the stage on a 3M-triangle scene: the weld, a
    // sequential pass over the vertices, then the adjacency and the growth, counted in the
    // triangles the charts take.
    observer.begin(
        "charts",
        scene.vertices.position.len() as u64,
        "vertices welded",
    );
    let welded = weld(scene, observer);
    observer.begin("charts", scene.triangles.len() as u64, "triangles grown");
    let adjacency = Adjacency::new(scene, &welded);
    let cos_limit = settings.normal_angle_deg.to_radians().cos();

    // Step 3 - grow from seeds, largest triangle first; triangles a chart gives up seed later.
    let mut order: Vec<u32> = (0..scene.triangles.len() as u32).collect();
    order.par_sort_by(|&a, &b| {
        geometry.area[b as usize]
            .total_cmp(&geometry.area[a as usize])
            .then(a.cmp(&b))
    });
    let mut owner = vec![UNASSIGNED; scene.triangles.len()];
    let mut releases = vec![0u8; scene.triangles.len()];
    let mut members_of: Vec<Vec<u32>> = Vec::new();
    loop {
        let mut grew = false;
        for &seed in &order {
            if owner[seed as usize] != UNASSIGNED {
                continue;
            }
            let id = members_of.len() as u32;
            let members = grow(
                scene,
                &geometry,
                &adjacency,
                &mut owner,
                &mut releases,
                seed,
                id,
                cos_limit,
            );
            observer.advance(members.len() as u64);
            members_of.push(members);
            grew = true;
        }
        if !grew {
            break;
        }
    }

    // Step 5 - planes and rectangles.
    members_of
        .into_par_iter()
        .enumerate()
        .map(|(i, triangles)| {
            let (projection, rect) = fit_plane(scene, &geometry, &triangles);
            Chart {
                id: ChartId(i as u32),
                source: ChartId(i as u32),
                tile: None,
                material: scene.triangles[triangles[0] as usize].material,
                area: triangles.iter().map(|&t| geometry.area[t as usize]).sum(),
                triangles,
                projection,
                rect,
                uvs: None,
            }
        })
        .collect()
}

/// Edges shared by at most this many triangles connect every pair of them; wider fans connect
/// consecutive ones only. Ordinary non-manifold edges (a few sheets meeting) keep every pair.
const FAN_ALL_PAIRS: usize = 8;
/// A triangle step 4 has released this many times is no longer admitted by growth, only
/// seeded: without it, k stacked copies are each grown into and released by k charts (k²).
const MAX_RELEASES: u8 = 4;
/// Step 4's rounds per chart; past them the chart is its seed alone (always valid: one
/// triangle is within the angle of its own normal and cannot fold), the rest seeds later.
const MAX_TRIM_ROUNDS: u32 = 32;
/// Fold tests a chart of m members may take: FOLD_TESTS_PER_MEMBER · m + FOLD_TESTS_BASE.
/// Past them the members not yet tested count as folding (are released), so a chart of long
/// slivers or coincident sheets costs linear time; ordinary charts take a few tests per member.
const FOLD_TESTS_PER_MEMBER: usize = 64;
const FOLD_TESTS_BASE: usize = 4096;
/// The fold grid holds at most this many cell entries per member: a grid too fine for long
/// slivers (each spanning many cells) is coarsened until it does.
const FOLD_CELLS_PER_MEMBER: u64 = 16;

/// The weld reports progress every this many vertices.
const WELD_PROGRESS_EVERY: usize = 1 << 14;

const UNASSIGNED: u32 = u32::MAX;
/// Marks triangles a chart is still deciding about.
const PENDING: u32 = u32::MAX - 1;

/// Per-triangle unit normal and area, in `f64`.
struct Geometry {
    normal: Vec<DVec3>,
    area: Vec<f64>,
}

impl Geometry {
    fn new(scene: &Scene) -> Geometry {
        let (normal, area) = scene
            .triangles
            .par_iter()
            .map(|t| {
                let [a, b, c] = t
                    .vertices
                    .map(|v| scene.vertices.position[v as usize].as_dvec3());
                let cross = (b - a).cross(c - a);
                let length = cross.length();
                (cross / length, 0.5 * length)
            })
            .unzip();
        Geometry { normal, area }
    }
}

/// Step 1 - a representative vertex per vertex: the first of those within the tolerance.
fn weld(scene: &Scene, observer: &dyn crate::Observer) -> Vec<u32> {
    let bounds = scene.world_bounds();
    let tolerance = (bounds.size().length() * WELD_TOLERANCE).max(f64::MIN_POSITIVE);
    let cell = 2.0 * tolerance;
    let key = |p: DVec3| {
        let q = (p / cell).floor();
        (q.x as i64, q.y as i64, q.z as i64)
    };
    let positions = &scene.vertices.position;
    let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    let mut rep = Vec::with_capacity(positions.len());
    for (i, p) in positions.iter().enumerate() {
        if i % WELD_PROGRESS_EVERY == WELD_PROGRESS_EVERY - 1 {
            observer.advance(WELD_PROGRESS_EVERY as u64);
        }
        let p = p.as_dvec3();
        let (x, y, z) = key(p);
        // Only cells within the tolerance of the point can hold a match: usually just its own.
        let near = |c: f64, k: i64| {
            let f = c / cell - k as f64;
            (if f * cell < tolerance { -1 } else { 0 })..=(if (1.0 - f) * cell < tolerance {
                1
            } else {
                0
            })
        };
        let mut found = None;
        'search: for dx in near(p.x, x) {
            for dy in near(p.y, y) {
                for dz in near(p.z, z) {
                    if let Some(list) = grid.get(&(x + dx, y + dy, z + dz)) {
                        if let Some(&r) = list.iter().find(|&&r| {
                            (positions[r as usize].as_dvec3() - p).length() <= tolerance
                        }) {
                            found = Some(r);
                            break 'search;
                        }
                    }
                }
            }
        }
        rep.push(found.unwrap_or_else(|| {
            grid.entry((x, y, z)).or_default().push(i as u32);
            i as u32
        }));
    }
    rep
}

/// Step 2 - triangles sharing a welded edge, as CSR lists: all of them on an edge of at most
/// [`FAN_ALL_PAIRS`] triangles, consecutive ones (by index) on a wider fan, so the lists stay
/// linear in the triangles whatever the fans.
struct Adjacency {
    offsets: Vec<u32>,
    neighbours: Vec<u32>,
}

impl Adjacency {
    fn new(scene: &Scene, welded: &[u32]) -> Adjacency {
        let mut edges: Vec<(u64, u32)> = scene
            .triangles
            .par_iter()
            .enumerate()
            .flat_map_iter(|(t, tri)| {
                let r = tri.vertices.map(|v| welded[v as usize]);
                (0..3).filter_map(move |k| {
                    let (a, b) = (r[k], r[(k + 1) % 3]);
                    (a != b).then(|| (((a.min(b) as u64) << 32) | a.max(b) as u64, t as u32))
                })
            })
            .collect();
        edges.par_sort_unstable();
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for group in edges.chunk_by(|a, b| a.0 == b.0) {
            if group.len() <= FAN_ALL_PAIRS {
                for (i, a) in group.iter().enumerate() {
                    for b in &group[i + 1..] {
                        if a.1 != b.1 {
                            pairs.push((a.1, b.1));
                            pairs.push((b.1, a.1));
                        }
                    }
                }
            } else {
                // A wide fan (k coincident copies, or k sheets on one edge) would give k² pairs:
                // a chain in triangle order keeps the fan connected with 2(k − 1).
                for w in group.windows(2) {
                    if w[0].1 != w[1].1 {
                        pairs.push((w[0].1, w[1].1));
                        pairs.push((w[1].1, w[0].1));
                    }
                }
            }
        }
        pairs.par_sort_unstable();
        pairs.dedup();
        let mut offsets = vec![0u32; scene.triangles.len() + 1];
        for &(a, _) in &pairs {
            offsets[a as usize + 1] += 1;
        }
        for i in 0..scene.triangles.len() {
            offsets[i + 1] += offsets[i];
        }
        Adjacency {
            offsets,
            neighbours: pairs.into_iter().map(|(_, b)| b).collect(),
        }
    }

    fn of(&self, t: u32) -> &[u32] {
        &self.neighbours[self.offsets[t as usize] as usize..self.offsets[t as usize + 1] as usize]
    }
}

/// Steps 3 and 4 for one seed: grows, then trims until the chart meets its guarantees.
/// `releases` counts, per triangle, how often step 4 gave it up ([`MAX_RELEASES`]).
#[allow(clippy::too_many_arguments)]
fn grow(
    scene: &Scene,
    geometry: &Geometry,
    adjacency: &Adjacency,
    owner: &mut [u32],
    releases: &mut [u8],
    seed: u32,
    id: u32,
    cos_limit: f64,
) -> Vec<u32> {
    let material = scene.triangles[seed as usize].material;
    let mut members = vec![seed];
    owner[seed as usize] = PENDING;
    let mut direction = geometry.normal[seed as usize] * geometry.area[seed as usize];
    let mut next = 0;
    while next < members.len() {
        let t = members[next];
        next += 1;
        for &n in adjacency.of(t) {
            let ni = n as usize;
            if owner[ni] != UNASSIGNED
                || releases[ni] >= MAX_RELEASES
                || scene.triangles[ni].material != material
            {
                continue;
            }
            let candidate = direction + geometry.normal[ni] * geometry.area[ni];
            if geometry.normal[ni].dot(candidate.normalize()) >= cos_limit {
                direction = candidate;
                owner[ni] = PENDING;
                members.push(n);
            }
        }
    }

    // Step 4 - the final direction may have drifted from early members, and the projection may
    // fold: drop offenders, keep the connected part with the seed, release the rest.
    let mut rounds = 0;
    loop {
        if rounds == MAX_TRIM_ROUNDS {
            for &t in &members {
                owner[t as usize] = UNASSIGNED;
                releases[t as usize] = releases[t as usize].saturating_add(1);
            }
            owner[seed as usize] = PENDING;
            members = vec![seed];
            break;
        }
        rounds += 1;
        let direction = mean_normal(geometry, &members);
        let mut drop: Vec<bool> = members
            .iter()
            .map(|&t| geometry.normal[t as usize].dot(direction) < cos_limit)
            .collect();
        if !drop.iter().any(|&d| d) {
            let overlapping = folds(scene, &members, direction);
            overlapping.into_iter().for_each(|k| drop[k] = true);
        }
        if !drop.iter().any(|&d| d) {
            break;
        }
        let kept: Vec<u32> = members
            .iter()
            .zip(&drop)
            .filter(|(_, d)| !**d)
            .map(|(t, _)| *t)
            .collect();
        for (&t, &d) in members.iter().zip(&drop) {
            if d {
                owner[t as usize] = UNASSIGNED;
            }
        }
        let connected = component(adjacency, owner, &kept, seed);
        for &t in &members {
            owner[t as usize] = UNASSIGNED;
        }
        for &t in &connected {
            owner[t as usize] = PENDING;
        }
        for &t in &members {
            if owner[t as usize] == UNASSIGNED {
                releases[t as usize] = releases[t as usize].saturating_add(1);
            }
        }
        members = connected;
    }
    for &t in &members {
        owner[t as usize] = id;
    }
    members
}

fn mean_normal(geometry: &Geometry, members: &[u32]) -> DVec3 {
    members
        .iter()
        .map(|&t| geometry.normal[t as usize] * geometry.area[t as usize])
        .sum::<DVec3>()
        .normalize()
}

/// The members connected to `seed` (or, if the seed was dropped, to the first kept member)
/// through edges between kept members (those marked `PENDING`).
fn component(adjacency: &Adjacency, owner: &[u32], kept: &[u32], seed: u32) -> Vec<u32> {
    let start = if owner[seed as usize] == PENDING {
        seed
    } else {
        match kept.first() {
            Some(&t) => t,
            None => return vec![seed],
        }
    };
    let mut seen: HashMap<u32, ()> = HashMap::new();
    seen.insert(start, ());
    let mut out = vec![start];
    let mut next = 0;
    while next < out.len() {
        let t = out[next];
        next += 1;
        for &n in adjacency.of(t) {
            if owner[n as usize] == PENDING && seen.insert(n, ()).is_none() {
                out.push(n);
            }
        }
    }
    out
}

/// Positions of members (indices into `members`) whose projection along `direction` overlaps
/// an earlier member's: the later of each overlapping pair.
fn folds(scene: &Scene, members: &[u32], direction: DVec3) -> Vec<usize> {
    let (u, v) = basis(direction);
    let project = |t: u32| {
        scene.triangles[t as usize].vertices.map(|i| {
            let p = scene.vertices.position[i as usize].as_dvec3();
            DVec2::new(p.dot(u), p.dot(v))
        })
    };
    let triangles: Vec<[DVec2; 3]> = members.iter().map(|&t| project(t)).collect();
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for t in &triangles {
        for p in t {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
    }
    let extent = (hi - lo).max_element().max(1e-12);
    // A grid with about one triangle per cell; pairs are tested only within shared cells.
    let mut cells = (triangles.len() as f64).sqrt().ceil().clamp(1.0, 2048.0);
    let range = |t: &[DVec2; 3], cell: f64| {
        let a = t[0].min(t[1]).min(t[2]);
        let b = t[0].max(t[1]).max(t[2]);
        let q = |p: DVec2| ((p - lo) / cell).floor().as_i64vec2();
        (q(a), q(b))
    };
    let entries = |cell: f64| -> u64 {
        triangles
            .iter()
            .map(|t| {
                let (a, b) = range(t, cell);
                (b.x - a.x + 1) as u64 * (b.y - a.y + 1) as u64
            })
            .sum()
    };
    // Long slivers span many cells each: coarsen until the entries are linear in the members.
    let max_entries = FOLD_CELLS_PER_MEMBER * triangles.len() as u64;
    while cells > 1.0 && entries(extent / cells) > max_entries {
        cells = (cells / 2.0).floor().max(1.0);
    }
    let cell = extent / cells;
    let epsilon = extent * 1e-9;
    let mut budget = FOLD_TESTS_PER_MEMBER * triangles.len() + FOLD_TESTS_BASE;
    // A member folds when it overlaps any earlier member in a shared cell. Members are visited
    // in order, each cell listing the earlier ones, and a member's tests stop at its first
    // overlap: k coincident copies cost k tests, not k². Past the budget, the members left
    // count as folding (released to seed later charts), which keeps the guarantee.
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    let mut offending = vec![false; triangles.len()];
    let mut tested_by = vec![usize::MAX; triangles.len()];
    for (k, t) in triangles.iter().enumerate() {
        let (a, b) = range(t, cell);
        'cells: for x in a.x..=b.x {
            for y in a.y..=b.y {
                let list = grid.entry((x, y)).or_default();
                if !offending[k] {
                    for &other in list.iter() {
                        // A pair sharing several cells is tested once.
                        if tested_by[other] == k {
                            continue;
                        }
                        tested_by[other] = k;
                        if budget == 0 {
                            offending[k] = true;
                            break;
                        }
                        budget -= 1;
                        if overlap(&triangles[other], t, epsilon) {
                            offending[k] = true;
                            break;
                        }
                    }
                }
                // A folding member is still an earlier member for later ones; once the budget
                // is spent, every later member folds untested and the lists no longer matter.
                list.push(k);
                if budget == 0 {
                    offending[k] = true;
                    break 'cells;
                }
            }
        }
    }
    offending
        .iter()
        .enumerate()
        .filter(|(_, o)| **o)
        .map(|(k, _)| k)
        .collect()
}

/// Whether two triangles' interiors overlap by more than `epsilon` (separating axis test on the
/// six edge normals; touching neighbours are separated by their shared edge).
fn overlap(a: &[DVec2; 3], b: &[DVec2; 3], epsilon: f64) -> bool {
    for tri in [a, b] {
        for k in 0..3 {
            let e = tri[(k + 1) % 3] - tri[k];
            let axis = DVec2::new(-e.y, e.x);
            let span = |t: &[DVec2; 3]| {
                let d = t.map(|p| p.dot(axis));
                (d[0].min(d[1]).min(d[2]), d[0].max(d[1]).max(d[2]))
            };
            let (a0, a1) = span(a);
            let (b0, b1) = span(b);
            let scale = axis.length();
            if a1 <= b0 + epsilon * scale || b1 <= a0 + epsilon * scale {
                return false;
            }
        }
    }
    true
}

/// Any orthonormal (u, v) with u × v = n.
pub(crate) fn basis(n: DVec3) -> (DVec3, DVec3) {
    let helper = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let u = helper.cross(n).normalize();
    (u, n.cross(u))
}

/// Step 5 - the projection whose axes give the smallest bounding rectangle, origin at its corner.
fn fit_plane(scene: &Scene, geometry: &Geometry, members: &[u32]) -> (Projection, Rect) {
    let normal = mean_normal(geometry, members);
    let (u0, v0) = basis(normal);
    let mut points: Vec<DVec2> = members
        .iter()
        .flat_map(|&t| scene.triangles[t as usize].vertices)
        .map(|i| {
            let p = scene.vertices.position[i as usize].as_dvec3();
            DVec2::new(p.dot(u0), p.dot(v0))
        })
        .collect();
    let hull = convex_hull(&mut points);
    let angle = min_area_angle(&hull);
    let (c, s) = (angle.cos(), angle.sin());
    let u = u0 * c + v0 * s;
    let v = normal.cross(u);
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for p in &hull {
        let q = DVec2::new(p.x * c + p.y * s, -p.x * s + p.y * c);
        lo = lo.min(q);
        hi = hi.max(q);
    }
    // The plane passes through the members' mean height along the normal.
    let height = members
        .iter()
        .flat_map(|&t| scene.triangles[t as usize].vertices)
        .map(|i| scene.vertices.position[i as usize].as_dvec3().dot(normal))
        .sum::<f64>()
        / (3 * members.len()) as f64;
    let origin = u * lo.x + v * lo.y + normal * height;
    let projection = Projection {
        origin,
        u,
        v,
        normal,
    };
    (
        projection,
        Rect {
            min: DVec2::ZERO,
            max: hi - lo,
        },
    )
}

/// Andrew's monotone chain; counter-clockwise, without collinear points.
pub(crate) fn convex_hull(points: &mut [DVec2]) -> Vec<DVec2> {
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    if points.len() < 3 {
        return points.to_vec();
    }
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<DVec2> = Vec::with_capacity(points.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec2>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// The rotation (radians) of the plane axes that minimises the hull's bounding rectangle: one of
/// the rectangle's sides lies along a hull edge (Freeman & Shapira 1975).
pub(crate) fn min_area_angle(hull: &[DVec2]) -> f64 {
    let mut best = (f64::INFINITY, 0.0);
    for k in 0..hull.len() {
        let e = hull[(k + 1) % hull.len()] - hull[k];
        if e.length_squared() == 0.0 {
            continue;
        }
        let angle = e.y.atan2(e.x);
        let (c, s) = (angle.cos(), angle.sin());
        let mut lo = DVec2::splat(f64::INFINITY);
        let mut hi = DVec2::splat(f64::NEG_INFINITY);
        for p in hull {
            let q = DVec2::new(p.x * c + p.y * s, -p.x * s + p.y * c);
            lo = lo.min(q);
            hi = hi.max(q);
        }
        let area = (hi - lo).x * (hi - lo).y;
        if area < best.0 - 1e-12 * area.abs() {
            best = (area, angle);
        }
    }
    best.1
}

/// Cuts a chart into a grid of tiles whose textures have at most `max_side` texels per side at
/// `texel_m` metres per texel. Tiles keep the chart's projection; their ids are placeholders
/// (the caller numbers the final chart list) and their `source` is the chart's.
pub fn tile(scene: &Scene, chart: &Chart, texel_m: f64, max_side: u32) -> Vec<Chart> {
    let size = chart.rect.size();
    let side = max_side as f64 * texel_m;
    let (nx, ny) = (
        (size.x / side).ceil().max(1.0) as u32,
        (size.y / side).ceil().max(1.0) as u32,
    );
    let projected = projected(scene, chart);
    let mut tiles = Vec::with_capacity((nx * ny) as usize);
    for j in 0..ny {
        for i in 0..nx {
            let min = chart.rect.min + DVec2::new(i as f64 * side, j as f64 * side);
            let rect = Rect {
                min,
                max: (min + DVec2::splat(side)).min(chart.rect.max),
            };
            let mut triangles = Vec::new();
            let mut uvs = Vec::new();
            let mut area = 0.0;
            for (&t, p) in chart.triangles.iter().zip(&projected) {
                let clipped = clip_to_rect(p, &rect);
                if clipped.len() >= 3 {
                    let plane_area = polygon_area(&clipped);
                    if plane_area > 0.0 {
                        area += if chart.uvs.is_some() {
                            // Coordinates linear per triangle: the clipped share of its area.
                            triangle_area(scene, t) * plane_area / polygon_area(p)
                        } else {
                            let cos = triangle_normal(scene, t).dot(chart.projection.normal);
                            plane_area / cos
                        };
                        triangles.push(t);
                        uvs.push(*p);
                    }
                }
            }
            if !triangles.is_empty() {
                tiles.push(Chart {
                    id: chart.id,
                    material: chart.material,
                    triangles,
                    projection: chart.projection,
                    rect,
                    area,
                    source: chart.source,
                    tile: Some((i, j)),
                    uvs: chart.uvs.is_some().then_some(uvs),
                });
            }
        }
    }
    tiles
}

/// How many stage-1 charts of a chart list were cut into tiles.
pub fn tiled_count(charts: &[Chart]) -> usize {
    let mut sources: Vec<u32> = charts
        .iter()
        .filter(|c| c.tile.is_some())
        .map(|c| c.source.0)
        .collect();
    sources.sort_unstable();
    sources.dedup();
    sources.len()
}

/// Surface area of a scene triangle, m².
pub(crate) fn triangle_area(scene: &Scene, t: u32) -> f64 {
    let [a, b, c] = scene.triangles[t as usize]
        .vertices
        .map(|v| scene.vertices.position[v as usize].as_dvec3());
    0.5 * (b - a).cross(c - a).length()
}

fn triangle_normal(scene: &Scene, t: u32) -> DVec3 {
    let [a, b, c] = scene.triangles[t as usize]
        .vertices
        .map(|v| scene.vertices.position[v as usize].as_dvec3());
    (b - a).cross(c - a).normalize()
}

/// The part of a counter-clockwise polygon inside a rectangle (Sutherland–Hodgman), as a
/// counter-clockwise polygon; fewer than three points when nothing is inside.
pub fn clip_to_rect(polygon: &[DVec2], rect: &Rect) -> Vec<DVec2> {
    let mut out: Vec<DVec2> = polygon.to_vec();
    // Each boundary as (axis, bound, keep-below).
    for (axis, bound, below) in [
        (0, rect.min.x, false),
        (0, rect.max.x, true),
        (1, rect.min.y, false),
        (1, rect.max.y, true),
    ] {
        let input = std::mem::take(&mut out);
        let inside = |p: &DVec2| {
            if below {
                p[axis] <= bound
            } else {
                p[axis] >= bound
            }
        };
        for k in 0..input.len() {
            let (a, b) = (input[k], input[(k + 1) % input.len()]);
            if inside(&a) {
                out.push(a);
            }
            if inside(&a) != inside(&b) {
                let t = (bound - a[axis]) / (b[axis] - a[axis]);
                out.push(a + (b - a) * t);
            }
        }
        if out.is_empty() {
            break;
        }
    }
    out
}

/// Signed area of a polygon (positive when counter-clockwise).
pub(crate) fn polygon_area(polygon: &[DVec2]) -> f64 {
    let n = polygon.len();
    0.5 * (0..n)
        .map(|k| polygon[k].perp_dot(polygon[(k + 1) % n]))
        .sum::<f64>()
}

/// Per-vertex chart coordinates of a chart's triangles (plane coordinates, or [`Chart::uvs`]),
/// for stages that rasterise them.
pub fn projected(scene: &Scene, chart: &Chart) -> Vec<[DVec2; 3]> {
    if let Some(uvs) = &chart.uvs {
        return uvs.clone();
    }
    chart
        .triangles
        .iter()
        .map(|&t| {
            scene.triangles[t as usize].vertices.map(|v| {
                chart
                    .projection
                    .plane(scene.vertices.position[v as usize].as_dvec3())
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn scene(positions: &[DVec3], triangles: &[[u32; 3]]) -> Scene {
        Scene::from_triangles(positions, triangles, &vec![Vec3::ONE; positions.len()])
    }

    /// A grid of n × n quads over the unit square in the XZ plane, facing +Y.
    fn grid(n: u32, welded: bool) -> Scene {
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        let p = |i: u32, j: u32| DVec3::new(i as f64 / n as f64, 0.0, -(j as f64) / n as f64);
        if welded {
            for j in 0..=n {
                for i in 0..=n {
                    positions.push(p(i, j));
                }
            }
            let id = |i: u32, j: u32| j * (n + 1) + i;
            for j in 0..n {
                for i in 0..n {
                    triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                    triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
                }
            }
        } else {
            for j in 0..n {
                for i in 0..n {
                    for corners in [
                        [p(i, j), p(i + 1, j), p(i + 1, j + 1)],
                        [p(i, j), p(i + 1, j + 1), p(i, j + 1)],
                    ] {
                        let base = positions.len() as u32;
                        positions.extend(corners);
                        triangles.push([base, base + 1, base + 2]);
                    }
                }
            }
        }
        scene(&positions, &triangles)
    }

    fn assert_within_angle(scene: &Scene, charts: &[Chart], degrees: f64) {
        let geometry = Geometry::new(scene);
        let cos = degrees.to_radians().cos();
        for c in charts {
            for &t in &c.triangles {
                let d = geometry.normal[t as usize].dot(c.projection.normal);
                assert!(
                    d >= cos - 1e-12,
                    "chart {:?}: member at {:.2}°",
                    c.id,
                    d.acos().to_degrees()
                );
            }
        }
    }

    fn assert_no_folds(scene: &Scene, charts: &[Chart]) {
        for c in charts {
            let p = projected(scene, c);
            for i in 0..p.len() {
                for j in i + 1..p.len() {
                    assert!(!overlap(&p[i], &p[j], 1e-9), "chart {:?} folds", c.id);
                }
            }
        }
    }

    #[test]
    fn tiles_cover_the_chart_exactly() {
        // A 1 × 1 m chart at 1 cm per texel, at most 30 texels per tile: 4 × 4 tiles.
        let s = grid(3, true);
        let chart = &build(&s, &ChartSettings::default(), &crate::Quiet)[0];
        let tiles = tile(&s, chart, 0.01, 30);
        assert_eq!(tiles.len(), 16);
        let area: f64 = tiles.iter().map(|t| t.area).sum();
        assert!((area - 1.0).abs() < 1e-9, "{area}");
        for t in &tiles {
            let size = t.rect.size();
            assert!(size.x <= 0.3 + 1e-12 && size.y <= 0.3 + 1e-12);
            assert_eq!(t.source, chart.id);
        }
        // Every triangle lies in at least one tile.
        let mut seen: Vec<u32> = tiles
            .iter()
            .flat_map(|t| t.triangles.iter().copied())
            .collect();
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), chart.triangles.len());
    }

    #[test]
    fn clipping_a_triangle_to_a_rectangle() {
        let tri = [DVec2::ZERO, DVec2::new(2.0, 0.0), DVec2::new(0.0, 2.0)];
        let rect = Rect {
            min: DVec2::ZERO,
            max: DVec2::ONE,
        };
        // The unit square minus nothing: the triangle covers all of it but the corner beyond x+y=2.
        assert!((polygon_area(&clip_to_rect(&tri, &rect)) - 1.0).abs() < 1e-12);
        let away = Rect {
            min: DVec2::new(1.5, 1.5),
            max: DVec2::new(3.0, 3.0),
        };
        assert!(clip_to_rect(&tri, &away).len() < 3);
        let half = Rect {
            min: DVec2::new(0.0, 0.0),
            max: DVec2::new(1.0, 3.0),
        };
        assert!((polygon_area(&clip_to_rect(&tri, &half)) - 1.5).abs() < 1e-12);
    }

    #[test]
    fn a_planar_quad_is_one_chart() {
        let s = grid(4, true);
        let charts = build(&s, &ChartSettings::default(), &crate::Quiet);
        assert_eq!(charts.len(), 1);
        assert_eq!(charts[0].triangles.len(), 32);
        assert!((charts[0].area - 1.0).abs() < 1e-6);
        assert!((charts[0].projection.normal - DVec3::Y).length() < 1e-9);
        // The smallest bounding rectangle of a unit square is the square.
        assert!((charts[0].rect.size() - DVec2::ONE).abs().max_element() < 1e-6);
    }

    #[test]
    fn unwelded_input_gives_the_same_charts() {
        let welded = build(&grid(4, true), &ChartSettings::default(), &crate::Quiet);
        let unwelded = build(&grid(4, false), &ChartSettings::default(), &crate::Quiet);
        assert_eq!(unwelded.len(), welded.len());
        let mut a: Vec<u32> = welded[0].triangles.clone();
        let mut b: Vec<u32> = unwelded[0].triangles.clone();
        a.sort();
        b.sort();
        assert_eq!(a, b);
    }

    #[test]
    fn a_cube_is_six_charts() {
        let corners: Vec<DVec3> = (0..8)
            .map(|i| DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
            .collect();
        let faces = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let triangles: Vec<[u32; 3]> = faces
            .iter()
            .flat_map(|f| [[f[0], f[1], f[2]], [f[0], f[2], f[3]]])
            .collect();
        let s = scene(&corners, &triangles);
        let charts = build(&s, &ChartSettings::default(), &crate::Quiet);
        assert_eq!(charts.len(), 6);
        for c in &charts {
            assert_eq!(c.triangles.len(), 2);
            assert!((c.area - 1.0).abs() < 1e-9);
        }
        assert_within_angle(&s, &charts, 45.0);
    }

    #[test]
    fn sphere_charts_keep_their_members_within_the_angle() {
        let (rings, segments) = (16u32, 32u32);
        let mut positions = vec![DVec3::Y, -DVec3::Y];
        for r in 1..rings {
            let phi = std::f64::consts::PI * r as f64 / rings as f64;
            for s in 0..segments {
                let theta = 2.0 * std::f64::consts::PI * s as f64 / segments as f64;
                positions.push(DVec3::new(
                    phi.sin() * theta.cos(),
                    phi.cos(),
                    -phi.sin() * theta.sin(),
                ));
            }
        }
        let id = |r: u32, s: u32| 2 + (r - 1) * segments + s % segments;
        let mut triangles = Vec::new();
        for s in 0..segments {
            triangles.push([0, id(1, s), id(1, s + 1)]);
            triangles.push([1, id(rings - 1, s + 1), id(rings - 1, s)]);
            for r in 1..rings - 1 {
                triangles.push([id(r, s), id(r + 1, s), id(r + 1, s + 1)]);
                triangles.push([id(r, s), id(r + 1, s + 1), id(r, s + 1)]);
            }
        }
        let s = scene(&positions, &triangles);
        for angle in [45.0, 30.0, 60.0] {
            let charts = build(
                &s,
                &ChartSettings {
                    normal_angle_deg: angle,
                    ..Default::default()
                },
                &crate::Quiet,
            );
            assert_within_angle(&s, &charts, angle);
            assert_no_folds(&s, &charts);
            let members: usize = charts.iter().map(|c| c.triangles.len()).sum();
            assert_eq!(
                members,
                triangles.len(),
                "every triangle in exactly one chart"
            );
            // A sphere needs several charts, but far fewer than triangles.
            assert!(
                charts.len() >= 4 && charts.len() < triangles.len() / 8,
                "{} charts at {angle}°",
                charts.len()
            );
        }
    }

    /// A helicoid ribbon (a spiral ramp) rises gently, so every normal is within a few degrees
    /// of vertical, yet after one turn its projection overlaps itself: it must be split.
    #[test]
    fn a_folded_strip_is_split() {
        let (steps, turns) = (90u32, 1.5);
        let mut positions = Vec::new();
        for k in 0..=steps {
            let a = 2.0 * std::f64::consts::PI * turns * k as f64 / steps as f64;
            let h = 0.3 * a / (2.0 * std::f64::consts::PI);
            positions.push(DVec3::new(a.cos(), h, -a.sin()));
            positions.push(DVec3::new(2.0 * a.cos(), h, -2.0 * a.sin()));
        }
        let mut triangles = Vec::new();
        for k in 0..steps {
            let (i0, o0, i1, o1) = (2 * k, 2 * k + 1, 2 * k + 2, 2 * k + 3);
            triangles.push([i0, o0, o1]);
            triangles.push([i0, o1, i1]);
        }
        let s = scene(&positions, &triangles);
        let geometry = Geometry::new(&s);
        assert!(
            geometry.normal.iter().all(|n| n.y > 0.9),
            "the ramp is gentle"
        );
        let charts = build(&s, &ChartSettings::default(), &crate::Quiet);
        assert!(charts.len() >= 2, "{} chart(s)", charts.len());
        assert_no_folds(&s, &charts);
        assert_within_angle(&s, &charts, 45.0);
    }

    /// Every triangle in exactly one chart.
    fn assert_partition(scene: &Scene, charts: &[Chart]) {
        let mut seen = vec![0u32; scene.triangles.len()];
        for c in charts {
            for &t in &c.triangles {
                seen[t as usize] += 1;
            }
        }
        assert!(seen.iter().all(|&n| n == 1));
    }

    /// k triangles on one edge, third corners along a line in their common plane: each
    /// overlaps every other.
    fn coplanar_fan(k: u32) -> Scene {
        let mut positions = vec![DVec3::ZERO, DVec3::Z];
        let mut triangles = Vec::new();
        for i in 0..k {
            positions.push(DVec3::new(1.0 + i as f64 * 1e-3, 0.0, 0.5));
            triangles.push([0, 1, 2 + i]);
        }
        scene(&positions, &triangles)
    }

    #[test]
    fn a_wide_fan_connects_consecutive_triangles_only() {
        let s = coplanar_fan(1000);
        let welded = weld(&s, &crate::Quiet);
        let adjacency = Adjacency::new(&s, &welded);
        // A chain: 2 (k − 1) entries, not k (k − 1).
        assert_eq!(adjacency.neighbours.len(), 2 * 999);
        assert_eq!(adjacency.of(500), &[499, 501]);
        // A narrow one keeps every pair.
        let s = coplanar_fan(FAN_ALL_PAIRS as u32);
        let adjacency = Adjacency::new(&s, &weld(&s, &crate::Quiet));
        let k = FAN_ALL_PAIRS;
        assert_eq!(adjacency.neighbours.len(), k * (k - 1));
    }

    #[test]
    fn coincident_copies_take_linear_fold_tests() {
        // Copy 0 is tested by nobody, every later copy stops at its first test (against copy
        // 0, the first entry of the shared cell): k − 1 tests, not k²/2.
        let k = 5000u32;
        let positions = [DVec3::ZERO, DVec3::X, DVec3::Z];
        let s = scene(&positions, &vec![[0, 2, 1]; k as usize]);
        let members: Vec<u32> = (0..k).collect();
        let folding = folds(&s, &members, DVec3::Y);
        assert_eq!(folding, (1..k as usize).collect::<Vec<_>>());
    }

    #[test]
    fn stacked_copies_and_fans_give_valid_charts_quickly() {
        let start = std::time::Instant::now();
        let positions = [DVec3::ZERO, DVec3::X, DVec3::Z];
        let copies = scene(&positions, &vec![[0, 2, 1]; 20_000]);
        let charts = build(&copies, &ChartSettings::default(), &crate::Quiet);
        // No two copies may share a chart: one chart each.
        assert_eq!(charts.len(), 20_000);
        assert_partition(&copies, &charts);
        let fan = coplanar_fan(5000);
        let charts = build(&fan, &ChartSettings::default(), &crate::Quiet);
        assert_partition(&fan, &charts);
        assert_no_folds(&fan, &charts);
        // Quadratic work (the behaviour before the bounds) took minutes at these sizes.
        assert!(
            start.elapsed().as_secs_f64() < 20.0,
            "{:?}",
            start.elapsed()
        );
    }

    #[test]
    fn slivers_spanning_the_chart_keep_the_fold_grid_small() {
        // Long thin parallel slivers across the whole chart, none overlapping: each spans
        // √n cells of the finest grid, which is coarsened; the result is still fold-free and
        // keeps every sliver (their tests fit the budget).
        let n = 400u32;
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for i in 0..n {
            let z = i as f64 * 1e-3;
            let b = positions.len() as u32;
            positions.extend([
                DVec3::new(0.0, 0.0, z),
                DVec3::new(1.0, 0.0, z + 0.9e-3),
                DVec3::new(1.0, 0.0, z),
            ]);
            triangles.push([b, b + 1, b + 2]);
        }
        let s = scene(&positions, &triangles);
        let members: Vec<u32> = (0..n).collect();
        assert!(folds(&s, &members, DVec3::Y).is_empty());
    }
}
