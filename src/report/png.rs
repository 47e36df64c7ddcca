//! PNG encoding shared by every raster picture (line plots, mesh and field pictures): lossless
//! 8-bit RGB at the encoder's default deflate level, written twice, without row filters and with
//! adaptive ones (side by side), keeping the smaller. Measured on the prototype's report (`cargo bench --bench
//! png`, validation/design.md, section on the report size): no filter wins for the mesh picture
//! (dense thin edges: 238 KB against 300 KB adaptive), adaptive for most line plots; the best
//! deflate level would gain at most 3 % for three times the time. Against the png crate's
//! defaults used before (fast level, Sub filter) the pictures are 2.3 to 10 times smaller, pixel
//! for pixel the same. Also the base64 text of a `data:` URI, for embedding a PNG in the
//! self-contained HTML report.

/// Encodes 8-bit RGB pixels (`width * height * 3` bytes, row-major) as a PNG file image.
pub fn encode_rgb(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, String> {
    let n = width as usize * height as usize * 3;
    if rgb.len() != n {
        return Err(format!(
            "PNG encoding: {} bytes for a {width}x{height} RGB picture ({n} expected)",
            rgb.len()
        ));
    }
    // the two encodings are independent: side by side (rayon) on a free core
    let (plain, adaptive) = rayon::join(
        || encode(rgb, width, height, false),
        || encode(rgb, width, height, true),
    );
    match (plain, adaptive) {
        (Ok(a), Ok(b)) => Ok(if b.len() < a.len() { b } else { a }),
        (Err(e), _) | (_, Err(e)) => Err(format!("PNG encoding: {e}")),
    }
}

fn encode(
    rgb: &[u8],
    width: u32,
    height: u32,
    adaptive: bool,
) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Default);
        if adaptive {
            enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        } else {
            enc.set_filter(png::FilterType::NoFilter);
        }
        let mut writer = enc.write_header()?;
        writer.write_image_data(rgb)?;
        writer.finish()?;
    }
    Ok(out)
}

/// Encodes RGB pixels as an indexed (palette) PNG, one byte per pixel: losslessly when the
/// picture has at most 256 colours, else each pixel mapped to the nearest colour of `palette`
/// (at most 256 entries; e.g. a field picture's colour bands, their shades and greys: only
/// the anti-aliased edges of text and lines change). Falls back to [`encode_rgb`] when that is
/// smaller. Field pictures are 2-3x smaller this way than as RGB.
pub fn encode_indexed(
    rgb: &[u8],
    width: u32,
    height: u32,
    palette: &[[u8; 3]],
) -> Result<Vec<u8>, String> {
    let n = width as usize * height as usize;
    if rgb.len() != n * 3 {
        return Err(format!(
            "PNG encoding: {} bytes for a {width}x{height} RGB picture ({} expected)",
            rgb.len(),
            n * 3
        ));
    }
    let Some((pal, idx, lossless)) = palette_indices(rgb, palette) else {
        return encode_rgb(rgb, width, height);
    };
    let enc = |adaptive: bool| indexed_png(&idx, &pal, (width, height), adaptive);
    let (a, b) = rayon::join(|| enc(false), || enc(true));
    let best = match (a, b) {
        (Ok(a), Ok(b)) => {
            if b.len() < a.len() {
                b
            } else {
                a
            }
        }
        (Err(e), _) | (_, Err(e)) => return Err(format!("PNG encoding: {e}")),
    };
    if lossless {
        Ok(best)
    } else {
        let rgb_png = encode_rgb(rgb, width, height)?;
        Ok(if rgb_png.len() < best.len() {
            rgb_png
        } else {
            best
        })
    }
}

/// The palette and the one-byte pixels of `rgb`: its own colours when there are at most 256
/// (lossless), else each pixel's nearest colour of `palette`; None when that is empty.
fn palette_indices(rgb: &[u8], palette: &[[u8; 3]]) -> Option<(Vec<[u8; 3]>, Vec<u8>, bool)> {
    use std::collections::HashMap;
    let mut exact: Vec<[u8; 3]> = Vec::new();
    let mut index: HashMap<[u8; 3], u8> = HashMap::new();
    for p in rgb.chunks_exact(3) {
        let c = [p[0], p[1], p[2]];
        if let std::collections::hash_map::Entry::Vacant(e) = index.entry(c) {
            if exact.len() == 256 {
                break;
            }
            e.insert(exact.len() as u8);
            exact.push(c);
        }
    }
    let lossless = exact.len() <= 256 && index.len() == exact.len() && {
        rgb.chunks_exact(3)
            .all(|p| index.contains_key(&[p[0], p[1], p[2]]))
    };
    let pal: Vec<[u8; 3]> = if lossless {
        exact
    } else {
        let mut p: Vec<[u8; 3]> = palette.iter().copied().take(256).collect();
        p.dedup();
        if p.is_empty() {
            return None;
        }
        index.clear();
        p
    };
    let nearest = |c: [u8; 3]| -> u8 {
        let d = |q: &[u8; 3]| {
            (0..3)
                .map(|k| (c[k] as i32 - q[k] as i32).pow(2))
                .sum::<i32>()
        };
        (0..pal.len()).min_by_key(|&k| d(&pal[k])).unwrap_or(0) as u8
    };
    let mut idx = Vec::with_capacity(rgb.len() / 3);
    for p in rgb.chunks_exact(3) {
        let c = [p[0], p[1], p[2]];
        let k = *index.entry(c).or_insert_with(|| nearest(c));
        idx.push(k);
    }
    Some((pal, idx, lossless))
}

/// The indexed PNG of the pixels `idx` into `pal`, with adaptive filtering or none.
fn indexed_png(
    idx: &[u8],
    pal: &[[u8; 3]],
    (width, height): (u32, u32),
    adaptive: bool,
) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut e = png::Encoder::new(&mut out, width, height);
        e.set_color(png::ColorType::Indexed);
        e.set_depth(png::BitDepth::Eight);
        e.set_palette(pal.iter().flatten().copied().collect::<Vec<u8>>());
        e.set_compression(png::Compression::Default);
        if adaptive {
            e.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        } else {
            e.set_filter(png::FilterType::NoFilter);
        }
        let mut w = e.write_header()?;
        w.write_image_data(idx)?;
        w.finish()?;
    }
    Ok(out)
}

/// The PNG file signature.
pub const SIGNATURE: &[u8; 8] = b"\x89PNG\r\n\x1a\n";

/// Standard base64 (RFC 4648, with padding) of `bytes`.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let v = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(v >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(bytes: &[u8]) -> (png::ColorType, u32, u32, Vec<u8>) {
        let dec = png::Decoder::new(bytes);
        let mut reader = dec.read_info().expect("header");
        let colour = reader.info().color_type;
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("frame");
        buf.truncate(info.buffer_size());
        (colour, info.width, info.height, buf)
    }

    #[test]
    fn encoding_is_lossless_rgb() {
        let (w, h) = (64u32, 32u32);
        let rgb: Vec<u8> = (0..w * h)
            .flat_map(|i| [(i % 256) as u8, (i / 256) as u8, (i * 7 % 251) as u8])
            .collect();
        let bytes = encode_rgb(&rgb, w, h).unwrap();
        assert_eq!(&bytes[..8], SIGNATURE);
        let (colour, dw, dh, back) = decode(&bytes);
        assert_eq!(colour, png::ColorType::Rgb);
        assert_eq!((dw, dh), (w, h));
        assert_eq!(back, rgb);
    }

    #[test]
    fn few_colours_are_indexed_losslessly_and_many_mapped_to_the_palette() {
        let (w, h) = (40u32, 20u32);
        let rgb: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                if i % 3 == 0 {
                    [10, 20, 30]
                } else {
                    [200, 100, 0]
                }
            })
            .collect();
        let bytes = encode_indexed(&rgb, w, h, &[]).unwrap();
        let (colour, _, _, back) = decode(&bytes);
        assert_eq!(colour, png::ColorType::Indexed);
        assert_eq!(back.len(), (w * h) as usize, "one index per pixel");
        // many colours (a grey ramp, then its blue-tinted copies: 800 pixels, more than 256
        // colours) go to the nearest of a two-colour palette
        let grad: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                let g = (i % 256) as u8;
                [g, g, g.wrapping_add((i / 256) as u8)]
            })
            .collect();
        let pal = [[0, 0, 0], [255, 255, 255]];
        let bytes = encode_indexed(&grad, w, h, &pal).unwrap();
        let mut reader = png::Decoder::new(bytes.as_slice()).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        reader.next_frame(&mut buf).unwrap();
        let info = reader.info();
        if info.color_type == png::ColorType::Indexed {
            let palette = info.palette.as_ref().unwrap();
            assert_eq!(palette.len(), 6, "two entries");
            assert_eq!(buf[0], 0, "0 maps to black");
            assert_eq!(buf[255], 1, "255 maps to white");
        }
        assert!(encode_indexed(&[0; 10], 2, 2, &pal).is_err());
    }

    #[test]
    fn wrong_buffer_size_is_an_error() {
        assert!(encode_rgb(&[0; 10], 2, 2).is_err());
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (raw, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(raw.as_bytes()), enc, "{raw}");
        }
        assert_eq!(base64(&[0xff, 0xfe, 0xfd]), "//79");
    }
}
