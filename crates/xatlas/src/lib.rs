//! A two-function binding of [xatlas](https://github.com/jpcy/xatlas) (vendored unmodified in
//! `vendor/`, MIT, built with `cc`) for lumatlas: [`charts`] (xatlas's segmentation and
//! per-chart parametrisation of a triangle mesh) and [`pack`] (xatlas's packer on given UV
//! charts). The crates.io `xatlas-rs` 0.1.3 binds a 2019 xatlas with MSVC-mangled link names
//! (it does not link on Linux) and without `AddUvMesh`, so this small C shim (`src/shim.cpp`)
//! replaces it; all unsafe code of lumatlas lives here.

use std::os::raw::{c_int, c_void};

extern "C" {
    fn lumatlas_xatlas_charts(
        positions: *const f32,
        vertex_count: u32,
        indices: *const u32,
        face_count: u32,
        materials: *const u32,
        face_chart: *mut i32,
        face_uv: *mut f32,
        progress: Option<extern "C" fn(i32, i32, *mut c_void)>,
        progress_user: *mut c_void,
    ) -> i32;
    #[allow(clippy::too_many_arguments)]
    fn lumatlas_xatlas_pack(
        uvs: *const f32,
        vertex_count: u32,
        indices: *const u32,
        face_count: u32,
        charts: *const u32,
        padding: u32,
        resolution: u32,
        rotate: bool,
        vertex_atlas: *mut i32,
        vertex_uv: *mut f32,
    ) -> c_int;
}

/// xatlas's charts of a mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Charts {
    pub count: u32,
    /// The chart of each face; `None` where xatlas left the face out (degenerate to it).
    pub face_chart: Vec<Option<u32>>,
    /// Each face's corners in its chart's parametrisation (xatlas's units: a similarity of
    /// the surface within each chart up to distortion, not metres).
    pub face_uv: Vec<[[f32; 2]; 3]>,
}

/// The two steps of [`charts`] that report progress.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    /// `AddMesh`: the mesh's topology.
    AddMesh,
    /// `ComputeCharts`: segmentation and parametrisation, most of the time.
    ComputeCharts,
}

/// Where [`charts`] reports progress: a step and its percentage, called from any of xatlas's
/// threads, each step's percentages rising to 100.
pub type Progress<'a> = &'a (dyn Fn(Step, u32) + Sync);

extern "C" fn forward_progress(step: i32, percent: i32, user: *mut c_void) {
    // SAFETY: `user` is the `&Progress` that `charts` passed, alive for the whole call.
    let progress = unsafe { &*(user as *const Progress) };
    let step = if step == 0 {
        Step::AddMesh
    } else {
        Step::ComputeCharts
    };
    progress(step, percent.clamp(0, 100) as u32);
}

/// xatlas's `ComputeCharts` (segmentation and parametrisation, default options) on a mesh;
/// charts never cross `materials` (one per face). `None` when xatlas refuses the mesh (an
/// index out of range).
pub fn charts(positions: &[[f32; 3]], faces: &[[u32; 3]], materials: &[u32]) -> Option<Charts> {
    charts_with_progress(positions, faces, materials, &|_, _| {})
}

/// [`charts`], reporting its progress to `progress`.
pub fn charts_with_progress(
    positions: &[[f32; 3]],
    faces: &[[u32; 3]],
    materials: &[u32],
    progress: Progress,
) -> Option<Charts> {
    assert_eq!(faces.len(), materials.len());
    let n = faces.len();
    let mut face_chart = vec![-1i32; n];
    let mut face_uv = vec![[[0f32; 2]; 3]; n];
    // SAFETY: the pointers cover `positions.len()` vertices, `n` faces, `n` materials and the
    // `n`-sized outputs, which the shim writes within those bounds only; `progress` outlives
    // the call, which is the only time the shim uses it.
    let count = unsafe {
        lumatlas_xatlas_charts(
            positions.as_ptr().cast(),
            positions.len() as u32,
            faces.as_ptr().cast(),
            n as u32,
            materials.as_ptr(),
            face_chart.as_mut_ptr(),
            face_uv.as_mut_ptr().cast(),
            Some(forward_progress),
            &progress as *const Progress as *mut c_void,
        )
    };
    (count >= 0).then(|| Charts {
        count: count as u32,
        face_chart: face_chart
            .into_iter()
            .map(|c| u32::try_from(c).ok())
            .collect(),
        face_uv,
    })
}

/// Where [`pack`] put each vertex.
#[derive(Clone, Debug, PartialEq)]
pub struct Packing {
    pub atlases: u32,
    /// Per input vertex: its atlas (`None`: not placed, its face was degenerate to xatlas) and
    /// packed UV, texels.
    pub vertex_atlas: Vec<Option<u32>>,
    pub vertex_uv: Vec<[f32; 2]>,
}

/// xatlas's `PackCharts` on a UV mesh (texels, one unit per texel): faces with the same
/// `charts` id that share UVs form one chart, placed whole (translated, or transposed when
/// `rotate`), with `padding` texels around, into as many `resolution`² atlases as needed.
/// `None` when xatlas refuses the mesh.
pub fn pack(
    uvs: &[[f32; 2]],
    faces: &[[u32; 3]],
    charts: &[u32],
    padding: u32,
    resolution: u32,
    rotate: bool,
) -> Option<Packing> {
    assert_eq!(faces.len(), charts.len());
    let mut vertex_atlas = vec![-1i32; uvs.len()];
    let mut vertex_uv = vec![[0f32; 2]; uvs.len()];
    // SAFETY: as in `charts`; the shim writes one output per input vertex.
    let count = unsafe {
        lumatlas_xatlas_pack(
            uvs.as_ptr().cast(),
            uvs.len() as u32,
            faces.as_ptr().cast(),
            faces.len() as u32,
            charts.as_ptr(),
            padding,
            resolution,
            rotate,
            vertex_atlas.as_mut_ptr(),
            vertex_uv.as_mut_ptr().cast(),
        )
    };
    (count >= 0).then(|| Packing {
        atlases: count as u32,
        vertex_atlas: vertex_atlas
            .into_iter()
            .map(|a| u32::try_from(a).ok())
            .collect(),
        vertex_uv,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square of two triangles at `x` metres.
    fn square(x: f32) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let p = vec![
            [x, 0.0, 0.0],
            [x + 1.0, 0.0, 0.0],
            [x + 1.0, 1.0, 0.0],
            [x, 1.0, 0.0],
        ];
        (p, vec![[0, 1, 2], [0, 2, 3]])
    }

    #[test]
    fn a_flat_square_is_one_chart_with_a_similar_parametrisation() {
        let (p, f) = square(0.0);
        let c = charts(&p, &f, &[0, 0]).unwrap();
        assert_eq!(c.count, 1);
        assert_eq!(c.face_chart, vec![Some(0), Some(0)]);
        // Side lengths keep their ratios: |01| = |12|, |02| = √2 |01|.
        let d = |a: [f32; 2], b: [f32; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        let [a, b, c2] = c.face_uv[0];
        assert!((d(a, b) - d(b, c2)).abs() < 1e-3 * d(a, b));
        assert!((d(a, c2) - 2f32.sqrt() * d(a, b)).abs() < 1e-3 * d(a, b));
    }

    #[test]
    fn two_charts_are_packed_apart_and_translated_whole() {
        // Two 10 × 10 texel squares, each its own chart id, into one 64² atlas.
        let mut uvs = Vec::new();
        let mut faces = Vec::new();
        let mut ids = Vec::new();
        for k in 0..2u32 {
            let base = uvs.len() as u32;
            uvs.extend([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]);
            faces.extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
            ids.extend([k, k]);
        }
        let p = pack(&uvs, &faces, &ids, 2, 64, false).unwrap();
        assert_eq!(p.atlases, 1);
        let offset = |v: usize| [p.vertex_uv[v][0] - uvs[v][0], p.vertex_uv[v][1] - uvs[v][1]];
        for k in 0..2 {
            let o = offset(4 * k);
            for v in 4 * k..4 * k + 4 {
                assert_eq!(p.vertex_atlas[v], Some(0));
                assert!((offset(v)[0] - o[0]).abs() < 1e-4 && (offset(v)[1] - o[1]).abs() < 1e-4);
            }
        }
        let (a, b) = (offset(0), offset(4));
        assert!(
            (a[0] - b[0]).abs() >= 10.0 || (a[1] - b[1]).abs() >= 10.0,
            "{a:?} {b:?}"
        );
    }
}
