//! A calibration file's camera as the TOML a scenario (`[camera]` with `[camera.lens]`) or a
//! recording (`camera.toml`'s `[lens]`) takes.

use ofvision::calibration::Calibration;
use serde::Serialize;

/// The scenario's camera keys a calibration fixes.
#[derive(Serialize)]
struct CameraKeys {
    /// The ideal pinhole the estimates and the controller use: the calibration's `fx`.
    f_px: f64,
    width_px: u32,
    height_px: u32,
    lens: ofio::Lens,
}

#[derive(Serialize)]
struct Doc {
    camera: CameraKeys,
}

/// `c` as a scenario's `[camera]` table, with a comment on how to use it.
pub fn calibration_toml(c: &Calibration) -> Result<String, toml::ser::Error> {
    let body = toml::to_string(&Doc {
        camera: CameraKeys {
            f_px: c.lens.fx_px,
            width_px: c.width_px,
            height_px: c.height_px,
            lens: c.lens,
        },
    })?;
    Ok(format!(
        "# A scenario's camera (add section_px and rate_hz as needed); in a recording's\n\
         # camera.toml the [camera] keys stand at the top and [camera.lens] is [lens].\n\
         # f_px is the ideal pinhole the estimates are expressed in (here the lens's fx).\n{body}"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_calibration_prints_as_a_camera_the_scenario_reads_back() {
        let c = ofvision::calibration::parse_calibration(
            "image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n  \
             data: [400, 0, 320, 0, 401, 240, 0, 0, 1]\ndistortion_model: plumb_bob\n\
             distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [-0.1, 0.01, 0, 0, 0]\n",
        )
        .unwrap();
        let text = calibration_toml(&c).unwrap();
        #[derive(serde::Deserialize)]
        struct Back {
            camera: ofsim::camera::CameraParams,
        }
        let back: Back = toml::from_str(&text).unwrap();
        assert_eq!(back.camera.lens, Some(c.lens));
        assert_eq!((back.camera.width_px, back.camera.f_px), (640, 400.0));
        back.camera.validate().unwrap();
    }
}
