//! A whole camera frame as the vision pipeline's [`FrameSource`]: the section and the views it
//! asks for, cropped and binned from the frame (what the simulator's renderer draws directly).
//!
//! A view's pixel `(x, y)` covers the camera coordinates from `(u0 + x step, v0 + y step)` to
//! `(u0 + (x + 1) step, v0 + (y + 1) step)` (px from the image centre); it is the mean of the
//! frame over that square, the frame's pixels taken as constant over their squares: a
//! camera's binning, and on the pixel grid at step 1 a plain crop. Outside the frame the edge
//! pixel stands in.
//!
//! Off the grid the mean comes from a summed-area table of the frame's pixels under the view
//! (built once a view), interpolated bilinearly at the square's corners: the table of a
//! piecewise-constant image is bilinear inside each pixel, so the interpolation is exact, and
//! a pixel costs four lookups whatever the binning. (Until 0.1's runtime drew each pixel as
//! the mean of `round(step)^2` bilinear samples: 49 at the 6.5 px binning of the tracker's
//! widest view, which made drawing views the largest part of a frame's latency.)

use offrame::FrameSource;
use ofio::{GrayImage, View};

/// A frame and the side of its central section.
#[derive(Debug, Clone)]
pub struct ImageViews<'a> {
    /// The frame.
    pub image: &'a GrayImage,
    /// The section's side, px.
    pub section_px: u32,
    /// Time spent drawing views, s.
    pub spent_s: f64,
}

impl ImageViews<'_> {
    /// A view on the pixel grid (an integer step, its corner on a pixel corner): each pixel
    /// the mean of the `step x step` frame pixels it covers, as the general path gives it,
    /// without its interpolation.
    fn draw_aligned(&self, view: &View, c0: i64, r0: i64, n: i64) -> Option<GrayImage> {
        let (w, h) = (i64::from(self.image.width), i64::from(self.image.height));
        let (vw, vh) = (i64::from(view.width), i64::from(view.height));
        if c0 >= 0 && r0 >= 0 && c0 + vw * n <= w && r0 + vh * n <= h {
            return self.bin_inside(view, c0 as usize, r0 as usize, n as usize);
        }
        let mut out = Vec::with_capacity(view.width as usize * view.height as usize);
        for y in 0..i64::from(view.height) {
            for x in 0..i64::from(view.width) {
                let mut sum = 0u32;
                for j in 0..n {
                    let r = (r0 + y * n + j).clamp(0, h - 1);
                    let row = (r * w) as usize;
                    for i in 0..n {
                        let c = (c0 + x * n + i).clamp(0, w - 1) as usize;
                        sum += u32::from(self.image.data.get(row + c).copied().unwrap_or(0));
                    }
                }
                let count = (n * n) as u32;
                out.push(((sum + count / 2) / count) as u8);
            }
        }
        GrayImage::from_raw(view.width, view.height, out).ok()
    }

    /// [`Self::draw_aligned`] for a view inside the frame: each output row sums its `n` frame
    /// rows' slices, then each `n`-pixel run of the sums (the same integers, the same rounding);
    /// at `n = 1` a crop, its rows copied whole.
    fn bin_inside(&self, view: &View, c0: usize, r0: usize, n: usize) -> Option<GrayImage> {
        let (w, vw) = (self.image.width as usize, view.width as usize);
        let mut out = Vec::with_capacity(vw * view.height as usize);
        if n == 1 {
            for r in r0..r0 + view.height as usize {
                out.extend_from_slice(self.image.data.get(r * w + c0..r * w + c0 + vw)?);
            }
            return GrayImage::from_raw(view.width, view.height, out).ok();
        }
        let mut sums = vec![0u32; vw * n];
        let count = (n * n) as u32;
        for y in 0..view.height as usize {
            sums.fill(0);
            for j in 0..n {
                let at = (r0 + y * n + j) * w + c0;
                let row = self.image.data.get(at..at + vw * n)?;
                for (s, p) in sums.iter_mut().zip(row) {
                    *s += u32::from(*p);
                }
            }
            out.extend(
                sums.chunks_exact(n)
                    .map(|c| ((c.iter().sum::<u32>() + count / 2) / count) as u8),
            );
        }
        GrayImage::from_raw(view.width, view.height, out).ok()
    }

    /// The view, drawn from the frame.
    pub fn draw(&self, view: &View) -> Option<GrayImage> {
        if !(view.step > 0.0 && view.step.is_finite() && view.u0.is_finite() && view.v0.is_finite())
        {
            return None;
        }
        let c0 = view.u0 + f64::from(self.image.width) / 2.0;
        let r0 = view.v0 + f64::from(self.image.height) / 2.0;
        let on_grid = |x: f64| (x - x.round()).abs() < 1e-9 && x.abs() < 1e9;
        if on_grid(view.step) && on_grid(c0) && on_grid(r0) && view.step <= 64.0 {
            return self.draw_aligned(
                view,
                c0.round() as i64,
                r0.round() as i64,
                view.step.round() as i64,
            );
        }
        AreaTable::under(self.image, view)?.view(view)
    }
}

/// The frame's pixel sums over a window, edge pixels replicated outside the frame: `sum[j][i]`
/// is the sum of the pixels of columns `c0..c0 + i` and rows `r0..r0 + j`.
struct AreaTable {
    c0: i64,
    r0: i64,
    cols: usize,
    rows: usize,
    sum: Vec<u32>,
    frame_w: f64,
    frame_h: f64,
}

impl AreaTable {
    /// The table of the frame's pixels under `view`, a pixel of margin around it; `None` for a
    /// view that covers more than 4093 frame pixels a side (its sums would overflow `u32`).
    fn under(image: &GrayImage, view: &View) -> Option<Self> {
        let (fw, fh) = (f64::from(image.width), f64::from(image.height));
        let c0 = (view.u0 + fw / 2.0).floor() - 1.0;
        let r0 = (view.v0 + fh / 2.0).floor() - 1.0;
        let cols = (f64::from(view.width) * view.step).ceil() + 3.0;
        let rows = (f64::from(view.height) * view.step).ceil() + 3.0;
        let fits = |x: f64| x.is_finite() && x.abs() < 1e9;
        if !(fits(c0) && fits(r0) && cols <= 4096.0 && rows <= 4096.0) || image.width == 0 {
            return None;
        }
        let (c0, r0, cols, rows) = (c0 as i64, r0 as i64, cols as usize, rows as usize);
        let (w, h) = (i64::from(image.width), i64::from(image.height));
        let mut sum = vec![0u32; (cols + 1) * (rows + 1)];
        let mut line = vec![0u8; cols];
        // The table's columns inside the frame; those left and right of it repeat the edge.
        let inside = (
            (-c0).clamp(0, cols as i64) as usize,
            (w - c0).clamp(0, cols as i64) as usize,
        );
        for j in 0..rows {
            let r = (r0 + j as i64).clamp(0, h - 1) as usize * w as usize;
            let src = image.data.get(r..r + w as usize)?;
            let (first, last) = (*src.first()?, *src.last()?);
            let (left, rest) = line.split_at_mut(inside.0);
            left.fill(first);
            let (mid, right) = rest.split_at_mut(inside.1.saturating_sub(inside.0));
            right.fill(last);
            if !mid.is_empty() {
                let from = (c0 + inside.0 as i64).max(0) as usize;
                mid.copy_from_slice(src.get(from..from + mid.len())?);
            }
            let (prev, cur) = sum.split_at_mut((j + 1) * (cols + 1));
            let prev = prev.get(j * (cols + 1)..)?;
            let mut run = 0u32;
            for ((out, above), v) in cur.iter_mut().skip(1).zip(prev.iter().skip(1)).zip(&line) {
                run += u32::from(*v);
                *out = above + run;
            }
        }
        Some(Self {
            c0,
            r0,
            cols,
            rows,
            sum,
            frame_w: fw,
            frame_h: fh,
        })
    }

    /// Camera `u` as a table column and the fraction past it (clamped to the table).
    fn col(&self, u: f64) -> (usize, f64) {
        let x = (u + self.frame_w / 2.0 - self.c0 as f64).clamp(0.0, self.cols as f64);
        let i = (x.floor() as usize).min(self.cols - 1);
        (i, x - i as f64)
    }

    /// Camera `v` as a table row and the fraction past it (clamped to the table).
    fn row(&self, v: f64) -> (usize, f64) {
        let y = (v + self.frame_h / 2.0 - self.r0 as f64).clamp(0.0, self.rows as f64);
        let j = (y.floor() as usize).min(self.rows - 1);
        (j, y - j as f64)
    }

    /// The sum from the table's corner to a point, interpolated bilinearly.
    fn to(&self, (i, a): (usize, f64), (j, b): (usize, f64)) -> f64 {
        let s = |i: usize, j: usize| {
            self.sum
                .get(j * (self.cols + 1) + i)
                .copied()
                .map_or(0.0, f64::from)
        };
        let top = s(i, j) * (1.0 - a) + s(i + 1, j) * a;
        let bottom = s(i, j + 1) * (1.0 - a) + s(i + 1, j + 1) * a;
        top * (1.0 - b) + bottom * b
    }

    /// `view`, each pixel the mean over its square.
    fn view(&self, view: &View) -> Option<GrayImage> {
        let area = view.step * view.step;
        let cols: Vec<(usize, f64)> = (0..=view.width)
            .map(|x| self.col(view.u0 + f64::from(x) * view.step))
            .collect();
        let mut out = Vec::with_capacity(view.width as usize * view.height as usize);
        for y in 0..view.height {
            let top = self.row(view.v0 + f64::from(y) * view.step);
            let bottom = self.row(view.v0 + f64::from(y + 1) * view.step);
            for c in cols.windows(2) {
                let (left, right) = (c[0], c[1]);
                let box_sum = self.to(right, bottom) - self.to(left, bottom) - self.to(right, top)
                    + self.to(left, top);
                out.push((box_sum / area).round().clamp(0.0, 255.0) as u8);
            }
        }
        GrayImage::from_raw(view.width, view.height, out).ok()
    }
}

impl FrameSource for ImageViews<'_> {
    fn section(&mut self) -> GrayImage {
        let t0 = std::time::Instant::now();
        let s = self
            .draw(&View::centred(self.section_px))
            .unwrap_or_else(|| GrayImage::new(self.section_px.max(1), self.section_px.max(1)));
        self.spent_s += t0.elapsed().as_secs_f64();
        s
    }

    fn view(&mut self, view: &View) -> Option<GrayImage> {
        let t0 = std::time::Instant::now();
        let v = self.draw(view);
        self.spent_s += t0.elapsed().as_secs_f64();
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_section_is_a_crop_and_a_binned_view_the_mean() {
        let (w, h) = (8_u32, 6_u32);
        let data: Vec<u8> = (0..w * h).map(|i| (i * 5) as u8).collect();
        let image =
            GrayImage::from_raw(w, h, data.clone()).unwrap_or_else(|_| GrayImage::new(1, 1));
        let mut v = ImageViews {
            image: &image,
            section_px: 4,
            spent_s: 0.0,
        };
        let s = v.section();
        // The central 4 x 4: columns 2..6, rows 1..5
        let want: Vec<u8> = (1..5)
            .flat_map(|r| (2..6).map(move |c| (r, c)))
            .map(|(r, c)| data[r * 8 + c])
            .collect();
        assert_eq!(s.data, want);
        // The whole frame binned 2 x 2: each the mean of its four pixels
        let b = v
            .view(&View {
                u0: -4.0,
                v0: -3.0,
                step: 2.0,
                width: 4,
                height: 3,
            })
            .unwrap_or_else(|| GrayImage::new(1, 1));
        let mean = |c: usize, r: usize| {
            let p = |c: usize, r: usize| f64::from(data[r * 8 + c]);
            ((p(c, r) + p(c + 1, r) + p(c, r + 1) + p(c + 1, r + 1)) / 4.0).round() as u8
        };
        assert_eq!(b.data[0], mean(0, 0));
        assert_eq!(b.data[5], mean(2, 2));
        assert!(v
            .view(&View {
                u0: f64::NAN,
                v0: 0.0,
                step: 1.0,
                width: 2,
                height: 2
            })
            .is_none());
    }

    #[test]
    fn off_the_grid_a_view_is_interpolated() {
        let data: Vec<u8> = (0..48).map(|i| (i * 5) as u8).collect();
        let image =
            GrayImage::from_raw(8, 6, data.clone()).unwrap_or_else(|_| GrayImage::new(1, 1));
        let v = ImageViews {
            image: &image,
            section_px: 4,
            spent_s: 0.0,
        };
        // Half a pixel right of the grid: the mean of two neighbours
        let off = v
            .draw(&View {
                u0: -3.5,
                v0: -1.0,
                step: 1.0,
                width: 2,
                height: 1,
            })
            .unwrap_or_else(|| GrayImage::new(1, 1));
        let want = ((f64::from(data[2 * 8]) + f64::from(data[2 * 8 + 1])) / 2.0).round() as u8;
        assert_eq!(off.data[0], want);
    }

    /// The exact mean of the frame (edge pixels outside) over `[ua, ub) x [va, vb)`, camera
    /// px, by each pixel's overlap.
    fn exact_mean(image: &GrayImage, ua: f64, ub: f64, va: f64, vb: f64) -> f64 {
        let (w, h) = (i64::from(image.width), i64::from(image.height));
        let (xa, xb) = (ua + w as f64 / 2.0, ub + w as f64 / 2.0);
        let (ya, yb) = (va + h as f64 / 2.0, vb + h as f64 / 2.0);
        let mut sum = 0.0;
        for r in (ya.floor() as i64)..(yb.ceil() as i64) {
            let oy = (yb.min(r as f64 + 1.0) - ya.max(r as f64)).max(0.0);
            for c in (xa.floor() as i64)..(xb.ceil() as i64) {
                let ox = (xb.min(c as f64 + 1.0) - xa.max(c as f64)).max(0.0);
                let (cc, rr) = (c.clamp(0, w - 1), r.clamp(0, h - 1));
                sum += ox * oy * f64::from(image.data[(rr * w + cc) as usize]);
            }
        }
        sum / ((xb - xa) * (yb - ya))
    }

    #[test]
    fn off_the_grid_each_pixel_is_the_frames_mean_over_its_square() {
        let (w, h) = (37_u32, 29_u32);
        // A texture with every pixel its own value: no two neighbours alike.
        let data: Vec<u8> = (0..w * h)
            .map(|i| ((i * 97 + i / 7 * 31) % 251) as u8)
            .collect();
        let image = GrayImage::from_raw(w, h, data).unwrap_or_else(|_| GrayImage::new(1, 1));
        let v = ImageViews {
            image: &image,
            section_px: 4,
            spent_s: 0.0,
        };
        // Fractional corners and binnings, one view reaching past the frame's corner.
        for (u0, v0, step, n) in [
            (-10.3, -7.6, 1.0, 9),
            (-18.5, -14.5, 0.7, 12),
            (-12.25, -9.75, 2.6, 8),
            (-3.1, 2.9, 6.5, 4),
            (-25.0, -20.2, 3.3, 7),
            (30.5, -40.1, 1.7, 5),
            (-60.2, 20.3, 2.2, 5),
        ] {
            let view = View {
                u0,
                v0,
                step,
                width: n,
                height: n - 1,
            };
            let got = v.draw(&view).unwrap_or_else(|| GrayImage::new(1, 1));
            assert_eq!((got.width, got.height), (n, n - 1));
            for y in 0..n - 1 {
                for x in 0..n {
                    let (ua, va) = (u0 + f64::from(x) * step, v0 + f64::from(y) * step);
                    let want = exact_mean(&image, ua, ua + step, va, va + step);
                    let px = f64::from(got.data[(y * n + x) as usize]);
                    assert!(
                        (px - want).abs() <= 0.5 + 1e-6,
                        "{view:?} ({x}, {y}): {px} against {want:.3}"
                    );
                }
            }
        }
        // Too large to sum in u32, and not finite: refused.
        let huge = View {
            u0: 0.0,
            v0: 0.0,
            step: 40.5,
            width: 128,
            height: 128,
        };
        assert!(v.draw(&huge).is_none());
    }
}
