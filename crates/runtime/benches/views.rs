//! Drawing the vision pipeline's views from a whole 900 x 900 frame, as ofrt does every frame:
//! the flow's section (a crop) and the pad tracker's views, narrow and wide, off the pixel
//! grid. Beside each, the per-pixel supersampling ofrt used before its summed-area table
//! (`round(step)^2` bilinear samples a pixel), kept here to give the ratio in one run.
//!
//! `cargo bench -p ofrt --bench views`

use criterion::{criterion_group, criterion_main, Criterion};
use ofio::{GrayImage, View};
use ofrt::image_views::ImageViews;
use std::hint::black_box;

/// The earlier drawing: the mean of `n x n` bilinear samples a pixel, `n = round(step)`.
fn supersampled(image: &GrayImage, view: &View) -> Vec<u8> {
    let (w, h) = (image.width as isize, image.height as isize);
    let at = |col: f64, row: f64| {
        let px = |c: isize, r: isize| {
            let (c, r) = (c.clamp(0, w - 1) as usize, r.clamp(0, h - 1) as usize);
            f64::from(image.data[r * w as usize + c])
        };
        let (c0, r0) = (col.floor(), row.floor());
        let (fc, fr) = (col - c0, row - r0);
        let (c, r) = (c0 as isize, r0 as isize);
        let top = px(c, r) * (1.0 - fc) + px(c + 1, r) * fc;
        let bottom = px(c, r + 1) * (1.0 - fc) + px(c + 1, r + 1) * fc;
        top * (1.0 - fr) + bottom * fr
    };
    let n = view.step.round().max(1.0) as u32;
    let (hw, hh) = (w as f64 / 2.0, h as f64 / 2.0);
    let mut out = Vec::with_capacity(view.width as usize * view.height as usize);
    for y in 0..view.height {
        for x in 0..view.width {
            let mut sum = 0.0;
            for j in 0..n {
                for i in 0..n {
                    let u =
                        view.u0 + (f64::from(x) + (f64::from(i) + 0.5) / f64::from(n)) * view.step;
                    let v =
                        view.v0 + (f64::from(y) + (f64::from(j) + 0.5) / f64::from(n)) * view.step;
                    sum += at(u + hw - 0.5, v + hh - 0.5);
                }
            }
            out.push((sum / f64::from(n * n)).round().clamp(0.0, 255.0) as u8);
        }
    }
    out
}

fn views(c: &mut Criterion) {
    let side = 900_u32;
    let data: Vec<u8> = (0..side * side)
        .map(|i| ((i * 97 + i / 7 * 31) % 251) as u8)
        .collect();
    let image = GrayImage::from_raw(side, side, data).unwrap_or_else(|_| GrayImage::new(1, 1));
    let frame = ImageViews {
        image: &image,
        section_px: 200,
        spent_s: 0.0,
    };
    // The tracker's views: 128 px across, binned 1.56 (a 200 px window) and 6.5 (its widest,
    // 832 px), their corners off the grid as a moving pad puts them.
    let tracked = |step: f64| View {
        u0: -37.3,
        v0: 12.6 - 64.0 * step,
        step,
        width: 128,
        height: 128,
    };
    let mut g = c.benchmark_group("views");
    g.bench_function("section_200", |b| {
        b.iter(|| black_box(frame.draw(&View::centred(200))))
    });
    for step in [1.5625, 6.5] {
        let view = tracked(step);
        g.bench_function(format!("tracked_step_{step}"), |b| {
            b.iter(|| black_box(frame.draw(&view)))
        });
        g.bench_function(format!("tracked_step_{step}_supersampled"), |b| {
            b.iter(|| black_box(supersampled(&image, &view)))
        });
    }
    g.finish();
}

criterion_group!(benches, views);
criterion_main!(benches);
