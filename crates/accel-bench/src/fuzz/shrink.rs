//! Shrinking a failing (triangles, ray) pair: fewer triangles, then simpler coordinates, while a
//! predicate (the structure still fails; rebuilt from scratch at every step) holds.

use super::case::Tri;
use accel_core::Ray;

/// The shrunk case and how much work it took.
#[derive(Clone, Debug)]
pub struct Shrunk {
    /// Remaining triangles.
    pub tris: Vec<Tri>,
    /// The (simplified) ray.
    pub ray: Ray,
    /// Accepted simplification steps.
    pub steps: usize,
    /// Predicate evaluations.
    pub tries: usize,
}

/// Shrink with at most `budget` predicate evaluations. Triangles are dropped in chunks of half,
/// a quarter, ... down to one by one (delta debugging) while `fails` holds; then every coordinate
/// of the triangles and the ray (and the ray's interval) is simplified in turn — to 0, to the
/// nearest integer, to fewer mantissa bits, halved towards the origin — keeping the first
/// simpler value that still fails, until a pass changes nothing. `fails(tris, ray)` must hold
/// for the input.
pub fn shrink(
    tris: Vec<Tri>,
    ray: Ray,
    budget: usize,
    fails: &dyn Fn(&[Tri], &Ray) -> bool,
) -> Shrunk {
    let mut s = Shrunk {
        tris,
        ray,
        steps: 0,
        tries: 0,
    };
    let check = |s: &mut Shrunk, tris: &[Tri], ray: &Ray| {
        if s.tries >= budget {
            return false;
        }
        s.tries += 1;
        fails(tris, ray)
    };
    // Fewer triangles.
    let mut chunk = s.tris.len().div_ceil(2);
    while chunk >= 1 && s.tris.len() > 1 {
        let mut i = 0;
        while i < s.tris.len() && s.tris.len() > 1 {
            let end = (i + chunk).min(s.tris.len());
            let candidate: Vec<Tri> = s.tris[..i].iter().chain(&s.tris[end..]).copied().collect();
            let ray = s.ray;
            if !candidate.is_empty() && check(&mut s, &candidate, &ray) {
                s.tris = candidate;
                s.steps += 1;
            } else {
                i += chunk;
            }
        }
        if chunk == 1 {
            break;
        }
        chunk = chunk.div_ceil(2);
    }
    // Simpler coordinates.
    loop {
        let mut changed = false;
        for slot in 0..s.tris.len() * 9 + 8 {
            let current = get(&s, slot);
            for x in simpler(current, slot_kind(slot, s.tris.len())) {
                let mut t = s.tris.clone();
                let mut r = s.ray;
                set(&mut t, &mut r, slot, x);
                if check(&mut s, &t, &r) {
                    s.tris = t;
                    s.ray = r;
                    s.steps += 1;
                    changed = true;
                    break;
                }
            }
        }
        if !changed || s.tries >= budget {
            return s;
        }
    }
}

/// Slot `k`: triangle coordinates first (9 per triangle), then origin, direction, t_min, t_max.
fn get(s: &Shrunk, k: usize) -> f32 {
    let n = s.tris.len() * 9;
    if k < n {
        s.tris[k / 9][(k % 9) / 3][k % 3]
    } else {
        match k - n {
            j @ 0..=2 => s.ray.org[j],
            j @ 3..=5 => s.ray.dir[j - 3],
            6 => s.ray.t_min,
            _ => s.ray.t_max,
        }
    }
}

fn set(tris: &mut [Tri], ray: &mut Ray, k: usize, x: f32) {
    let n = tris.len() * 9;
    if k < n {
        tris[k / 9][(k % 9) / 3][k % 3] = x;
    } else {
        match k - n {
            j @ 0..=2 => ray.org[j] = x,
            j @ 3..=5 => ray.dir[j - 3] = x,
            6 => ray.t_min = x,
            _ => ray.t_max = x,
        }
    }
}

/// What a slot holds, for its candidate values.
#[derive(Clone, Copy, PartialEq)]
enum Slot {
    /// A coordinate of a vertex, the origin or the direction.
    Coordinate,
    /// `t_min` (simplest: 0).
    TMin,
    /// `t_max` (simplest: +inf).
    TMax,
}

fn slot_kind(k: usize, tris: usize) -> Slot {
    match k.checked_sub(tris * 9 + 6) {
        Some(0) => Slot::TMin,
        Some(_) => Slot::TMax,
        None => Slot::Coordinate,
    }
}

/// Candidate simpler values of `x`, simplest first, all different from `x`: the interval's
/// default end, then 0, the nearest integer, `x` with 0, 1, ... 22 mantissa bits, and `x / 2`;
/// never larger in magnitude than `max(|x|, 1)`, never negative for the interval.
fn simpler(x: f32, slot: Slot) -> Vec<f32> {
    let mut c = match slot {
        Slot::TMin => vec![0.0],
        Slot::TMax => vec![f32::INFINITY],
        Slot::Coordinate => vec![],
    };
    if x.is_finite() {
        let mut general = vec![0.0, x.round()];
        general.extend((0..23).map(|keep| round_mantissa(x, keep)));
        general.push(x * 0.5);
        c.extend(
            general
                .into_iter()
                .filter(|y| y.abs() <= x.abs().max(1.0) && !(slot != Slot::Coordinate && *y < 0.0)),
        );
    }
    let mut out: Vec<f32> = Vec::new();
    for y in c {
        if y.to_bits() != x.to_bits() && !out.iter().any(|o| o.to_bits() == y.to_bits()) {
            out.push(y);
        }
    }
    out
}

/// `x` rounded to `keep` mantissa bits (to nearest).
fn round_mantissa(x: f32, keep: u32) -> f32 {
    let drop = 23 - keep;
    let b = x.to_bits();
    let half = 1u32 << (drop - 1);
    let r = (b + half) & !((1u32 << drop) - 1);
    let y = f32::from_bits(r);
    if y.is_finite() {
        y
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use accel_core::Vec3;

    #[test]
    fn shrinks_to_the_one_triangle_that_matters() {
        let tris: Vec<Tri> = (0..37)
            .map(|i| {
                let o = Vec3::new(i as f32 * 1.37, 0.3, 0.71);
                [o, o + Vec3::X, o + Vec3::Y]
            })
            .collect();
        let ray = Ray::new(Vec3::new(0.1, 0.2, 3.3), -Vec3::Z, 0.0, f32::INFINITY);
        // "Fails" while triangle 17's first vertex is kept with x > 20.
        let fails = |t: &[Tri], _: &Ray| t.iter().any(|t| t[0].x > 20.0);
        let s = shrink(tris, ray, 10_000, &fails);
        assert_eq!(s.tris.len(), 1);
        assert!(s.tris[0][0].x > 20.0);
        // Coordinates became simple: the rest are zero and the failing one is an integer.
        assert_eq!(s.tris[0][0].x, s.tris[0][0].x.round());
        assert!(s.tris[0][1..].iter().all(|v| *v == Vec3::ZERO));
        assert_eq!(s.ray.org, Vec3::ZERO);
        assert_eq!((s.ray.t_min, s.ray.t_max), (0.0, f32::INFINITY));
    }

    #[test]
    fn respects_the_budget() {
        let tris = vec![[Vec3::ONE, Vec3::X, Vec3::Y]; 8];
        let ray = Ray::new(Vec3::ONE, Vec3::X, 0.0, 1.0);
        let s = shrink(tris, ray, 5, &|_, _| true);
        assert!(s.tries <= 5);
    }

    #[test]
    fn mantissa_rounding() {
        assert_eq!(round_mantissa(1.7, 0), 2.0);
        assert_eq!(round_mantissa(1.25, 2), 1.25);
        assert_eq!(round_mantissa(1.2, 1), 1.0);
    }
}
