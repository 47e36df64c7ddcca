//! The colour scales of the field pictures (viridis for a magnitude, blue-white-red for a
//! signed field, in bands), the palette of their indexed PNGs, and the round ticks of the axes
//! and the colour bar.

/// How values map to colours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scale {
    /// 0 (dark) to `top` (bright), viridis; larger values are drawn with the top colour.
    Sequential {
        /// The value of the top colour.
        top: f64,
    },
    /// -`max_abs` (blue) through 0 (white) to +`max_abs` (red).
    Diverging {
        /// The magnitude of the end colours.
        max_abs: f64,
    },
}

/// Viridis (5 anchors, linear between them); t in [0, 1].
pub fn viridis(t: f64) -> [u8; 3] {
    const C: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    ramp(&C, t)
}

/// Blue - white - red (Moreland's cool-warm ends); t in [0, 1], 0.5 white.
pub fn diverging(t: f64) -> [u8; 3] {
    const C: [[f64; 3]; 5] = [
        [59.0, 76.0, 192.0],
        [141.0, 176.0, 254.0],
        [245.0, 245.0, 245.0],
        [244.0, 154.0, 123.0],
        [180.0, 4.0, 38.0],
    ];
    ramp(&C, t)
}

fn ramp(c: &[[f64; 3]; 5], t: f64) -> [u8; 3] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f64;
    let lerp = |k: usize| (c[i][k] + (c[i + 1][k] - c[i][k]) * f).round() as u8;
    [lerp(0), lerp(1), lerp(2)]
}

/// Colour bands of the scale (as FEMM's density plot has bands: fine enough to look smooth,
/// few enough for a compact PNG).
const BANDS: f64 = 64.0;

impl Scale {
    /// The colour of `v`.
    pub fn colour(&self, v: f64) -> [u8; 3] {
        let band = |t: f64| ((t.clamp(0.0, 1.0) * BANDS).floor().min(BANDS - 1.0) + 0.5) / BANDS;
        match *self {
            Scale::Sequential { top } => viridis(band(v / top.max(f64::MIN_POSITIVE))),
            Scale::Diverging { max_abs } => {
                diverging(band(0.5 + 0.5 * v / max_abs.max(f64::MIN_POSITIVE)))
            }
        }
    }

    /// The value range of the colour bar.
    pub fn range(&self) -> (f64, f64) {
        match *self {
            Scale::Sequential { top } => (0.0, top),
            Scale::Diverging { max_abs } => (-max_abs, max_abs),
        }
    }
}

/// Round tick values inside `[lo, hi]`: steps of 1, 2 or 5 times a power of ten, about `n` of
/// them; with the number of decimals their labels need.
pub fn nice_ticks(lo: f64, hi: f64, n: usize) -> (Vec<f64>, usize) {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return (vec![lo], 0);
    }
    let raw = span / n.max(1) as f64;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p);
    let decimals = (-(step.log10().floor() as i32)).max(0) as usize;
    let first = (lo / step).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let ticks = (first..=last).map(|k| k as f64 * step).collect();
    (ticks, decimals)
}

/// A tick label with `decimals` decimals, never "-0".
pub fn tick_label(v: f64, decimals: usize) -> String {
    crate::format::fixed(v, decimals)
}

/// The colours a picture is made of, for its indexed PNG: the scale's bands, the same darkened
/// as under a label box, greys (text, axes, flux lines), white and the zoom frame's red.
pub(super) fn palette(scale: &Scale) -> Vec<[u8; 3]> {
    let (lo, hi) = scale.range();
    let bands: Vec<[u8; 3]> = (0..BANDS as usize)
        .map(|k| scale.colour(lo + (k as f64 + 0.5) / BANDS * (hi - lo)))
        .collect();
    let mut p = bands.clone();
    p.extend(
        bands
            .iter()
            .map(|c| c.map(|x| (x as f64 * 0.45).round() as u8)),
    );
    p.extend((0..=255u32).step_by(9).map(|g| [g as u8; 3]));
    p.extend([[255, 255, 255], [0, 0, 0], [255, 60, 60], [15, 15, 15]]);
    p.truncate(256);
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_labels_have_the_decimals_they_need() {
        let (t, d) = nice_ticks(0.0, 2.478, 6);
        assert_eq!(t, vec![0.0, 0.5, 1.0, 1.5, 2.0]);
        assert_eq!(d, 1);
        assert_eq!(tick_label(1.5, d), "1.5");
        let (t, d) = nice_ticks(-0.4, 0.4, 6);
        assert!(t.contains(&0.0) && d == 1, "{t:?}");
        assert_eq!(tick_label(-1e-17, 1), "0.0");
        let (t, _) = nice_ticks(3.0, 3.6, 6);
        assert!(
            t.len() >= 3 && t.iter().all(|x| (3.0..=3.6).contains(x)),
            "{t:?}"
        );
    }

    #[test]
    fn scales_map_their_ends_to_the_ends_of_the_colour_maps() {
        let s = Scale::Sequential { top: 2.0 };
        assert_eq!(s.colour(0.0), viridis(0.5 / BANDS));
        assert_eq!(s.colour(5.0), s.colour(2.0), "clipped at the top");
        let d = Scale::Diverging { max_abs: 3.0 };
        let white = d.colour(0.0);
        assert!(white.iter().all(|&c| c > 230), "{white:?}");
        let (neg, pos) = (d.colour(-3.0), d.colour(3.0));
        assert!(neg[2] > neg[0] && pos[0] > pos[2], "blue below, red above");
        assert_eq!(d.range(), (-3.0, 3.0));
    }
}
