//! The line work of a field picture: flux levels, segments clipped to a window and joined
//! into polylines.

/// Joins segments that share end points (within `tol`) into polylines.
pub fn chain(segs: &[[[f64; 2]; 2]], tol: f64) -> Vec<Vec<[f64; 2]>> {
    use std::collections::HashMap;
    let key = |p: [f64; 2]| ((p[0] / tol).round() as i64, (p[1] / tol).round() as i64);
    let mut at: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, s) in segs.iter().enumerate() {
        at.entry(key(s[0])).or_default().push(i);
        at.entry(key(s[1])).or_default().push(i);
    }
    let mut used = vec![false; segs.len()];
    let mut out = Vec::new();
    for start in 0..segs.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let mut line = std::collections::VecDeque::from(vec![segs[start][0], segs[start][1]]);
        for forward in [true, false] {
            loop {
                let end = if forward {
                    *line.back().unwrap()
                } else {
                    *line.front().unwrap()
                };
                let next = at
                    .get(&key(end))
                    .and_then(|v| v.iter().find(|&&j| !used[j]).copied());
                let Some(j) = next else { break };
                used[j] = true;
                let s = segs[j];
                let far = if key(s[0]) == key(end) { s[1] } else { s[0] };
                if forward {
                    line.push_back(far);
                } else {
                    line.push_front(far);
                }
            }
        }
        out.push(line.into_iter().collect());
    }
    out
}

/// The part of the segment a-b inside the window w = [r0, r1, z0, z1] (Liang-Barsky).
pub fn clip_segment(a: [f64; 2], b: [f64; 2], w: [f64; 4]) -> Option<[[f64; 2]; 2]> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d[0], a[0] - w[0]),
        (d[0], w[1] - a[0]),
        (-d[1], a[1] - w[2]),
        (d[1], w[3] - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then(|| {
        let at = |t: f64| [a[0] + t * d[0], a[1] + t * d[1]];
        [at(t0), at(t1)]
    })
}

/// Flux levels: `n` evenly spaced contours strictly inside the range of `values`.
pub(super) fn flux_levels(values: &[f64], n: usize) -> Vec<f64> {
    let (lo, hi) = values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return vec![];
    }
    (1..=n)
        .map(|k| lo + (hi - lo) * k as f64 / (n + 1) as f64)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_are_clipped_to_the_window() {
        let w = [0.0, 1.0, 0.0, 1.0];
        // crossing the whole window, both ends outside: kept, cut at the border
        let s = clip_segment([-1.0, 0.5], [2.0, 0.5], w).unwrap();
        assert_eq!(s, [[0.0, 0.5], [1.0, 0.5]]);
        assert!(clip_segment([-1.0, 2.0], [2.0, 2.0], w).is_none());
        let s = clip_segment([0.5, 0.5], [0.5, 3.0], w).unwrap();
        assert_eq!(s, [[0.5, 0.5], [0.5, 1.0]]);
    }

    #[test]
    fn segments_sharing_ends_chain_into_one_polyline() {
        let segs = [
            [[1.0, 0.0], [2.0, 0.0]],
            [[0.0, 0.0], [1.0, 1e-15]],
            [[2.0, 0.0], [3.0, 1.0]],
            [[5.0, 5.0], [6.0, 5.0]],
        ];
        let lines = chain(&segs, 1e-9);
        assert_eq!(lines.len(), 2);
        let long = lines
            .iter()
            .find(|l| l.len() == 4)
            .expect("three joined segments");
        assert!(long[0] == [0.0, 0.0] || long[0] == [3.0, 1.0], "{long:?}");
    }
}
