use lumatlas::*;
use std::path::Path;
use std::sync::Mutex;

fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap();
    let f: Vec<&str> = s.rsplit(')').next().unwrap().split_whitespace().collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}

struct Obs(Mutex<Vec<(String, f64, std::time::Instant)>>);
impl Observer for Obs {
    fn stage(&self, line: &str) {
        self.0.lock().unwrap().push((
            line.split(':').next().unwrap().to_string(),
            cpu(),
            std::time::Instant::now(),
        ));
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scene = scene::load(Path::new(&args[1]), &Default::default()).unwrap();
    let mut s = Settings::default();
    if args.len() > 3 {
        s.atlas.atlases = args[2].parse().unwrap();
        s.atlas.atlas_size = args[3].parse().unwrap();
    }
    let obs = Obs(Mutex::new(Vec::new()));
    let baked = bake(&scene, &s, &obs, &mut |_, _| Ok(())).unwrap();
    let v = obs.0.lock().unwrap();
    let i = v.iter().position(|x| x.0 == "bake").unwrap();
    println!(
        "bake cpu {:.2} s wall {:.2} s | {}",
        v[i].1 - v[i - 1].1,
        (v[i].2 - v[i - 1].2).as_secs_f64(),
        baked.error.line()
    );
}
