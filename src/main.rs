//! The `lumatlas` command line: turns arguments into `Settings` and calls the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use lumatlas::chart_texture::TextureSettings;
use lumatlas::charts::{ChartMethod, ChartSettings};
use lumatlas::compress::CompressSettings;
use lumatlas::error::ErrorKind;
use lumatlas::output::Split;
use lumatlas::report::LightmapReport;
use lumatlas::scene::{LoadOptions, MemoryLimit, MissingIlluminance};
use lumatlas::settings::{AllocationMethod, AllocationSettings, AtlasSettings, Packer};
use lumatlas::settings::{GltfMode, OutputSettings, PngCompression, SimplifySettings};
use lumatlas::shading::Quantity;
use lumatlas::tonemap::ToneMap;
use lumatlas::tonemap::{Operator, TonemapSettings, White};
use lumatlas::write::gltf::Look;
use lumatlas::{AtlasId, BakeError, BakedAtlas, Settings};

#[derive(Parser)]
#[command(
    name = "lumatlas",
    version,
    about = "Bake lighting-simulation glTF scenes into texture atlases"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args)]
struct InputArgs {
    /// Name of the per-vertex illuminance attribute (FLOAT VEC3 or SCALAR, lux).
    #[arg(long, default_value = lumatlas::scene::read::DEFAULT_ATTRIBUTE)]
    attribute: String,
    /// What to do with a triangle primitive that lacks the attribute.
    #[arg(long, value_enum, default_value_t = MissingIlluminance::Error)]
    missing_illuminance: MissingIlluminance,
    /// Most triangles the scene may hold after instancing (checked before any geometry is read).
    #[arg(long, default_value_t = lumatlas::scene::read::DEFAULT_MAX_TRIANGLES)]
    max_triangles: u64,
}

/// Options of the bake stages (defaults as in `Settings`).
#[derive(clap::Args)]
struct BakeArgs {
    /// Stage 1: who makes the charts: planar (ours, by normal angle, one plane each) or xatlas
    /// (xatlas's charts and per-chart parametrisation).
    #[arg(long, value_enum, default_value_t = ChartMethod::Planar)]
    charts: ChartMethod,
    /// Stage 1: largest angle between a triangle's normal and its chart's direction, degrees.
    #[arg(long, default_value_t = lumatlas::charts::DEFAULT_NORMAL_ANGLE_DEG)]
    normal_angle: f64,
    /// Stage 2: texel size, metres (never coarser than the base colour texture on a chart).
    #[arg(long, default_value_t = lumatlas::chart_texture::DEFAULT_TEXEL_M)]
    texel: f64,
    /// Stage 2: stratified samples per texel.
    #[arg(long, default_value_t = lumatlas::chart_texture::DEFAULT_JITTER)]
    jitter: u32,
    /// Stage 2: what the textures hold.
    #[arg(long, value_enum, default_value_t = Quantity::Luminance)]
    quantity: Quantity,
    /// Tone-mapping operator.
    #[arg(long, value_enum, default_value_t = Operator::Linear)]
    tonemap: Operator,
    /// White point in the quantity's units (cd/m² or lux), or "auto" (99th percentile over area).
    #[arg(long, default_value = "auto", value_parser = parse_white)]
    white: White,
    /// Stage 3: "good enough", levels of 255: no chart is refined once its largest texel error
    /// is below this (the paper's rule: halve while every texel is within it of its 2×2 mean).
    #[arg(long, default_value_t = lumatlas::compress::DEFAULT_THRESHOLD)]
    threshold: f32,
    /// How chart resolutions are chosen: error (per-chart error curves, one multiplier under
    /// the budget) or paper (isotropic 2×2 halving, then one common scale).
    #[arg(long, value_enum, default_value_t = AllocationMethod::Error)]
    allocation: AllocationMethod,
    /// The finest texel the error allocation may refine a chart to, metres.
    #[arg(long, default_value_t = lumatlas::settings::DEFAULT_FINEST_TEXEL_M)]
    finest_texel: f64,
    /// Stage 3: smallest chart texture side, texels.
    #[arg(long, default_value_t = lumatlas::compress::DEFAULT_MIN_SIZE)]
    min_size: u32,
    /// Number of atlases.
    #[arg(long, default_value_t = lumatlas::settings::DEFAULT_ATLASES)]
    atlases: u32,
    /// Largest atlas side, texels (a power of two).
    #[arg(long, default_value_t = lumatlas::settings::DEFAULT_ATLAS_SIZE)]
    atlas_size: u32,
    /// How charts are placed in an atlas: shape (coverage masks interlocked), rect (MaxRects
    /// on padded rectangles) or xatlas (xatlas's packer on the charts' triangles).
    #[arg(long, value_enum, default_value_t = Packer::Shape)]
    packer: Packer,
    /// Gutter texels on each side of a chart in an atlas.
    #[arg(long, default_value_t = lumatlas::settings::DEFAULT_PADDING)]
    padding: u32,
    /// Also write atlas_NN.exr with the linear quantity.
    #[arg(long)]
    hdr: bool,
    /// Write scene.glb instead of scene.gltf + scene.bin.
    #[arg(long)]
    glb: bool,
    /// glTF materials: unlit (the baked atlas shows as is) or lightmap (the input's materials
    /// and textures, times an illuminance atlas through MOZ_lightmap).
    #[arg(long, value_enum, default_value_t = GltfMode::Unlit)]
    gltf_mode: GltfMode,
    /// PNG compression of every image written: fast (PNG-tuned DEFLATE), default or best
    /// (zlib levels 6 and 9: up to a third smaller, 30 and 70 times slower to encode).
    #[arg(long, value_enum, default_value_t = PngCompression::Fast)]
    png_compression: PngCompression,
    /// Largest geometric deviation of the simplified output mesh, metres (0: no simplification).
    #[arg(long, default_value_t = lumatlas::settings::DEFAULT_SIMPLIFY_ERROR_M)]
    simplify_error: f64,
}

fn parse_white(s: &str) -> Result<White, String> {
    if s == "auto" {
        return Ok(White::Auto);
    }
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(White::Value(v)),
        _ => Err(format!("\"{s}\" is neither \"auto\" nor a positive number")),
    }
}

fn check_range(what: &str, ok: bool, message: &str) -> Result<(), Failure> {
    if ok {
        Ok(())
    } else {
        Err(Failure {
            kind: ErrorKind::Caller,
            message: format!("{what} {message}"),
        })
    }
}

impl BakeArgs {
    fn settings(&self, input: LoadOptions) -> Result<Settings, Failure> {
        check_range(
            "--normal-angle",
            self.normal_angle > 0.0 && self.normal_angle < 90.0,
            "must be between 0 and 90 degrees",
        )?;
        check_range(
            "--texel",
            self.texel > 0.0 && self.texel.is_finite(),
            "must be a positive number of metres",
        )?;
        check_range(
            "--jitter",
            (1..=256).contains(&self.jitter),
            "must be 1 to 256",
        )?;
        check_range("--threshold", self.threshold > 0.0, "must be positive")?;
        check_range(
            "--finest-texel",
            self.finest_texel > 0.0 && self.finest_texel.is_finite(),
            "must be a positive number of metres",
        )?;
        check_range(
            "--simplify-error",
            self.simplify_error >= 0.0 && self.simplify_error.is_finite(),
            "must be a non-negative number of metres",
        )?;
        check_range("--min-size", self.min_size >= 1, "must be at least 1")?;
        check_range("--atlases", self.atlases >= 1, "must be at least 1")?;
        check_range(
            "--atlas-size",
            self.atlas_size.is_power_of_two() && (16..=16384).contains(&self.atlas_size),
            "must be a power of two from 16 to 16384",
        )?;
        check_range(
            "--padding",
            4 * self.padding < self.atlas_size,
            "must leave at least half the atlas side for charts",
        )?;
        let mut input = input;
        if let Some(limit) = &mut input.memory {
            limit.reserved = lumatlas::memory::bake_bytes(self.atlases, self.atlas_size);
        }
        Ok(Settings {
            input,
            charts: ChartSettings {
                normal_angle_deg: self.normal_angle,
                method: self.charts,
            },
            tonemap: TonemapSettings {
                operator: self.tonemap,
                white: self.white,
            },
            texture: TextureSettings {
                texel_m: self.texel,
                jitter: self.jitter,
                quantity: self.quantity,
            },
            compress: CompressSettings {
                threshold: self.threshold,
                min_size: self.min_size,
            },
            allocation: AllocationSettings {
                method: self.allocation,
                finest_texel_m: self.finest_texel,
            },
            atlas: AtlasSettings {
                atlases: self.atlases,
                atlas_size: self.atlas_size,
                padding: self.padding,
                packer: self.packer,
            },
            simplify: SimplifySettings {
                max_error_m: self.simplify_error,
            },
            output: OutputSettings {
                hdr: self.hdr,
                glb: self.glb,
                gltf_mode: self.gltf_mode,
                png_compression: self.png_compression,
            },
        })
    }
}

#[derive(Subcommand)]
enum Command {
    /// Bake a scene: charts, chart textures, compression (later: atlases and output scenes).
    Bake {
        /// Input .gltf or .glb file.
        input: PathBuf,
        /// Output folder (created if missing), replaced as a whole once the bake is written.
        #[arg(short, long)]
        output: PathBuf,
        /// Print a line per stage.
        #[arg(short, long)]
        verbose: bool,
        /// Bake into a folder that holds files other than an earlier bake's: replace only
        /// lumatlas's outputs there and keep everything else.
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        input_args: InputArgs,
        #[command(flatten)]
        bake_args: BakeArgs,
    },
    /// Print what a scene holds: counts, materials, illuminance statistics, bounds, warnings.
    Inspect {
        /// Input .gltf or .glb file.
        input: PathBuf,
        #[command(flatten)]
        input_args: InputArgs,
    },
    /// Write a deterministic lit sample scene as GLB.
    Sample {
        /// cornell, room, cabin or gallery.
        name: String,
        /// Output .glb file.
        #[arg(short, long)]
        output: PathBuf,
        /// Target triangle count (cabin only; default 1,000,000).
        #[arg(long)]
        triangles: Option<usize>,
    },
}

/// An error as the user sees it: one line, and the exit code of its kind.
struct Failure {
    kind: ErrorKind,
    message: String,
}

impl<E: std::fmt::Display> From<(ErrorKind, E)> for Failure {
    fn from((kind, e): (ErrorKind, E)) -> Self {
        Failure {
            kind,
            message: e.to_string(),
        }
    }
}

impl InputArgs {
    fn options(&self) -> LoadOptions {
        LoadOptions {
            attribute: self.attribute.clone(),
            missing_illuminance: self.missing_illuminance,
            max_triangles: self.max_triangles,
            // The scene alone; a bake adds its own share (`BakeArgs::settings`).
            memory: lumatlas::memory::available().map(|available| MemoryLimit {
                available,
                reserved: 0,
            }),
        }
    }
}

/// `-v`: stage lines on standard error and a progress bar while baking.
struct Verbose {
    on: bool,
    bar: std::sync::OnceLock<indicatif::ProgressBar>,
}

impl Verbose {
    fn line(&self, line: &str) {
        if self.on {
            match self.bar.get() {
                Some(bar) if !bar.is_finished() => bar.println(line),
                _ => eprintln!("{line}"),
            }
        }
    }
}

impl lumatlas::Observer for Verbose {
    fn stage(&self, line: &str) {
        if let Some(bar) = self.bar.get() {
            bar.finish_and_clear();
        }
        self.line(line);
    }

    fn baking(&self, charts: u64) {
        if self.on {
            let bar = indicatif::ProgressBar::new(charts).with_style(
                indicatif::ProgressStyle::with_template(
                    "bake: {bar:40} {pos}/{len} charts, {eta} left",
                )
                .expect("a valid template"),
            );
            let _ = self.bar.set(bar);
        }
    }

    fn baked_one(&self) {
        if let Some(bar) = self.bar.get() {
            bar.inc(1);
        }
    }
}

/// The name of atlas `id`: `PREFIX_NN.EXTENSION`.
fn atlas_file(prefix: &str, id: AtlasId, extension: &str) -> String {
    format!("{prefix}_{:02}.{extension}", id.0)
}

/// A writer's error as the bake's: the writer's message already names the path, so only its
/// cause is kept (else "cannot write X: cannot write X: ...").
fn write_failure(path: &Path, e: lumatlas::write::WriteError) -> BakeError {
    match e {
        lumatlas::write::WriteError::Io { path, source } => BakeError::Write {
            path,
            message: source.to_string(),
        },
        lumatlas::write::WriteError::Encode(message) => BakeError::Write {
            path: path.to_path_buf(),
            message,
        },
    }
}

/// Loads the scene; on failure the warnings counted before it come first (a file of lines only
/// fails with "no triangles", and the skipped lines say why).
fn load(input: &Path, options: &LoadOptions) -> Result<lumatlas::Scene, Failure> {
    lumatlas::scene::read::load_counting(input, options).map_err(|failed| {
        print_warnings(&failed.warnings);
        Failure::from((failed.error.kind(), failed.error))
    })
}

fn print_warnings(warnings: &lumatlas::scene::Warnings) {
    for warning in warnings.lines() {
        eprintln!("lumatlas: warning: {warning}");
    }
}

/// Bakes `input` into `target` as one unit: every check that needs no work (the input is a
/// regular file, the output location is usable) comes first, the files are written into a
/// staging folder, and [`lumatlas::outdir::Staging::commit`] moves them into place only once all
/// are written. A failure drops the staging folder and leaves `target` as it was.
fn bake(
    input: &Path,
    target: &Path,
    verbose: bool,
    force: bool,
    settings: &Settings,
) -> Result<(), Failure> {
    lumatlas::scene::read::check_input(input).map_err(|e| (e.kind(), e))?;
    let staging = lumatlas::outdir::prepare(target, input, force).map_err(|e| (e.kind(), e))?;
    let output = staging.dir();
    let observer = Verbose {
        on: verbose,
        bar: std::sync::OnceLock::new(),
    };
    let start = Instant::now();
    let scene = load(input, &settings.input)?;
    let load_s = start.elapsed().as_secs_f64();
    observer.line(&format!(
        "load: {} triangles, {} vertices, {} materials ({load_s:.2} s)",
        scene.triangles.len(),
        scene.vertices.len(),
        scene.materials.len()
    ));
    print_warnings(&scene.warnings);

    // The method: atlases of the quantity, for VRML and the unlit glTF.
    let hdr = settings.output.hdr;
    let png_compression = settings.output.png_compression;
    let mut sink = |id: AtlasId, atlas: &BakedAtlas| -> Result<(), BakeError> {
        let png = output.join(atlas_file("atlas", id, "png"));
        lumatlas::write::write_png(&png, atlas.display, png_compression)
            .map_err(|e| write_failure(&png, e))?;
        if hdr {
            let exr = output.join(atlas_file("atlas", id, "exr"));
            lumatlas::raster::write_exr(&exr, atlas.image).map_err(|e| write_failure(&exr, e))?;
        }
        Ok(())
    };
    let baked =
        lumatlas::bake(&scene, settings, &observer, &mut sink).map_err(|e| (e.kind(), e))?;
    let files = |prefix: &str, n: usize| -> Vec<String> {
        (0..n)
            .map(|i| atlas_file(prefix, AtlasId(i as u32), "png"))
            .collect()
    };
    let atlases = files("atlas", baked.layout.atlases.len());

    let start = Instant::now();
    let mesh = &baked.mesh;
    lumatlas::write::vrml::write(output, mesh, &atlases).map_err(|e| (ErrorKind::Caller, e))?;
    let mut lightmap_report = None;
    match settings.output.gltf_mode {
        GltfMode::Unlit => {
            let look = Look::Unlit { atlases: &atlases };
            lumatlas::write::gltf::write(output, mesh, look, settings.output.glb)
                .map_err(|e| (ErrorKind::Caller, e))?;
        }
        GltfMode::Lightmap => {
            lightmap_report = Some(lightmap(output, &scene, settings, &baked, &observer)?);
        }
    }
    let write_s = start.elapsed().as_secs_f64();
    let gltf = if settings.output.glb {
        "scene.glb"
    } else {
        "scene.gltf, scene.bin"
    };
    observer.line(&format!(
        "write: {gltf}, scene.wrl with {} triangles ({write_s:.2} s)",
        mesh.triangle_count()
    ));

    let timings = [("load".to_string(), load_s), ("write".to_string(), write_s)]
        .into_iter()
        .collect();
    let mut report = lumatlas::report::build(input, &scene, &baked, &atlases, timings);
    report.triangles_out = mesh.triangle_count();
    report.lightmap = lightmap_report;
    report.files = staging.written().map_err(|e| (e.kind(), e))?;
    report.files.push(lumatlas::outdir::REPORT.to_string());
    report.files.sort();
    lumatlas::report::write(output, &report).map_err(|e| (ErrorKind::Caller, e))?;
    let target = staging.target().to_path_buf();
    staging.commit().map_err(|e| (e.kind(), e))?;
    observer.line(&format!(
        "report: {}",
        target.join(lumatlas::outdir::REPORT).display()
    ));
    Ok(())
}

/// `--gltf-mode lightmap`: a second bake of illuminance alone (no texture detail, so far
/// smaller atlases), the input's base colour textures exported, and `scene.gltf` with the input
/// materials on TEXCOORD_0 and the illuminance atlases on TEXCOORD_1 through `MOZ_lightmap`.
fn lightmap(
    output: &Path,
    scene: &lumatlas::Scene,
    settings: &Settings,
    main: &lumatlas::Baked,
    observer: &Verbose,
) -> Result<LightmapReport, Failure> {
    let mut lm = settings.clone();
    lm.texture.quantity = Quantity::Illuminance;
    lm.tonemap = TonemapSettings::default();
    let png_compression = settings.output.png_compression;
    let mut sink = |id: AtlasId, atlas: &BakedAtlas| -> Result<(), BakeError> {
        let png = output.join(atlas_file("lightmap", id, "png"));
        let lightmap = lumatlas::raster::linear_rgb8(atlas.image, atlas.tonemap.white);
        lumatlas::write::write_png(&png, &lightmap, png_compression)
            .map_err(|e| write_failure(&png, e))
    };
    observer.line("lightmap: baking illuminance atlases");
    let baked = lumatlas::bake(scene, &lm, observer, &mut sink).map_err(|e| (e.kind(), e))?;
    let lightmaps: Vec<String> = (0..baked.layout.atlases.len())
        .map(|i| atlas_file("lightmap", AtlasId(i as u32), "png"))
        .collect();
    // The input's base colour textures, as files beside the scene.
    let mut textures = Vec::with_capacity(scene.textures.len());
    for (i, texture) in scene.textures.iter().enumerate() {
        let name = format!("texture_{i:02}.png");
        lumatlas::write::write_png(&output.join(&name), &texture.image, png_compression)
            .map_err(|e| (ErrorKind::Caller, e))?;
        textures.push(name);
    }
    let (charts, layout) = (&baked.charts, &baked.layout);
    let mut mesh =
        lumatlas::output::build(scene, charts, layout, baked.layout_padding, Split::Material);
    let placing = (charts.as_slice(), layout, baked.layout_padding);
    lumatlas::simplify::simplify(&mut mesh, settings.simplify.max_error_m, Some(placing));
    let scale = baked.tonemap.white;
    let intensity = lightmap_intensity(scale, &main.tonemap);
    let look = Look::Lightmap {
        scene,
        textures: &textures,
        lightmaps: &lightmaps,
        intensity,
    };
    lumatlas::write::gltf::write(output, &mesh, look, settings.output.glb)
        .map_err(|e| (ErrorKind::Caller, e))?;
    Ok(LightmapReport {
        files: lightmaps,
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

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Bake {
            input,
            output,
            verbose,
            force,
            input_args,
            bake_args,
        } => {
            let settings = bake_args.settings(input_args.options())?;
            bake(&input, &output, verbose, force, &settings)
        }
        Command::Inspect { input, input_args } => {
            let settings = Settings {
                input: input_args.options(),
                ..Settings::default()
            };
            let scene = load(&input, &settings.input)?;
            println!("{}", input.display());
            println!("{}", lumatlas::inspect::summarize(&scene));
            Ok(())
        }
        Command::Sample {
            name,
            output,
            triangles,
        } => {
            let sample =
                lumatlas::sample::SampleName::parse(&name, triangles).map_err(|e| (e.kind(), e))?;
            let stats = lumatlas::sample::write(&sample, &output).map_err(|e| (e.kind(), e))?;
            let curved = if stats.curved > 0 {
                format!(", {} curved surfaces", stats.curved)
            } else {
                String::new()
            };
            println!(
                "{}: {} triangles, {} vertices, {} materials, {} planar surfaces{curved}",
                output.display(),
                stats.triangles,
                stats.vertices,
                stats.materials,
                stats.surfaces
            );
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // A panic is a bug in lumatlas: report it in one line with its own exit code, never a trace.
    std::panic::set_hook(Box::new(|info| {
        let location = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let payload = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        eprintln!("lumatlas: internal error: {payload}{location} (please report this with the input file)");
    }));
    match std::panic::catch_unwind(|| run(cli)) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(failure)) => {
            eprintln!("lumatlas: error: {}", failure.message);
            ExitCode::from(failure.kind.exit_code() as u8)
        }
        Err(_) => ExitCode::from(ErrorKind::Internal.exit_code() as u8),
    }
}
