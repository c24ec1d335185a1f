//! The landing pad at the target: nested ArUco markers the camera sees from the start of an
//! approach down to touchdown.
//!
//! ## Why nested markers
//!
//! A marker is found when it spans about 30 px or more (the 6 x 6 cells of a 4 x 4 ArUco marker
//! with its border, about 5 px a cell) and is decoded only when all of it is in view. From the
//! paper's start, 35 m from the target, with our 300 px lens, a 4 m marker spans 34 px; at the
//! 0.2 m skid height the whole image covers 0.6 m of ground. No one size serves both, so the pad
//! nests three markers of sides 4 m, 0.5 m and 62.5 mm, each eight times smaller than the one
//! around it and centred in it: the outer two are markers whose four central cells are white
//! (ids 16 and 45 of DICT_4X4_50, the only two of its fifty), and the next marker with its white
//! quiet zone sits inside those cells, covering at most 14 % of each, so that the outer marker
//! still reads every bit. Whichever markers are in view give the pad's centre, the target.
//!
//! ## Geometry
//!
//! Each level is the marker (6 x 6 cells, `side_m` across) in a one-cell white quiet zone: 8 x 8
//! cells. Cell `(row, col)` of the marker (OpenCV's `drawMarker` layout, row 0 at the top)
//! covers ground `x` (north) from `-side/2 + col * cell` and `y` (east) from
//! `-side/2 + row * cell` around the target: a camera at yaw 0 sees the marker as drawn (image x
//! along body x, image y along body y).
//!
//! ## Rendering
//!
//! Each level is rasterised at [`TEXELS_PER_CELL`] texels a cell with the levels inside it, and
//! mip-mapped; a ground point is sampled from the innermost level that holds it and spans at
//! least four footprints, trilinear at its footprint, so that a far pad averages its small
//! markers as a camera would.

use crate::vehicle::V3;
use serde::{Deserialize, Serialize};

/// The pad drawn at the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PadKind {
    /// No pad: the target is a point on the textured ground.
    #[default]
    None,
    /// Three nested ArUco markers (DICT_4X4_50 ids 16, 45, 0; 4 m, 0.5 m, 62.5 mm).
    NestedAruco,
}

/// One level of the pad: an ArUco marker of `side_m` (its border included).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PadLevel {
    /// The marker's id in ArUco's DICT_4X4_50.
    pub id: u32,
    /// The marker's side, its black border included, m.
    pub side_m: f64,
    /// Its 6 x 6 cells, row by row, true for white (OpenCV's `drawMarker` with a 1-cell border).
    pub cells: [[bool; 6]; 6],
}

const fn row(bits: u8) -> [bool; 6] {
    [
        bits & 0b10_0000 != 0,
        bits & 0b01_0000 != 0,
        bits & 0b00_1000 != 0,
        bits & 0b00_0100 != 0,
        bits & 0b00_0010 != 0,
        bits & 0b00_0001 != 0,
    ]
}

/// The nested pad's levels, outer first (their cells as OpenCV 4.6 draws them; a test of
/// ofvision checks them against `cv::aruco::drawMarker`).
pub const NESTED_ARUCO: [PadLevel; 3] = [
    PadLevel {
        id: 16,
        side_m: 4.0,
        cells: [
            row(0b000000),
            row(0b001000),
            row(0b001100),
            row(0b001100),
            row(0b001010),
            row(0b000000),
        ],
    },
    PadLevel {
        id: 45,
        side_m: 0.5,
        cells: [
            row(0b000000),
            row(0b000100),
            row(0b011100),
            row(0b011100),
            row(0b010110),
            row(0b000000),
        ],
    },
    PadLevel {
        id: 0,
        side_m: 0.0625,
        cells: [
            row(0b000000),
            row(0b010110),
            row(0b001010),
            row(0b000110),
            row(0b000100),
            row(0b000000),
        ],
    },
];

/// The texture value of the pad's white and black (a printed pad in daylight: neither clipped).
pub const WHITE: f32 = 0.92;
/// See [`WHITE`].
pub const BLACK: f32 = 0.06;

/// Texels a cell in a level's raster.
pub const TEXELS_PER_CELL: usize = 32;

/// A level's extent: the marker and its one-cell quiet zone, m.
fn extent_m(level: &PadLevel) -> f64 {
    level.side_m * 8.0 / 6.0
}

/// The pad's value at `(x, y)` m from its centre (point sampled, every level), or `None`
/// outside it.
fn point_value(levels: &[PadLevel], x: f64, y: f64) -> Option<f32> {
    let (outer, inner) = levels.split_first()?;
    let half = extent_m(outer) / 2.0;
    if x.abs() >= half || y.abs() >= half {
        return None;
    }
    if let Some(v) = point_value(inner, x, y) {
        return Some(v);
    }
    let cell = outer.side_m / 6.0;
    let (c, r) = ((x + half) / cell - 1.0, (y + half) / cell - 1.0);
    let white = if (0.0..6.0).contains(&c) && (0.0..6.0).contains(&r) {
        outer.cells[r as usize][c as usize]
    } else {
        true // the quiet zone
    };
    Some(if white { WHITE } else { BLACK })
}

/// A mip-mapped square raster with clamped edges.
#[derive(Debug, Clone)]
struct Mips {
    /// Level `l`: side `n >> l`, row-major.
    levels: Vec<(usize, Vec<f32>)>,
}

impl Mips {
    fn new(n: usize, base: Vec<f32>) -> Self {
        let mut levels = vec![(n, base)];
        while let Some((side, prev)) = levels.last().filter(|(s, _)| *s > 1) {
            let h = side / 2;
            let at = |x: usize, y: usize| prev.get(y * side + x).copied().unwrap_or(0.0);
            let next = (0..h * h)
                .map(|k| {
                    let (x, y) = (2 * (k % h), 2 * (k / h));
                    0.25 * (at(x, y) + at(x + 1, y) + at(x, y + 1) + at(x + 1, y + 1))
                })
                .collect();
            levels.push((h, next));
        }
        Self { levels }
    }

    /// Bilinear at `(s, t)` in `[0, 1)^2` of mip level `l`, edges clamped.
    fn bilinear(&self, l: usize, s: f64, t: f64) -> f32 {
        let Some((n, texels)) = self.levels.get(l.min(self.levels.len() - 1)) else {
            return WHITE;
        };
        let (x, y) = (s * *n as f64 - 0.5, t * *n as f64 - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let clamp = |i: f64| (i.max(0.0) as usize).min(n - 1);
        let at = |i: f64, j: f64| {
            texels
                .get(clamp(j) * n + clamp(i))
                .copied()
                .unwrap_or(WHITE)
        };
        let top = at(x0, y0) + (at(x0 + 1.0, y0) - at(x0, y0)) * fx;
        let bottom = at(x0, y0 + 1.0) + (at(x0 + 1.0, y0 + 1.0) - at(x0, y0 + 1.0)) * fx;
        top + (bottom - top) * fy
    }

    /// Trilinear at level of detail `lod` (log2 of the footprint in base texels).
    fn trilinear(&self, s: f64, t: f64, lod: f64) -> f32 {
        let lod = lod.clamp(0.0, (self.levels.len() - 1) as f64);
        let l = lod.floor();
        let a = self.bilinear(l as usize, s, t);
        let frac = (lod - l) as f32;
        if frac <= 0.0 {
            return a;
        }
        a + (self.bilinear(l as usize + 1, s, t) - a) * frac
    }
}

/// The landing pad on the ground, centred on the target.
#[derive(Debug, Clone)]
pub struct LandingPad {
    /// The centre (the target), NED, m; on the ground.
    pub centre_ned_m: V3,
    levels: Vec<PadLevel>,
    /// Each level's raster (with the levels inside it), outer first.
    rasters: Vec<Mips>,
}

impl LandingPad {
    /// The pad of `kind` at `centre_ned_m`, or `None` for no pad.
    pub fn new(kind: PadKind, centre_ned_m: V3) -> Option<Self> {
        let levels = match kind {
            PadKind::None => return None,
            PadKind::NestedAruco => NESTED_ARUCO.to_vec(),
        };
        let n = 8 * TEXELS_PER_CELL;
        let rasters = (0..levels.len())
            .map(|k| {
                let ext = extent_m(&levels[k]);
                let base = (0..n * n)
                    .map(|i| {
                        let x = -ext / 2.0 + ((i % n) as f64 + 0.5) * ext / n as f64;
                        let y = -ext / 2.0 + ((i / n) as f64 + 0.5) * ext / n as f64;
                        point_value(&levels[k..], x, y).unwrap_or(WHITE)
                    })
                    .collect();
                Mips::new(n, base)
            })
            .collect();
        Some(Self {
            centre_ned_m,
            levels,
            rasters,
        })
    }

    /// The levels, outer first.
    pub fn levels(&self) -> &[PadLevel] {
        &self.levels
    }

    /// Half the pad's outer extent, m.
    pub fn half_extent_m(&self) -> f64 {
        self.levels.first().map_or(0.0, |l| extent_m(l) / 2.0)
    }

    /// True when ground point `(x, y)` (NED, m) is on the pad.
    #[inline]
    pub fn contains(&self, x_m: f64, y_m: f64) -> bool {
        let half = self.half_extent_m();
        (x_m - self.centre_ned_m.x).abs() < half && (y_m - self.centre_ned_m.y).abs() < half
    }

    /// The pad's value at ground point `(x, y)` (NED, m) filtered over a footprint of
    /// `footprint_m`, or `None` off the pad.
    pub fn value(&self, x_m: f64, y_m: f64, footprint_m: f64) -> Option<f32> {
        let (dx, dy) = (x_m - self.centre_ned_m.x, y_m - self.centre_ned_m.y);
        let half = self.half_extent_m();
        if dx.abs() >= half || dy.abs() >= half {
            return None;
        }
        // The innermost level that holds the point and spans at least four footprints.
        let mut chosen = 0;
        for (k, level) in self.levels.iter().enumerate() {
            let ext = extent_m(level);
            if dx.abs() < ext / 2.0 && dy.abs() < ext / 2.0 && ext >= 4.0 * footprint_m {
                chosen = k;
            }
        }
        let (level, raster) = (self.levels.get(chosen)?, self.rasters.get(chosen)?);
        let ext = extent_m(level);
        let texel_m = ext / (8 * TEXELS_PER_CELL) as f64;
        let lod = (footprint_m / texel_m).max(1e-9).log2();
        Some(raster.trilinear(dx / ext + 0.5, dy / ext + 0.5, lod))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cells_sit_where_the_geometry_says_and_nest() {
        let pad = LandingPad::new(PadKind::NestedAruco, V3::zeros()).unwrap();
        let fine = 1e-4;
        // Outer border cell (0, 0), at the top-left of the outer marker: black.
        let cell = 4.0 / 6.0;
        assert_eq!(
            pad.value(-2.0 + cell / 2.0, -2.0 + cell / 2.0, fine),
            Some(BLACK)
        );
        // The outer quiet zone: white; off the pad: none.
        assert_eq!(pad.value(-2.0 - cell / 2.0, 0.0, fine), Some(WHITE));
        assert_eq!(pad.value(3.0, 0.0, fine), None);
        // Cell (1, 2) of id 16 is white, (1, 1) black.
        let at = |r: f64, c: f64| pad.value(-2.0 + (c + 0.5) * cell, -2.0 + (r + 0.5) * cell, fine);
        assert_eq!(at(1.0, 2.0), Some(WHITE));
        assert_eq!(at(1.0, 1.0), Some(BLACK));
        // The middle marker's border, just inside its 0.5 m side.
        assert_eq!(pad.value(-0.24, 0.0, fine), Some(BLACK));
        // Far away (a 0.5 m footprint), the small markers average to grey: neither extreme.
        let v = pad.value(0.0, 0.0, 0.5).unwrap();
        assert!(v > BLACK + 0.05 && v < WHITE, "{v}");
    }
}
