//! Stage 1 by xatlas (`--charts xatlas`): xatlas's segmentation and per-chart parametrisation
//! (`ComputeCharts`, default options, through [`lumatlas_xatlas`]) instead of our planar charts;
//! stages 2–5 then run on them unchanged, reading a chart's coordinates through
//! [`charts::projected`].
//!
//! Step 1 hands xatlas the whole scene with its materials (xatlas never grows a chart across
//! them). Step 2 gathers each chart's triangles; a triangle xatlas leaves out (degenerate to
//! it) becomes a chart of its own, in its own plane. Step 3 turns each chart's parametrisation
//! into metres: one scale per chart so that its area in chart coordinates equals its surface
//! area (xatlas's units are arbitrary per chart), mirrored if need be so that front faces keep
//! counter-clockwise coordinates as in a plane projection, then rotated to the smallest bounding
//! rectangle and moved to start at the origin, as planar charts are. The coordinates are linear
//! per triangle only ([`Chart::uvs`]); what distortion xatlas's map has stays in the bake, and
//! the error measurement sees it.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::charts::{self, Chart, ChartId, Projection, Rect};
use crate::scene::Scene;

/// Stage 1 by xatlas: all charts of a scene (the guarantees in [`crate::charts`]).
pub fn build(scene: &Scene, observer: &dyn crate::Observer) -> Vec<Chart> {
    // Step 1 - xatlas's charts of the whole scene.
    let positions: Vec<[f32; 3]> = scene
        .vertices
        .position
        .iter()
        .map(|p| p.to_array())
        .collect();
    let faces: Vec<[u32; 3]> = scene.triangles.iter().map(|t| t.vertices).collect();
    let materials: Vec<u32> = scene.triangles.iter().map(|t| t.material.0).collect();
    // xatlas's progress, per step in percent, from its threads: each step's bar is advanced
    // by what its percentage rose since the last call.
    let reported = std::sync::Mutex::new(None::<(lumatlas_xatlas::Step, u32)>);
    let progress = |step: lumatlas_xatlas::Step, percent: u32| {
        let mut last = reported.lock().unwrap_or_else(|e| e.into_inner());
        let done = match *last {
            Some((s, done)) if s == step => done,
            _ => {
                let stage = match step {
                    lumatlas_xatlas::Step::AddMesh => "charts (xatlas's mesh set-up)",
                    lumatlas_xatlas::Step::ComputeCharts => "charts (xatlas's charts)",
                };
                observer.begin(stage, 100, "%");
                0
            }
        };
        if percent > done {
            observer.advance((percent - done) as u64);
        }
        *last = Some((step, percent.max(done)));
    };
    let xatlas = lumatlas_xatlas::charts_with_progress(&positions, &faces, &materials, &progress)
        .expect("the scene's indices are in range, which is all xatlas checks");

    // Step 2 - each chart's triangles; the ones xatlas left out alone.
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); xatlas.count as usize];
    for (t, chart) in xatlas.face_chart.iter().enumerate() {
        match chart {
            Some(c) => members[*c as usize].push(t as u32),
            None => members.push(vec![t as u32]),
        }
    }
    members.retain(|m| !m.is_empty());

    // Step 3 - coordinates in metres.
    members
        .into_par_iter()
        .enumerate()
        .map(|(i, triangles)| {
            let raw: Vec<[DVec2; 3]> = triangles
                .iter()
                .map(|&t| match xatlas.face_chart[t as usize] {
                    Some(_) => {
                        xatlas.face_uv[t as usize].map(|p| DVec2::new(p[0] as f64, p[1] as f64))
                    }
                    None => own_plane(scene, t),
                })
                .collect();
            chart(scene, ChartId(i as u32), triangles, raw)
        })
        .collect()
}

/// A triangle's corners in its own plane.
fn own_plane(scene: &Scene, t: u32) -> [DVec2; 3] {
    let p = corners(scene, t);
    let normal = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or(DVec3::Z);
    let (u, v) = charts::basis(normal);
    p.map(|q| DVec2::new((q - p[0]).dot(u), (q - p[0]).dot(v)))
}

fn corners(scene: &Scene, t: u32) -> [DVec3; 3] {
    scene.triangles[t as usize]
        .vertices
        .map(|v| scene.vertices.position[v as usize].as_dvec3())
}

/// One chart from its members and their raw coordinates (any similarity of metres).
fn chart(scene: &Scene, id: ChartId, triangles: Vec<u32>, raw: Vec<[DVec2; 3]>) -> Chart {
    let signed = |c: &[DVec2; 3]| 0.5 * (c[1] - c[0]).perp_dot(c[2] - c[0]);
    let area: f64 = triangles
        .iter()
        .map(|&t| charts::triangle_area(scene, t))
        .sum();
    let normal_sum: DVec3 = triangles
        .iter()
        .map(|&t| {
            let p = corners(scene, t);
            (p[1] - p[0]).cross(p[2] - p[0])
        })
        .sum();
    // Scale to metres (area for area) and mirror to counter-clockwise.
    let uv_area: f64 = raw.iter().map(signed).sum();
    let scale = if uv_area.abs() > 0.0 {
        (area / uv_area.abs()).sqrt()
    } else {
        1.0
    };
    let mirror = if uv_area < 0.0 { -1.0 } else { 1.0 };
    let metres: Vec<[DVec2; 3]> = raw
        .iter()
        .map(|c| c.map(|p| DVec2::new(p.x * scale, p.y * scale * mirror)))
        .collect();
    // The smallest bounding rectangle's axes, its corner at the origin.
    let mut points: Vec<DVec2> = metres.iter().flatten().copied().collect();
    let hull = charts::convex_hull(&mut points);
    let angle = charts::min_area_angle(&hull);
    let (c, s) = (angle.cos(), angle.sin());
    let rotate = |p: DVec2| DVec2::new(p.x * c + p.y * s, -p.x * s + p.y * c);
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for &p in &hull {
        lo = lo.min(rotate(p));
        hi = hi.max(rotate(p));
    }
    let uvs: Vec<[DVec2; 3]> = metres.iter().map(|t| t.map(|p| rotate(p) - lo)).collect();
    let normal = normal_sum.normalize_or(DVec3::Z);
    let (u, v) = charts::basis(normal);
    Chart {
        id,
        material: scene.triangles[triangles[0] as usize].material,
        projection: Projection {
            origin: corners(scene, triangles[0])[0],
            u,
            v,
            normal,
        },
        rect: Rect {
            min: DVec2::ZERO,
            max: (hi - lo).max(DVec2::splat(1e-9)),
        },
        area,
        source: id,
        tile: None,
        uvs: Some(uvs),
        triangles,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::charts::ChartSettings;
    use crate::tests::quad;

    #[test]
    fn every_triangle_is_in_one_chart_whose_coordinates_keep_its_area() {
        let scene = crate::tests::room();
        let charts = build(&scene, &crate::Quiet);
        let mut owner = vec![0u32; scene.triangles.len()];
        for c in &charts {
            for &t in &c.triangles {
                owner[t as usize] += 1;
            }
            assert!(c
                .triangles
                .iter()
                .all(|&t| scene.triangles[t as usize].material == c.material));
            let uvs = c.uvs.as_ref().unwrap();
            assert_eq!(uvs.len(), c.triangles.len());
            let uv_area: f64 = uvs
                .iter()
                .map(|p| 0.5 * (p[1] - p[0]).perp_dot(p[2] - p[0]))
                .sum();
            assert!(
                (uv_area - c.area).abs() <= 1e-6 * c.area.max(1e-9),
                "{uv_area} vs {}",
                c.area
            );
            for p in uvs.iter().flatten() {
                assert!(p.x >= -1e-9 && p.y >= -1e-9);
                assert!(p.x <= c.rect.max.x + 1e-9 && p.y <= c.rect.max.y + 1e-9);
            }
        }
        assert!(owner.iter().all(|&n| n == 1));
    }

    #[test]
    fn a_flat_quad_maps_without_distortion() {
        let scene = quad(|_| 100.0);
        let charts = charts::build(
            &scene,
            &ChartSettings {
                method: charts::ChartMethod::Xatlas,
                ..Default::default()
            },
            &crate::Quiet,
        );
        assert_eq!(charts.len(), 1);
        let c = &charts[0];
        // Every edge keeps its length (a similarity scaled area for area is an isometry).
        for (k, &t) in c.triangles.iter().enumerate() {
            let p = corners(&scene, t);
            let q = c.uvs.as_ref().unwrap()[k];
            for (i, j) in [(0, 1), (1, 2), (2, 0)] {
                let (d3, d2) = ((p[j] - p[i]).length(), (q[j] - q[i]).length());
                assert!((d3 - d2).abs() < 1e-4 * d3, "{d3} vs {d2}");
            }
        }
    }
}
