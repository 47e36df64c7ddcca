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
