//! Linear-light access to an sRGB frame: colour, greenness and brightness per pixel, bilinear
//! colour between pixels.

use image::RgbImage;

/// Linear-light access to an sRGB frame.
pub(crate) struct View<'a> {
    img: &'a [u8],
    w: usize,
    h: usize,
    lut: &'a [f32; 256],
}

impl<'a> View<'a> {
    pub(crate) fn new(frame: &'a RgbImage, lut: &'a [f32; 256]) -> Self {
        Self {
            img: frame.as_raw(),
            w: frame.width() as usize,
            h: frame.height() as usize,
            lut,
        }
    }

    #[inline]
    pub(crate) fn rgb(&self, u: usize, v: usize) -> [f32; 3] {
        let i = 3 * (v * self.w + u);
        [
            self.lut[self.img[i] as usize],
            self.lut[self.img[i + 1] as usize],
            self.lut[self.img[i + 2] as usize],
        ]
    }

    /// Frame width and height, px.
    pub(crate) fn size(&self) -> (usize, usize) {
        (self.w, self.h)
    }

    #[inline]
    pub(crate) fn green(&self, u: usize, v: usize) -> f32 {
        greenness(self.rgb(u, v))
    }

    /// Brightness as the largest linear channel (HSV value in linear light): a dark body
    /// against a saturated dark-blue wall differs little in luminance but much in this.
    #[inline]
    pub(crate) fn luminance(&self, u: usize, v: usize) -> f32 {
        let [r, g, b] = self.rgb(u, v);
        r.max(g).max(b)
    }

    /// Bilinear linear-light colour, `None` outside the frame.
    pub(crate) fn rgb_at(&self, u: f64, v: f64) -> Option<[f32; 3]> {
        if !(u >= 0.0 && v >= 0.0 && u <= (self.w - 1) as f64 && v <= (self.h - 1) as f64) {
            return None;
        }
        let (iu, iv) = ((u as usize).min(self.w - 2), (v as usize).min(self.h - 2));
        let (fu, fv) = ((u - iu as f64) as f32, (v - iv as f64) as f32);
        let (a, b) = (self.rgb(iu, iv), self.rgb(iu + 1, iv));
        let (c, d) = (self.rgb(iu, iv + 1), self.rgb(iu + 1, iv + 1));
        Some(std::array::from_fn(|k| {
            let top = a[k] + (b[k] - a[k]) * fu;
            top + (c[k] + (d[k] - c[k]) * fu - top) * fv
        }))
    }
}

/// The sRGB decoding table.
pub(crate) fn srgb_lut() -> [f32; 256] {
    let mut t = [0f32; 256];
    for (i, x) in t.iter_mut().enumerate() {
        *x = crate::color::srgb_decode(i as u8);
    }
    t
}

/// Greenness `G − (R + B)/2` of a linear-light colour.
#[inline]
pub(crate) fn greenness([r, g, b]: [f32; 3]) -> f32 {
    g - 0.5 * (r + b)
}
