//! A coarser output mesh: the image now comes from the texture, not from the vertices, so the
//! written mesh can be far coarser than the input — the paper's main saving in triangles.
//!
//! All parts are simplified together by meshoptimizer, as one index buffer over one vertex
//! buffer. Each chart has its own vertices (see [`crate::output`]), so chart borders are
//! attribute seams: vertices with equal positions and different identities. meshoptimizer only
//! collapses a seam vertex along its seam, together with its twin on the other side, so both
//! sides of a border stay identical — no cracks, no T-junctions. It pairs them by exact position,
//! while the same point of two input meshes (a floor and a wall, each with its own transform)
//! may come out a few f32 steps apart: such positions are welded first ([`weld`]), else each
//! side of that border is simplified on its own and they part (on the room, 27 m of open edges
//! where the input is closed). Where the input has T-junctions (a point of one mesh on an edge
//! of another, [`close_t_junctions`]) the edge is cut at the point first, so that those
//! borders are seams too. The error limit is absolute, in
//! metres. Vertices are only removed, never moved, so every remaining vertex keeps the atlas UV
//! its chart's projection gave it, and the texture maps exactly.
//!
//! xatlas charts ([`crate::charts::Chart::uvs`]) are linear in position per input triangle
//! only, so a coarser triangle's linear UVs show the texture a little off where the
//! parametrisation bends. There the chart coordinates (metres, from the written UVs) are
//! attributes of the simplification, weighted [`CHART_COORD_WEIGHT`] times positions: a collapse
//! must keep the surface within the error limit and the point the texture shows on it within
//! that share of it.

use std::collections::{BTreeMap, HashMap};

use glam::{DVec2, Vec3};
use rayon::prelude::*;

use crate::charts::{Chart, ChartId};
use crate::layout::Layout;
use crate::output::OutputMesh;
use crate::raster::plane_of_atlas_uv;

/// Per vertex of the joined buffer (`positions`, the parts' in order): whether it is locked,
/// as the vertex of a `kept` chart or at the same point as one.
fn locks(mesh: &OutputMesh, positions: &[[f32; 3]], kept: &[bool]) -> Vec<bool> {
    if !kept.iter().any(|&k| k) {
        return vec![false; positions.len()];
    }
    let key = |p: &[f32; 3]| p.map(f32::to_bits);
    let mut points = std::collections::HashSet::new();
    let mut base = 0;
    for part in &mesh.parts {
        for (t, chart) in part.triangles.iter().zip(&part.triangle_charts) {
            if kept.get(chart.0 as usize).copied().unwrap_or(false) {
                points.extend(t.iter().map(|&v| key(&positions[base + v as usize])));
            }
        }
        base += part.positions.len();
    }
    positions.iter().map(|p| points.contains(&key(p))).collect()
}

/// How much more a shift of the texture on the surface weighs than a geometric deviation (xatlas
/// charts). Measured on `samples/gallery.glb` at 1 × 2048, simplified at 1 mm, against 43.4 dB
/// unsimplified: weight 1: 40.0 dB, 66,107 triangles; 4: 41.8 dB, 66,686; 16: 42.6 dB, 70,687.
pub const CHART_COORD_WEIGHT: f32 = 16.0;

/// Simplifies the mesh in place; `max_error_m` is the largest geometric deviation allowed (0
/// leaves the mesh as it is). `placing` (the charts, their layout and its padding) lets xatlas
/// charts keep their texture in place (see above); `None` simplifies by geometry alone. The
/// charts `kept` marks (by [`ChartId`]; an empty slice marks none) keep every vertex, and so
/// does every vertex at the same point as one of theirs, so their borders stay closed.
pub fn simplify(
    mesh: &mut OutputMesh,
    max_error_m: f64,
    placing: Option<(&[Chart], &Layout, u32)>,
    kept: &[bool],
) {
    if max_error_m <= 0.0 || mesh.parts.is_empty() {
        return;
    }
    // Step 1 - one point where the input has one: positions a few f32 steps apart welded (in
    // the parts, so the writers write one point), T-junctions closed; then one vertex and
    // index buffer over all parts.
    let tol = weld_parts(mesh);
    close_t_junctions(mesh, tol);
    let mut positions: Vec<[f32; 3]> = Vec::new();
    let mut indices: Vec<u32> = Vec::new();
    let mut first_vertex = Vec::with_capacity(mesh.parts.len() + 1);
    for part in &mesh.parts {
        let base = positions.len() as u32;
        first_vertex.push(base);
        positions.extend(part.positions.iter().map(|p| p.to_array()));
        indices.extend(part.triangles.iter().flatten().map(|&i| i + base));
    }
    first_vertex.push(positions.len() as u32);
    let vertex_lock = locks(mesh, &positions, kept);

    // Step 2 - simplify as far as the error allows.
    let adapter = meshopt::VertexDataAdapter::new(meshopt::typed_to_bytes(&positions), 12, 0)
        .expect("12-byte positions at offset 0 make a valid adapter");
    let coords = placing
        .filter(|(charts, _, _)| charts.iter().any(|c| c.uvs.is_some()))
        .map(|(charts, layout, padding)| chart_coords(mesh, charts, layout, padding));
    let kept = match coords {
        None => meshopt::simplify_with_locks(
            &indices,
            &adapter,
            &vertex_lock,
            0,
            max_error_m as f32,
            meshopt::SimplifyOptions::ErrorAbsolute,
            None,
        ),
        Some(coords) => {
            // meshoptimizer measures positions in its unit cube, attributes as given.
            let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
            for p in &positions {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f32::max).max(1e-9);
            meshopt::simplify_with_attributes_and_locks(
                &indices,
                &adapter,
                &coords,
                &[CHART_COORD_WEIGHT / extent; 2],
                2 * std::mem::size_of::<f32>(),
                &vertex_lock,
                0,
                max_error_m as f32,
                meshopt::SimplifyOptions::ErrorAbsolute,
                None,
            )
        }
    };

    // Step 3 - back into parts (a triangle's vertices all lie in its part's range), keeping
    // only the vertices still used. A vertex belongs to one chart (charts have their own
    // vertices, and a collapse joins two vertices of one edge), so a new triangle's chart is
    // its first vertex's.
    let part_of = |v: u32| first_vertex.partition_point(|&f| f <= v) - 1;
    let mut triangles: Vec<Vec<[u32; 3]>> = vec![Vec::new(); mesh.parts.len()];
    for t in kept.chunks_exact(3) {
        let p = part_of(t[0]);
        let base = first_vertex[p];
        triangles[p].push([t[0] - base, t[1] - base, t[2] - base]);
    }
    for (part, triangles) in mesh.parts.iter_mut().zip(triangles) {
        let mut vertex_chart = vec![ChartId(u32::MAX); part.positions.len()];
        for (t, &chart) in part.triangles.iter().zip(&part.triangle_charts) {
            t.iter().for_each(|&v| vertex_chart[v as usize] = chart);
        }
        part.triangle_charts = triangles
            .iter()
            .map(|t| {
                debug_assert!(t
                    .iter()
                    .all(|&v| vertex_chart[v as usize] == vertex_chart[t[0] as usize]));
                vertex_chart[t[0] as usize]
            })
            .collect();
        let mut remap = vec![u32::MAX; part.positions.len()];
        let (mut positions, mut uvs, mut source_uvs) = (Vec::new(), Vec::new(), Vec::new());
        part.triangles = triangles
            .into_iter()
            .map(|t| {
                t.map(|v| {
                    if remap[v as usize] == u32::MAX {
                        remap[v as usize] = positions.len() as u32;
                        positions.push(part.positions[v as usize]);
                        uvs.push(part.uvs[v as usize]);
                        if let Some(s) = part.source_uvs.get(v as usize) {
                            source_uvs.push(*s);
                        }
                    }
                    remap[v as usize]
                })
            })
            .collect();
        part.positions = positions;
        part.uvs = uvs;
        part.source_uvs = source_uvs;
    }
    mesh.parts.retain(|p| !p.triangles.is_empty());
}

/// [`weld`] over all parts' positions, written back into the parts; returns the tolerance.
fn weld_parts(mesh: &mut OutputMesh) -> f32 {
    let mut positions: Vec<[f32; 3]> = mesh
        .parts
        .iter()
        .flat_map(|p| p.positions.iter().map(|q| q.to_array()))
        .collect();
    let tol = tolerance(&positions);
    if weld(&mut positions, tol) > 0 {
        let mut welded = positions.into_iter();
        for q in mesh.parts.iter_mut().flat_map(|p| p.positions.iter_mut()) {
            *q = Vec3::from_array(welded.next().expect("one position per vertex"));
        }
    }
    tol
}

/// How close two positions must be to be one point: 4 f32 steps of the largest coordinate
/// (`max |c| × 2^-21`), and at least 1 µm — far below any feature a bake keeps, far above the
/// rounding of one point through two transforms.
fn tolerance(positions: &[[f32; 3]]) -> f32 {
    let largest = positions.iter().flatten().fold(0f32, |m, c| m.max(c.abs()));
    (largest * 2f32.powi(-21)).max(1e-6)
}

/// Moves every position within `tol` (per axis) of an earlier one onto it, so that
/// meshoptimizer sees one point (module documentation); returns how many moved.
fn weld(positions: &mut [[f32; 3]], tol: f32) -> usize {
    let cell_size = 8.0 * tol;
    // Per cell its first point, then each point's next in its cell (u32::MAX ends).
    let mut first: HashMap<[i64; 3], u32> = HashMap::new();
    let mut next = vec![u32::MAX; positions.len()];
    let mut moved = 0;
    for i in 0..positions.len() {
        let p = positions[i];
        let cell = p.map(|c| (c / cell_size).floor() as i64);
        let range = |k: usize| {
            let offset = p[k] - cell[k] as f32 * cell_size;
            let lo = if offset <= tol { -1 } else { 0 };
            let hi = if offset >= cell_size - tol { 1 } else { 0 };
            lo..=hi
        };
        let near = |q: &[f32; 3]| (0..3).all(|k| (q[k] - p[k]).abs() <= tol);
        let mut found = None;
        'search: for dx in range(0) {
            for dy in range(1) {
                for dz in range(2) {
                    let key = [cell[0] + dx, cell[1] + dy, cell[2] + dz];
                    let mut r = first.get(&key).copied().unwrap_or(u32::MAX);
                    while r != u32::MAX {
                        if near(&positions[r as usize]) {
                            found = Some(r);
                            break 'search;
                        }
                        r = next[r as usize];
                    }
                }
            }
        }
        match found {
            Some(r) => {
                // By bits: meshoptimizer tells -0.0 from 0.0.
                if positions[r as usize].map(f32::to_bits) != p.map(f32::to_bits) {
                    positions[i] = positions[r as usize];
                    moved += 1;
                }
            }
            None => {
                if let Some(head) = first.insert(cell, i as u32) {
                    next[i] = head;
                }
            }
        }
    }
    moved
}

/// Longest walk along one open edge, in grid cells: a longer edge is left as it is, so that no
/// file makes this step unbounded.
const MAX_EDGE_CELLS: usize = 4096;

/// Splits every triangle edge that has another chart's point on it (a T-junction: the input's
/// ceiling meshed apart from its walls, a wall's top edge passing ceiling vertices) at those
/// points, so that both sides share them and meshoptimizer keeps the border closed, where a
/// viewer would show a dotted crack. Only open edges (one triangle, in position space) can have
/// one. The new vertices take the point's position exactly and their chart's coordinates along
/// the edge (linear there for every chart). Returns how many were inserted.
fn close_t_junctions(mesh: &mut OutputMesh, tol: f32) -> usize {
    // A chart's own edges pair up inside it, by vertex: only the rest, its border edges, can
    // be open, and they are few, so the memory of this step follows the charts' perimeters.
    // (A chart's triangles come in one run per part; were one in two runs, the edges between
    // them would pair up below, by position.)
    let mut border: Vec<(u32, u32)> = Vec::new(); // (triangle, part << 2 | side)
    let mut inside: HashMap<(u32, u32), u32> = HashMap::new();
    for (p, part) in mesh.parts.iter().enumerate() {
        let mut start = 0;
        while start < part.triangles.len() {
            let chart = part.triangle_charts[start];
            let mut end = start + 1;
            while end < part.triangles.len() && part.triangle_charts[end] == chart {
                end += 1;
            }
            inside.clear();
            for t in start..end {
                let tri = part.triangles[t];
                for k in 0..3 {
                    let (a, b) = (tri[k], tri[(k + 1) % 3]);
                    *inside.entry((a.min(b), a.max(b))).or_default() += 1;
                }
            }
            for t in start..end {
                let tri = part.triangles[t];
                for k in 0..3 {
                    let (a, b) = (tri[k], tri[(k + 1) % 3]);
                    if inside[&(a.min(b), a.max(b))] == 1 {
                        border.push((t as u32, (p as u32) << 2 | k as u32));
                    }
                }
            }
            start = end;
        }
    }
    drop(inside);
    // The border edges' ends as points, by exact position.
    let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
    let mut points: Vec<Vec3> = Vec::new();
    let mut point = |p: Vec3| {
        *ids.entry(p.to_array().map(f32::to_bits))
            .or_insert_with(|| {
                points.push(p);
                (points.len() - 1) as u32
            })
    };
    let mut edges: Vec<(u64, u32, u32, u32, u32)> = border
        .iter()
        .map(|&(t, pk)| {
            let part = &mesh.parts[(pk >> 2) as usize];
            let tri = part.triangles[t as usize];
            let k = (pk & 3) as usize;
            let a = point(part.positions[tri[k] as usize]);
            let b = point(part.positions[tri[(k + 1) % 3] as usize]);
            ((a.min(b) as u64) << 32 | a.max(b) as u64, t, pk, a, b)
        })
        .collect();
    drop((border, ids));
    // A border edge alone under its two points (undirected) is open: (triangle, part << 2 |
    // side, first point, second point along the triangle's side).
    edges.par_sort_unstable_by_key(|e| e.0);
    let mut open = Vec::new();
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 {
            j += 1;
        }
        if j == i + 1 {
            let (_, t, pk, a, b) = edges[i];
            open.push((t, pk, a, b));
        }
        i = j;
    }
    drop(edges);
    if open.is_empty() {
        return 0;
    }
    // The open edges' points in a grid of cells as long as the median open edge.
    let mut lengths: Vec<f32> = open
        .iter()
        .map(|&(_, _, a, b)| (points[b as usize] - points[a as usize]).length())
        .collect();
    let middle = lengths.len() / 2;
    let h = lengths
        .select_nth_unstable_by(middle, f32::total_cmp)
        .1
        .max(8.0 * tol);
    let cell_of = |p: Vec3| (p / h).floor().to_array().map(|c| c as i64);
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let mut on_open: Vec<u32> = open.iter().flat_map(|&(_, _, a, b)| [a, b]).collect();
    on_open.sort_unstable();
    on_open.dedup();
    for &q in &on_open {
        grid.entry(cell_of(points[q as usize])).or_default().push(q);
    }
    // Per open edge, the points strictly inside it with where they are along it (0 at its
    // first end, 1 at its second), in order.
    let mut splits: HashMap<(u32, u32), Cuts> = HashMap::new();
    let mut inserted = 0;
    let mut cells: Vec<[i64; 3]> = Vec::new();
    for &(triangle, pk, a, b) in &open {
        let (pa, pb) = (points[a as usize], points[b as usize]);
        let ab = pb - pa;
        let length = ab.length();
        let steps = (2.0 * length / h).ceil() as usize;
        if length <= 2.0 * tol || steps > MAX_EDGE_CELLS {
            continue;
        }
        cells.clear();
        for s in 0..=steps {
            let c = cell_of(pa + ab * (s as f32 / steps as f32));
            for d in 0..27i64 {
                cells.push([c[0] + d % 3 - 1, c[1] + d / 3 % 3 - 1, c[2] + d / 9 - 1]);
            }
        }
        cells.sort_unstable();
        cells.dedup();
        let mut found: Vec<(f32, u32)> = Vec::new();
        for q in cells.iter().filter_map(|c| grid.get(c)).flatten() {
            if *q == a || *q == b {
                continue;
            }
            let d = points[*q as usize] - pa;
            let t = d.dot(ab) / (length * length);
            if t * length > tol && (1.0 - t) * length > tol && (d - ab * t).length() <= tol {
                found.push((t, *q));
            }
        }
        if found.is_empty() {
            continue;
        }
        found.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        found.dedup_by_key(|f| f.1);
        inserted += found.len();
        splits.entry((pk >> 2, triangle)).or_default()[(pk & 3) as usize] = found;
    }
    // Each split triangle's new vertices, then the triangle cut at them.
    for ((p, t), sides) in splits.into_iter().collect::<BTreeMap<_, _>>() {
        let part = &mut mesh.parts[p as usize];
        let tri = part.triangles[t as usize];
        let mut pending: [Vec<u32>; 3] = Default::default();
        for k in 0..3 {
            // The side runs from the open edge's first point to its second, so `s` is along it.
            let (a, b) = (tri[k] as usize, tri[(k + 1) % 3] as usize);
            for &(s, q) in &sides[k] {
                part.positions.push(points[q as usize]);
                part.uvs.push(part.uvs[a].lerp(part.uvs[b], s));
                if !part.source_uvs.is_empty() {
                    let source = part.source_uvs[a].lerp(part.source_uvs[b], s);
                    part.source_uvs.push(source);
                }
                pending[k].push((part.positions.len() - 1) as u32);
            }
        }
        let mut cut = Vec::new();
        split(tri, pending, &mut cut);
        let chart = part.triangle_charts[t as usize];
        part.triangles[t as usize] = cut[0];
        for &c in &cut[1..] {
            part.triangles.push(c);
            part.triangle_charts.push(chart);
        }
    }
    inserted
}

/// Per side of a triangle, the points to cut it at (point ids), each with where it is along the
/// side, in order.
type Cuts = [Vec<(f32, u32)>; 3];

/// `tri` cut at the vertices `pending[k]` holds on its side k (from `tri[k]` to `tri[k + 1]`, in
/// order), into `out`.
fn split(tri: [u32; 3], mut pending: [Vec<u32>; 3], out: &mut Vec<[u32; 3]>) {
    let Some(k) = (0..3).find(|&k| !pending[k].is_empty()) else {
        out.push(tri);
        return;
    };
    let (a, b, c) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
    let rest = pending[k].split_off(1);
    let m = pending[k][0];
    let [after_b, after_c] = [(k + 1) % 3, (k + 2) % 3].map(|j| std::mem::take(&mut pending[j]));
    // [a, m, c] keeps side c→a; [m, b, c] keeps m→b and b→c.
    split([a, m, c], [Vec::new(), Vec::new(), after_c], out);
    split([m, b, c], [rest, after_b, Vec::new()], out);
}

/// Each vertex's chart coordinates (metres, from its atlas UV; charts without `uvs` give 0, as
/// their UVs are linear in position anyway), two per vertex, all parts in order.
fn chart_coords(mesh: &OutputMesh, charts: &[Chart], layout: &Layout, padding: u32) -> Vec<f32> {
    let placed = layout.placements(charts.len());
    let mut out = Vec::new();
    for part in &mesh.parts {
        let mut vertex_chart = vec![None; part.positions.len()];
        for (t, chart) in part.triangles.iter().zip(&part.triangle_charts) {
            t.iter()
                .for_each(|&v| vertex_chart[v as usize] = Some(chart.0 as usize));
        }
        for (uv, chart) in part.uvs.iter().zip(vertex_chart) {
            let q = match chart.and_then(|c| Some((c, placed[c]?))) {
                Some((c, (p, size))) if charts[c].uvs.is_some() => {
                    plane_of_atlas_uv(p, &charts[c], padding, size, uv.as_dvec2())
                }
                _ => DVec2::ZERO,
            };
            out.extend([q.x as f32, q.y as f32]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::Part;
    use crate::AtlasId;
    use glam::{DVec3, Vec2, Vec3};

    /// Two charts side by side in one plane, each a fine n × n grid with its own vertices on the
    /// shared border x = 1.
    fn two_grids(n: u32) -> OutputMesh {
        let grid = |x0: f32, atlas: u32| {
            let mut part = Part {
                atlas: AtlasId(atlas),
                double_sided: false,
                material: None,
                positions: Vec::new(),
                uvs: Vec::new(),
                source_uvs: Vec::new(),
                triangles: Vec::new(),
                triangle_charts: Vec::new(),
            };
            for j in 0..=n {
                for i in 0..=n {
                    let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
                    part.positions.push(Vec3::new(x0 + u, 0.0, -v));
                    part.uvs.push(Vec2::new(u, v));
                }
            }
            let id = |i: u32, j: u32| j * (n + 1) + i;
            for j in 0..n {
                for i in 0..n {
                    part.triangles
                        .push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                    part.triangles
                        .push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
                }
            }
            part.triangle_charts = vec![ChartId(atlas); part.triangles.len()];
            part
        };
        OutputMesh {
            origin: DVec3::ZERO,
            parts: vec![grid(0.0, 0), grid(1.0, 1)],
            views: Vec::new(),
        }
    }

    fn border_points(part: &Part) -> Vec<(i64, i64)> {
        let mut used: Vec<bool> = vec![false; part.positions.len()];
        part.triangles
            .iter()
            .flatten()
            .for_each(|&v| used[v as usize] = true);
        let mut pts: Vec<(i64, i64)> = part
            .positions
            .iter()
            .zip(&used)
            .filter(|(p, u)| **u && (p.x - 1.0).abs() < 1e-6)
            .map(|(p, _)| ((p.x * 1e5) as i64, (p.z * 1e5) as i64))
            .collect();
        pts.sort();
        pts
    }

    #[test]
    fn planar_charts_collapse_and_their_shared_border_stays_identical() {
        let mut mesh = two_grids(16);
        let before = mesh.triangle_count();
        simplify(&mut mesh, 0.001, None, &[]);
        assert!(
            mesh.triangle_count() * 20 <= before,
            "{} of {before} triangles left",
            mesh.triangle_count()
        );
        // No crack: both sides of x = 1 keep the same border vertices.
        assert_eq!(border_points(&mesh.parts[0]), border_points(&mesh.parts[1]));
        // Area is kept (the charts are planar).
        let area: f32 = mesh
            .parts
            .iter()
            .flat_map(|p| {
                p.triangles.iter().map(move |t| {
                    let [a, b, c] = t.map(|i| p.positions[i as usize]);
                    0.5 * (b - a).cross(c - a).length()
                })
            })
            .sum();
        assert!((area - 2.0).abs() < 1e-4, "{area}");
    }

    /// The room's floor and walls: the second chart's border points are the first's a few f32
    /// steps off (two input meshes, two transforms), and the second chart is curved, so it must
    /// keep its border vertices where the flat first one alone would drop them.
    #[test]
    fn border_points_a_few_steps_apart_are_welded_and_stay_identical() {
        let mut mesh = two_grids(16);
        for p in &mut mesh.parts[1].positions {
            let (u, v) = (p.x - 1.0, -p.z);
            p.y = 0.02 * (u * 12.0).sin() * (v * 12.0).sin();
            if u == 0.0 {
                p.x = f32::from_bits(1f32.to_bits() + 3);
            }
        }
        simplify(&mut mesh, 0.001, None, &[]);
        let border = |part: &Part| {
            let mut points: Vec<[u32; 3]> = part
                .triangles
                .iter()
                .flatten()
                .map(|&v| part.positions[v as usize])
                .filter(|p| (p.x - 1.0).abs() < 1e-5)
                .map(|p| p.to_array().map(f32::to_bits))
                .collect();
            points.sort();
            points.dedup();
            points
        };
        // The same border vertices, bit for bit, and more than the corners.
        assert_eq!(border(&mesh.parts[0]), border(&mesh.parts[1]));
        assert!(border(&mesh.parts[0]).len() > 2);
    }

    #[test]
    fn weld_moves_only_points_within_a_few_steps() {
        let near = f32::from_bits(2.7f32.to_bits() + 4);
        let mut points = [[2.7, 0.0, 4.0], [near, 0.0, 4.0], [2.7, 0.0, 4.00001]];
        let tol = tolerance(&points);
        assert_eq!(weld(&mut points, tol), 1);
        assert_eq!(points[1], points[0]);
        assert_eq!(points[2], [2.7, 0.0, 4.00001]);
    }

    /// A wall's top edge passing a ceiling vertex: the edge is cut there, the new vertex at the
    /// ceiling vertex's very position, with the wall chart's UV halfway along the edge.
    #[test]
    fn an_edge_with_another_charts_point_on_it_is_cut_there() {
        let part = |positions: Vec<Vec3>, triangles: Vec<[u32; 3]>, chart: u32| Part {
            atlas: AtlasId(chart),
            double_sided: false,
            material: None,
            uvs: positions.iter().map(|p| Vec2::new(p.x, p.z)).collect(),
            positions,
            source_uvs: Vec::new(),
            triangle_charts: vec![ChartId(chart); triangles.len()],
            triangles,
        };
        let v = |x: f32, z: f32| Vec3::new(x, 0.0, z);
        // Ceiling: two triangles on z ≥ 0 with a vertex at (0.5, 0); wall: one on z ≤ 0.
        let ceiling = part(
            vec![v(0.0, 0.0), v(0.5, 0.0), v(1.0, 0.0), v(0.5, 1.0)],
            vec![[0, 3, 1], [1, 3, 2]],
            0,
        );
        let wall = part(
            vec![v(0.0, 0.0), v(0.5, -1.0), v(1.0, 0.0)],
            vec![[0, 1, 2]],
            1,
        );
        let mut mesh = OutputMesh {
            origin: DVec3::ZERO,
            parts: vec![ceiling, wall],
            views: Vec::new(),
        };
        assert_eq!(close_t_junctions(&mut mesh, 1e-6), 1);
        let wall = &mesh.parts[1];
        assert_eq!(wall.triangles.len(), 2);
        assert_eq!(wall.positions[3], v(0.5, 0.0));
        assert_eq!(wall.uvs[3], Vec2::new(0.5, 0.0));
        // Both halves keep the wall's orientation and its area.
        let area = |t: &[u32; 3]| {
            let [a, b, c] = t.map(|i| wall.positions[i as usize]);
            (b - a).cross(c - a).y
        };
        assert!(wall.triangles.iter().all(|t| area(t) > 0.0) == (area(&[0, 1, 2]) > 0.0));
        let total: f32 = wall.triangles.iter().map(area).sum();
        assert!((total - area(&[0, 1, 2])).abs() < 1e-6);
        // Nothing left to cut.
        assert_eq!(close_t_junctions(&mut mesh, 1e-6), 0);
    }

    #[test]
    fn zero_error_leaves_the_mesh_alone() {
        let mut mesh = two_grids(4);
        let before = mesh.clone();
        simplify(&mut mesh, 0.0, None, &[]);
        assert_eq!(mesh, before);
    }
}
