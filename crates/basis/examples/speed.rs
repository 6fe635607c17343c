//! Encoding time and size of one RGB image (with a box-filtered chain) per codec.
//! Usage: [T=THREADS] cargo run --release -p lumatlas-basis --example speed -- IMAGE.ppm
//! (a binary PPM; T: the encoder's threads, the caller's included, default 2)
fn main() {
    let path = std::env::args().nth(1).expect("an image");
    let img = image_rs(&path);
    let (w, h) = (img.0, img.1);
    let mut chain = vec![img.2.clone()];
    for k in 1..lumatlas_basis::full_chain_levels(w, h) {
        let (pw, ph) = (
            (w >> (k - 1)).max(1) as usize,
            (h >> (k - 1)).max(1) as usize,
        );
        let (lw, lh) = ((w >> k).max(1) as usize, (h >> k).max(1) as usize);
        let prev = chain.last().unwrap();
        let mut next = vec![0u8; lw * lh * 3];
        for y in 0..lh {
            for x in 0..lw {
                for c in 0..3 {
                    let mut s = 0u32;
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let (px, py) = ((2 * x + dx).min(pw - 1), (2 * y + dy).min(ph - 1));
                        s += prev[(py * pw + px) * 3 + c] as u32;
                    }
                    next[(y * lw + x) * 3 + c] = ((s + 2) / 4) as u8;
                }
            }
        }
        chain.push(next);
    }
    let levels: Vec<lumatlas_basis::Level> = chain
        .iter()
        .enumerate()
        .map(|(k, rgb)| lumatlas_basis::Level {
            width: (w >> k).max(1),
            height: (h >> k).max(1),
            rgb,
        })
        .collect();
    for codec in [lumatlas_basis::Codec::Uastc, lumatlas_basis::Codec::Etc1s] {
        let t = std::time::Instant::now();
        let file = lumatlas_basis::encode(
            &levels,
            codec,
            lumatlas_basis::Transfer::Srgb,
            std::env::var("T").map_or(2, |t| t.parse().unwrap()),
        )
        .unwrap();
        println!(
            "{codec:?}: {:.2} s, {} bytes",
            t.elapsed().as_secs_f64(),
            file.len()
        );
    }
}

fn image_rs(path: &str) -> (u32, u32, Vec<u8>) {
    // A binary PPM (P6) keeps this example free of an image crate.
    let bytes = std::fs::read(path).unwrap();
    let text = String::from_utf8_lossy(&bytes[..64]).to_string();
    let mut parts = text.split_ascii_whitespace();
    assert_eq!(parts.next(), Some("P6"));
    let w: u32 = parts.next().unwrap().parse().unwrap();
    let h: u32 = parts.next().unwrap().parse().unwrap();
    let _max = parts.next().unwrap();
    let header = bytes.len() - (w * h * 3) as usize;
    (w, h, bytes[header..].to_vec())
}
