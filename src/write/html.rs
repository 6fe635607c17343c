//! `report.html`: a bake at a glance, opened from disk with no network. A summary (the input,
//! the atlases, the measured error, triangles in and out, time and memory per stage), then per
//! atlas a thumbnail with its charts outlined beside a heat map of where its displayed error
//! is. The pictures are small PNGs beside it (`report_atlas_NN.png`, `report_error_NN.png`).
//! Served by `lumatlas view`, the page adds a live 3D view of the VRML97 and the glTF scene in
//! X_ITE, which the server ships (browsers do not let a page from `file://` fetch scene files).

use std::io::Write;
use std::path::Path;

use image::{Rgb, RgbImage};

use crate::layout::Layout;
use crate::metrics::HeatMap;
use crate::report::Report;
use crate::settings::{PngCompression, Settings};
use crate::write::{atomic_write, write_png, WriteError};

/// The report's file name.
pub const REPORT_HTML: &str = "report.html";
/// Longer side of an atlas thumbnail, pixels.
pub const THUMBNAIL: u32 = 512;
/// The heat map's colour scale ends here, display levels (8 levels is a clearly visible step).
pub const HEAT_TOP_LEVELS: f32 = 8.0;

/// An atlas scaled down to [`THUMBNAIL`] (never up).
pub fn thumbnail(display: &RgbImage) -> RgbImage {
    let (w, h) = display.dimensions();
    let longer = w.max(h).max(1);
    if longer <= THUMBNAIL {
        return display.clone();
    }
    let scale = |side: u32| ((side as u64 * THUMBNAIL as u64) / longer as u64).max(1) as u32;
    image::imageops::thumbnail(display, scale(w), scale(h))
}

/// Outlines each chart's padded rectangle of atlas `atlas` on its thumbnail.
pub fn outline_charts(thumbnail: &mut RgbImage, layout: &Layout, atlas: usize, padding: u32) {
    let placed = &layout.atlases[atlas];
    let (tw, th) = thumbnail.dimensions();
    let (sx, sy) = (
        tw as f64 / placed.width.max(1) as f64,
        th as f64 / placed.height.max(1) as f64,
    );
    let colour = Rgb([255, 64, 160]);
    for chart in &placed.charts {
        let (w, h) = if chart.placement.rotated {
            (chart.height, chart.width)
        } else {
            (chart.width, chart.height)
        };
        let x0 = (chart.placement.x as f64 * sx) as u32;
        let y0 = (chart.placement.y as f64 * sy) as u32;
        let x1 = (((chart.placement.x + w + 2 * padding) as f64 * sx) as u32).min(tw - 1);
        let y1 = (((chart.placement.y + h + 2 * padding) as f64 * sy) as u32).min(th - 1);
        for x in x0.min(tw - 1)..=x1 {
            thumbnail.put_pixel(x, y0.min(th - 1), colour);
            thumbnail.put_pixel(x, y1, colour);
        }
        for y in y0.min(th - 1)..=y1 {
            thumbnail.put_pixel(x0.min(tw - 1), y, colour);
            thumbnail.put_pixel(x1, y, colour);
        }
    }
}

/// The heat map as an image: dark grey where no probe fell, else black (0 levels) through
/// blue, green and yellow to red at [`HEAT_TOP_LEVELS`] and beyond.
pub fn heat_image(heat: &HeatMap) -> RgbImage {
    let stops = [
        (0.0, [0.0, 0.0, 0.0]),
        (0.25, [0.0, 0.2, 1.0]),
        (0.5, [0.0, 0.8, 0.2]),
        (0.75, [1.0, 0.9, 0.0]),
        (1.0, [1.0, 0.0, 0.0]),
    ];
    RgbImage::from_fn(heat.width, heat.height, |x, y| {
        match heat.levels[(y * heat.width + x) as usize] {
            None => Rgb([48, 48, 48]),
            Some(levels) => {
                let t = (levels / HEAT_TOP_LEVELS).clamp(0.0, 1.0);
                let k = stops.windows(2).position(|s| t <= s[1].0).unwrap_or(3);
                let ((t0, c0), (t1, c1)) = (stops[k], stops[k + 1]);
                let f = (t - t0) / (t1 - t0);
                Rgb(std::array::from_fn(|i| {
                    ((c0[i] + (c1[i] - c0[i]) * f) * 255.0).round() as u8
                }))
            }
        }
    })
}

/// Writes the pictures of atlas `i` (its thumbnail, outlined, and its heat map).
pub fn write_pictures(
    dir: &Path,
    i: usize,
    thumbnail: &RgbImage,
    heat: Option<&HeatMap>,
    compression: PngCompression,
) -> Result<(), WriteError> {
    write_png(&dir.join(atlas_picture(i)), thumbnail, compression)?;
    if let Some(heat) = heat {
        write_png(&dir.join(error_picture(i)), &heat_image(heat), compression)?;
    }
    Ok(())
}

/// The picture of the `k`-th worst chart: as written, beside its reference.
pub fn worst_picture(k: usize) -> String {
    format!("report_worst_{k}.png")
}

fn atlas_picture(i: usize) -> String {
    format!("report_atlas_{i:02}.png")
}

fn error_picture(i: usize) -> String {
    format!("report_error_{i:02}.png")
}

/// Text for HTML: `&`, `<`, `>` and `"` escaped.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Writes `report.html` for `report`, baked with `settings`, into `dir`, beside the pictures
/// [`write_pictures`] wrote.
pub fn write(dir: &Path, report: &Report, settings: &Settings) -> Result<(), WriteError> {
    atomic_write(&dir.join(REPORT_HTML), |w| write_to(w, report, settings))
}

/// The HTML text.
pub fn write_to(w: &mut impl Write, report: &Report, settings: &Settings) -> std::io::Result<()> {
    let e = &report.error;
    writeln!(w, "<!DOCTYPE html>")?;
    writeln!(w, "<html lang=\"en\"><head><meta charset=\"utf-8\">")?;
    writeln!(w, "<title>lumatlas: {}</title>", escape(&report.input))?;
    // No favicon request: the server has none, and a 404 is a console error.
    writeln!(w, "<link rel=\"icon\" href=\"data:,\">")?;
    writeln!(
        w,
        "<style>body{{font:14px system-ui,sans-serif;margin:2em;background:#fafafa;color:#222}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{padding:2px 10px;text-align:left;\
         border-bottom:1px solid #ddd}}td.n{{text-align:right}}figure{{display:inline-block;\
         margin:0 1em 1em 0;vertical-align:top}}img{{border:1px solid #999;max-width:512px}}\
         img.heat,img.crop{{image-rendering:pixelated}}img.crop{{max-height:256px}}\
         img.heat{{width:512px}}</style></head><body>"
    )?;
    writeln!(w, "<h1>{}</h1>", escape(&report.input))?;
    writeln!(w, "<table>")?;
    let row =
        |w: &mut dyn Write, k: &str, v: String| writeln!(w, "<tr><th>{k}</th><td>{v}</td></tr>");
    row(w, "PSNR", format!("{:.1} dB", e.psnr))?;
    row(
        w,
        "error",
        format!(
            "RMSE {:.2}, p99 {:.1}, p99.9 {:.1}, max {:.0} display levels; mean relative {:.1} % \
             ({} points on the output mesh)",
            e.rmse,
            e.p99,
            e.p999,
            e.max,
            100.0 * e.rel_error_mean,
            e.samples
        ),
    )?;
    if let Some(closed) = &report.closed_loop {
        row(w, "closed loop", escape(&closed.summary()))?;
    }
    // Interior against border points per level: a border far under the interior is a viewer's
    // mipmaps averaging a chart with its neighbour.
    let per_level = |levels: &[crate::metrics::MipLevelError]| -> String {
        (levels.iter())
            .map(|m| {
                format!(
                    "{}: {:.1} / {:.1}",
                    m.level, m.interior_psnr_db, m.border_psnr_db
                )
            })
            .collect::<Vec<_>>()
            .join("; ")
    };
    if !e.mip_levels.is_empty() {
        row(
            w,
            "mip levels",
            format!(
                "PSNR inside / at chart borders, dB (safe up to level {}): {}",
                settings.atlas.mip_levels,
                per_level(&e.mip_levels)
            ),
        )?;
    }
    if let Some(t) = &e.transcoded {
        row(
            w,
            "KTX2",
            format!(
                "{}, as a viewer transcodes it to {}: PSNR {:.1} dB, p99.9 {:.1}, max {:.0}                  display levels; its own mip chain, inside / at chart borders, dB: {}",
                report.gpu_memory.format.name(),
                t.target.to_uppercase(),
                t.psnr_db,
                t.p999,
                t.max,
                per_level(&t.mip_levels)
            ),
        )?;
    }
    let mib = |bytes: u64| bytes as f64 / (1024.0 * 1024.0);
    let memory = &report.gpu_memory;
    row(
        w,
        "GPU memory",
        format!(
            "{:.1} MiB as RGBA8, {:.1} MiB as shipped ({}), with full mip chains; files {:.1} MiB",
            mib(memory.rgba8_bytes),
            mib(memory.shipped_bytes),
            memory.shipped_as.to_uppercase(),
            mib(memory.file_bytes)
        ),
    )?;
    row(
        w,
        "triangles",
        format!("{} in, {} out", report.triangles_in, report.triangles_out),
    )?;
    row(
        w,
        "charts",
        format!("{} ({} tiled)", report.charts, report.charts_tiled),
    )?;
    let sizes: Vec<String> = report
        .atlases
        .iter()
        .map(|a| format!("{}×{}", a.width, a.height))
        .collect();
    row(
        w,
        "atlases",
        format!("{}: {}", report.atlases.len(), sizes.join(", ")),
    )?;
    row(
        w,
        "tone map",
        escape(&format!(
            "{:?} {:?}, white {:.4}",
            report.tonemap.operator, report.tonemap.quantity, report.tonemap.white
        )),
    )?;
    row(
        w,
        "peak memory",
        format!("{:.0} MB", report.peak_rss_bytes as f64 / 1e6),
    )?;
    if !report.warnings.is_empty() {
        // What the input had that the bake counted, dropped or ignored (report.json's warnings).
        let warnings: Vec<String> = (report.warnings.iter())
            .map(|(k, v)| match v.as_array() {
                Some(names) => {
                    let names: Vec<&str> = names.iter().filter_map(|n| n.as_str()).collect();
                    format!("{k}: {}", names.join(", "))
                }
                None => format!("{k}: {v}"),
            })
            .collect();
        row(w, "input warnings", escape(&warnings.join("; ")))?;
    }
    writeln!(w, "</table>")?;
    write_live(w, report)?;
    write_options(w, settings)?;
    writeln!(w, "<h2>Time and memory per stage</h2><table>")?;
    writeln!(w, "<tr><th>stage</th><th>seconds</th><th>peak MB</th></tr>")?;
    for (stage, s) in &report.timings_s {
        let peak = report
            .peak_rss_bytes_by_stage
            .get(stage)
            .map(|b| format!("{:.0}", *b as f64 / 1e6))
            .unwrap_or_default();
        writeln!(
            w,
            "<tr><td>{}</td><td class=\"n\">{s:.2}</td><td class=\"n\">{peak}</td></tr>",
            escape(stage)
        )?;
    }
    writeln!(w, "</table>")?;
    if !e.worst_charts.is_empty() {
        writeln!(w, "<h2>Worst charts</h2><table>")?;
        writeln!(
            w,
            "<tr><th>chart</th><th>material</th><th>centre (m)</th><th>RMSE</th><th>points</th>\
             <th>as written | exact reference, same texels</th></tr>"
        )?;
        for (k, c) in e.worst_charts.iter().enumerate() {
            writeln!(
                w,
                "<tr><td>{}</td><td>{}</td><td>{:.2} {:.2} {:.2}</td><td class=\"n\">{:.2}</td>\
                 <td class=\"n\">{}</td><td><img class=\"crop\" src=\"{}\" alt=\"chart {} as \
                 written and its reference\"></td></tr>",
                c.chart,
                escape(&c.material),
                c.centre[0],
                c.centre[1],
                c.centre[2],
                c.rmse,
                c.points,
                worst_picture(k),
                c.chart
            )?;
        }
        writeln!(w, "</table>")?;
    }
    writeln!(
        w,
        "<h2>Atlases</h2><p>Each atlas with its charts' rectangles outlined, and where its \
         displayed error is: per cell the largest channel error of the points measured there, \
         black at 0 through blue, green and yellow to red at {HEAT_TOP_LEVELS:.0} levels and \
         beyond; grey where no point fell.</p>"
    )?;
    for (i, a) in report.atlases.iter().enumerate() {
        writeln!(
            w,
            "<h3>{} ({}×{}, {} charts, {:.0} % covered, texels {:.1} mm on average)</h3>",
            escape(&a.file),
            a.width,
            a.height,
            a.charts,
            100.0 * a.useful,
            1000.0 * a.texel_size_m
        )?;
        writeln!(
            w,
            "<figure><img src=\"{}\" alt=\"{} with its charts outlined\"><figcaption>atlas\
             </figcaption></figure>",
            atlas_picture(i),
            escape(&a.file)
        )?;
        if i < e.heat_maps.len() {
            writeln!(
                w,
                "<figure><img class=\"heat\" src=\"{}\" alt=\"error of {}\"><figcaption>error\
                 </figcaption></figure>",
                error_picture(i),
                escape(&a.file)
            )?;
        }
    }
    writeln!(w, "</body></html>")
}

/// Every option of the bake, a row per stage's settings as the library holds them (so nothing
/// is left out or renamed on the way: the names are `Settings`' fields, documented there).
fn write_options(w: &mut impl Write, settings: &Settings) -> std::io::Result<()> {
    writeln!(
        w,
        "<details><summary>Options (every setting of the bake)</summary><table class=\"options\">"
    )?;
    let Settings {
        input,
        charts,
        tonemap,
        texture,
        compress,
        allocation,
        atlas,
        simplify,
        output,
    } = settings;
    let rows: [(&str, String); 9] = [
        ("input", format!("{input:?}")),
        ("charts", format!("{charts:?}")),
        ("tonemap", format!("{tonemap:?}")),
        ("texture", format!("{texture:?}")),
        ("compress", format!("{compress:?}")),
        ("allocation", format!("{allocation:?}")),
        ("atlas", format!("{atlas:?}")),
        ("simplify", format!("{simplify:?}")),
        ("output", format!("{output:?}")),
    ];
    for (stage, value) in rows {
        writeln!(
            w,
            "<tr><th>{stage}</th><td><code>{}</code></td></tr>",
            escape(&value)
        )?;
    }
    writeln!(w, "</table></details>")
}

/// The scenes the live view offers (label, file), from the report's file list.
fn scenes(report: &Report) -> Vec<(&'static str, &str)> {
    let find = |ext: &str| report.files.iter().find(|f| f.ends_with(ext));
    let mut scenes = Vec::new();
    if let Some(f) = find(".wrl") {
        scenes.push(("VRML97", f.as_str()));
    }
    if let Some(f) = find(".gltf").or_else(|| find(".glb")) {
        // X_ITE reads no MOZ_lightmap: a lightmap bake's glTF shows its base colours under
        // X_ITE's headlight, which the button must say.
        let label = if report.lightmap.is_some() {
            "glTF without its lightmap (X_ITE reads no MOZ_lightmap)"
        } else {
            "glTF"
        };
        scenes.push((label, f.as_str()));
    }
    scenes
}

/// The live view: a note when the page comes from disk; served, X_ITE with a button per
/// scene and a list of the loaded scene's viewpoints. `#live` carries `data-state` (loading,
/// loaded, failed) and `data-scene` for scripts that wait on it (the suite's browser test).
fn write_live(w: &mut impl Write, report: &Report) -> std::io::Result<()> {
    let scenes = scenes(report);
    if scenes.is_empty() {
        return Ok(());
    }
    let list: Vec<String> = scenes
        .iter()
        .map(|(label, file)| serde_json::json!({ "label": label, "file": file }).to_string())
        .collect();
    writeln!(
        w,
        "<h2>Live view</h2><div id=\"live\" data-state=\"off\" data-scenes=\"{}\">\
         <p id=\"live-note\">Run <code>lumatlas view</code> on this folder to see the scenes \
         here: browsers do not let a page opened from disk load scene files.</p></div>",
        escape(&format!("[{}]", list.join(",")))
    )?;
    writeln!(w, "<script>{LIVE_SCRIPT}</script>")
}

/// The live view's script (see [`write_live`]); X_ITE's API: `browser.loadURL`, the scene's
/// root nodes and their `children`, a viewpoint's `set_bind`.
const LIVE_SCRIPT: &str = include_str!("live.js");
