//! lumatlas: bakes the per-vertex illuminance of lighting-simulation glTF scenes into texture
//! atlases on a coarse mesh, written as VRML97 and glTF.
//!
//! The pipeline, one module per stage (see `DEVELOPERS.md` for the method), run by [`bake`]:
//! - [`scene`]: the glTF reader and the scene model every stage reads;
//! - [`charts`] (stage 1), [`tonemap`] (the global operator), [`chart_texture`] (stage 2),
//!   [`compress`] (stage 3), [`group`] and [`layout`] (stage 4), [`pack`] and [`raster`]
//!   (stage 5); [`shading`] computes the quantity at a surface point for them;
//! - [`report`]: the `report.json` of a bake;
//! - [`inspect`]: statistics of a loaded scene;
//! - [`sample`]: deterministic lit sample scenes with the character of simulation output.
#![forbid(unsafe_code)]

pub mod chart_texture;
pub mod charts;
pub mod compress;
pub mod error;
pub mod fit;
pub mod group;
pub mod inspect;
pub mod layout;
pub mod metrics;
pub mod mipmap;
pub mod output;
pub mod pack;
pub mod raster;
pub mod report;
pub mod sample;
pub mod scene;
pub mod settings;
pub mod shading;
pub mod simplify;
pub mod tonemap;
pub mod write;

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use rayon::prelude::*;

pub use error::{BakeError, ErrorKind, LoadError, SampleError};
pub use scene::Scene;
pub use settings::Settings;

/// Index into [`Baked::layout`]'s atlases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct AtlasId(pub u32);

/// What the stages produced (the atlas images themselves went to the sink, one at a time).
pub struct Baked {
    pub charts: Vec<charts::Chart>,
    pub tonemap: tonemap::ToneMap,
    /// Stage-2 resolution per chart (same order as `charts`).
    pub resolutions: Vec<chart_texture::Resolution>,
    pub caps: chart_texture::CapReport,
    /// Stage-3 size per chart.
    pub compressed: Vec<compress::Compressed>,
    /// Stages 4–5: where every chart went.
    pub layout: layout::Layout,
    /// Per atlas: covered texels over all texels.
    pub useful: Vec<f64>,
    /// The padding the layout used, texels.
    pub layout_padding: u32,
    /// The measured error of the atlases as written.
    pub error: metrics::ErrorReport,
    /// Wall-clock seconds per stage.
    pub timings_s: BTreeMap<String, f64>,
    /// Peak resident memory per stage, bytes ("load": everything before the bake).
    pub peak_rss_bytes: BTreeMap<String, u64>,
}

/// One baked atlas, as the sink receives it.
pub struct BakedAtlas<'a> {
    /// The linear quantity.
    pub image: &'a raster::AtlasImage,
    /// The tone-mapped 8-bit sRGB image its PNG holds (and the error was measured on).
    pub display: &'a image::RgbImage,
    pub tonemap: &'a tonemap::ToneMap,
}

/// Hears about a bake as it goes.
pub trait Observer: Sync {
    /// One line per finished stage.
    fn stage(&self, _line: &str) {}
    /// Stage 5 starts baking this many charts.
    fn baking(&self, _charts: u64) {}
    /// One more chart baked.
    fn baked_one(&self) {}
}

/// An observer that ignores everything.
pub struct Quiet;
impl Observer for Quiet {}

/// Runs the method on a loaded scene. Each baked atlas goes to `sink` as soon as it is done,
/// so only one atlas is held at a time.
pub fn bake(
    scene: &Scene,
    settings: &Settings,
    observer: &dyn Observer,
    sink: &mut dyn FnMut(AtlasId, &BakedAtlas) -> Result<(), BakeError>,
) -> Result<Baked, BakeError> {
    let mut timings_s = BTreeMap::new();
    // Peak memory per stage: the kernel's high-water mark is reset as each stage starts.
    let mut peaks: BTreeMap<String, u64> = BTreeMap::new();
    let mut peak = |name: &str| {
        peaks.insert(name.to_string(), report::peak_rss_bytes());
        report::reset_peak_rss();
    };
    peak("load");
    let mut timed = |name: &str, start: Instant| {
        let seconds = start.elapsed().as_secs_f64();
        timings_s.insert(name.to_string(), seconds);
        seconds
    };

    // Stage 1 - charts.
    let start = Instant::now();
    let charts = charts::build(scene, &settings.charts);
    let s = timed("charts", start);
    peak("charts");
    observer.stage(&format!(
        "charts: {} charts from {} triangles ({s:.2} s)",
        charts.len(),
        scene.triangles.len()
    ));

    // The global tone map, before any texel is computed.
    let start = Instant::now();
    let tonemap = tonemap::compute(scene, settings.texture.quantity, &settings.tonemap);
    let s = timed("tonemap", start);
    peak("tonemap");
    observer.stage(&format!(
        "tonemap: {:?} {:?}, white {:.4} ({s:.2} s)",
        tonemap.operator, tonemap.quantity, tonemap.white
    ));

    // Stages 2 and 3 - chart textures and their compression.
    let (charts, resolutions, caps, compressed) =
        measure_charts(scene, charts, &tonemap, settings, &mut timings_s, observer);

    peak("chart_textures_and_compress");

    // Stage 4 - grouping by bisection, fitting the budget, packing.
    let start = Instant::now();
    let sizes: Vec<layout::ChartSize> = charts
        .iter()
        .zip(&resolutions)
        .zip(&compressed)
        .map(|((chart, r), c)| layout::ChartSize {
            width: c.width,
            height: c.height,
            texel_m: r.texel_m * (1u64 << c.halvings) as f64,
            area: chart.area,
        })
        .collect();
    let layout = layout::layout(&sizes, &settings.atlas, settings.compress.min_size)?;
    peak("group_and_pack");
    let s = start.elapsed().as_secs_f64();
    timings_s.insert("group_and_pack".to_string(), s);
    observer.stage(&format!(
        "group and pack: {} atlases, common scale {:.3} ({s:.2} s)",
        layout.atlases.len(),
        layout.scale_factor
    ));

    // Stage 5 - bake each atlas from the source data, one at a time.
    let start = Instant::now();
    observer.baking(layout.atlases.iter().map(|a| a.charts.len() as u64).sum());
    let probes = metrics::probes(
        scene,
        &charts,
        &layout,
        settings.atlas.padding,
        &tonemap,
        settings.texture.quantity,
    );
    let mut meter = metrics::ErrorMeter::new(probes);
    let mipmaps = match settings.texture.quantity {
        shading::Quantity::Luminance => mipmap::Mipmaps::new(scene),
        shading::Quantity::Illuminance => mipmap::Mipmaps::none(),
    };
    let mut useful = Vec::with_capacity(layout.atlases.len());
    for (i, atlas) in layout.atlases.iter().enumerate() {
        let image = raster::bake_atlas(
            scene,
            &charts,
            atlas,
            settings.atlas.padding,
            settings.texture.jitter,
            settings.texture.quantity,
            &mipmaps,
            &tonemap,
            &|| observer.baked_one(),
        );
        useful.push(image.useful());
        let display = raster::display_rgb8(&image, &tonemap);
        meter.atlas(i as u32, &display);
        sink(
            AtlasId(i as u32),
            &BakedAtlas {
                image: &image,
                display: &display,
                tonemap: &tonemap,
            },
        )?;
    }
    peak("bake");
    let s = start.elapsed().as_secs_f64();
    timings_s.insert("bake".to_string(), s);
    observer.stage(&format!(
        "bake: {} atlases written ({s:.2} s)",
        layout.atlases.len()
    ));
    let start = Instant::now();
    let error = meter.finish(scene, &charts, &tonemap);
    timings_s.insert("error".to_string(), start.elapsed().as_secs_f64());
    peak("error");
    observer.stage(&error.line());

    Ok(Baked {
        charts,
        tonemap,
        resolutions,
        caps,
        compressed,
        layout,
        useful,
        error,
        layout_padding: settings.atlas.padding,
        timings_s,
        peak_rss_bytes: peaks,
    })
}

/// One chart (or tile) after stages 2 and 3, with the time each took.
struct Measured {
    chart: charts::Chart,
    resolution: chart_texture::Resolution,
    compressed: compress::Compressed,
    render: Duration,
    compress: Duration,
}

type MeasuredCharts = (
    Vec<charts::Chart>,
    Vec<chart_texture::Resolution>,
    chart_texture::CapReport,
    Vec<compress::Compressed>,
);

/// Stages 2 and 3, chart by chart in parallel: only the charts in flight hold a full-resolution
/// texture; each leaves only its size behind. Tiles become charts of their own (renumbered).
fn measure_charts(
    scene: &Scene,
    charts: Vec<charts::Chart>,
    tonemap: &tonemap::ToneMap,
    settings: &Settings,
    timings_s: &mut BTreeMap<String, f64>,
    observer: &dyn Observer,
) -> MeasuredCharts {
    let start = Instant::now();
    let (resolutions, caps) = chart_texture::resolutions(
        scene,
        &charts,
        &settings.texture,
        settings.atlas.atlas_size,
        settings.atlas.atlases,
    );
    let measured: Vec<Measured> = charts
        .par_iter()
        .zip(&resolutions)
        .flat_map_iter(|(chart, resolution)| textures(scene, chart, resolution, tonemap, settings))
        .collect();
    // The two stages interleave; their wall time is shared in proportion to their work.
    let wall = start.elapsed().as_secs_f64();
    let render_cpu: f64 = measured.iter().map(|m| m.render.as_secs_f64()).sum();
    let compress_cpu: f64 = measured.iter().map(|m| m.compress.as_secs_f64()).sum();
    let share = render_cpu / (render_cpu + compress_cpu).max(1e-12);
    timings_s.insert("chart_textures".to_string(), wall * share);
    timings_s.insert("compress".to_string(), wall * (1.0 - share));
    let (mut charts, mut resolutions, mut compressed) = (Vec::new(), Vec::new(), Vec::new());
    for (i, m) in measured.into_iter().enumerate() {
        charts.push(charts::Chart {
            id: charts::ChartId(i as u32),
            ..m.chart
        });
        resolutions.push(m.resolution);
        compressed.push(m.compressed);
    }
    let full: u64 = resolutions.iter().map(|r| r.texels()).sum();
    let tiles = charts.iter().filter(|c| c.tile.is_some()).count();
    observer.stage(&format!(
        "chart textures: {full} texels at full resolution; {} charts cut into {tiles} tiles ({:.2} s)",
        charts::tiled_count(&charts),
        wall * share
    ));
    let small: u64 = compressed
        .iter()
        .map(|c| c.width as u64 * c.height as u64)
        .sum();
    observer.stage(&format!(
        "compress: {small} texels ({:.1}× smaller, {:.2} s)",
        full as f64 / small.max(1) as f64,
        wall * (1.0 - share)
    ));
    (charts, resolutions, caps, compressed)
}

/// Stages 2 and 3 for one chart. A chart wider than an atlas (less padding) is measured whole
/// when its texture fits one atlas of texels, and kept if compression brings it within an atlas
/// side; otherwise it is cut into tiles, each measured on its own.
fn textures(
    scene: &Scene,
    chart: &charts::Chart,
    resolution: &chart_texture::Resolution,
    tonemap: &tonemap::ToneMap,
    settings: &Settings,
) -> Vec<Measured> {
    let max_side = settings.atlas.max_chart_side();
    let atlas_texels = settings.atlas.atlas_size as u64 * settings.atlas.atlas_size as u64;
    let measure = |chart: charts::Chart, resolution: chart_texture::Resolution| {
        let t0 = Instant::now();
        let texture = chart_texture::render(scene, &chart, &resolution, tonemap, &settings.texture);
        let t1 = Instant::now();
        let compressed = compress::measure(&texture, &settings.compress);
        Measured {
            chart,
            resolution,
            compressed,
            render: t1 - t0,
            compress: t1.elapsed(),
        }
    };
    let fits = |w: u32, h: u32| w <= max_side && h <= max_side;
    if resolution.texels() <= atlas_texels {
        let whole = measure(chart.clone(), *resolution);
        if fits(whole.compressed.width, whole.compressed.height) {
            return vec![whole];
        }
    }
    charts::tile(scene, chart, resolution.texel_m, max_side)
        .into_iter()
        .map(|tile| {
            let r = resolution.for_chart(&tile);
            measure(tile, r)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DVec3, Vec3};

    /// A 30 m × 0.5 m strip along x, vertices every `step` metres, illuminance from `light`.
    fn strip(step: f64, light: impl Fn(usize) -> f32) -> Scene {
        let n = (30.0 / step).round() as usize;
        let mut positions = Vec::new();
        let mut illuminance = Vec::new();
        for i in 0..=n {
            for z in [0.0, -0.5] {
                positions.push(DVec3::new(i as f64 * step, 0.0, z));
                illuminance.push(Vec3::splat(light(i)));
            }
        }
        let triangles: Vec<[u32; 3]> = (0..n as u32)
            .flat_map(|i| [[2 * i, 2 * i + 2, 2 * i + 3], [2 * i, 2 * i + 3, 2 * i + 1]])
            .collect();
        Scene::from_triangles(&positions, &triangles, &illuminance)
    }

    fn settings() -> Settings {
        let mut s = Settings::default();
        s.tonemap.white = tonemap::White::Value(1000.0);
        s.texture.quantity = shading::Quantity::Illuminance;
        s
    }

    #[test]
    fn a_long_chart_that_compresses_into_an_atlas_stays_whole() {
        let scene = strip(1.0, |_| 300.0);
        let baked = bake(&scene, &settings(), &Quiet, &mut |_, _| Ok(())).unwrap();
        assert_eq!(baked.charts.len(), 1);
        assert_eq!(baked.charts[0].tile, None);
        let r = baked.resolutions[0];
        assert_eq!((r.width.max(r.height), r.width.min(r.height)), (3000, 50));
        // Constant: halved while both sides stay at least 16.
        let c = baked.compressed[0];
        assert_eq!((c.width.max(c.height), c.width.min(c.height)), (1500, 25));
    }

    #[test]
    fn a_long_chart_that_cannot_compress_is_tiled() {
        // Vertices every 2 cm alternating dark and bright: 1 cm texels alternate 250 and 750 lux.
        let scene = strip(0.02, |i| if i % 2 == 0 { 0.0 } else { 1000.0 });
        let baked = bake(&scene, &settings(), &Quiet, &mut |_, _| Ok(())).unwrap();
        assert_eq!(
            baked.charts.len(),
            2,
            "3000 texels in tiles of at most 2044"
        );
        for (c, r) in baked.charts.iter().zip(&baked.resolutions) {
            assert!(c.tile.is_some());
            assert!(r.width <= 2044 && r.height <= 2044);
        }
        let area: f64 = baked.charts.iter().map(|c| c.area).sum();
        assert!((area - 15.0).abs() < 1e-6, "{area}");
    }

    /// A 1 × 1 m quad facing +Y with illuminance `light(x)` at its corners (x = 0 or 1).
    fn quad(light: impl Fn(f64) -> f32) -> Scene {
        let p = [
            DVec3::ZERO,
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, -1.0),
            DVec3::new(0.0, 0.0, -1.0),
        ];
        let e: Vec<Vec3> = p.iter().map(|q| Vec3::splat(light(q.x))).collect();
        Scene::from_triangles(&p, &[[0, 1, 2], [0, 2, 3]], &e)
    }

    fn bake_images(scene: &Scene, settings: &Settings) -> (Baked, Vec<raster::AtlasImage>) {
        let mut images = Vec::new();
        let baked = bake(scene, settings, &Quiet, &mut |_, atlas| {
            let image = atlas.image;
            images.push(raster::AtlasImage {
                width: image.width,
                height: image.height,
                linear: image.linear.clone(),
                covered: image.covered.clone(),
            });
            Ok(())
        })
        .unwrap();
        (baked, images)
    }

    #[test]
    fn a_constant_chart_bakes_to_its_value_in_every_texel_and_its_gutter() {
        let (baked, images) = bake_images(&quad(|_| 400.0), &settings());
        assert_eq!(images.len(), 1);
        let atlas = &baked.layout.atlases[0];
        assert_eq!(atlas.charts.len(), 1);
        assert!(images[0].covered.iter().any(|&c| c));
        // Covered texels, the gutter and every unused texel: exactly 400 lux.
        assert!(images[0].linear.iter().all(|v| *v == Vec3::splat(400.0)));
    }

    #[test]
    fn a_linear_ramp_is_reproduced_within_half_a_level_at_texel_centres() {
        // From 100 lux: the texels are fitted for the bilinear lookup in display values, so at
        // sRGB's steep, curved start (0 to 25 levels across the first texel of a ramp from 0)
        // a texel's value is not its centre's; from 100 lux the curve is straight to 0.03 level
        // over a texel. (raster's tests check lookups anywhere in a chart.)
        let mut s = settings();
        s.compress.threshold = 0.01; // keep the full resolution
        let scene = quad(|x| (100.0 + 900.0 * x) as f32);
        let (baked, images) = bake_images(&scene, &s);
        let (atlas, image) = (&baked.layout.atlases[0], &images[0]);
        let placed = &atlas.charts[0];
        let chart = &baked.charts[placed.chart];
        let pad = s.atlas.padding;
        let mut checked = 0;
        for y in 1..placed.height - 1 {
            for x in 1..placed.width - 1 {
                // The plane point at the texel's centre, and the exact value there.
                let plane =
                    chart.rect.min + (glam::DVec2::new(x as f64, y as f64) + 0.5) * placed.texel_m;
                let world = chart.projection.origin
                    + chart.projection.u * plane.x
                    + chart.projection.v * plane.y;
                let exact = baked.tonemap.display(Vec3::splat(
                    (100.0 + 900.0 * (world.x + scene.origin.x)) as f32,
                ));
                let (col, row) = if placed.placement.rotated {
                    (placed.placement.x + pad + y, placed.placement.y + pad + x)
                } else {
                    (placed.placement.x + pad + x, placed.placement.y + pad + y)
                };
                let written = baked
                    .tonemap
                    .display(image.linear[(row * image.width + col) as usize])
                    .round();
                assert!(
                    (written.x - exact.x).abs() <= 0.5 + 1e-3,
                    "texel ({x}, {y}): {} vs {}",
                    written.x,
                    exact.x
                );
                checked += 1;
            }
        }
        assert!(checked > 90 * 90, "{checked}");
    }

    #[test]
    fn atlas_uvs_lie_inside_their_charts_rectangle_less_the_padding() {
        let scene = crate::scene::load(
            std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/samples/room.glb")),
            &Default::default(),
        )
        .unwrap();
        let mut s = Settings::default();
        s.atlas.atlases = 2;
        s.atlas.atlas_size = 512;
        let baked = bake(&scene, &s, &Quiet, &mut |_, _| Ok(())).unwrap();
        assert!(baked.layout.atlases.len() <= 2);
        let pad = s.atlas.padding as f64;
        for atlas in &baked.layout.atlases {
            assert!(atlas.width <= 512 && atlas.height <= 512);
            assert!(
                atlas.efficiency(s.atlas.padding) >= 0.85,
                "{}",
                atlas.efficiency(s.atlas.padding)
            );
            for placed in &atlas.charts {
                let chart = &baked.charts[placed.chart];
                if chart.tile.is_some() {
                    continue; // border-crossing triangles are clipped by the writers
                }
                let (w, h) = if placed.placement.rotated {
                    (placed.height, placed.width)
                } else {
                    (placed.width, placed.height)
                };
                let (x0, y0) = (
                    placed.placement.x as f64 + pad,
                    placed.placement.y as f64 + pad,
                );
                for &t in &chart.triangles {
                    for v in scene.triangles[t as usize].vertices {
                        let plane = chart
                            .projection
                            .plane(scene.vertices.position[v as usize].as_dvec3());
                        let uv = raster::atlas_uv(
                            placed,
                            chart,
                            s.atlas.padding,
                            (atlas.width, atlas.height),
                            plane,
                        );
                        let (col, row) = (
                            uv.x as f64 * atlas.width as f64,
                            uv.y as f64 * atlas.height as f64,
                        );
                        assert!(
                            col >= x0 - 1e-3 && col <= x0 + w as f64 + 1e-3,
                            "column {col} outside [{x0}, {}]",
                            x0 + w as f64
                        );
                        assert!(
                            row >= y0 - 1e-3 && row <= y0 + h as f64 + 1e-3,
                            "row {row} outside [{y0}, {}]",
                            y0 + h as f64
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_output_mesh_clips_tiles_and_keeps_the_surface() {
        let scene = strip(0.02, |i| if i % 2 == 0 { 0.0 } else { 1000.0 });
        let baked = bake(&scene, &settings(), &Quiet, &mut |_, _| Ok(())).unwrap();
        assert!(baked.charts.iter().all(|c| c.tile.is_some()));
        let mesh = output::build(&scene, &baked, output::Split::DoubleSided);
        let mut area = 0.0f64;
        for part in &mesh.parts {
            for t in &part.triangles {
                let [a, b, c] = t.map(|i| part.positions[i as usize].as_dvec3());
                let n = (b - a).cross(c - a);
                assert!(n.y > 0.0, "winding kept: {n:?} {a:?} {b:?} {c:?}");
                area += 0.5 * n.length();
            }
            assert!(part
                .uvs
                .iter()
                .all(|uv| (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y)));
        }
        assert!((area - 15.0).abs() < 1e-3, "{area}");
    }

    #[test]
    fn tiled_charts_share_vertices_so_they_simplify() {
        let scene = strip(0.02, |i| if i % 2 == 0 { 0.0 } else { 1000.0 });
        let baked = bake(&scene, &settings(), &Quiet, &mut |_, _| Ok(())).unwrap();
        let mut mesh = output::build(&scene, &baked, output::Split::DoubleSided);
        let before = mesh.triangle_count();
        simplify::simplify(&mut mesh, 0.001);
        assert!(
            mesh.triangle_count() * 50 < before,
            "{} of {before}",
            mesh.triangle_count()
        );
        let area: f64 = mesh
            .parts
            .iter()
            .flat_map(|p| {
                p.triangles.iter().map(move |t| {
                    let [a, b, c] = t.map(|i| p.positions[i as usize].as_dvec3());
                    0.5 * (b - a).cross(c - a).length()
                })
            })
            .sum();
        assert!((area - 15.0).abs() < 1e-3, "{area}");
    }

    #[test]
    fn the_measured_error_is_rounding_for_a_constant_and_small_for_a_ramp() {
        let (baked, _) = bake_images(&quad(|_| 400.0), &settings());
        let e = &baked.error;
        assert!(e.samples > 190_000, "{}", e.samples);
        // Only the 8-bit rounding remains: at most half a level.
        assert!(e.max <= 0.5 + 1e-3 && e.rmse <= 0.5, "{e:?}");
        // A ramp away from black (where sRGB is steepest): compression keeps it within the
        // threshold and the bilinear lookup follows it.
        let (baked, _) = bake_images(&quad(|x| (200.0 + 800.0 * x) as f32), &settings());
        assert!(
            baked.error.psnr > 45.0 && baked.error.p999 < 4.0,
            "{:?}",
            baked.error
        );
    }
}
