//! The bake's memory, estimated from the file's declared counts before anything large is
//! allocated (issue 10): a small file can declare a scene that no machine holds (a mesh
//! instanced 10⁵ times, a PNG header of 60,000² pixels), and the process would otherwise abort
//! part-way through an allocation instead of saying so.
//!
//! The estimate is deliberately on the high side. Its constants are the peaks measured on the
//! worst shapes, with `/usr/bin/time -f %M lumatlas bake`: 2 M identical triangles (every one a
//! chart of its own) peak at 737 MB, about 370 bytes a triangle; the 3 M-triangle cabin at
//! 678 MB; a single 8192² atlas adds 600 MB to the 300k cabin's 160 MB, about 9 bytes a texel.

use std::path::Path;

/// Bytes per triangle through the whole bake: the triangle, its chart (a chart per triangle
/// at worst), adjacency and the output mesh.
pub const BYTES_PER_TRIANGLE: u64 = 400;
/// Bytes per vertex: the reader's f64 world position and staging, and the scene's attributes.
pub const BYTES_PER_VERTEX: u64 = 64;
/// Bytes per base colour texture pixel: 8-bit RGBA, and linear f32 RGB levels of its
/// mipmap pyramid (4/3 of the base).
pub const BYTES_PER_TEXTURE_PIXEL: u64 = 4 + 16;
/// Bytes per atlas texel while an atlas is fitted, assembled, dilated and encoded.
pub const BYTES_PER_ATLAS_TEXEL: u64 = 12;
/// The atlases in memory at once: the bake's pipeline holds one being fitted and one being
/// written.
pub const ATLASES_IN_FLIGHT: u64 = 2;
/// What every bake holds whatever its size: code, thread stacks, the chart textures in flight.
pub const BASE_BYTES: u64 = 128 << 20;

/// The memory a bake of `atlases` atlases of `atlas_size`² needs beside its scene.
pub fn bake_bytes(atlases: u32, atlas_size: u32) -> u64 {
    let texels = atlas_size as u64 * atlas_size as u64;
    BASE_BYTES + ATLASES_IN_FLIGHT.min(atlases as u64) * texels * BYTES_PER_ATLAS_TEXEL
}

/// The memory a scene of these declared counts needs through the bake.
pub fn scene_bytes(triangles: u64, vertices: u64, texture_pixels: u64) -> u64 {
    triangles
        .saturating_mul(BYTES_PER_TRIANGLE)
        .saturating_add(vertices.saturating_mul(BYTES_PER_VERTEX))
        .saturating_add(texture_pixels.saturating_mul(BYTES_PER_TEXTURE_PIXEL))
}

/// The memory the system can give this process now (Linux's `MemAvailable`: free memory plus
/// what the kernel can reclaim); `None` where it cannot be read.
pub fn available() -> Option<u64> {
    available_in(Path::new("/proc/meminfo"))
}

fn available_in(meminfo: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(meminfo).ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let mut words = line.split_whitespace().skip(1);
    let kb: u64 = words.next()?.parse().ok()?;
    (words.next() == Some("kB")).then_some(kb * 1024)
}

/// `bytes` for a person: "1.4 GB", "380 MB".
pub fn human(bytes: u64) -> String {
    let mb = bytes as f64 / 1e6;
    if mb >= 1000.0 {
        format!("{:.1} GB", mb / 1000.0)
    } else {
        format!("{mb:.0} MB")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_covers_the_measured_peaks() {
        // 2 M identical triangles on 3 vertices, 16 atlases of 2048²: 737 MB measured.
        let identical = scene_bytes(2_000_000, 3, 0) + bake_bytes(16, 2048);
        assert!(identical > 737_000_000, "{}", human(identical));
        // The 300k cabin (about 160k vertices) in one 8192² atlas: 761 MB measured.
        let atlas = scene_bytes(300_000, 160_000, 0) + bake_bytes(1, 8192);
        assert!(atlas > 761_000_000, "{}", human(atlas));
        // And not wildly over: within 2.5× of what was measured.
        assert!(identical < 2_500_000_000 && atlas < 2_000_000_000);
    }

    #[test]
    fn available_memory_is_read_from_meminfo() {
        let dir = std::env::temp_dir().join(format!("lumatlas_meminfo_{}", std::process::id()));
        std::fs::write(&dir, "MemTotal: 100 kB\nMemAvailable:   2048 kB\n").unwrap();
        assert_eq!(available_in(&dir), Some(2048 * 1024));
        std::fs::write(&dir, "MemTotal: 100 kB\n").unwrap();
        assert_eq!(available_in(&dir), None);
        let _ = std::fs::remove_file(&dir);
        if cfg!(target_os = "linux") {
            assert!(available().is_some_and(|b| b > 0));
        }
        assert_eq!(human(1_400_000_000), "1.4 GB");
        assert_eq!(human(380_000_000), "380 MB");
    }
}
