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
//! side of that border is simplified on its own and they part (on the room, 27 m of cracks
//! along the walls' feet and the ceiling). The error limit is absolute, in
//! metres. Vertices are only removed, never moved, so every remaining vertex keeps the atlas UV
//! its chart's projection gave it, and the texture maps exactly.
//!
//! xatlas charts ([`crate::charts::Chart::uvs`]) are linear in position per input triangle
//! only, so a coarser triangle's linear UVs show the texture a little off where the
//! parametrisation bends. There the chart coordinates (metres, from the written UVs) are
//! attributes of the simplification, weighted [`CHART_COORD_WEIGHT`] times positions: a collapse
//! must keep the surface within the error limit and the point the texture shows on it within
//! that share of it.

use std::collections::HashMap;

use glam::{DVec2, Vec3};

use crate::charts::{Chart, ChartId};
use crate::layout::Layout;
use crate::output::OutputMesh;
use crate::raster::plane_of_atlas_uv;

/// How much more a shift of the texture on the surface weighs than a geometric deviation (xatlas
/// charts). Measured on `samples/gallery.glb` at 1 × 2048, simplified at 1 mm, against 43.4 dB
/// unsimplified: weight 1: 40.0 dB, 66,107 triangles; 4: 41.8 dB, 66,686; 16: 42.6 dB, 70,687.
pub const CHART_COORD_WEIGHT: f32 = 16.0;

/// Simplifies the mesh in place; `max_error_m` is the largest geometric deviation allowed (0
/// leaves the mesh as it is). `placing` (the charts, their layout and its padding) lets xatlas
/// charts keep their texture in place (see above); `None` simplifies by geometry alone.
pub fn simplify(
    mesh: &mut OutputMesh,
    max_error_m: f64,
    placing: Option<(&[Chart], &Layout, u32)>,
) {
    if max_error_m <= 0.0 || mesh.parts.is_empty() {
        return;
    }
    // Step 1 - one vertex and index buffer over all parts.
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
    // Near-equal positions made equal, here and in the parts (so the writers write one point).
    if weld(&mut positions) > 0 {
        for (p, part) in mesh.parts.iter_mut().enumerate() {
            let base = first_vertex[p] as usize;
            for (j, q) in part.positions.iter_mut().enumerate() {
                *q = Vec3::from_array(positions[base + j]);
            }
        }
    }

    // Step 2 - simplify as far as the error allows.
    let adapter = meshopt::VertexDataAdapter::new(meshopt::typed_to_bytes(&positions), 12, 0)
        .expect("12-byte positions at offset 0 make a valid adapter");
    let coords = placing
        .filter(|(charts, _, _)| charts.iter().any(|c| c.uvs.is_some()))
        .map(|(charts, layout, padding)| chart_coords(mesh, charts, layout, padding));
    let kept = match coords {
        None => meshopt::simplify(
            &indices,
            &adapter,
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
            let unlocked = vec![false; positions.len()];
            meshopt::simplify_with_attributes_and_locks(
                &indices,
                &adapter,
                &coords,
                &[CHART_COORD_WEIGHT / extent; 2],
                2 * std::mem::size_of::<f32>(),
                &unlocked,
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

/// Moves every position within a few f32 steps of an earlier one onto it, so that meshoptimizer
/// sees one point (module documentation); returns how many moved. "A few steps" is 4 steps of
/// the largest coordinate (`max |c| × 2^-21`), and at least 1 µm: far below any feature a bake
/// keeps, far above the rounding of one point through two transforms.
fn weld(positions: &mut [[f32; 3]]) -> usize {
    let largest = positions.iter().flatten().fold(0f32, |m, c| m.max(c.abs()));
    let tol = (largest * 2f32.powi(-21)).max(1e-6);
    // Cells 8 tolerances wide: a point's neighbours within tol are in its cell, or in the next
    // one along an axis where it lies within tol of the cell's side.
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
        simplify(&mut mesh, 0.001, None);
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
        simplify(&mut mesh, 0.001, None);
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
        assert_eq!(weld(&mut points), 1);
        assert_eq!(points[1], points[0]);
        assert_eq!(points[2], [2.7, 0.0, 4.00001]);
    }

    #[test]
    fn zero_error_leaves_the_mesh_alone() {
        let mut mesh = two_grids(4);
        let before = mesh.clone();
        simplify(&mut mesh, 0.0, None);
        assert_eq!(mesh, before);
    }
}
