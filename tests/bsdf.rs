//! Every BSDF: its samples are distributed as its density says (chi-square, Mitsuba 3
//! style), its density integrates to the probability that sampling succeeds, its albedo is
//! at most 1 (exactly 1 when lossless), and the non-delta ones are reciprocal.

use glam::{Vec2, Vec3};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::f64::consts::PI;
use wavepath_stages::material::bsdf::Bsdf;
use wavepath_stages::sampling::rng::{path_key, uniform};

const SAMPLES: u32 = 500_000;
/// Significance of each chi-square test.
const ALPHA: f64 = 1e-3;
/// Bins over the sphere of directions: `ZB` in cos θ ∈ [−1, 1] × `PB` in φ.
const ZB: usize = 40;
const PB: usize = 40;

fn uniforms(seed: u64, i: u32) -> (Vec2, f32) {
    let k = path_key(seed, i, 0);
    (Vec2::new(uniform(k, 0), uniform(k, 1)), uniform(k, 2))
}

fn direction(z: f64, phi: f64) -> Vec3 {
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32)
}

fn bin_of(d: Vec3) -> usize {
    let z = ((f64::from(d.z) + 1.0) / 2.0 * ZB as f64).clamp(0.0, (ZB - 1) as f64) as usize;
    let phi = f64::from(d.y).atan2(f64::from(d.x)).rem_euclid(2.0 * PI);
    let p = (phi / (2.0 * PI) * PB as f64).clamp(0.0, (PB - 1) as f64) as usize;
    z * PB + p
}

/// ∫ pdf over each bin by the midpoint rule on `sub` × `sub` cells per bin (dω = dz dφ).
fn bin_integrals(bsdf: &Bsdf, wo: Vec3, sub: usize) -> Vec<f64> {
    let (dz, dphi) = (2.0 / (ZB * sub) as f64, 2.0 * PI / (PB * sub) as f64);
    let mut out = vec![0.0; ZB * PB];
    for zi in 0..ZB * sub {
        let z = -1.0 + (zi as f64 + 0.5) * dz;
        for pi in 0..PB * sub {
            let phi = (pi as f64 + 0.5) * dphi;
            out[(zi / sub) * PB + pi / sub] +=
                f64::from(bsdf.pdf(wo, direction(z, phi))) * dz * dphi;
        }
    }
    out
}

fn check_sampling(name: &str, bsdf: Bsdf, wo: Vec3) {
    let mut counts = vec![0u64; ZB * PB];
    let mut succeeded = 0u64;
    for i in 0..SAMPLES {
        let (u, lobe) = uniforms(3, i);
        if let Some(s) = bsdf.sample(wo, u, lobe) {
            assert!((s.wi.length() - 1.0).abs() < 1e-4, "{name}: unit direction");
            assert!(
                s.pdf > 0.0 && s.weight.is_finite(),
                "{name}: finite weight, positive pdf"
            );
            // The pdf the sample reports is the density pdf() gives for it.
            let p = bsdf.pdf(wo, s.wi);
            assert!(
                (p - s.pdf).abs() <= 1e-3 * s.pdf.max(p),
                "{name}: sample pdf {} vs pdf() {p}",
                s.pdf
            );
            // The weight is f·cos / pdf, so that MIS, which calls eval() and pdf(), agrees
            // with the sampler.
            let expected = bsdf.eval(wo, s.wi) / p;
            assert!(
                (s.weight - expected).abs().max_element()
                    <= 1e-3 * expected.max_element().max(1e-3),
                "{name}: weight {} vs eval/pdf {expected}",
                s.weight
            );
            counts[bin_of(s.wi)] += 1;
            succeeded += 1;
        }
    }
    let coarse = bin_integrals(&bsdf, wo, 8);
    let fine = bin_integrals(&bsdf, wo, 16);
    let total: f64 = fine.iter().sum();
    let quadrature_error = (total - coarse.iter().sum::<f64>()).abs();
    let rate = succeeded as f64 / f64::from(SAMPLES);
    let binomial = (rate * (1.0 - rate) / f64::from(SAMPLES)).sqrt();
    assert!(
        (total - rate).abs() <= 4.0 * binomial + 2.0 * quadrature_error + 1e-4,
        "{name}: ∫pdf = {total} but {rate} of samples succeed (±{binomial}, quadrature ±{quadrature_error})"
    );

    // Pool bins whose expected count is under 5 (the chi-square approximation needs it).
    let (mut observed, mut expected) = (Vec::new(), Vec::new());
    let (mut pooled_o, mut pooled_e) = (0u64, 0.0f64);
    for (o, p) in counts.iter().zip(&fine) {
        let e = p / total * succeeded as f64;
        if e < 5.0 {
            pooled_o += o;
            pooled_e += e;
        } else {
            observed.push(*o);
            expected.push(e);
        }
    }
    if pooled_e >= 5.0 {
        observed.push(pooled_o);
        expected.push(pooled_e);
    } else {
        assert!(
            pooled_o <= 10,
            "{name}: {pooled_o} samples where the density is ~0"
        );
    }
    let statistic: f64 = observed
        .iter()
        .zip(&expected)
        .map(|(&o, &e)| (o as f64 - e).powi(2) / e)
        .sum();
    let dof = (observed.len() - 1) as f64;
    let p = 1.0 - ChiSquared::new(dof).expect("dof").cdf(statistic);
    eprintln!(
        "{name}: ∫pdf {total:.5} vs success {rate:.5}; chi-square {statistic:.1} on {dof} dof, p = {p:.3}"
    );
    assert!(
        p > ALPHA,
        "{name}: chi-square rejects the sampling routine: p = {p}"
    );
}

fn incident(theta_degrees: f64) -> Vec3 {
    let t = theta_degrees.to_radians();
    Vec3::new(t.sin() as f32, 0.0, t.cos() as f32)
}

fn non_delta() -> Vec<(String, Bsdf)> {
    let mut v = vec![(
        "lambertian".to_string(),
        Bsdf::Lambertian {
            reflectance: Vec3::new(0.8, 0.5, 0.2),
        },
    )];
    for alpha in [0.1, 0.3, 0.7] {
        v.push((
            format!("ggx α={alpha}"),
            Bsdf::Conductor {
                reflectance: Vec3::new(0.9, 0.6, 0.3),
                alpha,
            },
        ));
    }
    for alpha in [0.05, 0.4] {
        v.push((
            format!("plastic α={alpha}"),
            Bsdf::Plastic {
                diffuse: Vec3::new(0.6, 0.3, 0.1),
                specular: Vec3::splat(0.04),
                alpha,
            },
        ));
    }
    v
}

#[test]
fn sampling_matches_the_density_for_every_non_delta_bsdf() {
    for (name, bsdf) in non_delta() {
        for theta in [0.0, 30.0, 60.0, 85.0] {
            check_sampling(&format!("{name} θo={theta}°"), bsdf, incident(theta));
        }
        // Two-sided: seen from below, the same lobe mirrored.
        check_sampling(&format!("{name} from below"), bsdf, -incident(40.0));
    }
}

/// The albedo ∫ f cos dωi = E[weight] of the sampling routine, with its standard error.
fn albedo(bsdf: Bsdf, wo: Vec3) -> (f64, f64) {
    let (mut sum, mut sum_sq) = (0.0f64, 0.0f64);
    for i in 0..SAMPLES {
        let (u, lobe) = uniforms(9, i);
        let w = bsdf
            .sample(wo, u, lobe)
            .map_or(0.0, |s| f64::from(s.weight.max_element()));
        sum += w;
        sum_sq += w * w;
    }
    let n = f64::from(SAMPLES);
    let mean = sum / n;
    (mean, ((sum_sq / n - mean * mean) / n).sqrt())
}

#[test]
fn white_furnace_albedo_is_at_most_one_and_exactly_one_when_lossless() {
    for theta in [0.0, 45.0, 70.0, 89.0] {
        let wo = incident(theta);
        for (name, bsdf) in [
            (
                "lambertian ρ=1",
                Bsdf::Lambertian {
                    reflectance: Vec3::ONE,
                },
            ),
            (
                "ggx α=0.2 F0=1",
                Bsdf::Conductor {
                    reflectance: Vec3::ONE,
                    alpha: 0.2,
                },
            ),
            (
                "ggx α=0.8 F0=1",
                Bsdf::Conductor {
                    reflectance: Vec3::ONE,
                    alpha: 0.8,
                },
            ),
            (
                "plastic Kd=1 Ks=0.04 α=0.2",
                Bsdf::Plastic {
                    diffuse: Vec3::ONE,
                    specular: Vec3::splat(0.04),
                    alpha: 0.2,
                },
            ),
            (
                "plastic Kd=0.5 Ks=0.5 α=0.1",
                Bsdf::Plastic {
                    diffuse: Vec3::splat(0.5),
                    specular: Vec3::splat(0.5),
                    alpha: 0.1,
                },
            ),
            (
                "plastic Kd=1 Ks=1 α=0.6",
                Bsdf::Plastic {
                    diffuse: Vec3::ONE,
                    specular: Vec3::ONE,
                    alpha: 0.6,
                },
            ),
        ] {
            let (a, se) = albedo(bsdf, wo);
            eprintln!("{name} θo={theta}°: albedo {a:.5} ± {se:.1e}");
            assert!(a <= 1.0 + 4.0 * se, "{name} θo={theta}°: albedo {a} > 1");
        }
        // Lambertian ρ = 1: f cos / pdf = 1 for every sample.
        assert_eq!(
            albedo(
                Bsdf::Lambertian {
                    reflectance: Vec3::ONE
                },
                wo
            ),
            (1.0, 0.0)
        );
        // A white mirror reflects everything.
        let mirror = Bsdf::Mirror {
            reflectance: Vec3::ONE,
        };
        assert_eq!(
            mirror.sample(wo, Vec2::ZERO, 0.5).map(|s| s.weight),
            Some(Vec3::ONE)
        );
        // A lossless dielectric, from outside and from inside: reflection carries weight 1;
        // transmission carries 1/η² of radiance, i.e. all of the energy (× η² back).
        for (side, w) in [("outside", wo), ("inside", -wo)] {
            let ior = 1.5f32;
            let glass = Bsdf::Dielectric {
                ior,
                transmission: Vec3::ONE,
            };
            for i in 0..10_000 {
                let (u, lobe) = uniforms(4, i);
                let s = glass
                    .sample(w, u, lobe)
                    .expect("a dielectric always scatters");
                let eta = if w.z > 0.0 { ior } else { 1.0 / ior };
                let energy = if s.wi.z * w.z > 0.0 {
                    s.weight
                } else {
                    s.weight * eta * eta
                };
                assert!(
                    (energy - Vec3::ONE).abs().max_element() < 1e-5,
                    "{side} θ={theta}: energy {energy}"
                );
            }
        }
    }
}

#[test]
fn fresnel_choice_of_the_dielectric_is_the_fresnel_reflectance() {
    let (ior, wo) = (1.5f32, incident(60.0));
    let glass = Bsdf::Dielectric {
        ior,
        transmission: Vec3::ONE,
    };
    let f = f64::from(wavepath_stages::material::microfacet::fresnel_dielectric(
        wo.z, ior,
    ));
    let n = 200_000u32;
    let reflected = (0..n)
        .filter(|&i| {
            uniforms(6, i).1 < 1.0 && {
                let (u, lobe) = uniforms(6, i);
                glass.sample(wo, u, lobe).is_some_and(|s| s.wi.z > 0.0)
            }
        })
        .count() as f64
        / f64::from(n);
    let se = (f * (1.0 - f) / f64::from(n)).sqrt();
    assert!(
        (reflected - f).abs() < 4.0 * se,
        "reflected {reflected} vs Fresnel {f} ± {se}"
    );
}

#[test]
fn non_delta_bsdfs_are_reciprocal() {
    for (name, bsdf) in non_delta() {
        for i in 0..2000u32 {
            let k = path_key(8, i, 0);
            let a = direction(
                f64::from(uniform(k, 0)),
                2.0 * PI * f64::from(uniform(k, 1)),
            );
            let b = direction(
                f64::from(uniform(k, 2)),
                2.0 * PI * f64::from(uniform(k, 3)),
            );
            // eval returns f · |cos θi|: divide the cosine out to compare f itself.
            let f_ab = bsdf.eval(a, b) / b.z.abs();
            let f_ba = bsdf.eval(b, a) / a.z.abs();
            let tolerance = 1e-4 * f_ab.max_element().max(1.0);
            assert!(
                (f_ab - f_ba).abs().max_element() <= tolerance,
                "{name}: f({a}, {b}) = {f_ab} but f({b}, {a}) = {f_ba}"
            );
        }
    }
}

/// ∫ f cos dωi by quadrature over the hemisphere (midpoint rule in z and φ, `n` × 4n cells).
fn albedo_by_quadrature(bsdf: &Bsdf, wo: Vec3, n: usize) -> f64 {
    let (dz, dphi) = (1.0 / n as f64, 2.0 * PI / (4 * n) as f64);
    let mut sum = 0.0;
    for zi in 0..n {
        for pi in 0..4 * n {
            let wi = direction((zi as f64 + 0.5) * dz, (pi as f64 + 0.5) * dphi);
            sum += f64::from(bsdf.eval(wo, wi).x) * dz * dphi;
        }
    }
    sum
}

#[test]
fn ggx_distribution_is_normalised_and_albedo_agrees_with_quadrature() {
    use wavepath_stages::material::microfacet::ggx_d;
    for alpha in [0.1f32, 0.3, 0.8] {
        // ∫ D(m) cos θm dm = 1 over the hemisphere: D is a density of projected area.
        let n = 4000;
        let d_integral: f64 = (0..n)
            .map(|i| {
                let z = (i as f64 + 0.5) / n as f64;
                f64::from(ggx_d(direction(z, 0.0), alpha)) * z * (1.0 / n as f64) * 2.0 * PI
            })
            .sum();
        assert!(
            (d_integral - 1.0).abs() < 2e-3,
            "α={alpha}: ∫D cos = {d_integral}"
        );
        for theta in [0.0, 60.0] {
            let bsdf = Bsdf::Conductor {
                reflectance: Vec3::ONE,
                alpha,
            };
            let wo = incident(theta);
            let (mc, se) = albedo(bsdf, wo);
            let (q1, q2) = (
                albedo_by_quadrature(&bsdf, wo, 400),
                albedo_by_quadrature(&bsdf, wo, 800),
            );
            eprintln!(
                "α={alpha} θo={theta}°: albedo Monte Carlo {mc:.5} ± {se:.1e}, quadrature {q2:.5} (coarser {q1:.5})"
            );
            assert!(
                (mc - q2).abs() <= 4.0 * se + 2.0 * (q2 - q1).abs() + 1e-4,
                "α={alpha} θo={theta}°"
            );
        }
    }
}
