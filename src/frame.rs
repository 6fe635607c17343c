//! A chart's texel frame: how its texture lies on its plane. Stage 2, the allocation, the layout,
//! the raster, the metrics and both writers read it from here, so the rule is written once.
//!
//! # Pixel contract
//! Texel (x, y) of a chart texture, stored at `y · width + x`, covers plane coordinates
//! `[x·tᵤ, (x+1)·tᵤ) × [y·tᵥ, (y+1)·tᵥ)` measured from the corner `rect.min` of the chart's
//! rectangle, where `(tᵤ, tᵥ)` is [`TexelFrame::texel`] (metres per texel along the chart's
//! plane axes u and v, which may differ: a long thin chart may be halved along its length
//! only). Its centre is at `(x + ½, y + ½)` in texel units. Placing the texture in an atlas
//! (transposed when the placement is rotated) is [`crate::raster::atlas_uv`]'s business.

use glam::DVec2;

use crate::charts::Chart;

/// A rectangle of texels, `[x0, x1) × [y0, y1)`: the part of a texture a pass works on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Window {
    /// All of a `w × h` texture.
    pub fn all(w: usize, h: usize) -> Window {
        Window {
            x0: 0,
            y0: 0,
            x1: w,
            y1: h,
        }
    }

    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }

    pub fn height(&self) -> usize {
        self.y1 - self.y0
    }

    /// The texels of the window that the box `[lo, hi]` (texel units) touches; empty (`x1 ≤ x0`
    /// or `y1 ≤ y0`) when it touches none.
    pub fn touched_by(&self, lo: DVec2, hi: DVec2) -> Window {
        Window {
            x0: (lo.x.floor().max(0.0) as usize).max(self.x0),
            y0: (lo.y.floor().max(0.0) as usize).max(self.y0),
            x1: (hi.x.ceil() as usize).min(self.x1),
            y1: (hi.y.ceil() as usize).min(self.y1),
        }
    }

    /// The window grown by `margin` texels per side, within `w × h`.
    pub fn grown(&self, margin: usize, w: usize, h: usize) -> Window {
        Window {
            x0: self.x0.saturating_sub(margin),
            y0: self.y0.saturating_sub(margin),
            x1: (self.x1 + margin).min(w),
            y1: (self.y1 + margin).min(h),
        }
    }
}

/// A chart's texture resolution: texel size per plane axis and the texture's size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexelFrame {
    /// Metres per texel along the chart's plane axes u (x) and v (y).
    pub texel: DVec2,
    pub width: u32,
    pub height: u32,
}

impl TexelFrame {
    /// The frame covering a chart's rectangle with texels of `texel` metres per axis.
    pub fn of(chart: &Chart, texel: DVec2) -> TexelFrame {
        TexelFrame::covering(chart.rect.size(), texel)
    }

    /// The frame covering a rectangle of `size` metres with texels of `texel` metres per axis.
    pub fn covering(size: DVec2, texel: DVec2) -> TexelFrame {
        let side = |len: f64, t: f64| ((len / t).ceil() as u32).max(1);
        TexelFrame {
            texel,
            width: side(size.x, texel.x),
            height: side(size.y, texel.y),
        }
    }

    /// Square texels of `texel_m` metres.
    pub fn isotropic(chart: &Chart, texel_m: f64) -> TexelFrame {
        TexelFrame::of(chart, DVec2::splat(texel_m))
    }

    /// The same texel size over another chart (a tile).
    pub fn for_chart(&self, chart: &Chart) -> TexelFrame {
        TexelFrame::of(chart, self.texel)
    }

    pub fn texels(&self) -> u64 {
        self.width as u64 * self.height as u64
    }

    /// The geometric mean of the two texel sizes, metres (what reports call the texel size).
    pub fn mean_texel_m(&self) -> f64 {
        (self.texel.x * self.texel.y).sqrt()
    }

    /// Texel coordinates (texel units, origin at the rectangle's corner) of a plane point.
    pub fn texel_of(&self, chart: &Chart, plane: DVec2) -> DVec2 {
        (plane - chart.rect.min) / self.texel
    }

    /// The plane point at texel coordinates `t`.
    pub fn plane_of(&self, chart: &Chart, t: DVec2) -> DVec2 {
        chart.rect.min + t * self.texel
    }
}
