//! The sample scenes built of planar pieces (the gallery is in `gallery.rs`). Metres, y up;
//! illuminance in lux, luminance in cd/m².

use glam::{Vec2, Vec3};

use super::glb::GlbCamera;
use super::light::{RectLight, Sun};
use super::refine::{base_triangles, RefineParams};
use super::surface::{Paint, UvMap};
use super::texture::Pattern;
use super::Blueprint;

const WARM: Vec3 = Vec3::new(1.0, 0.9, 0.75);
const SKY: Vec3 = Vec3::new(0.75, 0.85, 1.0);
const SUN: Vec3 = Vec3::new(1.0, 0.95, 0.85);

/// A Cornell-style box, 2.5 m on a side, open at +z.
pub fn cornell() -> Blueprint {
    let mut b = Blueprint::default();
    let white = b.material("White", Vec3::splat(0.73), None);
    let red = b.material("Red", Vec3::new(0.63, 0.065, 0.05), None);
    let green = b.material("Green", Vec3::new(0.14, 0.45, 0.09), None);
    let tiles = b.material("FloorTiles", Vec3::ONE, Some(Pattern::Tiles));
    let lamp = b.material("Lamp", Vec3::splat(0.8), None);
    let box_ = b.object("Box");
    let blocks = b.object("Blocks");
    let paint = |material, object| Paint {
        material,
        uv: UvMap::Fit,
        object,
    };
    let s = 2.5;
    let q = &mut b.builder;
    q.quad(
        Vec3::new(0.0, 0.0, s),
        Vec3::X * s,
        -Vec3::Z * s,
        Paint {
            material: tiles,
            uv: UvMap::Tiled(Vec2::splat(1.0)),
            object: box_,
        },
    );
    q.quad(
        Vec3::new(0.0, s, 0.0),
        Vec3::X * s,
        Vec3::Z * s,
        paint(white, box_),
    );
    q.quad(Vec3::ZERO, Vec3::X * s, Vec3::Y * s, paint(white, box_));
    q.quad(
        Vec3::new(0.0, 0.0, s),
        -Vec3::Z * s,
        Vec3::Y * s,
        paint(red, box_),
    );
    q.quad(
        Vec3::new(s, 0.0, 0.0),
        Vec3::Z * s,
        Vec3::Y * s,
        paint(green, box_),
    );
    q.cuboid(
        Vec3::new(0.85, 0.75, 0.85),
        Vec3::new(0.37, 0.75, 0.37),
        0.29,
        paint(white, blocks),
    );
    q.cuboid(
        Vec3::new(1.7, 0.37, 1.6),
        Vec3::new(0.37, 0.37, 0.37),
        -0.3,
        paint(white, blocks),
    );
    let (corner, u, v) = (
        Vec3::new(0.95, s - 0.002, 0.95),
        Vec3::X * 0.6,
        Vec3::Z * 0.6,
    );
    let radiance = WARM * 9000.0;
    q.panel(corner, u, v, paint(lamp, box_), radiance);
    b.lights.push(RectLight {
        corner,
        u,
        v,
        radiance,
        samples: 6,
    });
    // The open front and occlusion near the blocks lose most of the interreflected light.
    b.indirect = 0.12;
    b.refine = Some(RefineParams {
        base_cell: 0.1,
        threshold: 0.02,
        max_depth: 6,
        min_cell: 0.004,
        triangle_budget: 40_000,
    });
    b.camera = Some(GlbCamera {
        eye: Vec3::new(1.25, 1.25, 6.2),
        target: Vec3::new(1.25, 1.15, 0.0),
        yfov: 0.7,
    });
    b
}

/// A 5 × 4 × 2.8 m room: window in the east wall (sun patch on the floor), door in a frame in the
/// north wall (the frame's shadow falls on the door), a table, a brick west wall, a ceiling lamp.
pub fn room() -> Blueprint {
    let mut b = Blueprint::default();
    let plaster = b.material("Plaster", Vec3::new(0.78, 0.77, 0.72), None);
    let ceiling = b.material("Ceiling", Vec3::splat(0.82), None);
    let paint_green = b.material("PaintedWall", Vec3::new(0.55, 0.62, 0.52), None);
    let bricks = b.material("Bricks", Vec3::ONE, Some(Pattern::Bricks));
    let planks = b.material("FloorPlanks", Vec3::ONE, Some(Pattern::Planks));
    let door_wood = b.material("Door", Vec3::ONE, Some(Pattern::Wood));
    let frame = b.material("DoorFrame", Vec3::splat(0.85), None);
    let table_wood = b.material("Table", Vec3::new(0.9, 0.85, 0.8), Some(Pattern::Wood));
    let lamp = b.material("Lamp", Vec3::splat(0.85), None);
    let glass = b.material("WindowPane", Vec3::splat(0.9), None);
    let (w, h, d) = (5.0, 2.8, 4.0);
    let shell = b.object("Room");
    let door_obj = b.object("Door");
    let table_obj = b.object("Table");
    let fit = |material, object| Paint {
        material,
        uv: UvMap::Fit,
        object,
    };
    let q = &mut b.builder;
    // Floor, ceiling, plain walls.
    q.quad(
        Vec3::new(0.0, 0.0, d),
        Vec3::X * w,
        -Vec3::Z * d,
        Paint {
            material: planks,
            uv: UvMap::Tiled(Vec2::splat(2.0)),
            object: shell,
        },
    );
    q.quad(
        Vec3::new(0.0, h, 0.0),
        Vec3::X * w,
        Vec3::Z * d,
        fit(ceiling, shell),
    );
    q.quad(
        Vec3::ZERO,
        Vec3::X * w,
        Vec3::Y * h,
        fit(paint_green, shell),
    );
    q.quad(
        Vec3::new(0.0, 0.0, d),
        -Vec3::Z * d,
        Vec3::Y * h,
        Paint {
            material: bricks,
            uv: UvMap::Tiled(Vec2::new(1.0, 0.6)),
            object: shell,
        },
    );
    // East wall with the window, its reveal and pane.
    let (ec, eu, ev) = (Vec3::new(w, 0.0, 0.0), Vec3::Z * d, Vec3::Y * h);
    let window = [1.2 / d, 2.8 / d, 0.9 / h, 2.2 / h];
    q.wall(ec, eu, ev, &[window], fit(plaster, shell));
    let depth = 0.25;
    q.reveal(ec, eu, ev, window, depth, fit(plaster, shell));
    let pane = (
        ec + window[0] * eu + window[2] * ev + Vec3::X * depth,
        (window[1] - window[0]) * eu,
        (window[3] - window[2]) * ev,
    );
    let sky = SKY * 1500.0;
    q.panel(pane.0, pane.1, pane.2, fit(glass, shell), sky);
    b.lights.push(RectLight {
        corner: pane.0,
        u: pane.1,
        v: pane.2,
        radiance: sky,
        samples: 5,
    });
    // North wall with the door: the leaf sits 4 cm into the wall, the frame stands 6 cm out.
    let (nc, nu, nv) = (Vec3::new(w, 0.0, d), -Vec3::X * w, Vec3::Y * h);
    let door = [(w - 1.5) / w, (w - 0.6) / w, 0.0, 2.1 / h];
    q.wall(nc, nu, nv, &[door], fit(plaster, shell));
    q.reveal(nc, nu, nv, door, 0.04, fit(frame, door_obj));
    q.quad(
        Vec3::new(1.5, 0.0, d + 0.04),
        -Vec3::X * 0.9,
        Vec3::Y * 2.1,
        fit(door_wood, door_obj),
    );
    let z = d - 0.03;
    q.cuboid(
        Vec3::new(0.55, 1.1, z),
        Vec3::new(0.05, 1.1, 0.03),
        0.0,
        fit(frame, door_obj),
    );
    q.cuboid(
        Vec3::new(1.55, 1.1, z),
        Vec3::new(0.05, 1.1, 0.03),
        0.0,
        fit(frame, door_obj),
    );
    q.cuboid(
        Vec3::new(1.05, 2.15, z),
        Vec3::new(0.55, 0.05, 0.03),
        0.0,
        fit(frame, door_obj),
    );
    // Table.
    let (tc, th) = (Vec3::new(2.2, 0.0, 1.9), 0.75);
    q.cuboid(
        tc + Vec3::Y * (th - 0.02),
        Vec3::new(0.7, 0.02, 0.4),
        0.0,
        fit(table_wood, table_obj),
    );
    for (dx, dz) in [(-0.64, -0.34), (0.64, -0.34), (0.64, 0.34), (-0.64, 0.34)] {
        q.cuboid(
            tc + Vec3::new(dx, (th - 0.04) / 2.0, dz),
            Vec3::new(0.03, (th - 0.04) / 2.0, 0.03),
            0.0,
            fit(table_wood, table_obj),
        );
    }
    // Ceiling lamp.
    let (corner, u, v) = (
        Vec3::new(2.25, h - 0.01, 1.75),
        Vec3::X * 0.5,
        Vec3::Z * 0.5,
    );
    let radiance = WARM * 9000.0;
    q.panel(corner, u, v, fit(lamp, shell), radiance);
    b.lights.push(RectLight {
        corner,
        u,
        v,
        radiance,
        samples: 6,
    });
    b.suns.push(Sun {
        direction: Vec3::new(0.75, 0.55, -0.2).normalize(),
        illuminance: SUN * 5000.0,
        angular_radius: 0.012,
        samples: 3,
    });
    // Interreflection near corners and furniture is mostly occluded, which the term ignores.
    b.indirect = 0.15;
    b.refine = Some(RefineParams {
        base_cell: 0.1,
        threshold: 0.02,
        max_depth: 7,
        min_cell: 0.004,
        triangle_budget: 100_000,
    });
    b.camera = Some(GlbCamera {
        eye: Vec3::new(0.5, 1.6, 0.4),
        target: Vec3::new(3.2, 1.0, 3.2),
        yfov: 1.0,
    });
    b
}

/// Seat rows per triangle target: about 62,500 triangles a row gives ~10,000 charts at 3 M.
const TRIANGLES_PER_ROW: usize = 62_500;
/// Distance between seat rows, m.
const PITCH: f32 = 0.8;

/// An aircraft-cabin-like interior: fuselage shell of 24 facets, a window per row and side, rows
/// of three-plus-three seats, overhead bins, a lowered ceiling with a light per row; sun through
/// the +z windows. Its length follows `triangles`.
pub fn cabin(triangles: usize) -> Blueprint {
    let mut b = Blueprint::default();
    let rows = (triangles / TRIANGLES_PER_ROW).max(1);
    let length = rows as f32 * PITCH + 2.0;
    let shell_mat = b.material("Shell", Vec3::new(0.8, 0.8, 0.78), None);
    let carpet = b.material("Carpet", Vec3::ONE, Some(Pattern::Carpet));
    let fabric = b.material("SeatFabric", Vec3::ONE, Some(Pattern::Fabric));
    let cover = b.material("HeadrestCover", Vec3::splat(0.85), None);
    let plastic = b.material("Plastic", Vec3::splat(0.35), None);
    let bin_mat = b.material("Bins", Vec3::new(0.75, 0.75, 0.72), None);
    let lamp = b.material("Lamp", Vec3::splat(0.85), None);
    let glass = b.material("WindowPane", Vec3::splat(0.9), None);
    let shell = b.object("Fuselage");
    let fit = |material, object| Paint {
        material,
        uv: UvMap::Fit,
        object,
    };

    // Fuselage: a circle of radius R about (y = CY, z = 0), cut by the floor at y = 0.
    const R: f32 = 1.9;
    const CY: f32 = 1.0;
    const FACETS: usize = 24;
    let floor_half = (R * R - CY * CY).sqrt();
    let start = (-CY / R).asin(); // angle of the floor's edge, below the horizontal
    let sweep = std::f32::consts::PI - 2.0 * start;
    let at = |a: f32| Vec3::new(0.0, CY + R * a.sin(), R * a.cos());
    let window_facet = |k: usize| {
        let mid = start + sweep * (k as f32 + 0.5) / FACETS as f32;
        (at(mid).y - 1.15).abs() < 0.17
    };
    for k in 0..FACETS {
        let a0 = start + sweep * k as f32 / FACETS as f32;
        let a1 = start + sweep * (k + 1) as f32 / FACETS as f32;
        // u across the facet, v along the cabin; u × v must face the axis.
        let (p0, p1) = (at(a0), at(a1));
        let (corner, u) = if (p1 - p0).cross(Vec3::X).dot(Vec3::new(0.0, CY, 0.0) - p0) > 0.0 {
            (p0, p1 - p0)
        } else {
            (p1, p0 - p1)
        };
        let v = Vec3::X * length;
        if window_facet(k) {
            let holes: Vec<[f32; 4]> = (0..rows)
                .map(|r| {
                    let x = 1.0 + r as f32 * PITCH + 0.25;
                    [0.12, 0.88, x / length, (x + 0.3) / length]
                })
                .collect();
            let q = &mut b.builder;
            q.wall(corner, u, v, &holes, fit(shell_mat, shell));
            for hole in &holes {
                q.reveal(corner, u, v, *hole, 0.08, fit(shell_mat, shell));
                let out = -u.cross(v).normalize() * 0.08;
                let pane = corner + hole[0] * u + hole[2] * v + out;
                q.panel(
                    pane,
                    (hole[1] - hole[0]) * u,
                    (hole[3] - hole[2]) * v,
                    fit(glass, shell),
                    SKY * 2000.0,
                );
            }
        } else {
            b.builder.quad(corner, u, v, fit(shell_mat, shell));
        }
    }
    let q = &mut b.builder;
    q.quad(
        Vec3::new(0.0, 0.0, floor_half),
        Vec3::X * length,
        -Vec3::Z * 2.0 * floor_half,
        Paint {
            material: carpet,
            uv: UvMap::Tiled(Vec2::splat(0.5)),
            object: shell,
        },
    );
    let top = CY + R;
    q.quad(
        Vec3::new(0.0, 0.0, floor_half),
        -Vec3::Z * 2.0 * floor_half,
        Vec3::Y * top,
        fit(shell_mat, shell),
    );
    q.quad(
        Vec3::new(length, 0.0, -floor_half),
        Vec3::Z * 2.0 * floor_half,
        Vec3::Y * top,
        fit(shell_mat, shell),
    );
    // Lowered ceiling between the bins, facing down.
    let ceiling_y = 2.3;
    q.quad(
        Vec3::new(0.0, ceiling_y, -0.62),
        Vec3::X * length,
        Vec3::Z * 1.24,
        fit(shell_mat, shell),
    );

    for r in 0..rows {
        let x = 1.0 + r as f32 * PITCH;
        let row = b.object(format!("Row{:03}", r + 1));
        let q = &mut b.builder;
        for side in [-1.0f32, 1.0] {
            for k in 0..3 {
                let z = side * (0.35 + 0.5 * k as f32);
                let fabric_paint = Paint {
                    material: fabric,
                    uv: UvMap::Tiled(Vec2::splat(0.1)),
                    object: row,
                };
                q.cuboid(
                    Vec3::new(x + 0.45, 0.45, z),
                    Vec3::new(0.22, 0.06, 0.22),
                    0.0,
                    fabric_paint,
                );
                q.cuboid(
                    Vec3::new(x + 0.7, 0.86, z),
                    Vec3::new(0.05, 0.35, 0.22),
                    0.0,
                    fabric_paint,
                );
                q.cuboid(
                    Vec3::new(x + 0.64, 1.12, z),
                    Vec3::new(0.012, 0.08, 0.2),
                    0.0,
                    fit(cover, row),
                );
            }
            for z in [0.1, 0.6, 1.1, 1.58] {
                q.cuboid(
                    Vec3::new(x + 0.45, 0.62, side * z),
                    Vec3::new(0.2, 0.03, 0.025),
                    0.0,
                    fit(plastic, row),
                );
            }
            for z in [0.35, 1.35] {
                q.cuboid(
                    Vec3::new(x + 0.45, 0.195, side * z),
                    Vec3::new(0.02, 0.195, 0.02),
                    0.0,
                    fit(plastic, row),
                );
            }
            q.cuboid(
                Vec3::new(x + 0.4, 2.08, side * 0.95),
                Vec3::new(0.395, 0.2, 0.32),
                0.0,
                fit(bin_mat, row),
            );
        }
        let (corner, u, v) = (
            Vec3::new(x + 0.15, ceiling_y - 0.005, -0.12),
            Vec3::X * 0.5,
            Vec3::Z * 0.24,
        );
        let radiance = WARM * 6000.0;
        q.panel(corner, u, v, fit(lamp, row), radiance);
        b.lights.push(RectLight {
            corner,
            u,
            v,
            radiance,
            samples: 2,
        });
    }
    b.suns.push(Sun {
        direction: Vec3::new(0.3, 0.35, 1.0).normalize(),
        illuminance: SUN * 4000.0,
        angular_radius: 0.01,
        samples: 1,
    });
    // Seats and bins occlude most of the interreflected light.
    b.indirect = 0.15;

    // The base grid takes about 45 % of the target; refinement near shadows takes the rest.
    let surfaces = &b.builder.surfaces;
    let (mut lo, mut hi) = (0.005f32, 2.0f32);
    for _ in 0..40 {
        let mid = (lo * hi).sqrt();
        if base_triangles(surfaces, mid) > triangles * 45 / 100 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    b.refine = Some(RefineParams {
        base_cell: hi,
        threshold: 0.03,
        max_depth: 5,
        min_cell: 0.004,
        triangle_budget: triangles,
    });
    b.camera = Some(GlbCamera {
        eye: Vec3::new(0.3, 1.5, 0.0),
        target: Vec3::new(length, 1.1, 0.0),
        yfov: 1.0,
    });
    b
}

/// A classroom lit by trough luminaires, built as issue 21 found them: each a U-shaped housing
/// (80 mm wide inside, 60 mm deep, 1.4 m long) open downwards around a 16 mm tube 12 mm below
/// its top. The tube's upper face lights the housing's inner top face to ~35,000 lux on its
/// centre line, falling below 1,000 lux within 4 cm: a sharp ridge across a chart 8 cm wide,
/// which the error curves must see (the thin-chart blind spot). Desks and a board make the rest
/// of a room, in the evening: no daylight, so the lamps set the tone map's white.
pub fn classroom() -> Blueprint {
    let mut b = Blueprint::default();
    let plaster = b.material("Plaster", Vec3::new(0.8, 0.79, 0.75), None);
    let ceiling = b.material("Ceiling", Vec3::splat(0.85), None);
    let floor = b.material("FloorTiles", Vec3::ONE, Some(Pattern::Tiles));
    let board = b.material("Board", Vec3::new(0.08, 0.16, 0.1), None);
    let desk = b.material("Desk", Vec3::new(0.9, 0.85, 0.8), Some(Pattern::Wood));
    let housing = b.material("Housing", Vec3::splat(0.85), None);
    let tube = b.material("Tube", Vec3::splat(0.9), None);
    let (w, h, d) = (10.0, 3.0, 7.5);
    let room = b.object("Classroom");
    let lamps = b.object("Luminaires");
    let desks = b.object("Desks");
    let fit = |material, object| Paint {
        material,
        uv: UvMap::Fit,
        object,
    };
    let q = &mut b.builder;
    q.quad(
        Vec3::new(0.0, 0.0, d),
        Vec3::X * w,
        -Vec3::Z * d,
        Paint {
            material: floor,
            uv: UvMap::Tiled(Vec2::splat(2.0)),
            object: room,
        },
    );
    q.quad(
        Vec3::new(0.0, h, 0.0),
        Vec3::X * w,
        Vec3::Z * d,
        fit(ceiling, room),
    );
    q.quad(Vec3::ZERO, Vec3::X * w, Vec3::Y * h, fit(plaster, room));
    q.quad(
        Vec3::new(w, 0.0, d),
        -Vec3::X * w,
        Vec3::Y * h,
        fit(plaster, room),
    );
    q.quad(
        Vec3::new(0.0, 0.0, d),
        -Vec3::Z * d,
        Vec3::Y * h,
        fit(plaster, room),
    );
    // The board on the west wall, 1 cm proud of it.
    q.quad(
        Vec3::new(0.01, 0.9, 4.5),
        -Vec3::Z * 3.0,
        Vec3::Y * 1.2,
        fit(board, room),
    );
    // East wall: the windows are dark (an evening class), so the lamps set the tone map's white.
    q.quad(
        Vec3::new(w, 0.0, 0.0),
        Vec3::Z * d,
        Vec3::Y * h,
        fit(plaster, room),
    );
    // Desks: 3 rows of 4, a top and four legs each.
    for row in 0..3 {
        for col in 0..4 {
            let c = Vec3::new(1.8 + 2.2 * col as f32, 0.0, 1.9 + 2.0 * row as f32);
            q.cuboid(
                c + Vec3::Y * 0.74,
                Vec3::new(0.6, 0.015, 0.3),
                0.0,
                fit(desk, desks),
            );
            for (dx, dz) in [(-0.55, -0.25), (0.55, -0.25), (0.55, 0.25), (-0.55, 0.25)] {
                q.cuboid(
                    c + Vec3::new(dx, 0.36, dz),
                    Vec3::new(0.02, 0.36, 0.02),
                    0.0,
                    fit(desk, desks),
                );
            }
        }
    }
    // Luminaires: 4 × 2, hung 0.5 m below the ceiling, along x.
    let (len, inner, deep, tube_w, gap) = (1.4, 0.08, 0.06, 0.016, 0.003);
    let radiance = WARM * 20_000.0;
    for &x0 in &[0.9, 3.5, 6.1, 8.7] {
        for &z in &[2.5, 5.0] {
            let top = h - 0.5;
            let (zl, zr) = (z - 0.5 * inner, z + 0.5 * inner);
            let (along, across, down) = (Vec3::X * len, Vec3::Z * inner, -Vec3::Y * deep);
            // Sheet metal 1 mm thick: each plate an inner face (corner, u, v, facing u × v)
            // and, 1 mm behind it, an outer face facing away.
            let mut plate = |corner: Vec3, u: Vec3, v: Vec3| {
                q.quad(corner, u, v, fit(housing, lamps));
                let back = -u.cross(v).normalize() * 0.001;
                q.quad(corner + back, v, u, fit(housing, lamps));
            };
            plate(Vec3::new(x0, top, zl), along, across); // top, facing down
            plate(Vec3::new(x0, top, zl), down, along); // side at zl, facing +z
            plate(Vec3::new(x0, top, zr), along, down); // side at zr, facing -z
            plate(Vec3::new(x0, top, zl), across, down); // end at x0, facing +x
            plate(Vec3::new(x0 + len, top, zl), down, across); // end at x0 + len, facing -x
                                                               // The tube: a 16 mm square prism `gap` below the top, every face emitting.
            let (t0, t1) = (top - gap - tube_w, top - gap);
            let (zt0, zt1) = (z - 0.5 * tube_w, z + 0.5 * tube_w);
            let faces = [
                // (corner, u, v) with u × v pointing out: up, down, −z, +z
                (Vec3::new(x0, t1, zt0), Vec3::Z * tube_w, along),
                (Vec3::new(x0, t0, zt0), along, Vec3::Z * tube_w),
                (Vec3::new(x0, t0, zt0), Vec3::Y * tube_w, along),
                (Vec3::new(x0, t0, zt1), along, Vec3::Y * tube_w),
            ];
            for (corner, u, v) in faces {
                q.panel(corner, u, v, fit(tube, lamps), radiance);
                b.lights.push(RectLight {
                    corner,
                    u,
                    v,
                    radiance,
                    samples: 4,
                });
            }
        }
    }
    b.indirect = 0.06;
    b.refine = Some(RefineParams {
        base_cell: 0.1,
        threshold: 0.02,
        max_depth: 7,
        min_cell: 0.004,
        triangle_budget: 200_000,
    });
    b.camera = Some(GlbCamera {
        eye: Vec3::new(0.6, 1.5, 0.5),
        target: Vec3::new(4.0, 2.2, 3.0),
        yfov: 1.0,
    });
    b
}
