//! Micro-benchmarks of the bake's hot loops (issue 11), on the committed room sample: `cargo
//! bench` runs them all, `cargo bench -- png` those whose name holds "png". Each measures one
//! public entry point, as the pipeline calls it, on inputs built once up front:
//! - `chart_texture/render`: stage 2, one textured chart rasterised with 4 samples per texel;
//! - `shading/texture_lookup`: the bilinear base colour lookup behind every textured sample;
//! - `compress/curves`: stage 3's error curves of that chart's texture;
//! - `layout/rect` and `layout/shape`: stage 4 for all the room's charts (the common scale's
//!   bisection and packing, MaxRects or coverage masks);
//! - `png/encode/*`: a baked atlas written as PNG at each `--png-compression`, into memory.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{
    criterion_group, criterion_main, BenchmarkGroup, Criterion, SamplingMode, Throughput,
};
use glam::Vec2;
use lumatlas::chart_texture::{ChartTexture, TextureSettings};
use lumatlas::charts::{Chart, ChartSettings};
use lumatlas::frame::TexelFrame;
use lumatlas::layout::ChartSize;
use lumatlas::settings::{AtlasSettings, PngCompression, Settings};
use lumatlas::tonemap::ToneMap;
use lumatlas::Scene;

/// The room sample and what stages 1 and 2 make of it.
struct Room {
    scene: Scene,
    charts: Vec<Chart>,
    frames: Vec<TexelFrame>,
    tonemap: ToneMap,
}

impl Room {
    fn load() -> Room {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("samples/room.glb");
        let settings = Settings::default();
        let scene = lumatlas::scene::load(&path, &settings.input).expect("the room loads");
        let charts = lumatlas::charts::build(&scene, &ChartSettings::default(), &lumatlas::Quiet);
        let tonemap =
            lumatlas::tonemap::compute(&scene, settings.texture.quantity, &settings.tonemap);
        let (frames, _) = lumatlas::chart_texture::resolutions(
            &scene,
            &charts,
            &settings.texture,
            settings.allocation.finest_texel_m,
            settings.atlas.atlas_size,
            settings.atlas.atlases,
        );
        Room {
            scene,
            charts,
            frames,
            tonemap,
        }
    }

    /// A textured chart of about 64k stage-2 texels: large enough that the texel loop, not
    /// the per-chart setup, dominates; small enough for many samples in a second.
    fn textured_chart(&self) -> usize {
        (0..self.charts.len())
            .filter(|&i| {
                let material = &self.scene.materials[self.charts[i].material.0 as usize];
                material.base_color_texture.is_some()
            })
            .min_by_key(|&i| self.frames[i].texels().abs_diff(1 << 16))
            .expect("the room has textured charts")
    }

    fn render(&self, chart: usize) -> ChartTexture {
        lumatlas::chart_texture::render(
            &self.scene,
            &self.charts[chart],
            &self.frames[chart],
            &self.tonemap,
            &TextureSettings::default(),
        )
    }
}

/// Few samples over a short time (`seconds` covers 10 runs of the slowest bench in the group):
/// a run of all the benches should take tens of seconds, not minutes.
fn quick<'a>(
    c: &'a mut Criterion,
    name: &str,
    seconds: u64,
) -> BenchmarkGroup<'a, criterion::measurement::WallTime> {
    let mut group = c.benchmark_group(name);
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(seconds));
    group
}

fn stages(c: &mut Criterion) {
    let room = Room::load();
    let chart = room.textured_chart();

    let mut group = quick(c, "chart_texture", 2);
    group.throughput(Throughput::Elements(room.frames[chart].texels()));
    group.bench_function("render", |b| b.iter(|| black_box(room.render(chart))));
    group.finish();

    // Texture coordinates spread over the largest texture several times (repeats wrap).
    let texture = room
        .scene
        .textures
        .iter()
        .max_by_key(|t| t.image.width() as u64 * t.image.height() as u64)
        .expect("the room has textures");
    let mut state = 0x2545_f491_u32;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state as f32 / u32::MAX as f32 * 4.0 - 1.0
    };
    let uvs: Vec<Vec2> = (0..4096).map(|_| Vec2::new(next(), next())).collect();
    let mut group = quick(c, "shading", 2);
    group.throughput(Throughput::Elements(uvs.len() as u64));
    group.bench_function("texture_lookup", |b| {
        b.iter(|| {
            uvs.iter()
                .map(|&uv| lumatlas::shading::texture_lookup(texture, black_box(uv)))
                .sum::<glam::Vec3>()
        })
    });
    group.finish();

    let texture = room.render(chart);
    let min_size = lumatlas::compress::DEFAULT_MIN_SIZE;
    let mut group = quick(c, "compress", 2);
    group.throughput(Throughput::Elements(room.frames[chart].texels()));
    group.bench_function("curves", |b| {
        b.iter(|| black_box(lumatlas::compress::curves(&texture)))
    });
    group.finish();

    let sizes: Vec<ChartSize> = room
        .charts
        .iter()
        .zip(&room.frames)
        .map(|(c, f)| ChartSize {
            width: f.width,
            height: f.height,
            texel: f.texel,
            area: c.area,
        })
        .collect();
    // A budget the stage-2 sizes overflow, so the common scale's bisection runs too.
    let atlas = AtlasSettings {
        atlases: 4,
        atlas_size: 1024,
        ..AtlasSettings::default()
    };
    let shapes = |i: usize, frame: &TexelFrame| {
        lumatlas::mask::chart_mask(&room.scene, &room.charts[i], frame)
    };
    let mut group = quick(c, "layout", 5);
    // The shape packer takes about 0.4 s: flat sampling (the same runs per sample) keeps 10
    // samples within the time, where linear sampling needs 55 runs.
    group.sampling_mode(SamplingMode::Flat);
    group.throughput(Throughput::Elements(sizes.len() as u64));
    group.bench_function("rect", |b| {
        b.iter(|| lumatlas::layout::layout(&sizes, &atlas, min_size, None, None).unwrap())
    });
    group.bench_function("shape", |b| {
        b.iter(|| {
            let shapes: lumatlas::layout::Shapes = &shapes;
            lumatlas::layout::layout(&sizes, &atlas, min_size, Some(shapes), None).unwrap()
        })
    });
    group.finish();
}

/// The first atlas of a bake of the room into one 1024² atlas: the kind of image the bake
/// encodes (charts of texture detail and smooth light, separated by dilated gutters).
fn baked_atlas() -> image::RgbImage {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("samples/room.glb");
    let mut settings = Settings::default();
    settings.atlas.atlases = 1;
    settings.atlas.atlas_size = 1024;
    let scene = lumatlas::scene::load(&path, &settings.input).expect("the room loads");
    let mut first = None;
    let mut sink = |_: lumatlas::AtlasId, atlas: &lumatlas::BakedAtlas| {
        first.get_or_insert_with(|| atlas.display.clone());
        Ok(())
    };
    lumatlas::bake(&scene, &settings, &lumatlas::Quiet, &mut sink).expect("the room bakes");
    first.expect("one atlas")
}

fn png(c: &mut Criterion) {
    let atlas = baked_atlas();
    let mut group = quick(c, "png/encode", 8);
    // Zlib's levels take 0.15 to 0.6 s per atlas (as for `layout`).
    group.sampling_mode(SamplingMode::Flat);
    group.throughput(Throughput::Bytes(atlas.as_raw().len() as u64));
    for (name, compression) in [
        ("fast", PngCompression::Fast),
        ("default", PngCompression::Default),
        ("best", PngCompression::Best),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut bytes = Vec::new();
                lumatlas::write::encode_png(&mut bytes, &atlas, compression).unwrap();
                bytes.len()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, stages, png);
criterion_main!(benches);
