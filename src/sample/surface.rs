//! The building blocks of the sample scenes: planar parallelograms, and boxes and walls made of
//! them. Each surface is meshed on its own (shared corners are not welded across surfaces), as
//! many simulation tools write their output.

use glam::{Mat3, Vec2, Vec3};

/// How a surface's texture coordinates follow its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum UvMap {
    /// One texture repeat per `tile` metres along u and v (repeating UVs).
    Tiled(Vec2),
    /// The texture stretched once over the surface.
    Fit,
}

/// A parallelogram `corner + s·u + t·v`, `s, t ∈ [0, 1]`, front side towards `u × v`.
#[derive(Clone, Debug)]
pub struct Surface {
    pub corner: Vec3,
    pub u: Vec3,
    pub v: Vec3,
    /// Index into the sample's materials.
    pub material: usize,
    pub uv: UvMap,
    /// Index into the sample's objects (one glTF node and mesh each).
    pub object: usize,
    /// Luminance of a light-emitting panel, cd/m²; such panels cast no shadows.
    pub emission: Option<Vec3>,
}

impl Surface {
    pub fn normal(&self) -> Vec3 {
        self.u.cross(self.v).normalize()
    }

    pub fn point(&self, s: f32, t: f32) -> Vec3 {
        self.corner + s * self.u + t * self.v
    }

    /// glTF texture coordinate at parameters (s, t); v grows downwards in the image, so t (up
    /// the surface) maps to 1 − v and textures appear upright.
    pub fn tex_coord(&self, s: f32, t: f32) -> Vec2 {
        match self.uv {
            UvMap::Tiled(tile) => Vec2::new(
                s * self.u.length() / tile.x,
                1.0 - t * self.v.length() / tile.y,
            ),
            UvMap::Fit => Vec2::new(s, 1.0 - t),
        }
    }

    /// Triangles covering it, for shadow rays, in tiles of at most `tile` metres: a long surface
    /// as one pair of triangles would have a box that every ray in the scene enters.
    pub fn occluder_triangles(&self, tile: f32) -> Vec<[Vec3; 3]> {
        let n = |len: f32| ((len / tile).ceil() as usize).max(1);
        let (nu, nv) = (n(self.u.length()), n(self.v.length()));
        let mut out = Vec::with_capacity(2 * nu * nv);
        for i in 0..nu {
            for j in 0..nv {
                let p = |a: usize, b: usize| self.point(a as f32 / nu as f32, b as f32 / nv as f32);
                let (a, b, c, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
                out.push([a, b, c]);
                out.push([a, c, d]);
            }
        }
        out
    }
}

/// What new surfaces get: material, texture mapping, object.
#[derive(Clone, Copy, Debug)]
pub struct Paint {
    pub material: usize,
    pub uv: UvMap,
    pub object: usize,
}

/// Collects surfaces.
#[derive(Default)]
pub struct Builder {
    pub surfaces: Vec<Surface>,
}

impl Builder {
    pub fn quad(&mut self, corner: Vec3, u: Vec3, v: Vec3, paint: Paint) {
        self.surfaces.push(Surface {
            corner,
            u,
            v,
            material: paint.material,
            uv: paint.uv,
            object: paint.object,
            emission: None,
        });
    }

    /// A light panel facing `u × v`, shown with luminance `emission`.
    pub fn panel(&mut self, corner: Vec3, u: Vec3, v: Vec3, paint: Paint, emission: Vec3) {
        self.quad(corner, u, v, paint);
        self.surfaces.last_mut().expect("just pushed").emission = Some(emission);
    }

    /// A box with outward faces: centre, half extents, rotation about +Y (radians).
    pub fn cuboid(&mut self, center: Vec3, half: Vec3, yaw: f32, paint: Paint) {
        let r = Mat3::from_rotation_y(yaw);
        let (x, y, z) = (
            r * Vec3::X * half.x,
            r * Vec3::Y * half.y,
            r * Vec3::Z * half.z,
        );
        let c = center;
        // Each face: corner, u, v with u × v pointing out.
        let faces = [
            (c + x - y + z, -2.0 * z, 2.0 * y), // +x
            (c - x - y - z, 2.0 * z, 2.0 * y),  // -x
            (c - x + y + z, 2.0 * x, -2.0 * z), // +y
            (c - x - y - z, 2.0 * x, 2.0 * z),  // -y
            (c - x - y + z, 2.0 * x, 2.0 * y),  // +z
            (c + x - y - z, -2.0 * x, 2.0 * y), // -z
        ];
        for (corner, u, v) in faces {
            self.quad(corner, u, v, paint);
        }
    }

    /// A wall `corner + s·u + t·v` with rectangular holes `(s0, s1, t0, t1)` (fractions),
    /// covered by the fewest rows of rectangles the holes' edges allow.
    pub fn wall(&mut self, corner: Vec3, u: Vec3, v: Vec3, holes: &[[f32; 4]], paint: Paint) {
        let mut ts: Vec<f32> = vec![0.0, 1.0];
        let mut ss: Vec<f32> = vec![0.0, 1.0];
        for h in holes {
            ss.extend([h[0], h[1]]);
            ts.extend([h[2], h[3]]);
        }
        for list in [&mut ss, &mut ts] {
            list.sort_by(f32::total_cmp);
            list.dedup();
        }
        let inside = |s: f32, t: f32| {
            holes
                .iter()
                .any(|h| s > h[0] && s < h[1] && t > h[2] && t < h[3])
        };
        for tw in ts.windows(2) {
            let tm = 0.5 * (tw[0] + tw[1]);
            let mut start: Option<f32> = None;
            for sw in ss.windows(2) {
                let filled = !inside(0.5 * (sw[0] + sw[1]), tm);
                match (filled, start) {
                    (true, None) => start = Some(sw[0]),
                    (false, Some(s0)) => {
                        self.quad(
                            corner + s0 * u + tw[0] * v,
                            (sw[0] - s0) * u,
                            (tw[1] - tw[0]) * v,
                            paint,
                        );
                        start = None;
                    }
                    _ => {}
                }
            }
            if let Some(s0) = start {
                self.quad(
                    corner + s0 * u + tw[0] * v,
                    (1.0 - s0) * u,
                    (tw[1] - tw[0]) * v,
                    paint,
                );
            }
        }
    }

    /// The four sides of a hole's reveal, `depth` behind the wall (along −(u × v)), facing in.
    pub fn reveal(
        &mut self,
        corner: Vec3,
        u: Vec3,
        v: Vec3,
        hole: [f32; 4],
        depth: f32,
        paint: Paint,
    ) {
        let back = -u.cross(v).normalize() * depth;
        let p = |s: f32, t: f32| corner + s * u + t * v;
        let (du, dv) = ((hole[1] - hole[0]) * u, (hole[3] - hole[2]) * v);
        // bottom (faces +v), top (faces −v), left (faces +u), right (faces −u)
        self.quad(p(hole[0], hole[2]), du, back, paint);
        self.quad(p(hole[1], hole[3]), -du, back, paint);
        self.quad(p(hole[0], hole[3]), -dv, back, paint);
        self.quad(p(hole[1], hole[2]), dv, back, paint);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAINT: Paint = Paint {
        material: 0,
        uv: UvMap::Fit,
        object: 0,
    };

    #[test]
    fn cuboid_faces_point_outwards() {
        let mut b = Builder::default();
        b.cuboid(
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(0.5, 1.0, 2.0),
            0.3,
            PAINT,
        );
        assert_eq!(b.surfaces.len(), 6);
        let area: f32 = b.surfaces.iter().map(|s| s.u.cross(s.v).length()).sum();
        assert!((area - 2.0 * (1.0 * 2.0 + 1.0 * 4.0 + 2.0 * 4.0)).abs() < 1e-4);
        for s in &b.surfaces {
            let centre = s.point(0.5, 0.5);
            assert!((centre - Vec3::new(1.0, 2.0, 3.0)).dot(s.normal()) > 0.0);
        }
    }

    #[test]
    fn wall_leaves_its_holes_open() {
        let mut b = Builder::default();
        b.wall(
            Vec3::ZERO,
            Vec3::X * 4.0,
            Vec3::Y * 2.0,
            &[[0.25, 0.5, 0.25, 0.75]],
            PAINT,
        );
        let area: f32 = b.surfaces.iter().map(|s| s.u.cross(s.v).length()).sum();
        assert!((area - (8.0 - 1.0 * 1.0)).abs() < 1e-4, "{area}");
        assert_eq!(b.surfaces.len(), 4);
    }

    #[test]
    fn reveal_faces_into_the_hole() {
        let mut b = Builder::default();
        let hole = [0.25, 0.5, 0.25, 0.75];
        b.reveal(Vec3::ZERO, Vec3::X * 4.0, Vec3::Y * 2.0, hole, 0.2, PAINT);
        let centre = Vec3::new(1.5, 1.0, -0.1);
        for s in &b.surfaces {
            assert!((centre - s.point(0.5, 0.5)).dot(s.normal()) > 0.0);
        }
    }
}
