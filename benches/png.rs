//! Benchmark (png): the PNG encoder settings on the pictures of a design report, to choose
//! `stiffact::report::png::encode_rgb`'s (validation/design.md, section on the report size).
//! Every PNG of the report directory is decoded and re-encoded with each setting; sizes in KB and
//! encoding times in ms. `cargo run -- design geometries/prototype.toml --out out/prototype`,
//! then `cargo bench --bench png -- out/prototype`.

use std::time::Instant;

fn encode(
    rgb: &[u8],
    w: u32,
    h: u32,
    level: png::Compression,
    filter: Option<png::FilterType>,
) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut e = png::Encoder::new(&mut out, w, h);
        e.set_color(png::ColorType::Rgb);
        e.set_depth(png::BitDepth::Eight);
        e.set_compression(level);
        match filter {
            Some(f) => e.set_filter(f),
            None => e.set_adaptive_filter(png::AdaptiveFilterType::Adaptive),
        }
        let mut wr = e.write_header().expect("header");
        wr.write_image_data(rgb).expect("image data");
    }
    out
}

fn main() {
    let dir = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with("--"))
        .unwrap_or_else(|| "out/prototype".into());
    let mut files: Vec<_> = ["plots", "servo"]
        .iter()
        .flat_map(|sub| {
            std::fs::read_dir(format!("{dir}/{sub}"))
                .into_iter()
                .flatten()
        })
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    files.sort();
    if files.is_empty() {
        eprintln!(
            "no PNG under {dir}/plots or {dir}/servo: run `stiffact design ... --out {dir}` first"
        );
        std::process::exit(2);
    }
    use png::{Compression as C, FilterType as F};
    let settings: [(&str, C, Option<F>); 6] = [
        ("fast, Sub (png defaults)", C::Fast, Some(F::Sub)),
        ("default, none", C::Default, Some(F::NoFilter)),
        ("default, adaptive", C::Default, None),
        ("best, none", C::Best, Some(F::NoFilter)),
        ("best, adaptive", C::Best, None),
        ("chosen: smaller of default none/adaptive", C::Default, None),
    ];
    print!("| picture | pixels |");
    for (name, _, _) in &settings {
        print!(" {name} KB (ms) |");
    }
    println!();
    println!("|---|---|{}", "---|".repeat(settings.len()));
    let mut totals = [0usize; 6];
    for path in &files {
        let bytes = std::fs::read(path).expect("read");
        let mut r = png::Decoder::new(bytes.as_slice())
            .read_info()
            .expect("PNG header");
        let mut rgb = vec![0; r.output_buffer_size()];
        let info = r.next_frame(&mut rgb).expect("PNG data");
        assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
        rgb.truncate(info.buffer_size());
        let (w, h) = (info.width, info.height);
        let name = path
            .strip_prefix(&dir)
            .unwrap_or(path)
            .display()
            .to_string();
        print!("| {name} | {w}x{h} |");
        for (k, (_, level, filter)) in settings.iter().enumerate() {
            let t = Instant::now();
            let out = if k == 5 {
                let a = encode(&rgb, w, h, C::Default, Some(F::NoFilter));
                let b = encode(&rgb, w, h, C::Default, None);
                if b.len() < a.len() {
                    b
                } else {
                    a
                }
            } else {
                encode(&rgb, w, h, *level, *filter)
            };
            let ms = t.elapsed().as_secs_f64() * 1e3;
            totals[k] += out.len();
            print!(" {:.1} ({ms:.0}) |", out.len() as f64 / 1e3);
        }
        println!();
    }
    print!("| total | |");
    for t in totals {
        print!(" {:.1} |", t as f64 / 1e3);
    }
    println!();
}
