//! The VRML97 writer (ISO/IEC 14772-1): `scene.wrl`, streamed to disk.
//!
//! One `Shape` per output part (an atlas and a double-sidedness): an `Appearance` with only an
//! `ImageTexture` (`repeatS`/`repeatT FALSE`) and no `Material`, so lighting is off and the baked
//! image shows as it is; an `IndexedFaceSet` with `Coordinate`, `TextureCoordinate` (t = 1 − v:
//! VRML's texture origin is the image's bottom-left), `coordIndex` and `texCoordIndex` (the same
//! indices, −1 after each triangle), `solid` TRUE unless double-sided, `ccw TRUE`. The scene sits
//! in a `Transform` whose translation restores the origin, so local coordinates stay small; they
//! are written with [`DECIMALS`] decimals (0.1 mm), texture coordinates with [`UV_DECIMALS`].
//! `NavigationInfo { headlight FALSE }` and a `Viewpoint` framing the scene's bounds.

use std::io::Write;
use std::path::Path;

use glam::Vec3;

use crate::output::OutputMesh;
use crate::write::{atomic_write, WriteError};

/// Decimals of local coordinates, metres.
pub const DECIMALS: usize = 4;
/// Decimals of texture coordinates (1/2048 of a texel at 2048 texels needs about 7).
pub const UV_DECIMALS: usize = 7;

/// Writes `scene.wrl` into `dir`; `images[atlas]` names each atlas file.
pub fn write(dir: &Path, mesh: &OutputMesh, images: &[String]) -> Result<(), WriteError> {
    atomic_write(&dir.join("scene.wrl"), |w| write_to(w, mesh, images))
}

/// Writes the VRML text.
pub fn write_to(w: &mut impl Write, mesh: &OutputMesh, images: &[String]) -> std::io::Result<()> {
    writeln!(w, "#VRML V2.0 utf8")?;
    writeln!(w, "# written by lumatlas {}", env!("CARGO_PKG_VERSION"))?;
    writeln!(
        w,
        "NavigationInfo {{ headlight FALSE type [ \"EXAMINE\" \"ANY\" ] }}"
    )?;
    write_viewpoint(w, mesh)?;
    let o = mesh.origin;
    writeln!(w, "Transform {{")?;
    writeln!(w, "  translation {:.4} {:.4} {:.4}", o.x, o.y, o.z)?;
    writeln!(w, "  children [")?;
    for part in &mesh.parts {
        writeln!(w, "    Shape {{")?;
        writeln!(w, "      appearance Appearance {{")?;
        writeln!(
            w,
            "        texture ImageTexture {{ url \"{}\" repeatS FALSE repeatT FALSE }}",
            images[part.atlas.0 as usize]
        )?;
        writeln!(w, "      }}")?;
        writeln!(w, "      geometry IndexedFaceSet {{")?;
        writeln!(
            w,
            "        solid {}",
            if part.double_sided { "FALSE" } else { "TRUE" }
        )?;
        writeln!(w, "        ccw TRUE")?;
        writeln!(w, "        coord Coordinate {{ point [")?;
        for p in &part.positions {
            writeln!(
                w,
                "          {:.3$} {:.3$} {:.3$},",
                p.x, p.y, p.z, DECIMALS
            )?;
        }
        writeln!(w, "        ] }}")?;
        writeln!(w, "        texCoord TextureCoordinate {{ point [")?;
        for t in &part.uvs {
            writeln!(w, "          {:.2$} {:.2$},", t.x, 1.0 - t.y, UV_DECIMALS)?;
        }
        writeln!(w, "        ] }}")?;
        for field in ["coordIndex", "texCoordIndex"] {
            writeln!(w, "        {field} [")?;
            for t in &part.triangles {
                writeln!(w, "          {} {} {} -1,", t[0], t[1], t[2])?;
            }
            writeln!(w, "        ]")?;
        }
        writeln!(w, "      }}")?;
        writeln!(w, "    }}")?;
    }
    writeln!(w, "  ]")?;
    writeln!(w, "}}")
}

/// A viewpoint outside the bounds' front-upper corner, looking at their centre (VRML cameras
/// look down −Z: the orientation rotates −Z onto the view direction).
fn write_viewpoint(w: &mut impl Write, mesh: &OutputMesh) -> std::io::Result<()> {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in mesh.parts.iter().flat_map(|p| &p.positions) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if !lo.is_finite() {
        return Ok(());
    }
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-3);
    let eye = centre + Vec3::new(0.6, 0.5, 1.0).normalize() * radius * 2.2;
    let dir = (centre - eye).normalize();
    let axis = Vec3::NEG_Z.cross(dir);
    let angle = Vec3::NEG_Z.dot(dir).clamp(-1.0, 1.0).acos();
    let axis = if axis.length() > 1e-6 {
        axis.normalize()
    } else {
        Vec3::Y
    };
    let world = eye.as_dvec3() + mesh.origin;
    writeln!(
        w,
        "Viewpoint {{ position {:.4} {:.4} {:.4} orientation {:.6} {:.6} {:.6} {:.6} fieldOfView 0.9 description \"overview\" }}",
        world.x, world.y, world.z, axis.x, axis.y, axis.z, angle
    )
}
