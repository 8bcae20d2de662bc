//! `lattice`: a rank-1 lattice sequence with a Korobov generator, Cranley–Patterson shifted per
//! pixel; plus the 2-D Fibonacci lattice as a point set.
//!
//! Rank-1 lattice: `x_i = {i·g / n}`, i < n. Lattice sequence (extensible in n = 2^m; Keller,
//! "Myths of Computer Graphics", MCQMC 2004): `x_i = {Φ_2(i)·g}`; its first 2^m points are the
//! lattice `{k·g / 2^m}`, for every m. In 32-bit fixed point `Φ_2(i)·2^32 = rev(i)` and dropping
//! the high word of `rev(i)·g` is the fractional part, so a value costs one multiply.
//!
//! Generator: Korobov, `g = (1, a, a², …) mod 2^32` with [`KOROBOV_MULTIPLIER`]. All components
//! are odd, so every dimension alone is a (0,1)-sequence in base 2 (perfect 1-D stratification).
//! Two consecutive dimensions d, d+1 have generators `a^d·(1, a)`, and since `a^d` is odd (a unit
//! mod 2^m) their 2^m points are exactly the lattice of (1, a): every 2-D pair of the dimension
//! table (film, light position, BSDF direction: consecutive dimensions) gets the same, searched
//! 2-D lattice. The multiplier maximises the worst normalised minimum distance (the max-min-distance
//! criterion of Dammertz, Dammertz & Keller, "Efficient Search for Two-Dimensional Rank-1
//! Lattices with Applications in Graphics") of the (1, a) lattice over all n = 2^4 … 2^20 at once,
//! since a sequence is used at every power of two; [`search_korobov_multiplier`] reproduces the
//! search (odd residues below 2^20, then the upper 12 bits for n up to 2^26; worst ρ = 0.7067 for
//! n ≤ 2^20, 0.7059 for 2^21 … 2^26), and a test checks the
//! merit of the constant. Higher-order projections (non-consecutive dimensions, 3-D) are not
//! optimised.
//!
//! Randomisation: a Cranley–Patterson shift per (pixel, dimension), `x ← {x + Δ}`, added in
//! fixed point. A shifted lattice keeps its structure and its stratification, and the estimator
//! becomes unbiased. Keller–Wächter–Binder (2023) instead hash a random odd generator per pixel;
//! a random generator is an arbitrary (on average poor) lattice, while the shift keeps the
//! searched one. Light paths use the same sequence over the path index with one shift per
//! dimension (from the light seed, and the path index bits above 32).
//!
//! Fibonacci lattice [`FibonacciLattice`]: `n = F_m`, `x_i = (i / F_m, {i·F_{m−1} / F_m})`, the
//! best 2-D lattice for smooth periodic integrands, but not extensible.

use super::hash::{hash_dimension, high32};
use super::{u32_to_unit_f32, ONE_MINUS_EPSILON};
use glam::Vec2;

/// The Korobov multiplier a of the generator `(1, a, a², …) mod 2^32`, from
/// [`search_korobov_multiplier`]. Its (1, a) lattice has a normalised minimum distance of at
/// least [`KOROBOV_MIN_MERIT`] at every n = 2^4 … 2^20.
pub const KOROBOV_MULTIPLIER: u32 = 52_446_739; // 0x0320_4613

/// The worst normalised minimum distance of [`KOROBOV_MULTIPLIER`] over n = 2^4 … 2^20.
pub const KOROBOV_MIN_MERIT: f64 = 0.7066;

/// Normalised minimum distance `ρ = d_min / d_hex` of the 2-D lattice `{(k/n, {k·a/n})}`,
/// n = 2^m, on the unit torus, where `d_hex = sqrt(2 / (√3·n))` is the minimum distance of the
/// densest (hexagonal) packing of n points, so ρ ∈ (0, 1]. `d_min` is the shortest non-zero
/// vector of the lattice `Z(1, a) + Z(0, n)` (scaled by n), found by Lagrange–Gauss reduction.
/// `None` for m outside 1..=31.
pub fn lattice_merit(a: u32, m: u32) -> Option<f64> {
    if !(1..=31).contains(&m) {
        return None;
    }
    let n = 1i64 << m;
    let norm = |v: (i64, i64)| v.0 * v.0 + v.1 * v.1;
    let (mut u, mut v) = ((1i64, (a as i64) & (n - 1)), (0i64, n));
    if norm(u) > norm(v) {
        std::mem::swap(&mut u, &mut v);
    }
    loop {
        let dot = (u.0 as i128 * v.0 as i128 + u.1 as i128 * v.1 as i128) as f64;
        let mu = (dot / norm(u) as f64).round() as i64;
        v = (v.0 - mu * u.0, v.1 - mu * u.1);
        if norm(v) >= norm(u) {
            break;
        }
        std::mem::swap(&mut u, &mut v);
    }
    let d_min = (norm(u) as f64).sqrt() / n as f64;
    let d_hex = (2.0 / (3f64.sqrt() * n as f64)).sqrt();
    Some(d_min / d_hex)
}

/// Worst [`lattice_merit`] of multiplier a over m in `ms`.
fn worst_merit(a: u32, ms: std::ops::RangeInclusive<u32>) -> f64 {
    ms.map(|m| lattice_merit(a, m).unwrap_or(0.0))
        .fold(f64::INFINITY, f64::min)
}

/// The Korobov multiplier search behind [`KOROBOV_MULTIPLIER`]: the odd a < 2^20 maximising the
/// worst merit over m = 4..=20 (only a mod 2^20 matters there), then the upper 12 bits maximising
/// the worst merit over m = 21..=26 with the lower bits fixed. Returns (a, worst merit m ≤ 20,
/// worst merit 21 ≤ m ≤ 26). Takes a few seconds.
pub fn search_korobov_multiplier() -> (u32, f64, f64) {
    let (mut best, mut best_merit) = (1u32, 0.0);
    for a in (1u32..1 << 20).step_by(2) {
        let merit = worst_merit(a, 4..=20);
        if merit > best_merit {
            (best, best_merit) = (a, merit);
        }
    }
    let (mut best_high, mut best_high_merit) = (best, 0.0);
    for high in 0u32..1 << 12 {
        let a = best | (high << 20);
        let merit = worst_merit(a, 21..=26);
        if merit > best_high_merit {
            (best_high, best_high_merit) = (a, merit);
        }
    }
    (best_high, best_merit, best_high_merit)
}

const fn korobov_powers() -> [u32; 256] {
    let mut g = [1u32; 256];
    let mut d = 1;
    while d < 256 {
        g[d] = g[d - 1].wrapping_mul(KOROBOV_MULTIPLIER);
        d += 1;
    }
    g
}

static GENERATOR: [u32; 256] = korobov_powers();

/// Component d of the Korobov generator, `a^d mod 2^32`.
#[inline]
pub fn korobov_generator(dimension: u32) -> u32 {
    match GENERATOR.get(dimension as usize) {
        Some(&g) => g,
        None => KOROBOV_MULTIPLIER.wrapping_pow(dimension),
    }
}

/// Point `index` of the (unshifted) lattice sequence in `dimension`, 32-bit fixed point:
/// `{Φ_2(i)·g_d}·2^32 = rev(i)·g_d mod 2^32`.
#[inline]
pub fn lattice_sequence(index: u32, dimension: u32) -> u32 {
    index
        .reverse_bits()
        .wrapping_mul(korobov_generator(dimension))
}

/// The stream of one pixel sample or light path: bit-reversed index and the key of its shifts.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LatticeStream {
    reversed_index: u32,
    key: u64,
}

impl LatticeStream {
    pub(crate) fn new(index: u32, key: u64) -> Self {
        LatticeStream {
            reversed_index: index.reverse_bits(),
            key,
        }
    }

    #[inline]
    pub(crate) fn sample(&self, dimension: u32) -> f32 {
        let shift = high32(hash_dimension(self.key, dimension));
        u32_to_unit_f32(
            self.reversed_index
                .wrapping_mul(korobov_generator(dimension))
                .wrapping_add(shift),
        )
    }
}

/// The 2-D Fibonacci lattice of `n = F_m` points with generator `(1, F_{m−1})`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FibonacciLattice {
    n: u32,
    g: u32,
}

impl FibonacciLattice {
    /// The lattice of the m-th Fibonacci number (F_1 = F_2 = 1), for m in 3..=47 (F_47 < 2^32).
    pub fn new(m: u32) -> Option<Self> {
        if !(3..=47).contains(&m) {
            return None;
        }
        let (mut previous, mut current) = (1u32, 1u32);
        for _ in 2..m {
            (previous, current) = (current, previous.checked_add(current)?);
        }
        Some(FibonacciLattice {
            n: current,
            g: previous,
        })
    }

    /// Number of points, F_m.
    pub fn len(&self) -> u32 {
        self.n
    }

    /// Never empty (F_3 = 2); present for the `len` convention.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The generator (1, F_{m−1}).
    pub fn generator(&self) -> (u32, u32) {
        (1, self.g)
    }

    /// Point i (taken mod n): `(i / n, {i·F_{m−1} / n})`, each coordinate below 1.
    pub fn point(&self, i: u32) -> Vec2 {
        let n = self.n as u64;
        let i = i as u64 % n;
        let y = i * self.g as u64 % n;
        let unit = |k: u64| ((k as f64 / n as f64) as f32).min(ONE_MINUS_EPSILON);
        Vec2::new(unit(i), unit(y))
    }

    /// All n points in order.
    pub fn points(&self) -> impl Iterator<Item = Vec2> + '_ {
        (0..self.n).map(|i| self.point(i))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[ignore = "prints the Korobov multiplier search (a few seconds)"]
    fn print_korobov_multiplier_search() {
        let (a, low, high) = search_korobov_multiplier();
        println!(
            "KOROBOV_MULTIPLIER = {a} ({a:#x}); worst merit m=4..20: {low:.4}; m=21..26: {high:.4}"
        );
    }

    #[test]
    fn korobov_multiplier_has_its_documented_merit_at_every_power_of_two() {
        for m in 4..=20 {
            let merit = lattice_merit(KOROBOV_MULTIPLIER, m).unwrap_or(0.0);
            assert!(merit >= KOROBOV_MIN_MERIT - 1e-9, "m={m}: {merit}");
        }
        // A bad multiplier: a = 1 puts all points on the diagonal, d_min = √2/n.
        let diagonal = lattice_merit(1, 10).unwrap_or(1.0);
        assert!(
            (diagonal - 2f64.sqrt() / 1024.0 / (2.0 / (3f64.sqrt() * 1024.0)).sqrt()).abs() < 1e-12
        );
    }

    #[test]
    fn fibonacci_lattice_has_the_known_points() {
        // F_7 = 13, generator (1, 8): point 1 = (1/13, 8/13), point 5 = (5/13, 40 mod 13 = 1 → 1/13).
        let lattice = FibonacciLattice::new(7);
        assert_eq!(
            lattice.map(|l| (l.len(), l.generator())),
            Some((13, (1, 8)))
        );
        if let Some(l) = lattice {
            assert_eq!(l.point(1), Vec2::new(1.0 / 13.0, 8.0 / 13.0));
            assert_eq!(l.point(5), Vec2::new(5.0 / 13.0, 1.0 / 13.0));
            assert_eq!(l.point(13), Vec2::ZERO);
        }
        assert_eq!(
            FibonacciLattice::new(47).map(|l| l.len()),
            Some(2_971_215_073)
        );
        assert_eq!(FibonacciLattice::new(48), None);
        assert_eq!(FibonacciLattice::new(2), None);
    }

    #[test]
    fn lattice_sequence_prefixes_are_the_lattices_of_the_generator() {
        // The first 2^m points of {Φ_2(i)·g} are {k·g/2^m}, k < 2^m, for each m.
        for m in [3u32, 8, 12] {
            for d in [0u32, 1, 5] {
                let mut seq: Vec<u32> = (0..1u32 << m).map(|i| lattice_sequence(i, d)).collect();
                let mut lattice: Vec<u32> = (0..1u32 << m)
                    .map(|k| (k.wrapping_mul(korobov_generator(d)) & ((1 << m) - 1)) << (32 - m))
                    .collect();
                seq.sort_unstable();
                lattice.sort_unstable();
                assert_eq!(seq, lattice, "m={m} d={d}");
            }
        }
        // Known values: Φ_2(1) = 1/2, so point 1 is {g/2} = 1/2 for every odd component.
        assert_eq!(lattice_sequence(1, 3), 1 << 31);
        assert_eq!(lattice_sequence(2, 0), 1 << 30);
    }
}
