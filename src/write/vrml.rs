//! The VRML97 writer (ISO/IEC 14772-1): `scene.wrl`, streamed to disk.
//!
//! One `Shape` per output part (an atlas and a double-sidedness): an `Appearance` with only an
//! `ImageTexture` (`repeatS`/`repeatT FALSE`) and no `Material`, so lighting is off and the baked
//! image shows as it is; an `IndexedFaceSet` with `Coordinate`, `TextureCoordinate` (t = 1 − v:
//! VRML's texture origin is the image's bottom-left), `coordIndex` and `texCoordIndex` (the same
//! indices, −1 after each triangle), `solid` TRUE unless double-sided, `ccw TRUE`. The scene sits
//! in a `Transform` whose translation restores the origin, so local coordinates stay small; they
//! are written with [`DECIMALS`] decimals (0.1 mm), texture coordinates with [`UV_DECIMALS`].
//! `NavigationInfo { headlight FALSE }` and a `Viewpoint` per view ([`OutputMesh::views`]: the
//! input's cameras, one inside, an overview), the default first.

use std::io::Write;
use std::path::Path;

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
    write_viewpoints(w, mesh)?;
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

/// A `Viewpoint` per view, the default first (VRML cameras look down −Z with +Y up, as the
/// view's rotation does; `fieldOfView` is the smaller angle, the vertical one on a wide window).
fn write_viewpoints(w: &mut impl Write, mesh: &OutputMesh) -> std::io::Result<()> {
    for view in &mesh.views {
        let (axis, angle) = view.rotation.to_axis_angle();
        let axis = if angle.abs() > 1e-12 && axis.is_finite() {
            axis
        } else {
            glam::DVec3::Y
        };
        let p = view.position;
        writeln!(
            w,
            "Viewpoint {{ position {:.4} {:.4} {:.4} orientation {:.6} {:.6} {:.6} {:.6} fieldOfView {:.4} description \"{}\" }}",
            p.x, p.y, p.z, axis.x, axis.y, axis.z, angle, view.yfov, sf_string(&view.name)
        )?;
    }
    Ok(())
}

/// Text inside a VRML SFString: quotes and backslashes escaped, line breaks as spaces.
fn sf_string(text: &str) -> String {
    text.chars()
        .flat_map(|c| match c {
            '"' => vec!['\\', '"'],
            '\\' => vec!['\\', '\\'],
            c if c.is_control() => vec![' '],
            c => vec![c],
        })
        .collect()
}
