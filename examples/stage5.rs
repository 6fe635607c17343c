use lumatlas::*;
use std::path::Path;

fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap();
    let f: Vec<&str> = s.rsplit(')').next().unwrap().split_whitespace().collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scene = scene::load(Path::new(&args[1]), &Default::default()).unwrap();
    let mut s = Settings::default();
    if args.len() > 3 {
        s.atlas.atlases = args[2].parse().unwrap();
        s.atlas.atlas_size = args[3].parse().unwrap();
    }
    let baked = bake(&scene, &s, &Quiet, &mut |_, _| Ok(())).unwrap();
    let mut best = f64::INFINITY;
    let reps: usize = std::env::var("REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    for _ in 0..reps {
        let t0 = cpu();
        let mipmaps = mipmap::Mipmaps::new(&scene);
        for atlas in &baked.layout.atlases {
            let image = raster::bake_atlas(
                &scene,
                &baked.charts,
                atlas,
                s.atlas.padding,
                s.texture.jitter,
                s.texture.quantity,
                &mipmaps,
                &baked.tonemap,
                &|| {},
            );
            std::hint::black_box(&image);
        }
        best = best.min(cpu() - t0);
    }
    println!(
        "stage5 bake_atlas cpu min {best:.2} s | {}",
        baked.error.line()
    );
}
