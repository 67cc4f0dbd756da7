//! Spectra in a Mitsuba scene as its RGB variants see them (`Properties::get_texture` in
//! Mitsuba 3's `src/core/properties.cpp`, `spectrum_list_to_srgb` in `src/core/spectrum.cpp`):
//! a list of wavelength:value pairs is integrated against the CIE 1931 colour-matching
//! functions into linear sRGB, weighted by the D65 illuminant for a reflectance and not for
//! an emitter's radiance; a reflectance is clamped to [0, 1], a radiance to ≥ 0. A uniform
//! value is a grey reflectance, but an emitter's uniform spectrum is the sRGB of a flat
//! spectrum, a little red (sRGB's white point is D65).

use anyhow::{Result, bail};

/// Samples of the tables, 5 nm apart.
const SAMPLES: usize = 95;
/// The tables' first and last wavelengths (nm).
const CIE_MIN: f64 = 360.0;
const CIE_MAX: f64 = 830.0;
/// Scales ȳ so that a unit spectrum has luminance 1.
const CIE_Y_NORMALIZATION: f64 = 1.0 / 106.750_259_399_414_06;
/// Scales D65 so that it has luminance 1.
const CIE_D65_NORMALIZATION: f64 = 1.0 / 98.997_417_518_762_55;

/// The CIE 1931 2° colour-matching functions x̄, ȳ, z̄ at {360, 365, …, 830} nm (the table
/// Mitsuba 3 interpolates linearly).
const CIE_1931: [[f32; SAMPLES]; 3] = [
    [
        0.0001299,
        0.0002321,
        0.0004149,
        0.0007416,
        0.001368,
        0.002236,
        0.004243,
        0.00765,
        0.01431,
        0.02319,
        0.04351,
        0.07763,
        0.13438,
        0.21477,
        0.2839,
        0.3285,
        0.34828,
        0.34806,
        0.3362,
        0.3187,
        0.2908,
        0.2511,
        0.19536,
        0.1421,
        0.09564,
        0.05795001,
        0.03201,
        0.0147,
        0.0049,
        0.0024,
        0.0093,
        0.0291,
        0.06327,
        0.1096,
        0.1655,
        0.2257499,
        0.2904,
        0.3597,
        0.4334499,
        0.5120501,
        0.5945,
        0.6784,
        0.7621,
        0.8425,
        0.9163,
        0.9786,
        1.0263,
        1.0567,
        1.0622,
        1.0456,
        1.0026,
        0.9384,
        0.8544499,
        0.7514,
        0.6424,
        0.5419,
        0.4479,
        0.3608,
        0.2835,
        0.2187,
        0.1649,
        0.1212,
        0.0874,
        0.0636,
        0.04677,
        0.0329,
        0.0227,
        0.01584,
        0.01135916,
        0.008110916,
        0.005790346,
        0.004109457,
        0.002899327,
        0.00204919,
        0.001439971,
        0.0009999493,
        0.0006900786,
        0.0004760213,
        0.0003323011,
        0.0002348261,
        0.0001661505,
        0.000117413,
        0.00008307527,
        0.00005870652,
        0.00004150994,
        0.00002935326,
        0.00002067383,
        0.00001455977,
        0.00001025398,
        0.000007221456,
        0.000005085868,
        0.000003581652,
        0.000002522525,
        0.000001776509,
        0.000001251141,
    ],
    [
        0.000003917,
        0.000006965,
        0.00001239,
        0.00002202,
        0.000039,
        0.000064,
        0.00012,
        0.000217,
        0.000396,
        0.00064,
        0.00121,
        0.00218,
        0.004,
        0.0073,
        0.0116,
        0.01684,
        0.023,
        0.0298,
        0.038,
        0.048,
        0.06,
        0.0739,
        0.09098,
        0.1126,
        0.13902,
        0.1693,
        0.20802,
        0.2586,
        0.323,
        0.4073,
        0.503,
        0.6082,
        0.71,
        0.7932,
        0.862,
        0.9148501,
        0.954,
        0.9803,
        0.9949501,
        1.0,
        0.995,
        0.9786,
        0.952,
        0.9154,
        0.87,
        0.8163,
        0.757,
        0.6949,
        0.631,
        0.5668,
        0.503,
        0.4412,
        0.381,
        0.321,
        0.265,
        0.217,
        0.175,
        0.1382,
        0.107,
        0.0816,
        0.061,
        0.04458,
        0.032,
        0.0232,
        0.017,
        0.01192,
        0.00821,
        0.005723,
        0.004102,
        0.002929,
        0.002091,
        0.001484,
        0.001047,
        0.00074,
        0.00052,
        0.0003611,
        0.0002492,
        0.0001719,
        0.00012,
        0.0000848,
        0.00006,
        0.0000424,
        0.00003,
        0.0000212,
        0.00001499,
        0.0000106,
        0.0000074657,
        0.0000052578,
        0.0000037029,
        0.0000026078,
        0.0000018366,
        0.0000012934,
        0.00000091093,
        0.00000064153,
        0.00000045181,
    ],
    [
        0.0006061,
        0.001086,
        0.001946,
        0.003486,
        0.006450001,
        0.01054999,
        0.02005001,
        0.03621,
        0.06785001,
        0.1102,
        0.2074,
        0.3713,
        0.6456,
        1.0390501,
        1.3856,
        1.62296,
        1.74706,
        1.7826,
        1.77211,
        1.7441,
        1.6692,
        1.5281,
        1.28764,
        1.0419,
        0.8129501,
        0.6162,
        0.46518,
        0.3533,
        0.272,
        0.2123,
        0.1582,
        0.1117,
        0.07824999,
        0.05725001,
        0.04216,
        0.02984,
        0.0203,
        0.0134,
        0.008749999,
        0.005749999,
        0.0039,
        0.002749999,
        0.0021,
        0.0018,
        0.001650001,
        0.0014,
        0.0011,
        0.001,
        0.0008,
        0.0006,
        0.00034,
        0.00024,
        0.00019,
        0.0001,
        0.00004999999,
        0.00003,
        0.00002,
        0.00001,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
];

/// The CIE D65 illuminant at the same wavelengths, relative to its power at 560 nm.
const D65: [f32; SAMPLES] = [
    46.6383, 49.3637, 52.0891, 51.0323, 49.9755, 52.3118, 54.6482, 68.7015, 82.7549, 87.1204,
    91.486, 92.4589, 93.4318, 90.057, 86.6823, 95.7736, 104.865, 110.936, 117.008, 117.41, 117.812,
    116.336, 114.861, 115.392, 115.923, 112.367, 108.811, 109.082, 109.354, 108.578, 107.802,
    106.296, 104.79, 106.239, 107.689, 106.047, 104.405, 104.225, 104.046, 102.023, 100.0, 98.1671,
    96.3342, 96.0611, 95.788, 92.2368, 88.6856, 89.3459, 90.0062, 89.8026, 89.5991, 88.6489,
    87.6987, 85.4936, 83.2886, 83.4939, 83.6992, 81.863, 80.0268, 80.1207, 80.2146, 81.2462,
    82.2778, 80.281, 78.2842, 74.0027, 69.7213, 70.6652, 71.6091, 72.979, 74.349, 67.9765, 61.604,
    65.7448, 69.8856, 72.4863, 75.087, 69.3398, 63.5927, 55.0054, 46.4182, 56.6118, 66.8054,
    65.0941, 63.3828, 63.8434, 64.304, 61.8779, 59.4519, 55.7054, 51.959, 54.6998, 57.4406,
    58.8765, 60.3125,
];

/// What a `<spectrum>` holds.
#[derive(Clone, Debug, PartialEq)]
pub enum Spectrum {
    /// One value at every wavelength.
    Uniform(f64),
    /// (wavelength in nm, value) pairs, wavelengths increasing.
    Samples(Vec<(f64, f64)>),
}

/// What the spectrum describes, which decides how it becomes RGB.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// A reflectance or transmittance: D65-weighted, clamped to [0, 1].
    Reflectance,
    /// An emitter's radiance (or an unbounded quantity): not weighted, clamped to ≥ 0.
    Emission,
}

impl Spectrum {
    /// Parses a `value` attribute: one number, or `wavelength:value` pairs separated by
    /// commas (and spaces).
    pub fn parse(text: &str) -> Result<Self> {
        if !text.contains(':') {
            return match text.trim().parse() {
                Ok(value) => Ok(Self::Uniform(value)),
                Err(_) => bail!("`{text}` is not a number nor wavelength:value pairs"),
            };
        }
        let mut samples: Vec<(f64, f64)> = Vec::new();
        for pair in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let parsed = pair
                .split_once(':')
                .and_then(|(w, v)| Some((w.trim().parse().ok()?, v.trim().parse().ok()?)));
            let Some((wavelength, value)) = parsed else {
                bail!("`{pair}` is not wavelength:value");
            };
            if samples.last().is_some_and(|&(last, _)| wavelength <= last) {
                bail!("the wavelengths of `{text}` do not increase");
            }
            samples.push((wavelength, value));
        }
        if samples.len() < 2 {
            bail!("`{text}`: a spectrum needs two wavelength:value pairs or more");
        }
        Ok(Self::Samples(samples))
    }

    /// The linear sRGB colour Mitsuba 3's RGB variants give this spectrum in `role`, and
    /// whether it was clamped (out of gamut: Mitsuba warns).
    pub fn to_rgb(&self, role: Role) -> ([f64; 3], bool) {
        match (self, role) {
            (Self::Uniform(value), Role::Reflectance) => ([*value; 3], false),
            (Self::Uniform(value), Role::Emission) => {
                (xyz_to_srgb([1.0; 3]).map(|c| c * value), false)
            }
            (Self::Samples(samples), role) => samples_to_srgb(samples, role),
        }
    }
}

/// `spectrum_list_to_srgb`: 1000 steps over [360, 830] nm, the spectrum linearly
/// interpolated between its samples and zero outside them.
fn samples_to_srgb(samples: &[(f64, f64)], role: Role) -> ([f64; 3], bool) {
    const STEPS: usize = 1000;
    let mut xyz = [0.0f64; 3];
    let (first, last) = (samples[0].0, samples[samples.len() - 1].0);
    for i in 0..STEPS {
        let w = CIE_MIN + (i as f64 / (STEPS - 1) as f64) * (CIE_MAX - CIE_MIN);
        if w < first || w > last {
            continue;
        }
        // The last sample at or below w (the interval's start), never the last sample.
        let index = samples[..samples.len() - 1]
            .iter()
            .rposition(|&(wavelength, _)| wavelength <= w)
            .unwrap_or(0);
        let ((w0, v0), (w1, v1)) = (samples[index], samples[index + 1]);
        let v = ((w - w1) * v0 + (w0 - w) * v1) / (w0 - w1);
        let weight = match role {
            Role::Reflectance => cie_d65(w),
            Role::Emission => 1.0,
        };
        let cmf = cie1931_xyz(w);
        for c in 0..3 {
            xyz[c] += cmf[c] * v * weight;
        }
    }
    let scale = (CIE_MAX - CIE_MIN) * CIE_Y_NORMALIZATION / STEPS as f64;
    let rgb = xyz_to_srgb(xyz.map(|c| c * scale));
    let (low, high) = match role {
        Role::Reflectance => (0.0, 1.0),
        Role::Emission => (0.0, f64::INFINITY),
    };
    let clamped = rgb.iter().any(|&c| c < low || c > high);
    (rgb.map(|c| c.clamp(low, high)), clamped)
}

/// The tables' value at wavelength `w` (nm), linearly interpolated; 0 outside them.
fn interpolate(table: &[f32; SAMPLES], w: f64) -> f64 {
    if !(CIE_MIN..=CIE_MAX).contains(&w) {
        return 0.0;
    }
    let t = (w - CIE_MIN) * ((SAMPLES - 1) as f64 / (CIE_MAX - CIE_MIN));
    let i0 = (t as usize).min(SAMPLES - 2);
    let w1 = t - i0 as f64;
    (1.0 - w1) * f64::from(table[i0]) + w1 * f64::from(table[i0 + 1])
}

/// x̄, ȳ, z̄ at `w` nm.
fn cie1931_xyz(w: f64) -> [f64; 3] {
    [0, 1, 2].map(|c| interpolate(&CIE_1931[c], w))
}

/// D65 at `w` nm, normalised to luminance 1.
fn cie_d65(w: f64) -> f64 {
    interpolate(&D65, w) * CIE_D65_NORMALIZATION
}

/// CIE XYZ to linear sRGB (Rec. 709 primaries, D65 white), Mitsuba's matrix.
fn xyz_to_srgb([x, y, z]: [f64; 3]) -> [f64; 3] {
    // The f32 constants of Mitsuba's matrix, widened as its parser widens them.
    let m = [
        [3.240479f32, -1.53715, -0.498535],
        [-0.969256, 1.875991, 0.041556],
        [0.055648, -0.204043, 1.057311],
    ];
    m.map(|row| f64::from(row[0]) * x + f64::from(row[1]) * y + f64::from(row[2]) * z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_reflectance_is_white_and_a_flat_radiance_is_srgb_of_a_flat_spectrum() {
        // D65-weighted, a flat unit reflectance lands on sRGB's white point, within the
        // tables' and the matrix's rounding.
        let (white, clamped) = Spectrum::parse("360:1, 830:1")
            .expect("parses")
            .to_rgb(Role::Reflectance);
        for c in white {
            assert!((c - 1.0).abs() < 0.01, "{white:?}");
        }
        assert!(!clamped || white.contains(&1.0));
        let (flat, _) = Spectrum::Uniform(2.0).to_rgb(Role::Emission);
        let expected = xyz_to_srgb([1.0; 3]).map(|c| 2.0 * c);
        assert_eq!(flat, expected);
        // Redder than D65 white: (1.205, 0.948, 0.909) per unit.
        assert!(flat[0] > flat[1] && flat[1] > flat[2], "{flat:?}");
        assert_eq!(Spectrum::Uniform(0.5).to_rgb(Role::Reflectance).0, [0.5; 3]);
    }

    #[test]
    fn red_paint_is_red_and_bad_lists_are_refused() {
        let red = Spectrum::parse("400:0.04, 500:0.05, 580:0.1, 600:0.3, 650:0.6, 700:0.64")
            .expect("parses")
            .to_rgb(Role::Reflectance)
            .0;
        assert!(red[0] > 3.0 * red[1] && red[0] > 3.0 * red[2], "{red:?}");
        for bad in ["400:0.1", "500:1, 400:2", "400:a, 500:1", "grey"] {
            assert!(Spectrum::parse(bad).is_err(), "{bad}");
        }
    }

    /// Mitsuba 3.9.1's own `spectrum_list_to_srgb` (scalar_rgb, f32) of the Cornell box of
    /// Mitsuba 2's example scene: its red and white paints and its light. Mitsuba sums the
    /// 1000 steps in f32, so the two agree to about 1000 f32 roundings (1e-4 relative).
    #[test]
    fn the_cornell_box_spectra_are_mitsubas_colours() {
        let red = "400:0.04, 404:0.046, 408:0.048, 412:0.053, 416:0.049, 420:0.05, 424:0.053, 428:0.055, 432:0.057, 436:0.056, 440:0.059, 444:0.057, 448:0.061, 452:0.061, 456:0.06, 460:0.062, 464:0.062, 468:0.062, 472:0.061, 476:0.062, 480:0.06, 484:0.059, 488:0.057, 492:0.058, 496:0.058, 500:0.058, 504:0.056, 508:0.055, 512:0.056, 516:0.059, 520:0.057, 524:0.055, 528:0.059, 532:0.059, 536:0.058, 540:0.059, 544:0.061, 548:0.061, 552:0.063, 556:0.063, 560:0.067, 564:0.068, 568:0.072, 572:0.08, 576:0.09, 580:0.099, 584:0.124, 588:0.154, 592:0.192, 596:0.255, 600:0.287, 604:0.349, 608:0.402, 612:0.443, 616:0.487, 620:0.513, 624:0.558, 628:0.584, 632:0.62, 636:0.606, 640:0.609, 644:0.651, 648:0.612, 652:0.61, 656:0.65, 660:0.638, 664:0.627, 668:0.62, 672:0.63, 676:0.628, 680:0.642, 684:0.639, 688:0.657, 692:0.639, 696:0.635, 700:0.642";
        let white = "400:0.343, 404:0.445, 408:0.551, 412:0.624, 416:0.665, 420:0.687, 424:0.708, 428:0.723, 432:0.715, 436:0.71, 440:0.745, 444:0.758, 448:0.739, 452:0.767, 456:0.777, 460:0.765, 464:0.751, 468:0.745, 472:0.748, 476:0.729, 480:0.745, 484:0.757, 488:0.753, 492:0.75, 496:0.746, 500:0.747, 504:0.735, 508:0.732, 512:0.739, 516:0.734, 520:0.725, 524:0.721, 528:0.733, 532:0.725, 536:0.732, 540:0.743, 544:0.744, 548:0.748, 552:0.728, 556:0.716, 560:0.733, 564:0.726, 568:0.713, 572:0.74, 576:0.754, 580:0.764, 584:0.752, 588:0.736, 592:0.734, 596:0.741, 600:0.74, 604:0.732, 608:0.745, 612:0.755, 616:0.751, 620:0.744, 624:0.731, 628:0.733, 632:0.744, 636:0.731, 640:0.712, 644:0.708, 648:0.729, 652:0.73, 656:0.727, 660:0.707, 664:0.703, 668:0.729, 672:0.75, 676:0.76, 680:0.751, 684:0.739, 688:0.724, 692:0.73, 696:0.74, 700:0.737";
        let cases = [
            (
                red,
                Role::Reflectance,
                [0.491_320_04, 0.049_227_98, 0.050_921_895],
            ),
            (
                white,
                Role::Reflectance,
                [0.735_012_77, 0.735_625_15, 0.736_264_23],
            ),
            (
                "400:0, 500:8, 600:15.6, 700:18.4",
                Role::Emission,
                [20.710_821, 10.854_642, 2.771_151],
            ),
        ];
        for (text, role, mitsuba) in cases {
            let (ours, _) = Spectrum::parse(text).expect("parses").to_rgb(role);
            for c in 0..3 {
                let relative = (ours[c] - mitsuba[c]).abs() / mitsuba[c];
                assert!(
                    relative < 1e-4,
                    "{role:?} {c}: {ours:?} against {mitsuba:?}"
                );
            }
        }
    }
}
