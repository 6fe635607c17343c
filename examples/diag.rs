use glam::{DVec2, DVec3, Vec3};
use lumatlas::*;
use std::path::Path;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scene = scene::load(Path::new(&args[1]), &Default::default()).unwrap();
    let mut s = Settings::default();
    if args.len() > 3 {
        s.atlas.atlases = args[2].parse().unwrap();
        s.atlas.atlas_size = args[3].parse().unwrap();
    }
    let mut displays = Vec::new();
    let baked = bake(&scene, &s, &Quiet, &mut |_, a| {
        displays.push(a.display.clone());
        Ok(())
    })
    .unwrap();
    let charts = &baked.charts;
    let pad = s.atlas.padding;
    let mut placement = vec![None; charts.len()];
    for (a, atlas) in baked.layout.atlases.iter().enumerate() {
        for placed in &atlas.charts {
            placement[placed.chart] = Some((a, *placed, (atlas.width, atlas.height)));
        }
    }
    let mut of_triangle: Vec<Vec<u32>> = vec![Vec::new(); scene.triangles.len()];
    for (c, chart) in charts.iter().enumerate() {
        for &t in &chart.triangles {
            of_triangle[t as usize].push(c as u32);
        }
    }
    // boundary edges per chart in plane coords
    let mut boundary: Vec<Option<Vec<(DVec2, DVec2)>>> = vec![None; charts.len()];
    let mut rows = Vec::new();
    for (t, b) in shading::area_uniform_points(&scene, metrics::ERROR_SAMPLES, 0x5eed_e440) {
        let t = t as usize;
        let [p0, p1, p2] = scene.triangles[t]
            .vertices
            .map(|v| scene.vertices.position[v as usize].as_dvec3());
        let point: DVec3 = p0 * b.x as f64 + p1 * b.y as f64 + p2 * b.z as f64;
        let Some((c, plane)) = of_triangle[t].iter().find_map(|&c| {
            let chart = &charts[c as usize];
            let q = chart.projection.plane(point);
            let r = chart.rect;
            let inside = q.x >= r.min.x && q.x <= r.max.x && q.y >= r.min.y && q.y <= r.max.y;
            inside.then_some((c as usize, q))
        }) else {
            continue;
        };
        let Some((a, placed, size)) = placement[c] else {
            continue;
        };
        let chart = &charts[c];
        let uv = raster::atlas_uv(&placed, chart, pad, size, plane);
        let linear = shading::quantity(&scene, t as u32, b, s.texture.quantity);
        let reference = baked.tonemap.display(linear);
        let d = &displays[a];
        let (w, h) = (d.width() as i64, d.height() as i64);
        let x = uv.x * w as f32 - 0.5;
        let y = uv.y * h as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let texel = |dx: i64, dy: i64| {
            let cx = (x0 as i64 + dx).clamp(0, w - 1);
            let cy = (y0 as i64 + dy).clamp(0, h - 1);
            Vec3::from(d.get_pixel(cx as u32, cy as u32).0.map(f32::from))
        };
        let top = texel(0, 0).lerp(texel(1, 0), fx);
        let bottom = texel(0, 1).lerp(texel(1, 1), fx);
        let v = top.lerp(bottom, fy);
        let err = (v - reference).abs().max_element();
        rows.push((err, c, t, plane, reference, placed));
    }
    rows.sort_by(|a, b| b.0.total_cmp(&a.0));
    let n = rows.len();
    let top = &rows[..n / 200];
    let mut out = String::new();
    for (err, c, t, plane, reference, placed) in top {
        let chart = &charts[*c];
        let edges = boundary[*c].get_or_insert_with(|| {
            let mut e: std::collections::HashMap<[[u32; 3]; 2], (DVec2, DVec2, u32)> =
                Default::default();
            for &tt in &chart.triangles {
                let vs = scene.triangles[tt as usize].vertices;
                for (i, j) in [(0, 1), (1, 2), (2, 0)] {
                    let (pa, pb) = (
                        scene.vertices.position[vs[i] as usize],
                        scene.vertices.position[vs[j] as usize],
                    );
                    let (ka, kb) = (
                        pa.to_array().map(f32::to_bits),
                        pb.to_array().map(f32::to_bits),
                    );
                    let k = if ka < kb { [ka, kb] } else { [kb, ka] };
                    let en = e.entry(k).or_insert((
                        chart.projection.plane(pa.as_dvec3()),
                        chart.projection.plane(pb.as_dvec3()),
                        0,
                    ));
                    en.2 += 1;
                }
            }
            e.values()
                .filter(|v| v.2 == 1)
                .map(|v| (v.0, v.1))
                .collect()
        });
        let dist = edges
            .iter()
            .map(|(a, b)| {
                let e = *b - *a;
                let tt = ((*plane - *a).dot(e) / e.length_squared()).clamp(0.0, 1.0);
                (*a + e * tt - *plane).length()
            })
            .fold(f64::INFINITY, f64::min)
            / placed.texel_m;
        let mat = &scene.materials[chart.material.0 as usize];
        out += &format!("{:.1} chart {} tri {} dist_texels {:.2} ref {:.0} {:.0} {:.0} mat {} size {}x{} texel {:.4}\n", err, c, t, dist, reference.x, reference.y, reference.z, mat.name.clone().unwrap_or_default(), placed.width, placed.height, placed.texel_m);
    }
    std::fs::write(&args[args.len() - 1], out).unwrap();
    println!("{}", baked.error.line());
}
