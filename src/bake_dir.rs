//! The whole job of `lumatlas bake`: a scene file baked into a folder of atlases, scenes and
//! `report.json`, as one unit ([`crate::outdir`]): every check that needs no work comes first,
//! the files are written into a staging folder, and they replace the folder's earlier bake only
//! once all are written. A failure leaves the folder as it was.
//!
//! ```
//! use lumatlas::{bake_dir::bake_to_dir, Quiet, Settings};
//! use std::path::Path;
//!
//! let out = std::env::temp_dir().join(format!("lumatlas-doc-{}", std::process::id()));
//! let report = bake_to_dir(
//!     Path::new("samples/cornell.glb"),
//!     &out,
//!     &Settings::default(),
//!     false, // refuse a folder holding files no earlier bake wrote
//!     &Quiet,
//! )?;
//! assert!(out.join("scene.wrl").exists() && out.join("report.json").exists());
//! assert!(report.error.psnr > 40.0);
//! # std::fs::remove_dir_all(&out).unwrap();
//! # Ok::<(), lumatlas::error::BakeDirError>(())
//! ```

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use crate::error::{BakeDirError, BakeError};
use crate::report::{LightmapReport, Report};
use crate::settings::{GltfMode, LightmapEncoding, Settings};
use crate::shading::Quantity;
use crate::tonemap::{ToneMap, TonemapSettings};
use crate::write::gltf::Look;
use crate::{AtlasId, BakedAtlas, Observer};

/// Bakes the scene file `input` into the folder `target` (see the module documentation) and
/// returns the report it wrote there. `force` allows a folder holding files no earlier bake
/// recorded: only lumatlas's outputs there are replaced. The observer hears the stage lines,
/// the input's warnings and the progress of the long stages.
pub fn bake_to_dir(
    input: &Path,
    target: &Path,
    settings: &Settings,
    force: bool,
    observer: &dyn Observer,
) -> Result<Report, BakeDirError> {
    crate::scene::read::check_input(input)?;
    let staging = crate::outdir::prepare(target, input, force)?;
    let output = staging.dir();
    let start = Instant::now();
    let scene = crate::scene::read::load_counting(input, &settings.input).map_err(|failed| {
        // A file of lines only fails with "no triangles", and the skipped lines say why.
        for warning in failed.warnings.lines() {
            observer.warning(&warning);
        }
        BakeDirError::Input(failed.error)
    })?;
    let load_s = start.elapsed().as_secs_f64();
    observer.stage(&format!(
        "load: {}, {} vertices, {} ({load_s:.2} s)",
        crate::count(scene.triangles.len() as u64, "triangle", "triangles"),
        scene.vertices.len(),
        crate::count(scene.materials.len() as u64, "material", "materials")
    ));
    for warning in scene.warnings.lines() {
        observer.warning(&warning);
    }

    // The method: atlases of the quantity, for VRML and the unlit glTF.
    let hdr = settings.output.hdr;
    let png_compression = settings.output.png_compression;
    let html = !settings.output.no_html;
    // report.html's thumbnails, made while each atlas is in memory (512² RGB each), by atlas:
    // the closed loop may bake the atlases again, and then they replace the earlier ones.
    let mut thumbnails = Vec::new();
    let mut written = 0;
    // Per atlas, its size and the bytes of its file as shipped (KTX2, else PNG), for the GPU
    // memory; by atlas too, as the thumbnails.
    let mut shipped: Vec<((u32, u32), u64)> = Vec::new();
    let mut sink = |id: AtlasId, atlas: &BakedAtlas| -> Result<(), BakeError> {
        written = written.max(id.0 + 1);
        if html {
            thumbnails.truncate(id.0 as usize);
            thumbnails.push(crate::write::html::thumbnail(atlas.display));
        }
        let png = output.join(atlas_file("atlas", id, "png"));
        crate::write::write_png(&png, atlas.display, png_compression)
            .map_err(|e| write_failure(&png, e))?;
        let mut bytes = std::fs::metadata(&png).map_or(0, |m| m.len());
        if let Some(file) = atlas.ktx2 {
            let ktx2 = output.join(atlas_file("atlas", id, "ktx2"));
            crate::write::atomic_write(&ktx2, |w| w.write_all(file))
                .map_err(|e| write_failure(&ktx2, e))?;
            bytes = file.len() as u64;
        }
        shipped.truncate(id.0 as usize);
        shipped.push((atlas.display.dimensions(), bytes));
        if hdr {
            let exr = output.join(atlas_file("atlas", id, "exr"));
            crate::raster::write_exr(&exr, atlas.image).map_err(|e| write_failure(&exr, e))?;
        }
        Ok(())
    };
    let baked = crate::bake(&scene, settings, observer, &mut sink)?;
    remove_atlases(output, "atlas", baked.layout.atlases.len(), written)?;
    let atlases: Vec<String> = (0..baked.layout.atlases.len())
        .map(|i| atlas_file("atlas", AtlasId(i as u32), "png"))
        .collect();
    let ktx2: Vec<String> = match settings.output.texture_format.codec() {
        Some(_) => (0..baked.layout.atlases.len())
            .map(|i| atlas_file("atlas", AtlasId(i as u32), "ktx2"))
            .collect(),
        None => Vec::new(),
    };
    let mut gpu_memory = crate::gpu_texture::GpuMemory::new(settings.output.texture_format);
    for &(size, bytes) in shipped.iter().take(baked.layout.atlases.len()) {
        gpu_memory.add(size, bytes);
    }

    let start = Instant::now();
    let mesh = &baked.mesh;
    crate::write::vrml::write(output, mesh, &atlases)?;
    let lightmap_report = match settings.output.gltf_mode {
        GltfMode::Unlit => {
            let look = Look::Unlit {
                atlases: &atlases,
                ktx2: &ktx2,
            };
            crate::write::gltf::write(output, mesh, look, settings.output.glb)?;
            None
        }
        GltfMode::Lightmap => Some(lightmap(output, &scene, settings, &baked, observer)?),
    };
    let write_s = start.elapsed().as_secs_f64();
    let gltf = if settings.output.glb {
        "scene.glb"
    } else {
        "scene.gltf, scene.bin"
    };
    observer.stage(&format!(
        "write: {gltf}, scene.wrl with {} ({write_s:.2} s)",
        crate::count(mesh.triangle_count() as u64, "triangle", "triangles")
    ));

    let timings = [("load".to_string(), load_s), ("write".to_string(), write_s)]
        .into_iter()
        .collect();
    let mut report = crate::report::build(input, &scene, &baked, &atlases, timings);
    report.triangles_out = mesh.triangle_count();
    report.gpu_memory = gpu_memory;
    report.lightmap = lightmap_report;
    // report.html and its pictures before report.json, whose file list records them; the
    // report's live view finds the scenes in the list so far.
    report.files = staging.written()?;
    if html {
        let padding = baked.layout_padding;
        for (i, mut thumbnail) in thumbnails.into_iter().enumerate() {
            crate::write::html::outline_charts(&mut thumbnail, &baked.layout, i, padding);
            let heat = report.error.heat_maps.get(i);
            crate::write::html::write_pictures(output, i, &thumbnail, heat, png_compression)?;
        }
        for (k, worst) in report.error.worst_charts.iter().enumerate() {
            if let Some(picture) = worst_chart(output, &scene, &baked, worst.chart, settings)? {
                let name = crate::write::html::worst_picture(k);
                crate::write::write_png(&output.join(name), &picture, png_compression)?;
            }
        }
        crate::write::html::write(output, &report, settings)?;
    }
    report.files = staging.written()?;
    report.files.push(crate::outdir::REPORT.to_string());
    report.files.sort();
    crate::report::write(output, &report)?;
    let target = staging.target().to_path_buf();
    staging.commit()?;
    observer.stage(&format!(
        "report: {}",
        target.join(crate::outdir::REPORT).display()
    ));
    Ok(report)
}

/// A worst chart for report.html: its texels as written (cropped from its atlas, in the chart's
/// own orientation) beside the exact reference at the same texels (the box mean of the stage's
/// jittered samples, tone-mapped alike); grey where no sample hits the chart. None for a chart
/// no atlas holds.
fn worst_chart(
    output: &Path,
    scene: &crate::Scene,
    baked: &crate::Baked,
    chart: u32,
    settings: &Settings,
) -> Result<Option<image::RgbImage>, BakeDirError> {
    let found = baked
        .layout
        .atlases
        .iter()
        .enumerate()
        .find_map(|(a, atlas)| {
            atlas
                .charts
                .iter()
                .find(|p| p.chart == chart as usize)
                .map(|p| (a, p))
        });
    let Some((a, placed)) = found else {
        return Ok(None);
    };
    let path = output.join(atlas_file("atlas", AtlasId(a as u32), "png"));
    let atlas = image::open(&path)
        .map_err(|e| crate::write::WriteError::Encode(format!("{}: {e}", path.display())))?
        .to_rgb8();
    let frame = placed.frame();
    let (mean, covered) = crate::chart_texture::render_linear(
        scene,
        &baked.charts[chart as usize],
        &frame,
        settings.texture.jitter,
        settings.texture.quantity,
    );
    let (w, h) = (frame.width, frame.height);
    let pad = baked.layout_padding;
    let grey = image::Rgb([96, 96, 96]);
    let gap = 4;
    let mut picture = image::RgbImage::from_pixel(2 * w + gap, h, image::Rgb([255, 255, 255]));
    for y in 0..h {
        for x in 0..w {
            let k = (y * w + x) as usize;
            // The atlas texel of chart texel (x, y): past the padding, transposed if rotated
            // (as raster::assemble places it).
            let (ax, ay) = match placed.placement.rotated {
                false => (placed.placement.x + pad + x, placed.placement.y + pad + y),
                true => (placed.placement.x + pad + y, placed.placement.y + pad + x),
            };
            let written = match atlas.get_pixel_checked(ax, ay) {
                Some(p) if covered[k] => *p,
                _ => grey,
            };
            let reference = if covered[k] {
                let d = baked.tonemap.display(mean[k]);
                image::Rgb(d.to_array().map(|c| c.round().clamp(0.0, 255.0) as u8))
            } else {
                grey
            };
            picture.put_pixel(x, y, written);
            picture.put_pixel(w + gap + x, y, reference);
        }
    }
    Ok(Some(crate::write::html::thumbnail(&picture)))
}

/// The name of atlas `id`: `PREFIX_NN.EXTENSION`.
fn atlas_file(prefix: &str, id: AtlasId, extension: &str) -> String {
    format!("{prefix}_{:02}.{extension}", id.0)
}

/// Removes the files of atlases `count..written`, which an earlier bake of the closed loop
/// wrote and the last one did not (it packed into fewer atlases): PNG, EXR and RGBE twin.
fn remove_atlases(
    output: &Path,
    prefix: &str,
    count: usize,
    written: u32,
) -> Result<(), BakeDirError> {
    for id in (count as u32..written).map(AtlasId) {
        let mut names = vec![
            atlas_file(prefix, id, "png"),
            atlas_file(prefix, id, "exr"),
            atlas_file(prefix, id, "ktx2"),
        ];
        if prefix == "lightmap" {
            names.push(rgbe_file(id));
        }
        for name in names {
            let path = output.join(name);
            match std::fs::remove_file(&path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(crate::outdir::OutdirError::Io { path, source: e }.into())
                }
                _ => {}
            }
        }
    }
    Ok(())
}

/// The shared-exponent twin of `lightmap_NN.png` (`--lightmap-encoding rgbe`).
fn rgbe_file(id: AtlasId) -> String {
    format!("lightmap_{:02}_rgbe.png", id.0)
}

/// A writer's error as the bake's: the writer's message already names the path, so only its
/// cause is kept (else "cannot write X: cannot write X: ...").
fn write_failure(path: &Path, e: crate::write::WriteError) -> BakeError {
    match e {
        crate::write::WriteError::Io { path, source } => BakeError::Write {
            path,
            message: source.to_string(),
        },
        crate::write::WriteError::Encode(message) => BakeError::Write {
            path: path.to_path_buf(),
            message,
        },
    }
}

/// `--gltf-mode lightmap`: a second bake of illuminance alone (no texture detail, so far
/// smaller atlases), the input's base colour textures exported, and `scene.gltf` with the input
/// materials on TEXCOORD_0 and the illuminance atlases on TEXCOORD_1 through `MOZ_lightmap`.
fn lightmap(
    output: &Path,
    scene: &crate::Scene,
    settings: &Settings,
    main: &crate::Baked,
    observer: &dyn Observer,
) -> Result<LightmapReport, BakeDirError> {
    let mut lm = settings.clone();
    lm.texture.quantity = Quantity::Illuminance;
    lm.tonemap = TonemapSettings::default();
    let png_compression = settings.output.png_compression;
    let encoding = settings.output.lightmap_encoding;
    let hdr = settings.output.hdr;
    let mut written = 0;
    let mut sink = |id: AtlasId, atlas: &BakedAtlas| -> Result<(), BakeError> {
        written = written.max(id.0 + 1);
        let png = output.join(atlas_file("lightmap", id, "png"));
        let (image, white) = (atlas.image, atlas.tonemap.white);
        let lightmap = crate::raster::linear_rgb8(image, white);
        crate::write::write_png(&png, &lightmap, png_compression)
            .map_err(|e| write_failure(&png, e))?;
        if encoding == LightmapEncoding::Rgbe {
            let twin = output.join(rgbe_file(id));
            let rgbe = crate::raster::rgbe8(image, white);
            crate::write::write_png(&twin, &rgbe, png_compression)
                .map_err(|e| write_failure(&twin, e))?;
        }
        if hdr {
            // Illuminance in lux, unclipped: the lightmap bake's quantity.
            let exr = output.join(atlas_file("lightmap", id, "exr"));
            crate::raster::write_exr(&exr, image).map_err(|e| write_failure(&exr, e))?;
        }
        Ok(())
    };
    observer.stage("lightmap: baking illuminance atlases");
    let baked = crate::bake(scene, &lm, observer, &mut sink)?;
    remove_atlases(output, "lightmap", baked.layout.atlases.len(), written)?;
    let ids = (0..baked.layout.atlases.len()).map(|i| AtlasId(i as u32));
    let lightmaps: Vec<String> = ids
        .clone()
        .map(|id| atlas_file("lightmap", id, "png"))
        .collect();
    let rgbe: Vec<String> = match encoding {
        LightmapEncoding::Rgbe => ids.map(rgbe_file).collect(),
        LightmapEncoding::Linear => Vec::new(),
    };
    // The input's base colour textures, as files beside the scene.
    let mut textures = Vec::with_capacity(scene.textures.len());
    for (i, texture) in scene.textures.iter().enumerate() {
        let name = format!("texture_{i:02}.png");
        crate::write::write_png(&output.join(&name), &texture.image, png_compression)?;
        textures.push(name);
    }
    let (charts, layout) = (&baked.charts, &baked.layout);
    let split = crate::output::Split::Material;
    let mut mesh = crate::output::build(scene, charts, layout, baked.layout_padding, split);
    let placing = (charts.as_slice(), layout, baked.layout_padding);
    // The regions the unlit mesh's simplification had to keep are kept here too.
    let kept = &baked.simplification.kept;
    crate::simplify::simplify(
        &mut mesh,
        settings.simplify.max_error_m,
        Some(placing),
        kept,
    );
    let scale = baked.tonemap.white;
    let intensity = lightmap_intensity(scale, &main.tonemap);
    let look = Look::Lightmap {
        scene,
        textures: &textures,
        lightmaps: &lightmaps,
        rgbe: &rgbe,
        intensity,
    };
    crate::write::gltf::write(output, &mesh, look, settings.output.glb)?;
    Ok(LightmapReport {
        files: lightmaps,
        encoding,
        rgbe_files: rgbe,
        scale_lux: scale,
        intensity,
        triangles: mesh.triangle_count(),
        atlases: baked
            .layout
            .atlases
            .iter()
            .map(|a| (a.width, a.height))
            .collect(),
    })
}

/// The `MOZ_lightmap` intensity (README, "Lightmap convention"): viewers show
/// `texel × intensity × ρ/π`; a texel t means `t × scale` lux, so intensity `scale / L_white`
/// shows ρE/π relative to the main bake's white luminance (white / π for an illuminance bake).
fn lightmap_intensity(scale: f32, main: &ToneMap) -> f32 {
    let white_luminance = match main.quantity {
        Quantity::Luminance => main.white,
        Quantity::Illuminance => main.white / std::f32::consts::PI,
    };
    scale / white_luminance
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atlases_an_earlier_pass_wrote_past_the_last_count_are_removed() {
        let dir = std::env::temp_dir().join(format!("lumatlas-remove-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let names = [
            "atlas_00.png",
            "atlas_01.png",
            "atlas_02.png",
            "atlas_02.exr",
            "atlas_03.png",
            "lightmap_02.png",
            "lightmap_02_rgbe.png",
        ];
        for name in names {
            std::fs::write(dir.join(name), b"").unwrap();
        }
        remove_atlases(&dir, "atlas", 2, 4).unwrap();
        remove_atlases(&dir, "lightmap", 2, 3).unwrap();
        let mut left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        left.sort();
        assert_eq!(left, ["atlas_00.png", "atlas_01.png"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
