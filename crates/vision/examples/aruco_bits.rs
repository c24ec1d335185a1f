//! Print the bits of DICT_4X4_50's markers (6 x 6 cells with the border; 1 = white).
use opencv::core::Mat;
use opencv::prelude::*;

fn main() -> opencv::Result<()> {
    let dict = opencv::aruco::get_predefined_dictionary(
        opencv::aruco::PREDEFINED_DICTIONARY_NAME::DICT_4X4_50,
    )?;
    for id in 0..50 {
        let mut img = Mat::default();
        opencv::aruco::draw_marker(&dict, id, 6, &mut img, 1)?;
        let mut rows = Vec::new();
        for r in 0..6 {
            let mut row = String::new();
            for c in 0..6 {
                row.push(if *img.at_2d::<u8>(r, c)? > 127 {
                    '1'
                } else {
                    '0'
                });
            }
            rows.push(row);
        }
        let centre_white = rows[2].as_bytes()[2] == b'1'
            && rows[2].as_bytes()[3] == b'1'
            && rows[3].as_bytes()[2] == b'1'
            && rows[3].as_bytes()[3] == b'1';
        println!(
            "{id:2} {} {}",
            rows.join(" "),
            if centre_white { "CENTRE" } else { "" }
        );
    }
    Ok(())
}
