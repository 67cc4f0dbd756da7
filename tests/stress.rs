//! Stiff and extreme cases (VALIDATION.md, "Stress cases"): each asserts an exact value or a
//! statistic bounded by the estimate's own standard error.

mod common;

use common::{
    assert_blocks_agree, furnace_of, inside_camera, inward_icosphere, pooled_mean, render_input,
    scene_path,
};
use glam::{DVec3, Vec3};
use wavepath::pipeline::{PipelineKind, RenderSettings, render};
use wavepath::prepare::{Overrides, prepare};
use wavepath_stages::accel::tracer::BvhKind;
use wavepath_stages::camera::Camera;
use wavepath_stages::estimator::EstimatorKind;
use wavepath_stages::film::tile::{FilmTile, Tile};
use wavepath_stages::material::bsdf::Bsdf;
use wavepath_stages::stage::accumulate::accumulate;
use wavepath_stages::world::{InputTriangle, Material, SceneInput, World};

/// Irradiance at `x` (normal `n`) from a uniform Lambertian polygon of radiance 1 (Lambert's
/// formula): E = ½ |Σᵢ Θᵢ (Γᵢ · n)|, Θᵢ the angle edge i subtends at x and Γᵢ the unit
/// normal of the plane through x and that edge. Angles by atan2, which stays accurate for
/// edges that subtend 1e-8 rad.
fn lambert_polygon_irradiance(x: DVec3, n: DVec3, polygon: &[DVec3]) -> f64 {
    let mut sum = 0.0;
    for (i, &a) in polygon.iter().enumerate() {
        let b = polygon[(i + 1) % polygon.len()];
        let (a, b) = ((a - x).normalize(), (b - x).normalize());
        let cross = a.cross(b);
        let angle = cross.length().atan2(a.dot(b));
        sum += angle * cross.normalize_or_zero().dot(n);
    }
    0.5 * sum.abs()
}

/// A square light of side `size`, centred `distance` above the origin, facing down and
/// tilted by `tilt_degrees` about the x axis, over a diffuse plane z = 0 of albedo ρ. Returns
/// the scene, the camera (between plane and light, looking straight down at the origin with
/// a footprint far smaller than anything the irradiance varies over) and the exact radiance
/// of the plane at the origin: ρ/π · Le · E.
/// With `trapezoid` one corner of the square moves halfway in, so that the light is two
/// triangles sampled one at a time rather than one parallelogram.
fn direct_light_case(
    size: f32,
    distance: f32,
    tilt_degrees: f32,
    trapezoid: bool,
) -> (SceneInput, Camera, f64) {
    let rho = 0.5f32;
    let h = 0.5 * size;
    let (sin, cos) = tilt_degrees.to_radians().sin_cos();
    let corner = |x: f32, y: f32| Vec3::new(x, y * cos, distance + y * sin);
    let last_x = if trapezoid { 0.5 * h } else { h };
    let quad = [
        corner(-h, -h),
        corner(-h, h),
        corner(h, h),
        corner(last_x, -h),
    ];
    let polygon: Vec<DVec3> = quad.iter().map(|v| v.as_dvec3()).collect();
    let unit = lambert_polygon_irradiance(DVec3::ZERO, DVec3::Z, &polygon);
    // Radiance chosen so that the plane's irradiance is about 1 whatever the geometry.
    let le = (1.0 / unit) as f32;
    let exact = f64::from(rho) / std::f64::consts::PI * f64::from(le) * unit;

    let extent = 2.0 * (distance + size);
    let plane = [
        Vec3::new(-extent, -extent, 0.0),
        Vec3::new(extent, -extent, 0.0),
        Vec3::new(extent, extent, 0.0),
        Vec3::new(-extent, extent, 0.0),
    ];
    let triangle = |positions, material| InputTriangle {
        positions,
        normals: None,
        uvs: None,
        material,
    };
    let scene = SceneInput {
        triangles: vec![
            triangle([plane[0], plane[1], plane[2]], 0),
            triangle([plane[0], plane[2], plane[3]], 0),
            triangle([quad[0], quad[1], quad[2]], 1),
            triangle([quad[0], quad[2], quad[3]], 1),
        ],
        materials: vec![
            Material::diffuse(Vec3::splat(rho), Vec3::ZERO),
            Material::diffuse(Vec3::ZERO, Vec3::splat(le)),
        ],
        environment: None,
        textures: Vec::new(),
    };
    let lowest = distance - h * sin.abs();
    let eye = 0.5 * lowest;
    let camera =
        Camera::look_at(Vec3::new(0.0, 0.0, eye), Vec3::ZERO, Vec3::Y, 1e-3, 8, 8).expect("camera");
    (scene, camera, exact)
}

/// Case 1: the plane's radiance under one polygonal light equals ρ/π · E from Lambert's
/// formula, for lights from 1e-4 to 10 across, 1e-3 to 1e4 away, tilted up to 89.9°, with
/// `mis` (the default). The square light is sampled as one parallelogram; two trapezoids
/// check sampling triangle by triangle, chosen in proportion to their areas. NEE alone (`cosine`, and the baselines `whitted` and `direct`, which
/// are NEE alone at the first hit) is held to it only where the light is no wider
/// than its distance: under a light 1000× wider than its distance its mean is carried by
/// samples landing within about that distance of the foot point, a 1e-6 share of the light,
/// so at 4096 samples the sample σ says nothing (measured: 0.0028 ± 0.0018 against 0.159;
/// VALIDATION.md).
#[test]
fn direct_light_from_one_polygon_equals_lamberts_formula() {
    let cases = [
        (1e-4, 1.0, 0.0),
        (1e-2, 1.0, 0.0),
        (1.0, 1.0, 0.0),
        (10.0, 1.0, 0.0),
        (1e-3, 1e-3, 0.0),
        (1.0, 1e-3, 0.0),
        (10.0, 1e-3, 0.0),
        (1.0, 1e2, 0.0),
        (10.0, 1e4, 0.0),
        (1e-4, 1e4, 0.0),
        (1.0, 1.0, 60.0),
        (1.0, 1.0, 85.0),
        (1.0, 1.0, 89.9),
        (0.3, 1.0, -80.0),
    ]
    .map(|(size, distance, tilt)| (size, distance, tilt, false));
    let trapezoids = [(1.0, 1.0, 0.0, true), (1.0, 1.0, 60.0, true)];
    for (size, distance, tilt, trapezoid) in cases.into_iter().chain(trapezoids) {
        let (scene, camera, exact) = direct_light_case(size, distance, tilt, trapezoid);
        let world = World::build(&scene, camera, BvhKind::Bvh8).expect("world builds");
        let parallelograms: Vec<bool> = world
            .lights
            .patches()
            .iter()
            .map(|p| p.parallelogram)
            .collect();
        let expected = if trapezoid {
            vec![false, false]
        } else {
            vec![true]
        };
        assert_eq!(
            parallelograms, expected,
            "size {size} distance {distance} tilt {tilt}: which light patches are parallelograms"
        );
        // `whitted` and `direct` (NEE at the first hit, then stop) are exact here too:
        // nothing but the light reaches the plane.
        let estimators: &[EstimatorKind] = if size <= distance {
            &[
                EstimatorKind::Mis,
                EstimatorKind::Cosine,
                EstimatorKind::Whitted,
                EstimatorKind::Direct,
            ]
        } else {
            &[EstimatorKind::Mis]
        };
        for &estimator in estimators {
            let settings = RenderSettings {
                spp: 64,
                seed: 5,
                threads: 2,
                estimator,
                ..Default::default()
            };
            let out = render_input(&scene, camera, &settings);
            assert_eq!(out.film.dropped(), 0, "no NaN/Inf");
            let (mean, se) = pooled_mean(&out.film);
            let z = (mean[0] - exact) / se[0];
            eprintln!(
                "size {size:e} distance {distance:e} tilt {tilt} trapezoid {trapezoid}: {} {:.7} ± {:.2e} vs exact {exact:.7} (z {z:+.2})",
                estimator.name(),
                mean[0],
                se[0]
            );
            // A tiny light makes NEE nearly noise-free: below f32 rounding (1e-6 relative)
            // the noise cannot be told from rounding, and the mean must match to 1e-5
            // relative, the rounding of the ~30 f32 operations one sample takes.
            let agrees = if se[0] < 1e-6 * exact {
                ((mean[0] - exact) / exact).abs() < 1e-5
            } else {
                z.abs() < 4.0
            };
            assert!(
                agrees,
                "size {size} distance {distance} tilt {tilt}, {}: {} ± {} vs {exact} (z {z:.2})",
                estimator.name(),
                mean[0],
                se[0]
            );
        }
    }
}

/// Case 2: the white furnace at ρ = 0.99 and 0.999 (radiance 100 Le and 1000 Le). Russian
/// roulette must stay unbiased with finite variance: paths average 1/(1 − ρ) bounces.
#[test]
fn high_albedo_furnace_stays_unbiased() {
    let le = 0.5f32;
    for (rho, spp) in [(0.99f32, 16), (0.999f32, 4)] {
        let exact = f64::from(le) / (1.0 - f64::from(rho));
        let settings = RenderSettings {
            spp,
            seed: 13,
            threads: 2,
            estimator: EstimatorKind::Mis,
            ..Default::default()
        };
        let scene = furnace_of(inward_icosphere(3), rho, le);
        let out = render_input(&scene, inside_camera(16, 16), &settings);
        let (mean, se) = pooled_mean(&out.film);
        let z = (mean[0] - exact) / se[0];
        let bounces = out.profile.closest_rays as f64 / out.paths as f64;
        eprintln!(
            "rho {rho}: {:.3} ± {:.3} vs {exact:.3} (z {z:+.2}), {bounces:.0} bounces per path, {:.2} s",
            mean[0], se[0], out.seconds
        );
        assert_eq!(out.film.dropped(), 0);
        assert!(se[0] > 0.0 && z.abs() < 4.0, "rho {rho}: z = {z:.2}");
    }
}

/// Case 3: the Cornell box with its light shrunk to 1e-3 of its area and its radiance raised
/// 1000× (`scenes/stress/cornell-tiny-light`). No sample is NaN or infinite, and MIS, whose
/// emitter hits now carry radiance 18 387 times a small weight, agrees with NEE alone block
/// by block. (NEE's unbiasedness for tiny lights against an exact answer is case 1; the share
/// of the error in fireflies is in VALIDATION.md.)
#[test]
fn tiny_intense_light_gives_finite_samples_and_mis_agrees_with_nee_alone() {
    let film_of = |estimator, seed| {
        let overrides = Overrides {
            spp: Some(256),
            width: Some(32),
            height: Some(32),
            threads: Some(2),
            seed: Some(seed),
            estimator: Some(estimator),
            ..Default::default()
        };
        let prepared = prepare(
            &scene_path("stress/cornell-tiny-light/scene.toml"),
            &overrides,
            |_| {},
        )
        .expect("loads");
        let out = render(&prepared.world, &prepared.settings, |_| {}).expect("renders");
        assert_eq!(out.film.dropped(), 0, "{estimator:?}: NaN or Inf samples");
        out.film
    };
    let mis = film_of(EstimatorKind::Mis, 1);
    let nee = film_of(EstimatorKind::Cosine, 2);
    assert_blocks_agree(&mis, &nee, "tiny light: mis vs cosine");
}

/// Case 4: the Cornell box scaled by 1e-4 and by 1e4, and moved 1e5 away along every axis,
/// renders the image of the box at the origin (block means within their combined standard
/// error): ray offsets scale with the hit point's rounding error and the triangle's size, not
/// with a fixed epsilon or the distance from the origin.
///
/// f32 cannot hold the box's vertices 1e5 away: they snap to a grid of 1/128 (the light's
/// area changes by 0.8 %). So each variant is compared with the box whose vertices went
/// there and back (`moved`, then `back`, both in f32; the way back from 1e5 is exact): the
/// same geometry, at the origin.
#[test]
fn cornell_box_is_invariant_to_scale_and_offset() {
    let overrides = Overrides {
        spp: Some(128),
        width: Some(32),
        height: Some(32),
        threads: Some(2),
        ..Default::default()
    };
    let prepared =
        prepare(&scene_path("cornell-box/scene.toml"), &overrides, |_| {}).expect("loads");
    let view = prepared.scene.view;
    let render_mapped = |map: &dyn Fn(Vec3) -> Vec3, seed: u64| {
        let mut input = prepared.scene.input.clone();
        for t in &mut input.triangles {
            t.positions = t.positions.map(map);
        }
        let camera = Camera::look_at(
            map(view.origin),
            map(view.target),
            view.up,
            view.vfov,
            32,
            32,
        )
        .expect("camera");
        let world = World::build(&input, camera, BvhKind::Bvh8).expect("world");
        let settings = RenderSettings {
            seed,
            ..prepared.settings
        };
        let out = render(&world, &settings, |_| {}).expect("renders");
        assert_eq!(out.film.dropped(), 0);
        out.film
    };
    for (scale, offset) in [
        (1e-4f32, Vec3::ZERO),
        (1e4, Vec3::ZERO),
        (1.0, Vec3::splat(1e5)),
    ] {
        let moved = |p: Vec3| p * scale + offset;
        let back = |p: Vec3| (p - offset) / scale;
        let at_origin = render_mapped(&|p| back(moved(p)), 1);
        let away = render_mapped(&moved, 2);
        assert_blocks_agree(
            &at_origin,
            &away,
            &format!("scale {scale:e}, offset {offset}"),
        );
    }
}

/// Case 6: degenerate geometry that a loader lets through, added to the Cornell box:
/// exact duplicates of the floor in glass and plastic (coplanar, overlapping), a back-wall
/// quad half over the wall in a rough conductor with vertex normals pointing away from its
/// geometric normal, a triangle whose vertex normals lie in its plane, a 1e-6-wide sliver,
/// and a camera standing exactly on the floor, so that its rays start on a surface. Every
/// estimator, on both pipelines (`branching`, 4 vertices deep, on the wavefront, its only
/// one), gives no NaN or infinite sample and a finite, non-negative image. (Zero-area triangles never reach the world: the loader skips and counts them,
/// `tests/bad_input.rs`.)
#[test]
fn degenerate_geometry_gives_no_nan_and_no_crash() {
    let prepared = common::cornell_box();
    let mut input = prepared.scene.input.clone();
    let first_new_material = input.materials.len() as u32;
    let material = |bsdf| Material {
        bsdf,
        emission: Vec3::ZERO,
        texture: None,
    };
    input.materials.extend([
        material(Bsdf::Dielectric {
            ior: 1.5,
            transmission: Vec3::ONE,
        }),
        material(Bsdf::Plastic {
            diffuse: Vec3::splat(0.4),
            specular: Vec3::splat(0.04),
            alpha: 0.1,
        }),
        material(Bsdf::Conductor {
            reflectance: Vec3::splat(0.9),
            alpha: 0.05,
        }),
    ]);
    let floor: Vec<InputTriangle> = input
        .triangles
        .iter()
        .filter(|t| t.positions.iter().all(|p| p.y == -1.0 && p.x.abs() > 0.99))
        .cloned()
        .collect();
    assert_eq!(
        floor.len(),
        2,
        "the Cornell box's floor is two triangles at x = ±1"
    );
    for (k, material) in [first_new_material, first_new_material + 1]
        .into_iter()
        .enumerate()
    {
        input.triangles.extend(floor.iter().map(|t| InputTriangle {
            material,
            // The second copy also winds the other way.
            positions: if k == 0 {
                t.positions
            } else {
                [t.positions[0], t.positions[2], t.positions[1]]
            },
            ..*t
        }));
    }
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let conductor = first_new_material + 2;
    let away = [Vec3::NEG_Z; 3]; // The back wall faces +z.
    input.triangles.extend([
        InputTriangle {
            positions: [v(-0.5, -0.5, -1.0), v(1.5, -0.5, -1.0), v(1.5, 0.5, -1.0)],
            normals: Some(away),
            uvs: None,
            material: conductor,
        },
        InputTriangle {
            positions: [v(-0.5, -0.5, -1.0), v(1.5, 0.5, -1.0), v(-0.5, 0.5, -1.0)],
            normals: Some(away),
            uvs: None,
            material: conductor,
        },
        InputTriangle {
            positions: [v(-0.6, -0.2, 0.0), v(-0.2, -0.2, 0.0), v(-0.4, 0.2, 0.0)],
            normals: Some([Vec3::X, Vec3::Y, Vec3::NEG_X]),
            uvs: None,
            material: conductor,
        },
        InputTriangle {
            positions: [v(0.2, -0.3, 0.3), v(0.8, 0.3, 0.3), v(0.2, -0.3, 0.300001)],
            normals: None,
            uvs: None,
            material: first_new_material,
        },
    ]);
    let camera = Camera::look_at(v(0.3, -1.0, 0.5), v(0.0, 0.0, -1.0), Vec3::Y, 60.0, 24, 24)
        .expect("camera");
    let world = World::build(&input, camera, BvhKind::Bvh8).expect("world");
    for estimator in EstimatorKind::ALL {
        for pipeline in [PipelineKind::Wavefront, PipelineKind::Megakernel] {
            let branching = estimator == EstimatorKind::Branching;
            if branching && pipeline == PipelineKind::Megakernel {
                continue; // The wavefront's alone.
            }
            let settings = RenderSettings {
                spp: 32,
                threads: 2,
                estimator,
                pipeline,
                max_depth: if branching { 4 } else { u32::MAX },
                ..prepared.settings
            };
            let out = render(&world, &settings, |_| {}).expect("renders");
            assert_eq!(
                out.film.dropped(),
                0,
                "{estimator:?} {pipeline:?}: NaN/Inf samples"
            );
            out.film.for_each_pixel(|x, y, sum, _, count| {
                for c in sum {
                    let mean = c / f64::from(count);
                    assert!(
                        mean.is_finite() && mean >= 0.0,
                        "{estimator:?} {pipeline:?}: pixel ({x}, {y}) = {mean}"
                    );
                }
            });
        }
    }
}

/// Case 7: 1e8 samples of a constant into one pixel return the constant (the issue asks for
/// f64 rounding; the film's sums are exact, so here it is the constant's own bits, since
/// 1e8 · 0.1f32 has 43 significant bits), and a pixel's sum does not depend on the order of
/// its samples at all: 1e6 different samples summed forward and backward give the same bits.
#[test]
fn long_accumulation_keeps_a_constant_and_does_not_depend_on_order() {
    let tile = Tile {
        x0: 0,
        y0: 0,
        width: 1,
        height: 1,
    };
    let mut film = FilmTile::new(tile, false);
    let value = Vec3::splat(0.1);
    let batch = vec![value; 1_000_000];
    for pass in 0..100u32 {
        accumulate(&batch, pass * 1_000_000, &mut film);
    }
    let n = f64::from(film.count[0]);
    assert_eq!(n, 1e8);
    let mean = film.sum_f64(0)[0] / n;
    assert_eq!(mean, f64::from(0.1f32));

    // 1e6 different samples, summed in increasing sample order and in reverse.
    let samples: Vec<Vec3> = (0..1_000_000u32)
        .map(|i| {
            Vec3::splat(wavepath_stages::sampling::rng::uniform(
                wavepath_stages::sampling::rng::path_key(1, 0, i),
                0,
            ))
        })
        .collect();
    let reversed: Vec<Vec3> = samples.iter().rev().copied().collect();
    let sum_of = |values: &[Vec3]| {
        let mut f = FilmTile::new(tile, false);
        accumulate(values, 0, &mut f);
        f.sum[0][0]
    };
    assert_eq!(sum_of(&samples), sum_of(&reversed));
}

/// Case 8: NaN and infinite samples are dropped and counted, never added to the film.
#[test]
fn nan_and_infinite_samples_are_dropped_and_counted() {
    let tile = Tile {
        x0: 0,
        y0: 0,
        width: 2,
        height: 1,
    };
    let mut film = FilmTile::new(tile, true);
    let samples = [
        Vec3::ONE,
        Vec3::new(f32::NAN, 0.0, 0.0),
        Vec3::new(0.0, f32::INFINITY, 0.0),
        Vec3::splat(2.0),
    ];
    // Slot s is sample s / 2 of pixel s % 2: pixel 0 gets 1 and Inf, pixel 1 NaN and 2.
    let dropped = accumulate(&samples, 0, &mut film);
    assert_eq!((dropped, film.dropped), (2, 2));
    assert_eq!(film.count, [1, 1]);
    assert_eq!([film.sum_f64(0), film.sum_f64(1)], [[1.0; 3], [2.0; 3]]);
    assert_eq!(film.sum_sq, [[1.0; 3], [4.0; 3]]);
    let odd = film.odd.as_ref().expect("halves kept");
    let odd_sums: Vec<[f64; 3]> = odd.sum.iter().map(|s| s.map(|c| c.to_f64())).collect();
    assert_eq!(
        (odd.count.as_slice(), odd_sums.as_slice()),
        (&[0, 1][..], &[[0.0; 3], [2.0; 3]][..])
    );
}
