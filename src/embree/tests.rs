//! Tests of the Embree wrapper against small hand-made scenes.
use super::*;
use rayon::prelude::*;

/// SplitMix64: a fixed-seed stream of uniform numbers for reproducible random rays.
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn in_box(&mut self, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(self.next_f32(), self.next_f32(), self.next_f32()) * (hi - lo) + Vec3::splat(lo)
    }
}

fn device() -> Device {
    Device::new(Some(2)).expect("Embree device")
}

/// Triangle v0 = (0,0,3), v1 = (1,0,3), v2 = (0,1,3) in the plane z = 3.
fn one_triangle() -> Accel {
    let mut b = SceneBuilder::new(&device()).unwrap();
    let id = b
        .add_triangles(
            &[
                Vec3::new(0.0, 0.0, 3.0),
                Vec3::new(1.0, 0.0, 3.0),
                Vec3::new(0.0, 1.0, 3.0),
            ],
            &[[0, 1, 2]],
        )
        .unwrap();
    assert_eq!(id, 0);
    b.commit(BuildOptions::default()).unwrap()
}

/// A closed unit cube [0,1]^3 as 12 triangles, plus a smaller cube inside, as two meshes.
fn small_mesh() -> Accel {
    small_mesh_with(BuildOptions::default())
}

fn small_mesh_with(options: BuildOptions) -> Accel {
    let cube = |lo: f32, hi: f32| {
        let p: Vec<Vec3> = (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { lo } else { hi },
                    if i & 2 == 0 { lo } else { hi },
                    if i & 4 == 0 { lo } else { hi },
                )
            })
            .collect();
        let quads = [
            [0, 1, 3, 2],
            [4, 6, 7, 5],
            [0, 4, 5, 1],
            [2, 3, 7, 6],
            [0, 2, 6, 4],
            [1, 5, 7, 3],
        ];
        let t: Vec<[u32; 3]> = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        (p, t)
    };
    let mut b = SceneBuilder::new(&device()).unwrap();
    let (p, t) = cube(0.0, 1.0);
    b.add_triangles(&p, &t).unwrap();
    let (p, t) = cube(0.3, 0.6);
    b.add_triangles(&p, &t).unwrap();
    b.commit(options).unwrap()
}

fn random_rays(n: usize, seed: u64) -> Vec<Ray> {
    let mut rng = SplitMix(seed);
    (0..n)
        .map(|_| {
            let o = rng.in_box(0.02, 0.98);
            let d = rng.in_box(-1.0, 1.0);
            let t_max = if rng.next_f32() < 0.5 {
                f32::INFINITY
            } else {
                0.5
            };
            Ray {
                origin: o,
                dir: d,
                t_min: 0.0,
                t_max,
            }
        })
        .collect()
}

#[test]
fn ray_through_triangle_hits_at_its_distance() {
    let accel = one_triangle();
    let hit = accel
        .intersect(&Ray::new(Vec3::new(0.25, 0.25, 0.0), Vec3::Z))
        .expect("hit");
    // Embree reports 2.9999998 for a plane at 3: a few ulps of rounding.
    assert!((hit.t - 3.0).abs() < 1e-5, "t = {}", hit.t);
    assert_eq!((hit.geom_id, hit.prim_id), (0, 0));
}

#[test]
fn ray_beside_triangle_misses() {
    let accel = one_triangle();
    assert!(accel
        .intersect(&Ray::new(Vec3::new(0.75, 0.75, 0.0), Vec3::Z))
        .is_none());
    assert!(accel
        .intersect(&Ray::new(Vec3::new(0.25, 0.25, 0.0), -Vec3::Z))
        .is_none());
}

#[test]
fn segment_range_is_respected() {
    let accel = one_triangle();
    let o = Vec3::new(0.25, 0.25, 0.0);
    let with = |t_min: f32, t_max: f32| Ray {
        origin: o,
        dir: Vec3::Z * 2.0,
        t_min,
        t_max,
    };
    // dir has length 2: the plane is at t = 1.5.
    assert!(accel.intersect(&with(0.0, 1.4)).is_none());
    assert!(accel.intersect(&with(1.6, f32::INFINITY)).is_none());
    let hit = accel.intersect(&with(1.4, 1.6)).expect("hit inside range");
    assert!((hit.t - 1.5).abs() < 1e-5);
    assert!(!accel.occluded(&with(0.0, 1.4)));
    assert!(accel.occluded(&with(1.4, 1.6)));
}

#[test]
fn barycentrics_and_geometric_normal_match_the_triangle() {
    let accel = one_triangle();
    let (u, v) = (0.2f32, 0.3f32);
    // p = (1-u-v)·v0 + u·v1 + v·v2 = (u, v, 3).
    let hit = accel
        .intersect(&Ray::new(Vec3::new(u, v, 0.0), Vec3::Z))
        .expect("hit");
    assert!(
        (hit.u - u).abs() < 1e-6 && (hit.v - v).abs() < 1e-6,
        "{hit:?}"
    );
    // (v1 - v0) × (v2 - v0) = x × y = +z, length 2·area = 1.
    assert!((hit.ng - Vec3::Z).length() < 1e-6, "ng = {}", hit.ng);
}

#[test]
fn occluded_agrees_with_intersect() {
    let accel = one_triangle();
    assert!(accel.occluded(&Ray::new(Vec3::new(0.25, 0.25, 0.0), Vec3::Z)));
    assert!(!accel.occluded(&Ray::new(Vec3::new(0.75, 0.75, 0.0), Vec3::Z)));
}

#[test]
fn untraceable_rays_are_recognised() {
    let ok = Ray::new(Vec3::ZERO, Vec3::Z);
    assert!(is_traceable(&ok));
    let bad = [
        Ray::new(Vec3::ZERO, Vec3::ZERO),
        Ray::new(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Z),
        Ray::new(Vec3::ZERO, Vec3::new(0.0, f32::INFINITY, 1.0)),
        Ray {
            t_min: 2.0,
            t_max: 1.0,
            ..ok
        },
        Ray { t_min: -1.0, ..ok },
        Ray {
            t_max: f32::NAN,
            ..ok
        },
    ];
    for r in &bad {
        assert!(!is_traceable(r), "{r:?}");
    }
}

/// In release builds (no debug assertions) an untraceable ray must come back as a miss.
#[cfg(not(debug_assertions))]
#[test]
fn untraceable_rays_miss_in_every_query() {
    let accel = one_triangle();
    let bad = [
        Ray::new(Vec3::new(0.25, 0.25, 0.0), Vec3::ZERO),
        Ray {
            t_min: 5.0,
            t_max: 1.0,
            ..Ray::new(Vec3::new(0.25, 0.25, 0.0), Vec3::Z)
        },
    ];
    for r in &bad {
        assert!(accel.intersect(r).is_none());
        assert!(!accel.occluded(r));
    }
    let mut hits = [None; 2];
    let mut occ = [true; 2];
    accel.intersect_batch(&bad, &mut hits);
    accel.occluded_batch(&bad, &mut occ);
    assert_eq!(hits, [None, None]);
    assert_eq!(occ, [false, false]);
}

#[test]
fn batches_equal_single_rays() {
    let accel = small_mesh();
    // 3001: not a multiple of 8 or of the chunk size, so partial packets are exercised.
    let rays = random_rays(3001, 7);
    let mut hits = vec![None; rays.len()];
    let mut occ = vec![false; rays.len()];
    accel.intersect_batch(&rays, &mut hits);
    accel.occluded_batch(&rays, &mut occ);
    let mut n_hits = 0;
    for (i, r) in rays.iter().enumerate() {
        let single = accel.intersect(r);
        // Packet and single-ray kernels may round differently in the last bits.
        match (single, hits[i]) {
            (None, None) => {}
            (Some(a), Some(b)) => {
                n_hits += 1;
                assert_eq!((a.geom_id, a.prim_id), (b.geom_id, b.prim_id), "ray {i}");
                assert!((a.t - b.t).abs() <= 1e-5 * a.t.max(1.0), "ray {i}");
            }
            (a, b) => panic!("ray {i}: single {a:?} batch {b:?}"),
        }
        assert_eq!(accel.occluded(r), occ[i], "ray {i}");
        assert_eq!(occ[i], single.is_some(), "ray {i}");
    }
    // Both outcomes occur, so the comparison checks something.
    assert!(n_hits > 100 && n_hits < rays.len());
}

/// The 16-wide packets ([`Packet16`]) answer as single rays, with either coherence hint,
/// untraceable and unused lanes as misses that are not occluded; a packet reused for the next
/// rays keeps nothing of the last. Hits must be the same triangles at t within 1e-5; how many
/// are bitwise the single-ray kernel's is printed (the path tracer's wavefront test relies on
/// all of them being so).
#[test]
fn packets_of_16_equal_single_rays() {
    for coherence in [Coherence::Incoherent, Coherence::Coherent] {
        packets_of_16_answer_as_single_rays(coherence);
    }
}

fn packets_of_16_answer_as_single_rays(coherence: Coherence) {
    let accel = small_mesh();
    let mut rays = random_rays(16 * 150, 13);
    // And rays as a camera traces them, the packets the coherence hint is for: from one eye
    // outside the cubes through a 48 × 30 grid of pixels, rows of 16 neighbours.
    let eye = Vec3::new(0.5, 0.45, -1.5);
    rays.extend((0..48 * 30).map(|i| {
        let (x, y) = ((i % 48) as f32 / 48.0 - 0.5, (i / 48) as f32 / 30.0 - 0.5);
        Ray::new(eye, Vec3::new(x, y, 1.2))
    }));
    // Untraceable rays at a few lanes (release builds: debug builds assert against them).
    if cfg!(not(debug_assertions)) {
        for i in (5..rays.len()).step_by(37) {
            rays[i].dir = Vec3::ZERO;
        }
    }
    let mut packet = Packet16::new();
    let (mut n_hits, mut bitwise) = (0, 0);
    for (c, chunk) in rays.chunks(16).enumerate() {
        // The last lanes of every third packet left inactive.
        let used = if c % 3 == 2 { 11 } else { 16 };
        packet.load(&chunk[..used]);
        accel.intersect16(&mut packet, coherence);
        for (lane, r) in chunk.iter().enumerate() {
            let single = if lane < used {
                accel.intersect(r)
            } else {
                None
            };
            match (single, packet.hit(lane)) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    n_hits += 1;
                    bitwise += usize::from(a == b);
                    assert_eq!((a.geom_id, a.prim_id), (b.geom_id, b.prim_id), "ray {lane}");
                    assert!((a.t - b.t).abs() <= 1e-5 * a.t.max(1.0), "ray {lane}");
                }
                (a, b) => panic!("packet {c} lane {lane}: single {a:?} packet {b:?}"),
            }
        }
        packet.load(&chunk[..used]);
        accel.occluded16(&mut packet);
        for (lane, r) in chunk.iter().enumerate() {
            let single = lane < used && accel.occluded(r);
            assert_eq!(packet.occluded(lane), single, "packet {c} lane {lane}");
        }
    }
    assert!(n_hits > 300 && n_hits < rays.len(), "{n_hits}");
    eprintln!("{coherence:?}: {bitwise} of {n_hits} hits bitwise the single-ray kernel's");
}

#[test]
fn rayon_queries_equal_serial_queries() {
    let accel = small_mesh();
    let rays = random_rays(4000, 11);
    let serial: Vec<Option<Hit>> = rays.iter().map(|r| accel.intersect(r)).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let parallel: Vec<Option<Hit>> =
        pool.install(|| rays.par_iter().map(|r| accel.intersect(r)).collect());
    assert_eq!(serial, parallel);
    let serial_occ: Vec<bool> = rays.iter().map(|r| accel.occluded(r)).collect();
    let parallel_occ: Vec<bool> =
        pool.install(|| rays.par_iter().map(|r| accel.occluded(r)).collect());
    assert_eq!(serial_occ, parallel_occ);
}

#[test]
fn invalid_device_config_is_an_error() {
    match Device::with_config("threads=abc") {
        Err(Error::Embree(msg)) => assert!(msg.contains("RTC_ERROR"), "{msg}"),
        other => panic!("expected an Embree error, got {other:?}"),
    }
    assert!(Device::with_config("threads=1\0").is_err());
    assert!(Device::new(Some(0)).is_err());
}

#[test]
fn device_properties_match_debian_build() {
    let p = device().properties();
    assert_eq!(p.version_major(), p.header_major);
    assert!(p.ray_mask_supported);
    assert!(!p.backface_culling);
    assert!(p.filter_function);
    assert!(!p.ignore_invalid_rays);
    assert_eq!(p.tasking_system, TaskingSystem::Tbb);
}

#[test]
fn bad_geometry_is_rejected_with_a_reason() {
    let mut b = SceneBuilder::new(&device()).unwrap();
    let tri = [[0u32, 1, 2]];
    let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let expect_scene_error = |r: Result<u32>, needle: &str| match r {
        Err(Error::Scene(msg)) => assert!(msg.contains(needle), "{msg}"),
        other => panic!("expected a scene error with {needle:?}, got {other:?}"),
    };
    expect_scene_error(
        b.add_triangles(&[Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Y], &tri),
        "vertex 1",
    );
    expect_scene_error(
        b.add_triangles(&[Vec3::ZERO, Vec3::X, Vec3::new(0.0, 2e18, 0.0)], &tri),
        "vertex 2",
    );
    expect_scene_error(b.add_triangles(&p, &[[0, 1, 3]]), "triangle 0");
    expect_scene_error(b.add_triangles(&p, &[]), "no triangles");
    // The builder is still usable after rejected meshes.
    assert_eq!(b.add_triangles(&p, &tri).unwrap(), 0);
    assert_eq!(b.geometry_count(), 1);
    assert!(b.commit(BuildOptions::default()).is_ok());
}

#[test]
fn every_build_option_gives_the_same_answers() {
    let rays = random_rays(2000, 3);
    let reference: Vec<Option<Hit>> = {
        let a = small_mesh_with(BuildOptions::default());
        rays.iter().map(|r| a.intersect(r)).collect()
    };
    for robust in [false, true] {
        for quality in [BuildQuality::Low, BuildQuality::Medium, BuildQuality::High] {
            let a = small_mesh_with(BuildOptions { robust, quality });
            for (r, want) in rays.iter().zip(&reference) {
                let got = a.intersect(r);
                // Random rays almost never graze an edge, where robust and fast kernels may
                // legitimately disagree; elsewhere the same triangle must be found.
                assert_eq!(
                    got.map(|h| (h.geom_id, h.prim_id)),
                    want.map(|h| (h.geom_id, h.prim_id)),
                    "robust {robust} quality {quality:?} ray {r:?}"
                );
            }
        }
    }
}

#[test]
fn raw_c_baseline_counts_the_wrappers_hits() {
    use super::baseline::{RawQuery, RawRays};
    let accel = small_mesh();
    // 3001 rays in tasks of 1000: a partial last task and a partial last packet.
    let rays = random_rays(3001, 13);
    let hits = rays.iter().filter(|r| accel.intersect(r).is_some()).count() as u64;
    let occluded = rays.iter().filter(|r| accel.occluded(r)).count() as u64;
    let raw = RawRays::new(&rays).unwrap();
    assert_eq!(raw.len(), rays.len());
    for (query, expected) in [
        (RawQuery::Intersect1, hits),
        (RawQuery::Occluded1, occluded),
        (RawQuery::Intersect8, hits),
        (RawQuery::Occluded8, occluded),
    ] {
        for (threads, coherence) in [
            (1, Coherence::Incoherent),
            (2, Coherence::Incoherent),
            (1, Coherence::Coherent),
        ] {
            let run = accel
                .trace_raw_c(&raw, 3, 1000, (query, coherence), threads)
                .unwrap();
            assert_eq!(
                run.hits,
                3 * expected,
                "{query:?}, {coherence:?}, {threads} threads"
            );
            assert!(run.wall_seconds >= 0.0 && run.cpu_seconds >= 0.0);
        }
    }
    assert!(hits > 100 && hits < rays.len() as u64);
}

#[test]
fn raw_c_baseline_rejects_what_it_cannot_trace() {
    use super::baseline::{RawQuery, RawRays};
    let accel = small_mesh();
    let bad = Ray {
        origin: Vec3::ZERO,
        dir: Vec3::ZERO,
        t_min: 0.0,
        t_max: 1.0,
    };
    assert!(RawRays::new(&[bad]).is_err());
    let raw = RawRays::new(&random_rays(10, 1)).unwrap();
    assert!(accel
        .trace_raw_c(&raw, 1, 0, (RawQuery::Occluded1, Coherence::Incoherent), 1)
        .is_err());
    assert!(accel
        .trace_raw_c(&raw, 1, 4, (RawQuery::Occluded1, Coherence::Incoherent), 0)
        .is_err());
    let empty = RawRays::new(&[]).unwrap();
    assert!(accel
        .trace_raw_c(
            &empty,
            1,
            4,
            (RawQuery::Occluded1, Coherence::Incoherent),
            1
        )
        .is_err());
}

#[test]
fn untraceable_lanes_do_not_disturb_their_packet() {
    let accel = one_triangle();
    let good = Ray::new(Vec3::new(0.25, 0.25, 0.0), Vec3::Z);
    let bad = [
        Ray::new(Vec3::new(f32::NAN, 0.25, 0.0), Vec3::Z),
        Ray::new(
            Vec3::new(0.25, 0.25, 0.0),
            Vec3::new(0.0, f32::INFINITY, 1.0),
        ),
        Ray {
            t_min: -1.0,
            ..good
        },
    ];
    // 13 rays: a full packet and a partial one, bad rays at lanes 1, 4, 7 and 10.
    let rays: Vec<Ray> = (0..13)
        .map(|i| if i % 3 == 1 { bad[i / 3 % 3] } else { good })
        .collect();
    let mut hits = vec![None; rays.len()];
    let mut occ = vec![false; rays.len()];
    accel.intersect_batch(&rays, &mut hits);
    accel.occluded_batch(&rays, &mut occ);
    for (i, (h, o)) in hits.iter().zip(&occ).enumerate() {
        let traceable = i % 3 != 1;
        assert_eq!(h.is_some(), traceable, "ray {i}");
        assert_eq!(*o, traceable, "ray {i}");
        if let Some(h) = h {
            assert!((h.t - 3.0).abs() < 1e-5, "ray {i}: t = {}", h.t);
        }
    }
}

#[test]
fn segment_packets_answer_as_single_segments() {
    let accel = small_mesh();
    let mut rng = SplitMix(23);
    let mut segments = SegmentPackets::default();
    // Two uses of the same buffers, the second shorter and not a multiple of 8, so stale
    // packets and a partial last packet are both exercised; one untraceable segment per use
    // (zero length) must be an inactive lane, answered as not occluded.
    for n in [1003usize, 37] {
        let ends: Vec<(Vec3, Vec3)> = (0..n)
            .map(|i| {
                let o = rng.in_box(-3.0, 3.0);
                (o, if i == 5 { o } else { rng.in_box(-3.0, 3.0) })
            })
            .collect();
        segments.clear();
        for &(o, e) in &ends {
            segments.push(o, e);
        }
        assert_eq!(segments.len(), n);
        for (i, &(o, e)) in ends.iter().enumerate() {
            let ray = segments.ray(i);
            assert_eq!(ray.is_none(), i == 5, "segment {i} of {n}");
            assert!(
                ray.is_none_or(|r| r == Ray::segment(o, e)),
                "segment {i} of {n}"
            );
        }
        accel.occlude_segments(&mut segments);
        let mut blocked = 0;
        for (i, &(o, e)) in ends.iter().enumerate() {
            let single = accel.occluded(&Ray::segment(o, e));
            assert_eq!(segments.occluded(i), single, "segment {i} of {n}");
            blocked += single as usize;
        }
        // Both answers occur, so the comparison checks something.
        assert!(blocked > 0 && blocked < n, "{blocked} of {n} blocked");
    }
}
