//! One `Settings` for the whole pipeline, a sub-struct per stage. `main` fills it from the
//! command line; every stage reads only its own part. Each field documents its unit and default.

use crate::chart_texture::TextureSettings;
use crate::charts::ChartSettings;
use crate::compress::CompressSettings;
use crate::scene::LoadOptions;
use crate::tonemap::TonemapSettings;

/// Default of [`AtlasSettings::atlases`].
pub const DEFAULT_ATLASES: u32 = 16;
/// Default of [`AtlasSettings::atlas_size`].
pub const DEFAULT_ATLAS_SIZE: u32 = 2048;
/// Default of [`AtlasSettings::padding`].
pub const DEFAULT_PADDING: u32 = 2;
/// Default of [`AtlasSettings::mip_levels`].
/// 3: gutters of 8 texels on a grid of 8. Measured (`lumatlas bake IN -o OUT --mip-levels L`),
/// the atlas texels it costs over L = 0: room +2.5 % (a 2048 × 256 atlas more), gallery +4.2 %,
/// the 300k cabin, whose budget binds, 0 and 51.22 → 51.21 dB; L = 4 costs the room +20 %
/// (a sixth 2048² atlas) and the gallery +12.5 %.
pub const DEFAULT_MIP_LEVELS: u32 = 3;

/// How a group's charts are placed in its atlas.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Packer {
    /// Coverage masks, dilated by the padding, interlocked by a bit-image search.
    #[default]
    Shape,
    /// Padded rectangles by MaxRects.
    Rect,
    /// xatlas's packer (`PackCharts`) on the charts' triangles in their texel frames.
    Xatlas,
}

/// The atlas budget. Stage 2 already needs it: its resolution caps are relative to it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AtlasSettings {
    /// Number of atlases N. Default: 16.
    pub atlases: u32,
    /// Largest atlas side, texels (a power of two). Default: 2048.
    pub atlas_size: u32,
    /// Texels of gutter on each side of a chart's rectangle (at least 2^`mip_levels` are
    /// used). Default: 2.
    pub padding: u32,
    /// Mip levels that average one chart only (mip-safe layout): charts are placed on a grid
    /// of 2^L texels, their gutters are at least 2^L wide and every grid block is filled from
    /// one chart, so a viewer's box-filtered mipmaps do not bleed across charts at levels
    /// 1..=L. Not with the xatlas packer (its placements are its own: only the gutter grows).
    /// Default: 3.
    pub mip_levels: u32,
    /// Default: shape.
    pub packer: Packer,
}

impl AtlasSettings {
    /// [`DEFAULT_MIP_LEVELS`], or fewer in atlases under 256 texels: gutters of 2^L at most
    /// a 32nd of the side (at 64², 8-texel gutters left 9 small charts no room in 2 atlases).
    pub fn default_mip_levels(atlas_size: u32) -> u32 {
        (0..=DEFAULT_MIP_LEVELS)
            .rev()
            .find(|&l| 32 * (1u64 << l) <= atlas_size as u64)
            .unwrap_or(0)
    }

    /// The grid the mip-safe layout places charts on, texels: 2^`mip_levels`.
    pub fn block(&self) -> u32 {
        1 << self.mip_levels.min(15)
    }

    /// The settings as the layout uses them: `padding` at least [`AtlasSettings::block`].
    pub fn mip_safe(&self) -> AtlasSettings {
        AtlasSettings {
            padding: self
                .padding
                .max(if self.mip_levels > 0 { self.block() } else { 0 }),
            ..*self
        }
    }

    /// The largest chart texture side that fits an atlas with its padding.
    pub fn max_chart_side(&self) -> u32 {
        self.atlas_size.saturating_sub(2 * self.padding).max(1)
    }
}

impl Default for AtlasSettings {
    fn default() -> Self {
        AtlasSettings {
            atlases: DEFAULT_ATLASES,
            atlas_size: DEFAULT_ATLAS_SIZE,
            padding: DEFAULT_PADDING,
            mip_levels: DEFAULT_MIP_LEVELS,
            packer: Packer::default(),
        }
    }
}

/// Default of [`AllocationSettings::finest_texel_m`]: the paper's 0.1 cm.
pub const DEFAULT_FINEST_TEXEL_M: f64 = 0.001;

/// How chart resolutions are chosen (stages 3–4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum AllocationMethod {
    /// Per-chart error curves and one multiplier: texels go where they buy the most error.
    #[default]
    Error,
    /// The paper's rule: isotropic 2×2 halving under the threshold, then one common scale.
    Paper,
}

/// The allocation of texels to charts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AllocationSettings {
    /// Default: error.
    pub method: AllocationMethod,
    /// The finest texel the error allocation may refine an untextured chart to, metres; a
    /// textured chart may go to half its base colour texture's texel instead, down to a quarter
    /// of this (also the finest a texture's density asks of stage 2). Default: 0.001.
    pub finest_texel_m: f64,
}

impl Default for AllocationSettings {
    fn default() -> Self {
        AllocationSettings {
            method: AllocationMethod::default(),
            finest_texel_m: DEFAULT_FINEST_TEXEL_M,
        }
    }
}

/// How the glTF output's materials show the bake.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum GltfMode {
    /// `KHR_materials_unlit` with the baked atlas: every viewer shows the bake as is.
    #[default]
    Unlit,
    /// The input's materials and textures, times an illuminance atlas (`MOZ_lightmap`).
    Lightmap,
}

/// How hard every PNG a bake writes is compressed (`--png-compression`). All three are lossless
/// and decode to the same pixels; they trade encoding time for file size.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum PngCompression {
    /// fdeflate's PNG-tuned DEFLATE, the default: about 480 MB/s of pixels on one core. The
    /// paper's 50 atlases of 2048² (630 MB of pixels) take 1.3 s; at zlib's default level,
    /// 40 s of a core, which a 20 s bake cannot hide.
    #[default]
    Fast,
    /// zlib's default level (6), about 16 MB/s: on the 300k cabin's atlases, files 30 %
    /// smaller (27 % on its lightmap atlases).
    Default,
    /// zlib's best level (9), about 6.5 MB/s: 2 % smaller than default (7 % on lightmaps).
    Best,
}

/// How a lightmap atlas's texels are stored (`--lightmap-encoding`; README, "Lightmap
/// convention"). Every loader reads `lightmap_NN.png`, 8-bit linear as `MOZ_lightmap` clients
/// (Hubs) take it; its steps are 11 % of brightness at 9/255, where a room's walls are when the
/// white is set by a sun patch, and dim walls show contour rings. `rgbe` adds a twin that loaders
/// which know it read instead.
///
/// Measured and left out (issue 13's note): 8-bit sRGB still has 6 % steps at 1 % of white and
/// loaders would show it too bright; a 16-bit PNG was 25 times larger on the room, and
/// Chromium decodes it to 8 bits by truncation, 4–6 % too dark in three.js.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LightmapEncoding {
    /// The default: also `lightmap_NN_rgbe.png`, the same illuminance with a shared exponent
    /// (RGB mantissas, the exponent in alpha), on the texture through `LUMATLAS_texture_rgbe`:
    /// adjacent values at most 0.8 % apart at every level, and no clipping above white.
    #[default]
    Rgbe,
    /// `lightmap_NN.png` alone.
    Linear,
}

/// The glTF output's atlas textures (`--texture-format`). The PNG atlases are written in every
/// case: VRML97 reads them, and a KTX2 texture names its PNG as the fallback `source`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TextureFormat {
    /// PNG only: viewers hold it as RGBA8 on the GPU and build their own mipmaps.
    #[default]
    Png,
    /// Also `atlas_NN.ktx2`, UASTC (Zstandard-supercompressed) with the chart-aware mip chain
    /// (`KHR_texture_basisu`): a quarter of RGBA8's GPU memory, near-lossless.
    Ktx2Uastc,
    /// Also `atlas_NN.ktx2`, ETC1S (BasisLZ): the smallest files, a quarter of RGBA8's GPU
    /// memory (as BC7) or an eighth (as ETC1), visibly lossy.
    Ktx2Etc1s,
}

impl TextureFormat {
    /// The command line's (and report.json's) name.
    pub fn name(self) -> &'static str {
        match self {
            TextureFormat::Png => "png",
            TextureFormat::Ktx2Uastc => "ktx2-uastc",
            TextureFormat::Ktx2Etc1s => "ktx2-etc1s",
        }
    }

    /// The Basis Universal codec of a KTX2 format.
    pub fn codec(self) -> Option<lumatlas_basis::Codec> {
        match self {
            TextureFormat::Png => None,
            TextureFormat::Ktx2Uastc => Some(lumatlas_basis::Codec::Uastc),
            TextureFormat::Ktx2Etc1s => Some(lumatlas_basis::Codec::Etc1s),
        }
    }
}

/// What is written besides the PNG atlases.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OutputSettings {
    /// Also write `atlas_NN.exr` with the linear quantity (and, in lightmap mode,
    /// `lightmap_NN.exr` with the illuminance, lux). Default: false.
    pub hdr: bool,
    /// Write `scene.glb` instead of `scene.gltf` + `scene.bin`. Default: false.
    pub glb: bool,
    /// Default: unlit.
    pub gltf_mode: GltfMode,
    /// Of `--gltf-mode lightmap`'s lightmap atlases. Default: rgbe.
    pub lightmap_encoding: LightmapEncoding,
    /// Of the atlases, the lightmap atlases and the exported textures. Default: fast.
    pub png_compression: PngCompression,
    /// Of the glTF's atlas textures (unlit mode only). Default: png.
    pub texture_format: TextureFormat,
    /// Leave out `report.html` and its pictures. Default: false (they are written).
    pub no_html: bool,
}

/// Default of [`SimplifySettings::max_error_m`] (`--simplify-error`), metres.
pub const DEFAULT_SIMPLIFY_ERROR_M: f64 = 0.001;

/// The coarser output mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimplifySettings {
    /// Largest geometric deviation, metres; 0 turns simplification off. Default: 0.001.
    pub max_error_m: f64,
}

impl Default for SimplifySettings {
    fn default() -> Self {
        SimplifySettings {
            max_error_m: DEFAULT_SIMPLIFY_ERROR_M,
        }
    }
}

/// All options of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Settings {
    /// Reading the input scene.
    pub input: LoadOptions,
    /// Stage 1.
    pub charts: ChartSettings,
    /// The global tone map, computed before stage 2.
    pub tonemap: TonemapSettings,
    /// Stage 2.
    pub texture: TextureSettings,
    /// Stage 3.
    pub compress: CompressSettings,
    /// Stages 3–4: how resolutions are chosen.
    pub allocation: AllocationSettings,
    /// Stages 4–5 (and the stage-2 caps).
    pub atlas: AtlasSettings,
    /// The output mesh.
    pub simplify: SimplifySettings,
    /// Output files.
    pub output: OutputSettings,
}
