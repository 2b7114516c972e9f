//! Quarter turns of an image and of points found in it. An overhead camera sees a lying infant at any
//! angle, and BlazePose's detector (trained on people more or less upright) misses some of them; the
//! landmark model aligns its own crop, so only the detection needs the image turned.

use tuck_api::RgbImage;

/// `rgb` turned `quarters` × 90° clockwise (0–3).
pub fn turn(rgb: &RgbImage, quarters: u8) -> RgbImage {
    let (w, h) = (rgb.width as usize, rgb.height as usize);
    let q = quarters % 4;
    let (tw, th) = if q % 2 == 1 { (h, w) } else { (w, h) };
    let mut data = vec![0u8; rgb.data.len()];
    for ty in 0..th {
        for tx in 0..tw {
            // The source pixel of turned pixel (tx, ty).
            let (x, y) = match q {
                0 => (tx, ty),
                1 => (ty, h - 1 - tx),
                2 => (w - 1 - tx, h - 1 - ty),
                _ => (w - 1 - ty, tx),
            };
            let (to, from) = ((ty * tw + tx) * 3, (y * w + x) * 3);
            data[to..to + 3].copy_from_slice(&rgb.data[from..from + 3]);
        }
    }
    RgbImage {
        width: tw as u32,
        height: th as u32,
        data,
    }
}

/// A point of the image turned `quarters` × 90° clockwise back in the original `width` × `height` image
/// (continuous pixel coordinates: the image spans 0..width).
pub fn back(point: [f32; 2], quarters: u8, width: u32, height: u32) -> [f32; 2] {
    let (w, h) = (width as f32, height as f32);
    let [x, y] = point;
    match quarters % 4 {
        0 => [x, y],
        1 => [y, h - x],
        2 => [w - x, h - y],
        _ => [w - y, x],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(w: u32, h: u32) -> RgbImage {
        let data = (0..w * h)
            .flat_map(|i| [(i % 251) as u8, (i / 251) as u8, 7])
            .collect();
        RgbImage {
            width: w,
            height: h,
            data,
        }
    }

    fn pixel(rgb: &RgbImage, x: u32, y: u32) -> [u8; 3] {
        let i = ((y * rgb.width + x) * 3) as usize;
        [rgb.data[i], rgb.data[i + 1], rgb.data[i + 2]]
    }

    #[test]
    fn a_pixel_and_its_centre_go_back_where_they_came_from() {
        let rgb = image(5, 3);
        for q in 0..4u8 {
            let t = turn(&rgb, q);
            assert_eq!(
                (t.width, t.height),
                if q % 2 == 1 { (3, 5) } else { (5, 3) }
            );
            for ty in 0..t.height {
                for tx in 0..t.width {
                    let [x, y] = back([tx as f32 + 0.5, ty as f32 + 0.5], q, 5, 3);
                    let (x, y) = ((x - 0.5).round() as u32, (y - 0.5).round() as u32);
                    assert_eq!(pixel(&t, tx, ty), pixel(&rgb, x, y), "q {q} at {tx},{ty}");
                }
            }
        }
        let four: RgbImage = (0..4).fold(rgb.clone(), |img, _| turn(&img, 1));
        assert_eq!(four.data, rgb.data);
    }
}
