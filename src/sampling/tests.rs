//! Properties of the [`Sampler`] contract that hold for every kind.

use super::testing::{fixed, is_base2_net};
use super::*;

fn all_samplers(resolution: (u32, u32), n: u32) -> Vec<Sampler> {
    SamplerKind::ALL
        .iter()
        .map(|&k| Sampler::new(k, 7, resolution).with_samples_per_pixel(n))
        .collect()
}

#[test]
fn names_round_trip() {
    for &kind in SamplerKind::ALL {
        assert_eq!(SamplerKind::from_name(kind.name()), Some(kind));
    }
    assert_eq!(SamplerKind::from_name("sobol_burley"), None);
}

#[test]
fn values_are_in_the_unit_interval_and_never_one_even_at_extreme_indices() {
    for sampler in all_samplers((1920, 1080), 16) {
        let pixels = [(0, 0), (1919, 1079), (u32::MAX, u32::MAX)];
        let indices = [0u32, 1, 65_535, 65_536, 1 << 31, u32::MAX - 1, u32::MAX];
        for &(x, y) in &pixels {
            for &s in &indices {
                let mut stream = sampler.pixel_sample(x, y, s);
                for _ in 0..300 {
                    let v = stream.next_1d();
                    assert!((0.0..1.0).contains(&v), "{:?}: {v}", sampler.kind());
                }
            }
        }
        for p in [0u64, 1 << 16, (1 << 32) - 1, 1 << 32, u64::MAX] {
            let mut stream = sampler.light_path(p);
            for _ in 0..300 {
                let v = stream.next_1d();
                assert!((0.0..1.0).contains(&v), "{:?}: {v}", sampler.kind());
            }
        }
    }
}

#[test]
fn seek_and_sequential_reads_agree() {
    for sampler in all_samplers((64, 64), 8) {
        let mut stream = sampler.pixel_sample(3, 4, 5);
        let in_order: Vec<u32> = (0..100).map(|_| stream.next_1d().to_bits()).collect();
        for d in [42u32, 0, 99, 7, 8, 1] {
            let mut s = sampler.pixel_sample(3, 4, 5);
            s.seek(d);
            assert_eq!(s.dimension(), d);
            assert_eq!(
                s.next_1d().to_bits(),
                in_order[d as usize],
                "{:?} d={d}",
                sampler.kind()
            );
        }
    }
}

/// A fingerprint of many streams computed on `threads` rayon threads.
fn fingerprint(sampler: Sampler, threads: usize) -> Vec<u32> {
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map(Some)
        .unwrap_or(None);
    let work = || {
        (0..64u32 * 64)
            .into_par_iter()
            .map(|p| {
                let mut stream = sampler.pixel_sample(p % 64, p / 64, p % 5);
                let mut light = sampler.light_path(p as u64 * 977);
                (0..40).fold(0u32, |h, _| {
                    (h ^ stream.next_1d().to_bits() ^ light.next_1d().to_bits().rotate_left(7))
                        .wrapping_mul(0x9e37_79b1)
                })
            })
            .collect()
    };
    match pool {
        Some(pool) => pool.install(work),
        None => work(),
    }
}

#[test]
fn streams_are_bit_identical_across_runs_and_thread_counts() {
    for sampler in all_samplers((64, 64), 4) {
        let one = fingerprint(sampler, 1);
        assert_eq!(one, fingerprint(sampler, 1));
        assert_eq!(one, fingerprint(sampler, 2));
        assert_eq!(one, fingerprint(sampler, 3));
    }
}

#[test]
fn kinds_seeds_and_camera_versus_light_paths_differ() {
    let first = |s: Sampler| s.pixel_sample(1, 2, 3).next_2d();
    for &kind in SamplerKind::ALL {
        let a = Sampler::new(kind, 1, (16, 16));
        let b = Sampler::new(kind, 2, (16, 16));
        assert_ne!(first(a), first(b), "{kind:?}: seed ignored");
        let camera: Vec<f32> = (0..16).map(|i| a.pixel_sample(0, 0, i).next_1d()).collect();
        let light: Vec<f32> = (0..16).map(|i| a.light_path(i as u64).next_1d()).collect();
        assert_ne!(
            camera, light,
            "{kind:?}: light paths reuse the camera scramble"
        );
    }
}

#[test]
fn sobol_pixel_samples_are_0_m_2_nets_in_every_pixel_and_far_index_blocks() {
    let sampler = Sampler::new(SamplerKind::Sobol, 3, (640, 480));
    for (x, y) in [(0, 0), (639, 479), (100, 200)] {
        for m in [4u32, 8, 12] {
            for start in [0u32, 1 << 16, (1 << 20) * 3, u32::MAX - ((1 << m) - 1)] {
                let points: Vec<(u32, u32)> = (start..=start + ((1 << m) - 1))
                    .map(|s| {
                        let u = sampler.pixel_sample(x, y, s).next_2d();
                        (fixed(u.x), fixed(u.y))
                    })
                    .collect();
                assert!(
                    is_base2_net(&points, m),
                    "pixel ({x},{y}) m={m} start={start}"
                );
            }
        }
    }
    // Light paths: VPL set k of N = 2^10 paths is itself a net, also past 2^16 and near 2^32.
    for k in [0u64, 70, (1 << 22) - 1] {
        let points: Vec<(u32, u32)> = (k << 10..(k + 1) << 10)
            .map(|p| {
                let u = sampler.light_path(p).next_2d();
                (fixed(u.x), fixed(u.y))
            })
            .collect();
        assert!(is_base2_net(&points, 10), "light set {k}");
    }
}

#[test]
fn distinct_indices_past_2_16_give_distinct_points() {
    // sobol_burley's limit: i and i + 2^16 must not alias.
    let sampler = Sampler::new(SamplerKind::Sobol, 0, (8, 8));
    for i in [0u32, 5, 1000] {
        let a = sampler.pixel_sample(1, 1, i).next_2d();
        let b = sampler.pixel_sample(1, 1, i + (1 << 16)).next_2d();
        assert_ne!(a, b);
    }
}

/// Counts per cell of an nx × ny grid over the pair (d, d+1) of one pixel's first n samples.
fn cell_counts(sampler: Sampler, d: u32, n: u32, nx: u32, ny: u32) -> Vec<u32> {
    let mut cells = vec![0u32; (nx * ny) as usize];
    for s in 0..n {
        let mut stream = sampler.pixel_sample(5, 9, s);
        stream.seek(d);
        let u = stream.next_2d();
        let cx = ((u.x * nx as f32) as u32).min(nx - 1);
        let cy = ((u.y * ny as f32) as u32).min(ny - 1);
        cells[(cy * nx + cx) as usize] += 1;
    }
    cells
}

#[test]
fn jittered_strata_hold_one_sample_each_for_every_stratified_pair_and_round() {
    let light_position = dimensions::bounce(1) + dimensions::LIGHT_POSITION;
    let direction = dimensions::bounce(3) + dimensions::BSDF_DIRECTION;
    for (n, nx, ny) in [(16u32, 4u32, 4u32), (8, 2, 4), (6, 2, 3)] {
        let sampler = Sampler::new(SamplerKind::Jittered, 11, (32, 32)).with_samples_per_pixel(n);
        for d in [dimensions::FILM, light_position, direction] {
            assert!(
                cell_counts(sampler, d, n, nx, ny).iter().all(|&c| c == 1),
                "n={n} d={d}"
            );
            // Two rounds: 2n samples, two per stratum.
            assert!(cell_counts(sampler, d, 2 * n, nx, ny)
                .iter()
                .all(|&c| c == 2));
        }
        // A 1-D decision: n intervals, one sample each.
        let roulette = dimensions::bounce(2) + dimensions::ROULETTE;
        let mut hit = vec![0u32; n as usize];
        for s in 0..n {
            let mut stream = sampler.pixel_sample(5, 9, s);
            stream.seek(roulette);
            hit[((stream.next_1d() * n as f32) as usize).min(n as usize - 1)] += 1;
        }
        assert!(hit.iter().all(|&c| c == 1));
    }
}

#[test]
fn jittered_pairs_are_shuffled_independently() {
    // Film stratum and light-position stratum of the same sample must not coincide for all samples.
    let n = 64;
    let sampler = Sampler::new(SamplerKind::Jittered, 2, (8, 8)).with_samples_per_pixel(n);
    let same = (0..n)
        .filter(|&s| {
            let mut stream = sampler.pixel_sample(0, 0, s);
            let film = (stream.next_2d() * 8.0).floor();
            stream.seek(dimensions::bounce(0) + dimensions::LIGHT_POSITION);
            film == (stream.next_2d() * 8.0).floor()
        })
        .count();
    // Independent permutations agree on a given sample with probability 1/64: ~1 expected.
    assert!(
        same < 8,
        "{same} of {n} samples share film and light strata"
    );
}

#[test]
fn halton_pixels_own_their_residue_class_and_stay_stratified_when_scrambled() {
    let resolution = (20, 10); // 2^5 ≥ 20, 3^3 ≥ 10: stride 864
    let sampler = Sampler::new(SamplerKind::Halton, 5, resolution);
    for (x, y) in [(0u32, 0u32), (19, 9), (7, 3)] {
        // Dims 0, 1: 2^a·3^b consecutive samples of the pixel fill a 2^a × 3^b grid once.
        for (nx, ny) in [(4u32, 3u32), (8, 9), (16, 27)] {
            let n = nx * ny;
            let mut cells = vec![0u32; n as usize];
            for s in 0..n {
                let u = sampler.pixel_sample(x, y, s).next_2d();
                let cx = (u.x * nx as f32) as u32;
                let cy = (u.y * ny as f32) as u32;
                cells[(cy * nx + cx) as usize] += 1;
            }
            assert!(
                cells.iter().all(|&c| c == 1),
                "pixel ({x},{y}) grid {nx}×{ny}"
            );
        }
        // Dim 2 (base 5): 125 consecutive samples hit every interval of width 1/125 once.
        let mut hit = vec![0u32; 125];
        for s in 0..125 {
            let mut stream = sampler.pixel_sample(x, y, s);
            stream.seek(2);
            hit[(stream.next_1d() * 125.0) as usize] += 1;
        }
        assert!(hit.iter().all(|&c| c == 1), "pixel ({x},{y}) base 5");
    }
    // Unscrambled check of the enumeration itself: Φ_2(i)·2^5 ∈ [x, x+1), Φ_3(i)·3^3 ∈ [y, y+1).
    let layout = halton::PixelLayout::new(resolution);
    for (x, y) in [(0u32, 0u32), (19, 9), (7, 3), (31, 26)] {
        for s in [0u32, 1, 1000] {
            let stream = halton::HaltonStream::pixel(&layout, x, y, s, 0);
            let i = stream.global_index();
            let px = halton::radical_inverse(2, i).unwrap_or(-1.0) * 32.0;
            let py = halton::radical_inverse(3, i).unwrap_or(-1.0) * 27.0;
            assert_eq!((px.floor() as u32, py.floor() as u32), (x, y), "s={s}");
        }
    }
}

#[test]
fn lattice_dimensions_stay_stratified_under_the_per_pixel_shift() {
    let sampler = Sampler::new(SamplerKind::Lattice, 9, (32, 32));
    for m in [4u32, 10] {
        let n = 1u32 << m;
        for d in [0u32, 1, 2, 7, 40] {
            let mut hit = vec![0u32; n as usize];
            for s in 0..n {
                let mut stream = sampler.pixel_sample(3, 30, s);
                stream.seek(d);
                hit[(stream.next_1d() * n as f32) as usize] += 1;
            }
            assert!(hit.iter().all(|&c| c == 1), "m={m} d={d}");
        }
    }
}

#[test]
fn random_values_have_uniform_mean_and_variance() {
    // Mean of N uniforms: σ = 1/sqrt(12N); 5σ bands. Variance 1/12 with σ ≈ sqrt(1/180/N).
    let sampler = Sampler::new(SamplerKind::Random, 1, (16, 16));
    let values: Vec<f64> = (0..4096u32)
        .flat_map(|s| {
            let mut stream = sampler.pixel_sample(s % 16, s / 256, s);
            (0..8)
                .map(move |_| stream.next_1d() as f64)
                .collect::<Vec<_>>()
        })
        .collect();
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    assert!((mean - 0.5).abs() < 5.0 / (12.0 * n).sqrt(), "mean {mean}");
    assert!(
        (var - 1.0 / 12.0).abs() < 5.0 * (1.0 / 180.0 / n).sqrt(),
        "variance {var}"
    );
}

#[test]
fn cosine_hemisphere_from_each_sampler_has_the_right_moments() {
    // E[cos θ] = 2/3, E[cos² θ] = 1/2 under cos θ/π; E[x] = E[y] = 0. With 4096 points the random
    // estimate has σ(z) = sqrt(1/2 − 4/9)/64 ≈ 0.0037; 4σ bands hold for every kind (QMC is tighter).
    for sampler in all_samplers((8, 8), 4096) {
        let (mut m1, mut m2, mut mx) = (0.0f64, 0.0f64, 0.0f64);
        for s in 0..4096 {
            let mut stream = sampler.pixel_sample(2, 3, s);
            stream.seek(dimensions::bounce(0) + dimensions::BSDF_DIRECTION);
            let w = warp::square_to_cosine_hemisphere(stream.next_2d());
            m1 += w.z as f64;
            m2 += (w.z * w.z) as f64;
            mx += w.x as f64;
        }
        let (m1, m2, mx) = (m1 / 4096.0, m2 / 4096.0, mx / 4096.0);
        let tol = 4.0 * 0.0037;
        assert!(
            (m1 - 2.0 / 3.0).abs() < tol,
            "{:?}: E[z] {m1}",
            sampler.kind()
        );
        assert!((m2 - 0.5).abs() < tol, "{:?}: E[z²] {m2}", sampler.kind());
        assert!(mx.abs() < 2.0 * tol, "{:?}: E[x] {mx}", sampler.kind());
    }
}

#[test]
fn stream_stays_small() {
    assert!(std::mem::size_of::<SampleStream>() <= 48);
}

#[test]
#[ignore = "timing: prints ns per value for each kind (no assertion)"]
fn print_ns_per_value() {
    use std::time::Instant;
    for sampler in all_samplers((1920, 1080), 64) {
        let start = Instant::now();
        let mut acc = 0.0f32;
        let paths = 200_000u32;
        for p in 0..paths {
            let mut stream = sampler.pixel_sample(p % 1920, (p / 1920) % 1080, p % 64);
            for _ in 0..40 {
                acc += stream.next_1d();
            }
        }
        let per_value = start.elapsed().as_nanos() as f64 / (paths as f64 * 40.0);
        let start = Instant::now();
        for p in 0..paths {
            let mut stream = sampler.light_path(p as u64);
            for _ in 0..40 {
                acc += stream.next_1d();
            }
        }
        let light = start.elapsed().as_nanos() as f64 / (paths as f64 * 40.0);
        println!(
            "{:>8}: {per_value:.1} ns/value (pixel streams, 40 dims incl. stream setup), {light:.1} ns/value (light paths)  [{acc:.0}]",
            sampler.kind().name()
        );
    }
}

#[test]
fn net_check_rejects_pseudo_random_points() {
    // Guards the net tests against a checker that accepts anything.
    let sampler = Sampler::new(SamplerKind::Random, 1, (8, 8));
    let points: Vec<(u32, u32)> = (0..256)
        .map(|s| {
            let u = sampler.pixel_sample(0, 0, s).next_2d();
            (fixed(u.x), fixed(u.y))
        })
        .collect();
    assert!(!is_base2_net(&points, 8));
}

/// FNV-1a (64-bit) over the bits of many values of `sampler`: pixel streams at extreme and
/// ordinary pixels and indices, every dimension up to 320 (true and padded Sobol' dimensions,
/// Halton primes, hashed dimensions), seeks backwards and forwards, and light paths.
fn value_digest(sampler: Sampler) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |v: f32| {
        for byte in v.to_bits().to_le_bytes() {
            h = (h ^ byte as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    let pixels = [(0u32, 0u32), (1, 0), (17, 33), (1919, 1079), (u32::MAX, 5)];
    let indices = [
        0u32,
        1,
        2,
        3,
        5,
        17,
        255,
        256,
        65_535,
        65_536,
        1 << 31,
        u32::MAX,
    ];
    for &(x, y) in &pixels {
        for &s in &indices {
            let mut stream = sampler.pixel_sample(x, y, s);
            for _ in 0..320 {
                eat(stream.next_1d());
            }
            for d in [57u32, 3, 58, 200, 0, 61, 1] {
                stream.seek(d);
                eat(stream.next_1d());
            }
        }
    }
    for p in [0u64, 1, 2, 977, 65_536, (1 << 32) - 1, 1 << 32, u64::MAX] {
        let mut stream = sampler.light_path(p);
        for _ in 0..100 {
            eat(stream.next_1d());
        }
    }
    h
}

#[test]
fn values_are_bitwise_those_of_the_reference_implementation() {
    // Digests of the implementation before the speed work of issue 11 (commit f5e21eb): any
    // optimisation of the generators must leave every value bitwise unchanged (images, resumes
    // and merged films depend on it).
    let expected: [(SamplerKind, u64); 5] = [
        (SamplerKind::Random, 0xac3bafac5477733c),
        (SamplerKind::Jittered, 0xad4eb79e7f22502f),
        (SamplerKind::Halton, 0x09a718820ec9ed9e),
        (SamplerKind::Sobol, 0xd1edd5cf9d8591b4),
        (SamplerKind::Lattice, 0xe98032103b800347),
    ];
    let mut got = Vec::new();
    for &(kind, _) in &expected {
        let a = value_digest(Sampler::new(kind, 0, (1920, 1080)).with_samples_per_pixel(16));
        let b = value_digest(Sampler::new(kind, 0x5eed, (64, 48)));
        got.push((kind, a ^ b.rotate_left(17)));
    }
    for (e, g) in expected.iter().zip(&got) {
        assert_eq!(e.1, g.1, "{:?} values changed: digest {:#018x}", e.0, g.1);
    }
}
