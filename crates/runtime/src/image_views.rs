//! A whole camera frame as the vision pipeline's [`FrameSource`]: the section and the views it
//! asks for, cropped and binned from the frame (what the simulator's renderer draws directly).
//!
//! A view's pixel `(x, y)` covers the camera coordinates from `(u0 + x step, v0 + y step)` to
//! `(u0 + (x + 1) step, v0 + (y + 1) step)` (px from the image centre); it is the mean of
//! `n x n` bilinear samples inside that square, `n = round(step)` (one sample at step 1, which
//! on the pixel grid is a plain crop). Outside the frame the edge pixel stands in.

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
    fn at(&self, col: f64, row: f64) -> f64 {
        let (w, h) = (self.image.width as usize, self.image.height as usize);
        let px = |c: isize, r: isize| -> f64 {
            let c = c.clamp(0, w as isize - 1) as usize;
            let r = r.clamp(0, h as isize - 1) as usize;
            f64::from(self.image.data.get(r * w + c).copied().unwrap_or(0))
        };
        let (c0, r0) = (col.floor(), row.floor());
        let (fc, fr) = (col - c0, row - r0);
        let (c, r) = (c0 as isize, r0 as isize);
        let top = px(c, r) * (1.0 - fc) + px(c + 1, r) * fc;
        let bottom = px(c, r + 1) * (1.0 - fc) + px(c + 1, r + 1) * fc;
        top * (1.0 - fr) + bottom * fr
    }

    /// A view on the pixel grid (an integer step, its corner on a pixel corner): each pixel
    /// the mean of the `step x step` frame pixels it covers, as the general path gives it,
    /// without its interpolation.
    fn draw_aligned(&self, view: &View, c0: i64, r0: i64, n: i64) -> Option<GrayImage> {
        let (w, h) = (i64::from(self.image.width), i64::from(self.image.height));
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
        let n = view.step.round().max(1.0) as u32;
        let half_w = f64::from(self.image.width) / 2.0;
        let half_h = f64::from(self.image.height) / 2.0;
        let mut out = Vec::with_capacity(view.width as usize * view.height as usize);
        for y in 0..view.height {
            for x in 0..view.width {
                let mut sum = 0.0;
                for j in 0..n {
                    for i in 0..n {
                        let u = view.u0
                            + (f64::from(x) + (f64::from(i) + 0.5) / f64::from(n)) * view.step;
                        let v = view.v0
                            + (f64::from(y) + (f64::from(j) + 0.5) / f64::from(n)) * view.step;
                        sum += self.at(u + half_w - 0.5, v + half_h - 0.5);
                    }
                }
                out.push((sum / f64::from(n * n)).round().clamp(0.0, 255.0) as u8);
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
}
