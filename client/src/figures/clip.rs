//! Clipping to a plot's data ranges, before plotters sees a point.
//!
//! plotters maps a point beyond the axes (or a non-finite one) to a pixel
//! outside the plotting area, over the axis labels and the title; so every
//! line and band is cut to the plot's rectangle first.

/// The data ranges of a plot, to which every drawn line is clipped.
#[derive(Clone, Copy, Debug)]
pub struct Rect {
    pub x: (f64, f64),
    pub y: (f64, f64),
}

impl Rect {
    pub fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x.0 && x <= self.x.1 && y >= self.y.0 && y <= self.y.1
    }

    /// The parts of the polyline `points` inside the rectangle, each a
    /// polyline of its own: a segment that crosses the border ends (or
    /// starts) at the crossing, and a non-finite point breaks the line.
    pub fn clip_path(&self, points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
        let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut current: Vec<(f64, f64)> = Vec::new();
        let finite = |(x, y): (f64, f64)| x.is_finite() && y.is_finite();
        let mut flush = |current: &mut Vec<(f64, f64)>| {
            if !current.is_empty() {
                pieces.push(std::mem::take(current));
            }
        };
        for (i, &p) in points.iter().enumerate() {
            let prev = i.checked_sub(1).map(|j| points[j]).filter(|&q| finite(q));
            if !finite(p) {
                flush(&mut current);
                continue;
            }
            match prev {
                None => {
                    if self.contains(p) {
                        current.push(p);
                    }
                }
                Some(q) => match self.clip_segment(q, p) {
                    Some((a, b)) => {
                        if current.last() != Some(&a) {
                            flush(&mut current);
                            current.push(a);
                        }
                        current.push(b);
                        if b != p {
                            flush(&mut current);
                        }
                    }
                    None => flush(&mut current),
                },
            }
        }
        flush(&mut current);
        pieces
    }

    /// The part of segment `a`-`b` inside the rectangle (Liang–Barsky).
    fn clip_segment(&self, a: (f64, f64), b: (f64, f64)) -> Option<((f64, f64), (f64, f64))> {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [(-dx, a.0 - self.x.0), (dx, self.x.1 - a.0), (-dy, a.1 - self.y.0), (dy, self.y.1 - a.1)] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else if p < 0.0 {
                t0 = t0.max(q / p);
            } else {
                t1 = t1.min(q / p);
            }
        }
        if t0 > t1 {
            return None;
        }
        let at = |t: f64| {
            if t == 0.0 {
                a
            } else if t == 1.0 {
                b
            } else {
                (a.0 + t * dx, a.1 + t * dy)
            }
        };
        // Rounding may leave a crossing a hair outside: pin it to the border.
        let pin = |(x, y): (f64, f64)| (x.clamp(self.x.0, self.x.1), y.clamp(self.y.0, self.y.1));
        Some((pin(at(t0)), pin(at(t1))))
    }

    /// The polygon `points` cut to the rectangle (Sutherland–Hodgman, one
    /// border at a time); non-finite vertices are left out.
    pub fn clip_polygon(&self, points: &[(f64, f64)]) -> Vec<(f64, f64)> {
        let mut poly: Vec<(f64, f64)> =
            points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
        type Border = (fn(&Rect, (f64, f64)) -> bool, fn(&Rect, (f64, f64), (f64, f64)) -> (f64, f64));
        let borders: [Border; 4] = [
            (|r, p| p.0 >= r.x.0, |r, a, b| cross_x(a, b, r.x.0)),
            (|r, p| p.0 <= r.x.1, |r, a, b| cross_x(a, b, r.x.1)),
            (|r, p| p.1 >= r.y.0, |r, a, b| cross_y(a, b, r.y.0)),
            (|r, p| p.1 <= r.y.1, |r, a, b| cross_y(a, b, r.y.1)),
        ];
        for (inside, cross) in borders {
            let input = std::mem::take(&mut poly);
            for (i, &p) in input.iter().enumerate() {
                let q = input[(i + input.len() - 1) % input.len()];
                match (inside(self, q), inside(self, p)) {
                    (true, true) => poly.push(p),
                    (true, false) => poly.push(cross(self, q, p)),
                    (false, true) => {
                        poly.push(cross(self, q, p));
                        poly.push(p);
                    }
                    (false, false) => {}
                }
            }
        }
        poly
    }
}

/// Where segment `a`-`b` meets the vertical line at `x`.
fn cross_x(a: (f64, f64), b: (f64, f64), x: f64) -> (f64, f64) {
    (x, a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0))
}

/// Where segment `a`-`b` meets the horizontal line at `y`.
fn cross_y(a: (f64, f64), b: (f64, f64), y: f64) -> (f64, f64) {
    (a.0 + (b.0 - a.0) * (y - a.1) / (b.1 - a.1), y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spike_above_the_plot_is_cut_at_its_top() {
        let r = Rect { x: (0.0, 4.0), y: (0.0, 1.0) };
        // A spike to 3 between t = 1 and t = 3, then a gap (NaN), then a point inside.
        let points = [(0.0, 0.5), (1.0, 0.5), (2.0, 3.0), (3.0, 0.5), (3.5, f64::NAN), (4.0, 0.2)];
        let pieces = r.clip_path(&points);
        for piece in &pieces {
            for p in piece {
                assert!(r.contains(*p), "{p:?} is outside the plot");
            }
        }
        // Up to the crossing at y = 1 (t = 1.2), from the crossing down (t = 2.8), and the lone last point.
        assert_eq!(pieces.len(), 3, "{pieces:?}");
        assert_eq!(pieces[0], vec![(0.0, 0.5), (1.0, 0.5), (1.2, 1.0)]);
        let (t, y) = pieces[1][0];
        assert!((t - 2.8).abs() < 1e-12 && y == 1.0, "{pieces:?}");
        assert_eq!(pieces[1].last(), Some(&(3.0, 0.5)));
        assert_eq!(pieces[2], vec![(4.0, 0.2)]);
        // A line wholly inside is drawn as it is.
        assert_eq!(r.clip_path(&points[..2]), vec![points[..2].to_vec()]);
    }

    #[test]
    fn a_band_is_cut_to_the_plot() {
        let r = Rect { x: (0.0, 2.0), y: (0.0, 1.0) };
        let band = [(0.0, 0.8), (1.0, 2.0), (2.0, 0.8), (2.0, 0.2), (1.0, -1.0), (0.0, 0.2)];
        let cut = r.clip_polygon(&band);
        assert!(cut.len() >= 6, "{cut:?}");
        assert!(cut.iter().all(|p| r.contains(*p)), "{cut:?}");
        assert!(cut.iter().any(|p| p.1 == 1.0) && cut.iter().any(|p| p.1 == 0.0), "touches both borders: {cut:?}");
    }
}
