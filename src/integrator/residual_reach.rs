//! Where a residual ray cannot find anything: a grid over the scene that tells, for a receiver y
//! and the side n its rays leave from, whether some surface within the residual range lies in
//! front of y's tangent plane.
//!
//! A residual ray from y in direction ω is t_max = √(|ω·n_s| / b) long
//! ([`super::instant_radiosity::residual_range`], n_s the shading normal) and, for the
//! connectable lobes that trace it, leaves into the open half-space {p : (p − y)·n > 0} (n the
//! geometric normal on the side it leaves) from an origin offset along n. A point p = y + tω it
//! can reach has t ≤ t_max, that is  ‖p − y‖³ ≤ r² |(p − y)·n_s|  with r = √(1/b): two lobes,
//! along ±n_s, each reaching r along the normal but only 0.62 r sideways. Each lobe lies in a
//! ball of radius R = √2 h r about y ± h r n_s, h = 27^(−1/4): for p in the lobe along n_s, with
//! z = (p − y)·n_s ≥ t³/r²,  ‖p − c‖² = t² − 2hrz + h²r² ≤ t² − 2h t³/r + h²r², whose maximum over
//! t is r²/(27h²) + h²r² = 2h²r² exactly when h⁴ = 1/27 (the smallest such ball). So a triangle
//! is out of reach when it lies on or behind the plane (max over its vertices of (v − y)·n ≤ 0),
//! or when its bounding box misses the lobe balls on the front side (on a flat-shaded triangle,
//! the only kind answered here, n_s = ±n and that is one ball). A grid lists for each cell the triangles whose bounding box comes within
//! r of it; when each listed triangle is out of reach, every residual ray from y misses, and the
//! residual estimate max{G − b, 0}/G · … is exactly 0 there: such rays are not traced, and the
//! image is bitwise the same (tested).
//!
//! The answer is precomputed, so a query is one bit: each flat-shaded triangle gets a raster over
//! its barycentric parallelogram of texels about r/8 across, with two bits per texel (one per
//! side), set when every receiver in the texel misses everything (the lobe balls grown by the
//! texel's circumradius, against the triangles the cells around the texel list). Asking the
//! cells at each receiver cost about 300 instructions, as much as it saved (callgrind, Cornell
//! box 128²); the raster's query is a bit lookup. Triangles with vertex normals (n_s varying
//! across them) get no raster: their rays are traced.
//!
//! Why: residual rays are one closest-hit query per receiver, 26 % of the instructions of a
//! Cornell box render (docs/performance.md, "Tenth round"), and most of them leave the middle of
//! a wall, where only the wall itself lies within reach. Where the answer is not cheap (a cell
//! near more than [`MAX_LISTED`] triangles, a build over its budgets: meshes of more than 2¹⁸
//! triangles, or a bound so small that r spans the scene) the answer is "may hit" and the ray
//! is traced.
//!
//! "On the plane" allows a tolerance δ = 8 ε × the scene's largest coordinate (about 10⁻⁶ of its
//! size), for the rounding of y (interpolated on its triangle) and of the dot products, so a
//! triangle that rises less than δ in front of y's plane counts as on it: rays that would graze
//! into coincident, z-fighting geometry that close are left out. Everywhere else the answer is
//! exact.

use glam::{UVec3, Vec2, Vec3};

/// Triangles a cell may list; a cell near more is "may hit".
pub const MAX_LISTED: usize = 16;
/// Cells per axis at most.
const MAX_CELLS_PER_AXIS: f32 = 32.0;
/// Cell-triangle insertions the build may make; beyond, no grid.
const MAX_INSERTIONS: u64 = 1 << 23;
/// Triangles at most (each covers at least one cell and one texel; beyond, the build's memory
/// and time are not worth it: no answers).
const MAX_TRIANGLES: usize = 1 << 18;
/// Texel-triangle tests the build may make, estimated as texels × [`MAX_LISTED`], and texels per
/// raster edge at most.
const MAX_TESTS: u64 = 1 << 23;
const MAX_TEXELS_PER_EDGE: f32 = 64.0;
/// Texels per range r along a triangle edge. At 16 the Cornell box 256² leaves out 0.84 M of
/// 2.02 M residual rays instead of 0.78 M, but the build's 122 M instructions (against 32 M)
/// outweigh that on a 128², 8-pass render (callgrind 2 027.8 M against 1 930.6 M in all).
const TEXELS_PER_RANGE: f32 = 8.0;
/// A cell's count when it is near more than [`MAX_LISTED`] triangles.
const DENSE: u32 = u32::MAX;
/// h = 27^(−1/4): the lobe ball's centre, in units of r along the shading normal (its radius is
/// √2 h), rounded up.
const LOBE_CENTRE: f32 = 0.438_691_4;

/// The precomputed answers (see the module documentation).
#[derive(Clone, Debug)]
pub struct ResidualReach {
    /// Per triangle, its raster (none: always trace).
    rasters: Vec<Option<Raster>>,
    /// Two bits per texel, raster after raster.
    bits: Vec<u64>,
}

/// The texels of one triangle: texel (i, j) holds the points p0 + u e1 + v e2 with
/// ⌊u T⌋ = i, ⌊v T⌋ = j.
#[derive(Clone, Copy, Debug)]
struct Raster {
    p0: Vec3,
    /// The dual basis of (e1, e2) in the triangle's plane: u = (p − p0)·a1, v = (p − p0)·a2.
    a1: Vec3,
    a2: Vec3,
    /// T, texels per edge.
    texels: u32,
    /// The first bit.
    offset: u64,
}

impl Raster {
    /// The texel of barycentric coordinates `uv`, clamped to the raster.
    #[inline]
    fn texel(&self, uv: Vec2) -> u32 {
        let t = self.texels as f32;
        let last = self.texels - 1;
        let (i, j) = ((uv.x * t) as u32, (uv.y * t) as u32);
        i.min(last) + j.min(last) * self.texels
    }
}

/// Which triangles lie near each cell of a uniform grid: within the range of some point of it.
struct Cells {
    lo: Vec3,
    inverse_cell: f32,
    dims: UVec3,
    /// Per cell, the start in `listed` and the count (or [`DENSE`]).
    cells: Vec<(u32, u32)>,
    listed: Vec<u32>,
}

impl Cells {
    fn new(boxes: &[(Vec3, Vec3)], lo: Vec3, extent: Vec3, range: f32) -> Option<Self> {
        // Cells of r/2, fewer where the scene is many ranges across.
        let cell = (range / 2.0)
            .max(extent.max_element() / MAX_CELLS_PER_AXIS)
            .max(f32::MIN_POSITIVE);
        let inverse_cell = 1.0 / cell;
        let dims = (extent * inverse_cell).floor().as_uvec3() + UVec3::ONE;
        let mut grid = Cells {
            lo,
            inverse_cell,
            dims,
            cells: Vec::new(),
            listed: Vec::new(),
        };
        let grown = |&(a, b): &(Vec3, Vec3)| (a - Vec3::splat(range), b + Vec3::splat(range));
        let insertions: u64 = boxes.iter().map(|b| grid.count(grown(b))).sum();
        if insertions > MAX_INSERTIONS {
            return None;
        }
        let mut counts = vec![0u32; (dims.x * dims.y * dims.z) as usize];
        for b in boxes {
            grid.for_cells(grown(b), |c| counts[c] = counts[c].saturating_add(1));
        }
        let mut start = 0u32;
        for &n in &counts {
            if n as usize > MAX_LISTED {
                grid.cells.push((start, DENSE));
            } else {
                grid.cells.push((start, 0));
                start += n;
            }
        }
        let mut listed = vec![0u32; start as usize];
        let mut cells = std::mem::take(&mut grid.cells);
        for (t, b) in boxes.iter().enumerate() {
            grid.for_cells(grown(b), |c| {
                let (s, n) = &mut cells[c];
                if *n != DENSE {
                    listed[(*s + *n) as usize] = t as u32;
                    *n += 1;
                }
            });
        }
        grid.cells = cells;
        grid.listed = listed;
        Some(grid)
    }

    fn cell_of(&self, p: Vec3) -> UVec3 {
        ((p - self.lo) * self.inverse_cell)
            .floor()
            .max(Vec3::ZERO)
            .as_uvec3()
            .min(self.dims - UVec3::ONE)
    }

    fn count(&self, (a, b): (Vec3, Vec3)) -> u64 {
        let n = (self.cell_of(b) - self.cell_of(a) + UVec3::ONE).as_u64vec3();
        n.x * n.y * n.z
    }

    fn for_cells(&self, (a, b): (Vec3, Vec3), mut f: impl FnMut(usize)) {
        let (a, b) = (self.cell_of(a), self.cell_of(b));
        for z in a.z..=b.z {
            for y in a.y..=b.y {
                for x in a.x..=b.x {
                    f(((z * self.dims.y + y) * self.dims.x + x) as usize);
                }
            }
        }
    }

    /// The triangles listed by the cells that box (a, b) overlaps, appended to `out` (sorted,
    /// without repeats); false when one of them lists too many.
    fn near(&self, bounds: (Vec3, Vec3), out: &mut Vec<u32>) -> bool {
        out.clear();
        let mut dense = false;
        self.for_cells(bounds, |c| {
            let (s, n) = self.cells[c];
            if n == DENSE {
                dense = true;
            } else {
                out.extend_from_slice(&self.listed[s as usize..(s + n) as usize]);
            }
        });
        out.sort_unstable();
        out.dedup();
        !dense
    }
}

impl ResidualReach {
    /// The answers for triangles `triangles` over `positions` (vertex normals `normals`, if any)
    /// and residual range `range` (r = √(1/b)); `None` where they would not pay (see the module
    /// documentation).
    pub fn new(
        positions: &[Vec3],
        normals: Option<&[Vec3]>,
        triangles: &[[u32; 3]],
        range: f32,
    ) -> Option<Self> {
        if triangles.len() > MAX_TRIANGLES {
            return None;
        }
        let vertices: Vec<[Vec3; 3]> = triangles
            .iter()
            .map(|t| t.map(|i| positions.get(i as usize).copied().unwrap_or(Vec3::NAN)))
            .collect();
        let (lo, hi) = vertices.iter().flatten().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let extent = hi - lo;
        if !(range > 0.0 && range.is_finite())
            || !extent.is_finite()
            || range >= extent.length()
            || vertices.iter().flatten().any(|p| !p.is_finite())
        {
            return None;
        }
        let boxes: Vec<(Vec3, Vec3)> = vertices
            .iter()
            .map(|v| (v[0].min(v[1]).min(v[2]), v[0].max(v[1]).max(v[2])))
            .collect();
        let cells = Cells::new(&boxes, lo, extent, range)?;
        let tolerance = lo.abs().max(hi.abs()).max_element() * f32::EPSILON * 8.0;
        let lobe_offset = LOBE_CENTRE * range;
        let lobe_radius = (2.0f32).sqrt() * LOBE_CENTRE * range * (1.0 + 1e-5);

        // The rasters' layout first, so the build's cost is known before it starts.
        let mut rasters: Vec<Option<Raster>> = Vec::with_capacity(vertices.len());
        // Geometric normals, normalize((p1 − p0) × (p2 − p0)) as the scene's (so "front" is the
        // side the scene's hits call front).
        let mut normals_g = Vec::with_capacity(vertices.len());
        let mut bits = 0u64;
        let mut tests = 0u64;
        for (t, v) in vertices.iter().enumerate() {
            let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
            let ng = e1.cross(e2).normalize_or_zero();
            normals_g.push(ng);
            let flat = match normals {
                None => true,
                Some(n) => triangles[t]
                    .iter()
                    .all(|&i| n.get(i as usize).is_some_and(|n| n.dot(ng) >= 1.0 - 1e-6)),
            };
            let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
            let det = d11 * d22 - d12 * d12;
            if !flat || ng == Vec3::ZERO || !(det > 0.0) || !det.is_finite() {
                rasters.push(None);
                continue;
            }
            let edge = e1.length().max(e2.length());
            let texels = (edge / range * TEXELS_PER_RANGE)
                .ceil()
                .clamp(1.0, MAX_TEXELS_PER_EDGE) as u32;
            rasters.push(Some(Raster {
                p0: v[0],
                a1: (e1 * d22 - e2 * d12) / det,
                a2: (e2 * d11 - e1 * d12) / det,
                texels,
                offset: bits,
            }));
            bits += 2 * (texels * texels) as u64;
            tests += (texels * texels) as u64 * MAX_LISTED as u64;
        }
        if tests > MAX_TESTS {
            return None;
        }
        let mut words = vec![0u64; bits.div_ceil(64) as usize];
        let mut near = Vec::new();
        for (t, raster) in rasters.iter().enumerate() {
            let Some(raster) = raster else { continue };
            let v = &vertices[t];
            let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
            let ng = normals_g[t];
            let n_t = raster.texels;
            let step = 1.0 / n_t as f32;
            // Half the texel's longer diagonal: every point of it is this close to its centre,
            // so the lobe ball of every receiver in it lies in the ball grown by that much.
            let radius = 0.5 * step * (e1 + e2).length().max((e1 - e2).length());
            let reach = (lobe_radius + radius) * (lobe_radius + radius);
            // The texel's bounding box is its centre ± this.
            let half = (e1.abs() + e2.abs()) * (0.5 * step);
            let sides = [ng, -ng].map(|n| (n, v[0].dot(n)));
            for j in 0..n_t {
                for i in 0..n_t {
                    // Texels wholly outside the triangle (u + v > 1 throughout) are never asked.
                    if (i + j) as f32 * step > 1.0 {
                        continue;
                    }
                    let centre =
                        v[0] + e1 * ((i as f32 + 0.5) * step) + e2 * ((j as f32 + 0.5) * step);
                    if !cells.near((centre - half, centre + half), &mut near) {
                        continue;
                    }
                    for (side, &(n, plane)) in sides.iter().enumerate() {
                        let ball = centre + n * lobe_offset;
                        let misses = near.iter().all(|&o| {
                            let w = &vertices[o as usize];
                            let ahead = w[0].dot(n).max(w[1].dot(n)).max(w[2].dot(n)) - plane;
                            let (a, b) = boxes[o as usize];
                            ahead <= tolerance
                                || (a - ball).max(ball - b).max(Vec3::ZERO).length_squared() > reach
                        });
                        if misses {
                            let bit = raster.offset + 2 * (i + j * n_t) as u64 + side as u64;
                            words[(bit / 64) as usize] |= 1 << (bit % 64);
                        }
                    }
                }
            }
        }
        Some(ResidualReach {
            rasters,
            bits: words,
        })
    }

    /// True when no residual ray from `p` on triangle `triangle`, leaving on the side its
    /// geometric normal points to (`front`) or the other, can hit a triangle within its range.
    #[inline]
    pub fn misses_everything(&self, triangle: u32, p: Vec3, front: bool) -> bool {
        let Some(Some(raster)) = self.rasters.get(triangle as usize) else {
            return false;
        };
        let d = p - raster.p0;
        let uv = Vec2::new(d.dot(raster.a1), d.dot(raster.a2)).max(Vec2::ZERO);
        let bit = raster.offset + 2 * raster.texel(uv) as u64 + (!front) as u64;
        self.bits[(bit / 64) as usize] >> (bit % 64) & 1 == 1
    }

    /// Texels (per side) that answer "misses", and all texels of all rasters.
    pub fn missing_texels(&self) -> (u64, u64) {
        let set: u64 = self.bits.iter().map(|w| w.count_ones() as u64).sum();
        let all: u64 = self
            .rasters
            .iter()
            .flatten()
            .map(|r| 2 * (r.texels * r.texels) as u64)
            .sum();
        (set, all)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A floor (two triangles, z = 0, 0..10 square, normal +z) and a wall at x = 10 rising from
    /// it (normal +x, so its −x side faces the floor).
    fn floor_and_wall() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let p = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(10.0, 0.0, 0.0),
            Vec3::new(10.0, 10.0, 0.0),
            Vec3::new(0.0, 10.0, 0.0),
            Vec3::new(10.0, 0.0, 10.0),
            Vec3::new(10.0, 10.0, 10.0),
        ];
        let t = vec![[0, 1, 2], [0, 2, 3], [1, 2, 5], [1, 5, 4]];
        (p, t)
    }

    /// The floor triangle under (x, y).
    fn floor(x: f32, y: f32) -> u32 {
        if x >= y {
            0
        } else {
            1
        }
    }

    #[test]
    fn a_floor_point_far_from_the_wall_misses_and_one_near_it_does_not() {
        let (p, t) = floor_and_wall();
        let reach = ResidualReach::new(&p, None, &t, 1.0).unwrap();
        let at = |x: f32, y: f32, front| {
            reach.misses_everything(floor(x, y), Vec3::new(x, y, 0.0), front)
        };
        assert!(at(2.0, 5.0, true));
        // Within reach of the wall: a ray toward +x can hit it.
        assert!(!at(9.5, 5.0, true));
        // Well within r of it, but sideways the range lobe reaches only 0.62 r.
        assert!(at(8.9, 5.0, true));
        // Nothing lies under the floor.
        assert!(at(9.5, 5.0, false));
        // The wall's side facing the floor (−x) sees it near the corner, its outside nothing.
        let wall = |z: f32, front| reach.misses_everything(2, Vec3::new(10.0, 6.0, z), front);
        assert!(!wall(0.5, false));
        assert!(wall(0.5, true));
        assert!(wall(8.0, false));
    }

    /// The answer "misses" is exact: from receivers where it is given, no ray into the side's
    /// half-space hits a triangle closer than its range r √cos (brute force over directions).
    #[test]
    fn misses_means_no_triangle_within_range_in_front() {
        let (p, t) = floor_and_wall();
        let r = 1.5;
        let reach = ResidualReach::new(&p, None, &t, r).unwrap();
        let brute = |tri: u32, y: Vec3, n: Vec3| {
            let frame = crate::geometry::Frame::from_normal(n);
            for k in 0..64 {
                for l in 1..16 {
                    let phi = k as f32 * std::f32::consts::TAU / 64.0;
                    let cos = l as f32 / 16.0;
                    let sin = (1.0 - cos * cos).sqrt();
                    let d = frame.to_world(Vec3::new(sin * phi.cos(), sin * phi.sin(), cos));
                    let range = r * cos.sqrt();
                    let o = y + n * 1e-4;
                    for other in &t {
                        let [a, b, c] = other.map(|i| p[i as usize]);
                        if let Some(h) = hit(o, d, a, b, c) {
                            assert!(
                                h > range,
                                "{tri} at {y} along {d}: {other:?} at {h} ≤ {range}"
                            );
                        }
                    }
                }
            }
        };
        let mut said_miss = [0; 2];
        for i in 0..40 {
            for j in 0..40 {
                let (u, v) = (0.125 + i as f32 * 0.25, 0.125 + j as f32 * 0.25);
                let y = Vec3::new(u, v, 0.0);
                if reach.misses_everything(floor(u, v), y, true) {
                    said_miss[0] += 1;
                    brute(floor(u, v), y, Vec3::Z);
                }
                let w = Vec3::new(10.0, u, v);
                let tri = if v <= u { 2 } else { 3 };
                if reach.misses_everything(tri, w, false) {
                    said_miss[1] += 1;
                    brute(tri, w, -Vec3::X);
                }
            }
        }
        // The floor farther than about 0.62 r from the wall, the wall higher than that above it.
        assert!(said_miss[0] > 40 * 40 * 3 / 4, "{said_miss:?}");
        assert!(said_miss[1] > 40 * 40 * 3 / 4, "{said_miss:?}");
    }

    /// Möller–Trumbore distance, for the brute-force check.
    fn hit(o: Vec3, d: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Option<f32> {
        let (e1, e2) = (b - a, c - a);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            return None;
        }
        let s = o - a;
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = d.dot(q) / det;
        let t = e2.dot(q) / det;
        (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0).then_some(t)
    }

    #[test]
    fn no_answers_where_they_cannot_pay() {
        let (p, t) = floor_and_wall();
        assert!(
            ResidualReach::new(&p, None, &t, 100.0).is_none(),
            "r spans the scene"
        );
        assert!(ResidualReach::new(&p, None, &t, f32::INFINITY).is_none());
        assert!(ResidualReach::new(&p, None, &t, 0.0).is_none());
        assert!(ResidualReach::new(&p, None, &[], 1.0).is_none());
        let mut bad = p.clone();
        bad[0] = Vec3::NAN;
        assert!(ResidualReach::new(&bad, None, &t, 1.0).is_none());
        // Vertex normals that bend: those triangles are always traced, the flat ones not.
        let mut normals = vec![Vec3::Z; p.len()];
        normals[3] = Vec3::new(0.6, 0.0, 0.8);
        let reach = ResidualReach::new(&p, Some(&normals), &t, 1.0).unwrap();
        assert!(!reach.misses_everything(1, Vec3::new(1.0, 5.0, 0.0), true));
        assert!(reach.misses_everything(0, Vec3::new(5.0, 1.0, 0.0), true));
        assert!(!reach.misses_everything(99, Vec3::ZERO, true));
    }

    #[test]
    fn crowded_cells_always_trace() {
        // 40 small coplanar triangles in one spot: the cells near them list too many.
        let mut p = Vec::new();
        let mut t = Vec::new();
        for i in 0..40u32 {
            let x = i as f32 * 0.01;
            p.extend([
                Vec3::new(x, 0.0, 0.0),
                Vec3::new(x + 0.01, 0.0, 0.0),
                Vec3::new(x, 0.01, 0.0),
            ]);
            t.push([3 * i, 3 * i + 1, 3 * i + 2]);
        }
        p.push(Vec3::new(20.0, 20.0, 0.0));
        t.push([0, 1, p.len() as u32 - 1]);
        let reach = ResidualReach::new(&p, None, &t, 1.0).unwrap();
        assert!(!reach.misses_everything(5, Vec3::new(0.052, 0.002, 0.0), true));
        let (set, all) = reach.missing_texels();
        assert!(set > 0 && set < all, "{set} of {all}");
    }
}
