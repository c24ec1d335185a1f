//! Where a panel's legend and its event labels go, so that neither covers the data: geometry
//! in data coordinates, apart from the drawing (`plot`) so that it is tested on its own.

/// A point in data coordinates.
pub type Point = (f64, f64);

/// An axis-aligned rectangle in data coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Left.
    pub x0: f64,
    /// Right.
    pub x1: f64,
    /// Bottom.
    pub y0: f64,
    /// Top.
    pub y1: f64,
}

impl Rect {
    /// Whether the segment `a`-`b` has a point in the rectangle (Liang-Barsky clipping).
    pub fn meets(&self, a: Point, b: Point) -> bool {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let edges = [
            (-dx, a.0 - self.x0),
            (dx, self.x1 - a.0),
            (-dy, a.1 - self.y0),
            (dy, self.y1 - a.1),
        ];
        for (p, q) in edges {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
                continue;
            }
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return false;
            }
        }
        true
    }

    /// Whether any segment of `line` (consecutive finite points) meets the rectangle.
    pub fn meets_line(&self, line: &[Point]) -> bool {
        let finite = |p: &Point| p.0.is_finite() && p.1.is_finite();
        match line {
            [only] => finite(only) && self.meets(*only, *only),
            _ => line
                .windows(2)
                .any(|w| finite(&w[0]) && finite(&w[1]) && self.meets(w[0], w[1])),
        }
    }
}

/// A corner of the plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Corner {
    /// Top right.
    UpperRight,
    /// Top left.
    UpperLeft,
    /// Bottom right.
    LowerRight,
    /// Bottom left.
    LowerLeft,
}

impl Corner {
    /// Every corner, in the order a legend prefers them.
    pub const ALL: [Corner; 4] = [
        Corner::UpperRight,
        Corner::UpperLeft,
        Corner::LowerRight,
        Corner::LowerLeft,
    ];

    /// The rectangle a box of `size` takes in this corner of `plot`, `margin` in from its
    /// edges.
    pub fn rect(self, plot: &Rect, size: Point, margin: Point) -> Rect {
        let right = matches!(self, Corner::UpperRight | Corner::LowerRight);
        let upper = matches!(self, Corner::UpperRight | Corner::UpperLeft);
        let (x0, x1) = if right {
            (plot.x1 - margin.0 - size.0, plot.x1)
        } else {
            (plot.x0, plot.x0 + margin.0 + size.0)
        };
        let (y0, y1) = if upper {
            (plot.y1 - margin.1 - size.1, plot.y1)
        } else {
            (plot.y0, plot.y0 + margin.1 + size.1)
        };
        Rect { x0, x1, y0, y1 }
    }
}

/// The first corner (in [`Corner::ALL`]'s order) where a legend of `size` meets none of
/// `lines`, if any.
pub fn free_corner(
    lines: &[Vec<Point>],
    plot: &Rect,
    size: Point,
    margin: Point,
) -> Option<Corner> {
    Corner::ALL.into_iter().find(|c| {
        let r = c.rect(plot, size, margin);
        !lines.iter().any(|l| r.meets_line(l))
    })
}

/// A row for each label `(x, width)` (in order of `x`, data units) so that labels of a row do
/// not overlap: each goes into the first row whose last label ends before it starts.
pub fn label_rows(labels: &[Point]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..labels.len()).collect();
    order.sort_by(|&a, &b| labels[a].0.total_cmp(&labels[b].0));
    let mut ends: Vec<f64> = Vec::new();
    let mut rows = vec![0; labels.len()];
    for i in order {
        let (x, w) = labels[i];
        let row = ends.iter().position(|&e| e < x).unwrap_or(ends.len());
        match ends.get_mut(row) {
            Some(e) => *e = x + w,
            None => ends.push(x + w),
        }
        rows[i] = row;
    }
    rows
}

/// For each label box `(x, y, width, height)` (pixels, y down, in drawing order), how far
/// down to move it so that it overlaps no box placed before it: a row of its height at a time,
/// at most `rows` rows (a label that finds no free place within them stays at the last).
pub fn pushed_down(boxes: &[(f64, f64, f64, f64)], rows: usize) -> Vec<f64> {
    let mut placed: Vec<(f64, f64, f64, f64)> = Vec::new();
    let overlaps = |a: &(f64, f64, f64, f64), b: &(f64, f64, f64, f64)| {
        a.0 < b.0 + b.2 && b.0 < a.0 + a.2 && a.1 < b.1 + b.3 && b.1 < a.1 + a.3
    };
    boxes
        .iter()
        .map(|b| {
            let mut shift = 0.0;
            for _ in 0..rows {
                let moved = (b.0, b.1 + shift, b.2, b.3);
                if !placed.iter().any(|p| overlaps(&moved, p)) {
                    break;
                }
                shift += b.3;
            }
            placed.push((b.0, b.1 + shift, b.2, b.3));
            shift
        })
        .collect()
}

/// The distance from point `(x, y)` to the box `(x, y, width, height)` (pixels), 0 inside it.
pub fn box_distance_px(b: &(f64, f64, f64, f64), (x, y): (f64, f64)) -> f64 {
    let dx = (b.0 - x).max(x - (b.0 + b.2)).max(0.0);
    let dy = (b.1 - y).max(y - (b.1 + b.3)).max(0.0);
    dx.hypot(dy)
}

/// Of the candidate places `(x, y, width, height)` (pixels) for one label, the index of the first
/// at least `clear_px` from every point of `avoid` (a curve's drawn points), else of the one
/// farthest from them; 0 when there are no points or no candidates.
pub fn clearest(candidates: &[(f64, f64, f64, f64)], avoid: &[(f64, f64)], clear_px: f64) -> usize {
    let clearance = |b: &(f64, f64, f64, f64)| {
        avoid
            .iter()
            .map(|&p| box_distance_px(b, p))
            .fold(f64::INFINITY, f64::min)
    };
    let scored: Vec<f64> = candidates.iter().map(clearance).collect();
    scored
        .iter()
        .position(|&c| c >= clear_px)
        .unwrap_or_else(|| {
            (0..scored.len())
                .max_by(|&a, &b| scored[a].total_cmp(&scored[b]).then(b.cmp(&a)))
                .unwrap_or(0)
        })
}

#[cfg(test)]
#[allow(clippy::indexing_slicing)]
mod tests {
    use super::*;

    #[test]
    fn a_label_takes_the_first_place_clear_of_the_curve_else_the_clearest() {
        let places = [
            (0.0, 0.0, 40.0, 10.0),
            (50.0, 0.0, 40.0, 10.0),
            (0.0, 30.0, 40.0, 10.0),
        ];
        // Nothing to avoid, or the curve far away: the first place.
        assert_eq!(clearest(&places, &[], 5.0), 0);
        assert_eq!(clearest(&places, &[(200.0, 200.0)], 5.0), 0);
        // The curve through the first place: the second, clear of it.
        assert_eq!(clearest(&places, &[(20.0, 5.0), (20.0, 12.0)], 5.0), 1);
        // A curve near every place: the farthest from it (the third, 15 px below the points).
        let near_all = [(20.0, 5.0), (70.0, 5.0), (45.0, 15.0)];
        assert_eq!(clearest(&places, &near_all, 50.0), 2);
        assert_eq!(clearest(&[], &near_all, 5.0), 0);
    }

    const PLOT: Rect = Rect {
        x0: 0.0,
        x1: 10.0,
        y0: 0.0,
        y1: 10.0,
    };

    #[test]
    fn segments_meet_a_rectangle_only_where_they_cross_it() {
        let r = Rect {
            x0: 2.0,
            x1: 4.0,
            y0: 2.0,
            y1: 4.0,
        };
        assert!(r.meets((0.0, 3.0), (10.0, 3.0)));
        assert!(r.meets((3.0, 3.0), (3.0, 3.0)));
        assert!(r.meets((0.0, 0.0), (10.0, 10.0)));
        assert!(!r.meets((0.0, 5.0), (10.0, 5.0)));
        assert!(!r.meets((0.0, 1.0), (1.0, 10.0)));
        // A two-point line across the whole plot (a reference) meets what it crosses.
        assert!(r.meets_line(&[(0.0, 2.5), (10.0, 2.5)]));
        assert!(!r.meets_line(&[(0.0, f64::NAN), (10.0, 2.5)]));
    }

    #[test]
    fn the_legend_goes_where_no_line_passes_or_nowhere() {
        let size = (3.0, 3.0);
        let m = (0.1, 0.1);
        // A line along the top: the lower right is free.
        let top = vec![(0.0, 9.0), (10.0, 9.0)];
        assert_eq!(
            free_corner(std::slice::from_ref(&top), &PLOT, size, m),
            Some(Corner::LowerRight)
        );
        // A reference line across the bottom as well (two points only): no corner is free.
        let bottom = vec![(0.0, 1.0), (10.0, 1.0)];
        assert_eq!(free_corner(&[top, bottom], &PLOT, size, m), None);
    }

    #[test]
    fn labels_that_would_overlap_go_into_rows() {
        // Two labels 1 apart, each 3 wide, and one past both.
        assert_eq!(label_rows(&[(4.0, 3.0), (5.0, 3.0), (8.0, 1.0)]), [0, 1, 0]);
        assert_eq!(label_rows(&[]), Vec::<usize>::new());
    }

    #[test]
    fn a_label_over_another_is_moved_down_until_free() {
        // The second overlaps the first; the third overlaps neither.
        let boxes = [
            (0.0, 0.0, 50.0, 10.0),
            (20.0, 5.0, 50.0, 10.0),
            (200.0, 0.0, 10.0, 10.0),
        ];
        assert_eq!(pushed_down(&boxes, 5), [0.0, 10.0, 0.0]);
        // Nowhere free within one row: it stays one row down.
        assert_eq!(pushed_down(&boxes[..2], 1), [0.0, 10.0]);
    }
}
