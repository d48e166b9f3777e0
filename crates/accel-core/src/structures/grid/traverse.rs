//! The conservative 3D-DDA shared by the uniform and the recursive grid, and the closest-hit and
//! any-hit queries over [`GridData`]. See the module docs of [`super`] for the exactness argument.

use super::data::{GridData, Level};
use crate::accel::Counters;
use crate::conservative::{margin, ray_slack, KAPPA};
use crate::geom::{Aabb, Hit, Ray};
use crate::kernel::Kernel;
use glam::Vec3;

use crate::traversal::Mailbox;

/// Per-ray data of a grid query.
pub(crate) struct GridRay<P> {
    pre: P,
    org: [f32; 3],
    dir: [f32; 3],
    inv: [f32; 3],
    neg: [bool; 3],
    t_min: f32,
    t_max: f32,
    /// Absolute part of the margin ([`ray_slack`] over the root box).
    slack: f32,
    /// The ray's interval widened by the margin: `[t_min − m, t_max + m]`.
    lo: f32,
    hi: f32,
}

impl<P> GridRay<P> {
    #[inline(always)]
    fn new<K: Kernel<Pre = P>>(ray: &Ray, bounds: &Aabb) -> Option<Self> {
        // `ray_slack` is `+inf` when not finite; clamped so that margins never make `inf − inf`
        // (a slack of f32::MAX still makes every decision conservative).
        let slack = ray_slack(ray, bounds).min(f32::MAX);
        let lo = ray.t_min - margin(ray.t_min, slack);
        let hi = ray.t_max + margin(ray.t_max, slack);
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return None;
        }
        Some(GridRay {
            pre: K::prepare(ray),
            org: ray.org.to_array(),
            dir: ray.dir.to_array(),
            inv: ray.dir.recip().to_array(),
            neg: [0, 1, 2].map(|a| ray.dir[a].is_sign_negative()),
            t_min: ray.t_min,
            t_max: ray.t_max,
            slack,
            lo,
            hi,
        })
    }

    /// `t` moved earlier by at least its margin `κ·|t| + slack` (`±inf` stay): `t·(1 ∓ 2κ) −
    /// slack`, whose two roundings (≤ 1 ulp of `t` each) stay far inside the extra `κ·|t|`
    /// (8 ulps); the slack is finite ([`GridRay::new`] clamps it), so no `inf − inf` arises.
    #[inline(always)]
    fn lower(&self, t: f32) -> f32 {
        t * if t >= 0.0 {
            1.0 - 2.0 * KAPPA
        } else {
            1.0 + 2.0 * KAPPA
        } - self.slack
    }

    /// `t` moved later by at least its margin (`±inf` stay), as [`Self::lower`].
    #[inline(always)]
    fn upper(&self, t: f32) -> f32 {
        t * if t >= 0.0 {
            1.0 + 2.0 * KAPPA
        } else {
            1.0 - 2.0 * KAPPA
        } + self.slack
    }

    /// The interval of the ray in the closed box `[min, max]` within `[t0, t1]`, or `None`. An axis
    /// with an infinite reciprocal (±0 direction component) constrains only by the origin lying in
    /// the closed slab; a miss by less than the margin counts as a touch at the entry.
    #[inline(always)]
    fn clip(&self, min: &[f32; 3], max: &[f32; 3], t0: f32, t1: f32) -> Option<(f32, f32)> {
        let (mut tn, mut tf) = (t0, t1);
        for a in 0..3 {
            let inv = self.inv[a];
            if inv.is_infinite() {
                if self.org[a] < min[a] || self.org[a] > max[a] {
                    return None;
                }
                continue;
            }
            let ta = (min[a] - self.org[a]) * inv;
            let tb = (max[a] - self.org[a]) * inv;
            tn = tn.max(ta.min(tb));
            tf = tf.min(ta.max(tb));
        }
        if tn <= tf {
            Some((tn, tf))
        } else if tn <= self.upper(tf) {
            Some((tn, tn))
        } else {
            None
        }
    }
}

/// What a walk does with the cells it reaches.
pub(crate) trait Visitor {
    /// Visit cell `cell` (local coordinates of the level being walked); `false` stops the query.
    fn visit(&mut self, cell: [u32; 3]) -> bool;
    /// No cell entered after this distance can hold a winner (early termination).
    fn limit(&self) -> f32;
}

/// One axis of a walk. Cells are numbered in traversal order `0..n` (reversed for a negative
/// direction); `T(q)`, `q = 1..n-1`, is the computed crossing of the interior plane between
/// traversal-order cells `q − 1` and `q`. At every `t` the candidate cells are `lo..=hi`: those
/// whose crossing interval, each end moved outwards by its margin, contains `t`.
struct Axis<'a> {
    planes: &'a [f32],
    n: u32,
    neg: bool,
    o: f32,
    inv: f32,
    lo: u32,
    hi: u32,
    /// `T(hi + 1)` (`+inf` at the last cell).
    tn: f32,
    /// When `hi + 1` becomes a candidate: `T(hi + 1) − m` (`+inf` at the last cell).
    enter: f32,
    /// When `lo` stops being one: `T(lo + 1) + m` (only meaningful while `lo < hi`).
    exit: f32,
}

impl Axis<'_> {
    /// The crossing `T(q)`.
    #[inline(always)]
    fn cross(&self, q: u32) -> f32 {
        let i = if self.neg { self.n - q } else { q };
        (self.planes[i as usize] - self.o) * self.inv
    }

    /// Grid index of traversal-order cell `c`.
    #[inline(always)]
    fn cell(&self, c: u32) -> u32 {
        if self.neg {
            self.n - 1 - c
        } else {
            c
        }
    }
}

/// Walk the cells of one level over `[t0, t1]` (already clipped to its fat box), visiting every
/// cell the ray may touch within the margins exactly once, in the order the ray reaches them
/// (cells entered at the same event in any order). Returns `false` if the visitor stopped.
#[inline(always)]
pub(crate) fn walk<P, V: Visitor>(
    planes: [&[f32]; 3],
    r: &GridRay<P>,
    t0: f32,
    t1: f32,
    v: &mut V,
) -> bool {
    let mut ax: [Axis; 3] = [0, 1, 2].map(|a| {
        let p = planes[a];
        let n = (p.len() - 1) as u32;
        let inv = r.inv[a];
        let mut s = Axis {
            planes: p,
            n,
            neg: r.neg[a] && inv.is_finite(),
            o: r.org[a],
            inv,
            lo: 0,
            hi: 0,
            tn: f32::INFINITY,
            enter: f32::INFINITY,
            exit: f32::INFINITY,
        };
        if !inv.is_finite() {
            // The ray does not move on this axis: the cells whose closed slab holds the origin.
            let inner = &p[1..n as usize];
            s.lo = inner.partition_point(|&x| x < s.o) as u32;
            s.hi = (inner.partition_point(|&x| x <= s.o) as u32).max(s.lo);
        } else {
            // Start from the cell of the computed entry point, then settle the candidate range by
            // the crossings themselves (the estimate only saves work; any start gives the same).
            let (p0, pn) = (p[0], p[n as usize]);
            let x = (r.org[a] + t0 * r.dir[a] - p0) / (pn - p0) * n as f32;
            let c = (x.max(0.0).min((n - 1) as f32)) as u32;
            let mut g = if s.neg { n - 1 - c } else { c };
            // lo: the first cell not left before t0 (`upper(T(q)) < t0` holds for q ≤ lo only).
            while g > 0 && r.upper(s.cross(g)) >= t0 {
                g -= 1;
            }
            while g + 1 < n && r.upper(s.cross(g + 1)) < t0 {
                g += 1;
            }
            s.lo = g;
            // hi: the last cell entered by t0 (`lower(T(q)) ≤ t0`).
            let mut h = g;
            while h + 1 < n {
                let tn = s.cross(h + 1);
                let e = r.lower(tn);
                if e <= t0 {
                    h += 1;
                } else {
                    s.tn = tn;
                    s.enter = e;
                    break;
                }
            }
            s.hi = h;
            if s.lo < s.hi {
                s.exit = r.upper(s.cross(s.lo + 1));
            }
        }
        s
    });
    // The cells around the entry point.
    for k in ax[2].lo..=ax[2].hi {
        for j in ax[1].lo..=ax[1].hi {
            for i in ax[0].lo..=ax[0].hi {
                if !v.visit([ax[0].cell(i), ax[1].cell(j), ax[2].cell(k)]) {
                    return false;
                }
            }
        }
    }
    // Current cell of the clean state (every axis a single candidate, `lo == hi`).
    let mut cur = [
        ax[0].cell(ax[0].lo),
        ax[1].cell(ax[1].lo),
        ax[2].cell(ax[2].lo),
    ];
    let mut clean = ax.iter().all(|s| s.lo == s.hi);
    loop {
        // The next entry event (branch-free selection of the smallest `enter`).
        let a01 = if ax[1].enter < ax[0].enter { 1 } else { 0 };
        let a = if ax[2].enter < ax[a01].enter { 2 } else { a01 };
        let te = ax[a].enter;
        if !(te <= t1 && te <= v.limit()) {
            return true;
        }
        if !clean {
            // Cells left before `te` (exits at the same time as the entry are applied after it).
            for s in ax.iter_mut() {
                while s.lo < s.hi && s.exit < te {
                    s.lo += 1;
                    s.exit = if s.lo < s.hi {
                        r.upper(s.cross(s.lo + 1))
                    } else {
                        f32::INFINITY
                    };
                }
            }
            if ax.iter().all(|s| s.lo == s.hi) {
                cur = [
                    ax[0].cell(ax[0].lo),
                    ax[1].cell(ax[1].lo),
                    ax[2].cell(ax[2].lo),
                ];
                clean = true;
            }
        }
        if clean {
            // Plain DDA step, unless another entry comes before the cell left is done with.
            let s = &mut ax[a];
            let ex = r.upper(s.tn);
            s.hi += 1;
            s.tn = if s.hi + 1 < s.n {
                s.cross(s.hi + 1)
            } else {
                f32::INFINITY
            };
            s.enter = r.lower(s.tn);
            let c = s.cell(s.hi);
            let next = ax[0].enter.min(ax[1].enter).min(ax[2].enter);
            if ex < next {
                ax[a].lo = ax[a].hi;
                cur[a] = c;
                if !v.visit(cur) {
                    return false;
                }
                continue;
            }
            // Near-simultaneous crossings: the general sweep takes over.
            ax[a].exit = ex;
            clean = false;
            let mut cell = cur;
            cell[a] = c;
            if !v.visit(cell) {
                return false;
            }
            continue;
        }
        let s = &mut ax[a];
        s.hi += 1;
        if s.lo + 1 == s.hi {
            // The plane just entered is the one `lo` leaves by.
            s.exit = r.upper(s.tn);
        }
        s.tn = if s.hi + 1 < s.n {
            s.cross(s.hi + 1)
        } else {
            f32::INFINITY
        };
        s.enter = r.lower(s.tn);
        // The new cells: index `hi` on axis `a` times the candidates of the other two axes.
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        let mut cell = [0u32; 3];
        cell[a] = ax[a].cell(ax[a].hi);
        for jb in ax[b].lo..=ax[b].hi {
            cell[b] = ax[b].cell(jb);
            for jc in ax[c].lo..=ax[c].hi {
                cell[c] = ax[c].cell(jc);
                if !v.visit(cell) {
                    return false;
                }
            }
        }
    }
}

/// The query state walked through the levels: closest hit (`ANY = false`) or any hit.
struct Query<'a, K: Kernel, C, const MB: bool, const HIER: bool, const ANY: bool> {
    g: &'a GridData,
    r: &'a GridRay<K::Pre>,
    level: &'a Level,
    /// Best hit so far: `t` (the ray's `t_max` while none), primitive (`u32::MAX`: none), u, v.
    t: f32,
    prim: u32,
    uv: (f32, f32),
    mb: Mailbox<MB>,
    c: &'a mut C,
}

impl<K: Kernel, C: Counters, const MB: bool, const HIER: bool, const ANY: bool> Visitor
    for Query<'_, K, C, MB, HIER, ANY>
{
    #[inline(always)]
    fn limit(&self) -> f32 {
        if ANY {
            f32::INFINITY
        } else {
            self.r.upper(self.t)
        }
    }

    #[inline(always)]
    fn visit(&mut self, cell: [u32; 3]) -> bool {
        let g = self.g;
        let gi = self.level.global(cell);
        self.c.cell();
        if !g.is_occupied(gi) {
            return true;
        }
        if HIER {
            if let Some(s) = g.sub_of(gi) {
                self.c.node();
                let child = &g.levels[s as usize];
                let hi = self.r.hi.min(self.limit());
                let Some((t0, t1)) = self.r.clip(&child.fat_min, &child.fat_max, self.r.lo, hi)
                else {
                    return true;
                };
                let saved = std::mem::replace(&mut self.level, child);
                let go = walk(g.level_planes(child), self.r, t0, t1, self);
                self.level = saved;
                return go;
            }
        }
        let (a, b) = (
            g.offsets[gi as usize] as usize,
            g.offsets[gi as usize + 1] as usize,
        );
        if a == b {
            return true;
        }
        self.c.leaf();
        for k in a..b {
            let id = g.index[k];
            if self.mb.seen(id) {
                continue;
            }
            self.c.prim();
            let tri: &[Vec3; 3] = if g.copy {
                &g.tris[k]
            } else {
                &g.tris[id as usize]
            };
            if ANY {
                if K::intersect(&self.r.pre, tri, self.r.t_min, self.r.t_max).is_some() {
                    self.prim = id;
                    return false;
                }
            } else if let Some((t, u, v)) = K::intersect(&self.r.pre, tri, self.r.t_min, self.t) {
                // `t ≤ self.t`: replace on a smaller t, or an equal t with a lower id.
                if t < self.t || id < self.prim {
                    self.t = t;
                    self.prim = id;
                    self.uv = (u, v);
                }
            }
        }
        true
    }
}

/// Run a query from the root level; returns the final state's `(t, prim, u, v)`.
#[inline(always)]
fn run<K: Kernel, C: Counters, const MB: bool, const HIER: bool, const ANY: bool>(
    g: &GridData,
    ray: &Ray,
    c: &mut C,
) -> Option<(f32, u32, f32, f32)> {
    // The DDA needs finite reciprocals and margins: rays that are not well formed hit nothing
    // (the facade answers them already; this keeps direct `Accel` calls from stepping out of range).
    if !ray.is_well_formed() {
        return None;
    }
    let r = GridRay::new::<K>(ray, &g.bounds)?;
    let root = g.levels.first()?;
    if g.index.is_empty() {
        return None;
    }
    let (t0, t1) = r.clip(&root.fat_min, &root.fat_max, r.lo, r.hi)?;
    let mut q = Query::<K, C, MB, HIER, ANY> {
        g,
        r: &r,
        level: root,
        t: ray.t_max,
        prim: u32::MAX,
        uv: (0.0, 0.0),
        mb: Mailbox::new(),
        c,
    };
    walk(g.level_planes(root), &r, t0, t1, &mut q);
    (q.prim != u32::MAX).then_some((q.t, q.prim, q.uv.0, q.uv.1))
}

/// Closest hit over a (recursive, `HIER`) grid.
pub(crate) fn closest<K: Kernel, C: Counters, const MB: bool, const HIER: bool>(
    g: &GridData,
    ray: &Ray,
    c: &mut C,
) -> Option<Hit> {
    run::<K, C, MB, HIER, false>(g, ray, c).map(|(t, prim, u, v)| Hit { t, prim, u, v })
}

/// Any hit over a (recursive, `HIER`) grid.
pub(crate) fn any<K: Kernel, C: Counters, const MB: bool, const HIER: bool>(
    g: &GridData,
    ray: &Ray,
    c: &mut C,
) -> bool {
    run::<K, C, MB, HIER, true>(g, ray, c).is_some()
}
