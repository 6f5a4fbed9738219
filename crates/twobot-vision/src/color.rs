//! Colour conversions: sRGB transfer curve and HSV.

/// Linear light (in [0, 1]) to an sRGB component in [0, 1] (IEC 61966-2-1).
pub(crate) fn srgb_encode(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// sRGB (8-bit) to linear light.
pub(crate) fn srgb_decode(c: u8) -> f32 {
    srgb_to_lin(c as f32 / 255.0)
}

/// An sRGB component in [0, 1] to linear light (IEC 61966-2-1).
pub(crate) fn srgb_to_lin(x: f32) -> f32 {
    if x <= 0.040_45 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// HSV (hue in degrees) to sRGB components in [0, 1].
pub(crate) fn hsv_to_rgb(h: f32, s: f32, v: f32) -> [f32; 3] {
    let c = v * s;
    let hp = (h.rem_euclid(360.0)) / 60.0;
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r + m, g + m, b + m]
}

/// Hue (degrees, [0, 360)) and saturation of an sRGB pixel; `None` for a grey one (no hue).
pub(crate) fn hue_saturation(r: u8, g: u8, b: u8) -> Option<(f32, f32)> {
    let (r, g, b) = (r as f32, g as f32, b as f32);
    let max = r.max(g).max(b);
    let delta = max - r.min(g).min(b);
    if delta <= 0.0 {
        return None;
    }
    let h = if max == r {
        60.0 * ((g - b) / delta).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / delta + 2.0)
    } else {
        60.0 * ((r - g) / delta + 4.0)
    };
    Some((h, delta / max))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// HSV to RGB and back: the hue and saturation of primaries and of a tennis-ball green.
    #[test]
    fn hsv_round_trips() {
        for (h, s, v) in [
            (0.0f32, 1.0f32, 1.0f32),
            (120.0, 1.0, 1.0),
            (240.0, 0.5, 0.8),
            (105.0, 0.6, 0.7),
        ] {
            let [r, g, b] = hsv_to_rgb(h, s, v).map(|c| (c * 255.0).round() as u8);
            let (h2, s2) = hue_saturation(r, g, b).unwrap_or((f32::NAN, f32::NAN));
            assert!(
                (h2 - h).abs() < 1.0 && (s2 - s).abs() < 0.01,
                "{h} {s}: {h2} {s2}"
            );
        }
        assert_eq!(hue_saturation(90, 90, 90), None);
    }

    /// The transfer curve: its fixed points, its knee and a round trip.
    #[test]
    fn srgb_curve() {
        assert_eq!(srgb_decode(0), 0.0);
        assert!((srgb_decode(255) - 1.0).abs() < 1e-6);
        // sRGB 0.5 is 21.4 % linear light (IEC 61966-2-1).
        assert!((srgb_to_lin(0.5) - 0.214_041).abs() < 1e-5);
        for c in [0.001f32, 0.04, 0.3, 0.9] {
            assert!((srgb_encode(srgb_to_lin(c)) - c).abs() < 1e-5);
        }
    }
}
