//! The time-series panels the figures share.

use crate::plot::{Band, Marker, Panel, Series, XYZ};
use ofsim::log::LogRow;
use ofsim::world::Obstacle;

/// One column of the log.
pub fn col(rows: &[LogRow], f: impl Fn(&LogRow) -> f64) -> Vec<f64> {
    rows.iter().map(f).collect()
}

/// A panel of the three components of `f`.
pub fn xyz_panel(
    rows: &[LogRow],
    label: &str,
    names: [&str; 3],
    f: impl Fn(&LogRow) -> [f64; 3],
) -> Panel {
    let t = col(rows, |r| r.t_s);
    Panel::new(
        label,
        "t (s)",
        (0..3)
            .map(|i| {
                Series::line(
                    names[i],
                    t.clone(),
                    rows.iter().map(|r| f(r)[i]).collect(),
                    XYZ[i],
                )
            })
            .collect(),
    )
}

/// Position and velocity panels of `with`, and of `without` dashed in the same colours (no
/// legend of their own: the figure's title says what the dashes are).
pub fn position_velocity_panels_both(with: &[LogRow], without: &[LogRow]) -> Vec<Panel> {
    let mut panels = position_velocity_panels(with);
    for (panel, other) in panels.iter_mut().zip(position_velocity_panels(without)) {
        let dashed = other.series.into_iter().map(|s| Series {
            name: String::new(),
            ..s.dashed()
        });
        panel.series.extend(dashed);
    }
    panels
}

/// Position and velocity panels (Fig. 4, 5, 12).
pub fn position_velocity_panels(rows: &[LogRow]) -> Vec<Panel> {
    vec![
        xyz_panel(
            rows,
            "position NED (m)",
            ["x north", "y east", "z down"],
            |r| [r.pos_ned_m.x, r.pos_ned_m.y, r.pos_ned_m.z],
        ),
        xyz_panel(rows, "velocity NED (m/s)", ["vx", "vy", "vz"], |r| {
            [r.vel_ned_m_s.x, r.vel_ned_m_s.y, r.vel_ned_m_s.z]
        }),
    ]
}

/// The distance to each obstacle's centre with and without the repulsion (dashed), in the
/// obstacle's colour, its sphere of influence (dotted) and its body (shaded, a distance under
/// its radius is a collision) as references, and the entries into and exits from the sphere
/// of influence (with the repulsion) marked.
pub fn distance_panel(with: &[LogRow], without: &[LogRow], obstacles: &[Obstacle]) -> Panel {
    let mut panel = Panel::new("distance to obstacle centre (m)", "t (s)", Vec::new());
    let t_with = col(with, |r| r.t_s);
    let t_end = with
        .iter()
        .chain(without)
        .map(|r| r.t_s)
        .fold(0.0, f64::max);
    for (k, o) in obstacles.iter().enumerate() {
        let c = o.center();
        let color = XYZ[k % 3];
        let d = |rows: &[LogRow]| col(rows, |r| (r.pos_ned_m - c).norm());
        let n = k + 1;
        panel.series.push(Series::line(
            format!("obstacle {n}, with repulsion"),
            t_with.clone(),
            d(with),
            color,
        ));
        panel.series.push(
            Series::line(
                format!("obstacle {n}, without"),
                col(without, |r| r.t_s),
                d(without),
                color,
            )
            .dashed(),
        );
        panel.series.push(
            Series::line(
                format!("obstacle {n}: B_o, {} m", o.influence_radius_m),
                vec![0.0, t_end],
                vec![o.influence_radius_m; 2],
                color,
            )
            .dotted(),
        );
        panel.bands.push(Band {
            name: format!("obstacle {n}: body, {} m", o.collision_radius_m),
            xs: vec![0.0, t_end],
            lo: vec![0.0; 2],
            hi: vec![o.collision_radius_m; 2],
            color,
        });
        panel
            .markers
            .extend(crossings(with, &c, o.influence_radius_m, n, color));
    }
    panel
}

/// The times the path enters and leaves the sphere of `radius` about `c`.
fn crossings(
    rows: &[LogRow],
    c: &ofsim::vehicle::V3,
    radius: f64,
    n: usize,
    color: plotters::style::RGBColor,
) -> Vec<Marker> {
    let inside: Vec<bool> = rows
        .iter()
        .map(|r| (r.pos_ned_m - c).norm() <= radius)
        .collect();
    rows.iter()
        .zip(inside.windows(2))
        .filter(|(_, w)| w[0] != w[1])
        .map(|(r, w)| Marker {
            x: r.t_s,
            label: format!("{} B_o {n}", if w[1] { "enters" } else { "leaves" }),
            color,
        })
        .collect()
}
