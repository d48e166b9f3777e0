//! Sweep events: encoding, the plane sweep, and the O(N log N) classify/merge split of
//! Wald & Havran 2006 that keeps the per-axis event lists sorted through splits.
//!
//! An event is one `u64`: the high 32 bits are the position mapped to an order-preserving
//! unsigned key, the low 32 bits are `kind << 30 | prim`. Sorting the integers therefore sorts
//! by (position, kind, primitive) with kinds END < PLANAR < START, which is the order the sweep
//! needs; keys are unique, so any sort gives the same sequence.

use super::{Builder, Candidate, PrimB, Side, Split, TopK};
use crate::geom::Aabb;
use std::cell::RefCell;

/// Event kind: a primitive's bounds end here.
pub(crate) const END: u32 = 0;
/// Event kind: a primitive's bounds are flat here (it lies in the plane).
pub(crate) const PLANAR: u32 = 1;
/// Event kind: a primitive's bounds start here.
pub(crate) const START: u32 = 2;

const PRIM_MASK: u32 = (1 << 30) - 1;

/// Order-preserving map from a finite f32 (with `-0.0` already normalised) to `u32`.
#[inline]
pub(crate) fn pos_key(x: f32) -> u32 {
    let b = x.to_bits();
    if b & 0x8000_0000 != 0 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// Inverse of [`pos_key`].
#[inline]
pub(crate) fn key_pos(k: u32) -> f32 {
    let b = if k & 0x8000_0000 != 0 {
        k & 0x7fff_ffff
    } else {
        !k
    };
    f32::from_bits(b)
}

/// Encode an event.
#[inline]
pub(crate) fn event(pos: f32, kind: u32, prim: u32) -> u64 {
    ((pos_key(pos) as u64) << 32) | ((kind << 30) | prim) as u64
}

/// Position of an event.
#[inline]
pub(crate) fn ev_pos(e: u64) -> f32 {
    key_pos((e >> 32) as u32)
}

/// Kind of an event.
#[inline]
pub(crate) fn ev_kind(e: u64) -> u32 {
    (e as u32) >> 30
}

/// Primitive of an event.
#[inline]
pub(crate) fn ev_prim(e: u64) -> u32 {
    (e as u32) & PRIM_MASK
}

/// Per-axis sorted event lists of a node, plus its primitive count.
#[derive(Debug)]
pub(crate) struct EventSet {
    /// Events per axis, each sorted ascending.
    pub ev: [Vec<u64>; 3],
    /// Number of primitives.
    pub n: usize,
}

/// Push the events of one primitive with bounds `b` onto the three lists.
#[inline]
pub(crate) fn push_events(ev: &mut [Vec<u64>; 3], prim: u32, b: &Aabb) {
    for (a, list) in ev.iter_mut().enumerate() {
        let (lo, hi) = (b.min[a], b.max[a]);
        if lo == hi {
            list.push(event(lo, PLANAR, prim));
        } else {
            list.push(event(lo, START, prim));
            list.push(event(hi, END, prim));
        }
    }
}

/// Events of a primitive list, sorted per axis (the O(N log N) step at every node of the
/// O(N log² N) build, and the one-time sort of the O(N log N) build).
pub(crate) fn events_of(list: &[PrimB]) -> EventSet {
    let mut ev: [Vec<u64>; 3] = std::array::from_fn(|_| Vec::with_capacity(2 * list.len()));
    for p in list {
        push_events(&mut ev, p.prim, &p.b);
    }
    for e in &mut ev {
        e.sort_unstable();
    }
    EventSet { ev, n: list.len() }
}

impl EventSet {
    /// The primitives, ascending.
    pub fn prims(&self) -> Vec<u32> {
        let mut v: Vec<u32> = self.ev[0]
            .iter()
            .filter(|&&e| ev_kind(e) != END)
            .map(|&e| ev_prim(e))
            .collect();
        v.sort_unstable();
        v
    }

    /// Union of the primitives' bounds (first and last event per axis).
    pub fn bounds(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        for a in 0..3 {
            if let (Some(&f), Some(&l)) = (self.ev[a].first(), self.ev[a].last()) {
                b.min[a] = ev_pos(f);
                b.max[a] = ev_pos(l);
            }
        }
        b
    }

    /// The primitives with their bounds, sorted by primitive id.
    pub fn to_list(&self, n_total: usize) -> Vec<PrimB> {
        let mut list: Vec<PrimB> = self.ev[0]
            .iter()
            .filter(|&&e| ev_kind(e) != END)
            .map(|&e| PrimB {
                prim: ev_prim(e),
                b: Aabb::EMPTY,
            })
            .collect();
        list.sort_unstable_by_key(|p| p.prim);
        with_scratch(n_total, |scratch| {
            let slot = &mut scratch.slots;
            for (i, p) in list.iter().enumerate() {
                slot[p.prim as usize] = i as u32;
            }
            for a in 0..3 {
                for &e in &self.ev[a] {
                    let b = &mut list[slot[ev_prim(e) as usize] as usize].b;
                    let x = ev_pos(e);
                    match ev_kind(e) {
                        END => b.max[a] = x,
                        START => b.min[a] = x,
                        _ => {
                            b.min[a] = x;
                            b.max[a] = x;
                        }
                    }
                }
            }
        });
        list
    }

    /// Planar groups strictly inside `cell`: (axis, position, primitives ascending).
    pub fn planar_groups(&self, cell: &Aabb) -> Vec<(usize, f32, Vec<u32>)> {
        let mut out: Vec<(usize, f32, Vec<u32>)> = Vec::new();
        for a in 0..3 {
            for &e in &self.ev[a] {
                if ev_kind(e) != PLANAR {
                    continue;
                }
                let p = ev_pos(e);
                if !(p > cell.min[a] && p < cell.max[a]) {
                    continue;
                }
                match out.last_mut() {
                    Some((la, lp, prims)) if *la == a && *lp == p => prims.push(ev_prim(e)),
                    _ => out.push((a, p, vec![ev_prim(e)])),
                }
            }
        }
        out
    }

    /// (N_L, N_R, N_P) at plane `axis = p`: bounds starting below, ending above, flat at p.
    pub fn count_at(&self, axis: usize, p: f32) -> (usize, usize, usize) {
        let (mut nl, mut nr, mut np) = (0, 0, 0);
        for &e in &self.ev[axis] {
            let x = ev_pos(e);
            match ev_kind(e) {
                START => nl += (x < p) as usize,
                END => nr += (x > p) as usize,
                _ => {
                    if x < p {
                        nl += 1
                    } else if x > p {
                        nr += 1
                    } else {
                        np += 1
                    }
                }
            }
        }
        (nl, nr, np)
    }
}

/// The plane sweep over sorted events (Wald & Havran 2006, Algorithm 2), offering every
/// distinct event position strictly inside `cell` to `top`.
pub(crate) fn sweep(b: &Builder, ev: &[Vec<u64>; 3], n: usize, cell: &Aabb, top: &mut TopK) {
    for (a, list) in ev.iter().enumerate() {
        let (cmin, cmax) = (cell.min[a], cell.max[a]);
        if cmin >= cmax {
            continue;
        }
        let geo = b.cost.geometry(cell, a);
        let (mut nl, mut nr) = (0usize, n);
        let len = list.len();
        let mut i = 0;
        while i < len {
            let k = list[i] >> 32;
            // Events at one position are contiguous, ordered END, PLANAR, START.
            let mut cnt = [0usize; 3];
            while i < len && list[i] >> 32 == k {
                cnt[ev_kind(list[i]) as usize] += 1;
                i += 1;
            }
            let (pe, pp, ps) = (cnt[END as usize], cnt[PLANAR as usize], cnt[START as usize]);
            nr -= pe + pp;
            let p = key_pos(k as u32);
            if p > cmin && p < cmax {
                top.offer(Candidate::evaluate(&b.cost, &geo, a, p, nl, nr, pp));
            }
            nl += ps + pp;
        }
    }
}

/// Per-thread scratch of the classify/merge split, reused across nodes.
#[derive(Default)]
struct Scratch {
    /// Per-primitive side flags, all `BOTH` between uses.
    sides: Vec<u8>,
    /// Per-primitive slot indices (contents unspecified between uses).
    slots: Vec<u32>,
    /// Straddling primitives of the current split.
    both: Vec<u32>,
    /// New events of the straddlers, per child and axis.
    new_ev: [[Vec<u64>; 3]; 2],
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// Run `f` with this thread's scratch, sized for `n_total` primitives.
fn with_scratch<R>(n_total: usize, f: impl FnOnce(&mut Scratch) -> R) -> R {
    SCRATCH.with(|s| {
        let mut s = s.borrow_mut();
        if s.sides.len() < n_total {
            s.sides.resize(n_total, BOTH);
        }
        if s.slots.len() < n_total {
            s.slots.resize(n_total, 0);
        }
        f(&mut s)
    })
}

const BOTH: u8 = 0;
const LEFT: u8 = 1;
const RIGHT: u8 = 2;

/// Merge `extra` (sorted here) into the sorted `dst` in place, from the back: each extra
/// element's slot is found by binary search and the run of larger `dst` elements is moved up
/// with one block copy, so a few straddler events cost O(m log n) searches plus memmoves.
fn merge_into(dst: &mut Vec<u64>, extra: &mut [u64]) {
    if extra.is_empty() {
        return;
    }
    extra.sort_unstable();
    let c = dst.len();
    let m = extra.len();
    dst.resize(c + m, 0);
    // dst[..i] holds the not yet moved originals; elements above `k` are final.
    let mut i = c;
    let mut k = c + m;
    for j in (0..m).rev() {
        let x = extra[j];
        let at = dst[..i].partition_point(|&y| y < x);
        let run = i - at;
        dst.copy_within(at..i, k - run);
        k -= run;
        i = at;
        k -= 1;
        dst[k] = x;
    }
}

/// Split a node's sorted events at `s` without re-sorting (Wald & Havran 2006, section 4.3):
/// classify primitives as left-only, right-only or straddling from the split axis' events,
/// carry the one-sided events over in order (the left ones compacted in place in the parent's
/// arrays), and merge in the freshly sorted events of the straddlers' child bounds (clipped to
/// each child cell).
pub(crate) fn split_events(
    b: &Builder,
    es: EventSet,
    s: &Split,
    lcell: &Aabb,
    rcell: &Aabb,
) -> (EventSet, EventSet) {
    let (axis, p) = (s.axis, s.pos);
    let planar_side = if s.side == Side::Left { LEFT } else { RIGHT };
    let EventSet { ev: mut left, n } = es;
    with_scratch(b.n_total, |sc| {
        let side = &mut sc.sides;
        for &e in &left[axis] {
            let x = ev_pos(e);
            let prim = ev_prim(e) as usize;
            match ev_kind(e) {
                END => {
                    if x <= p {
                        side[prim] = LEFT;
                    }
                }
                START => {
                    if x >= p {
                        side[prim] = RIGHT;
                    }
                }
                _ => {
                    side[prim] = if x < p {
                        LEFT
                    } else if x > p {
                        RIGHT
                    } else {
                        planar_side
                    };
                }
            }
        }
        sc.both.clear();
        let (mut nl, mut nr) = (0usize, 0usize);
        for &e in &left[axis] {
            if ev_kind(e) == END {
                continue;
            }
            match side[ev_prim(e) as usize] {
                LEFT => nl += 1,
                RIGHT => nr += 1,
                _ => sc.both.push(ev_prim(e)),
            }
        }
        let nb = sc.both.len();
        let mut right: [Vec<u64>; 3] = std::array::from_fn(|_| Vec::new());
        for a in 0..3 {
            let v = &mut left[a];
            let mut r = Vec::with_capacity(v.len() * (nr + nb) / n.max(1) + 2 * nb + 2);
            let mut w = 0;
            for i in 0..v.len() {
                let e = v[i];
                match side[ev_prim(e) as usize] {
                    LEFT => {
                        v[w] = e;
                        w += 1;
                    }
                    RIGHT => r.push(e),
                    _ => {}
                }
            }
            v.truncate(w);
            right[a] = r;
        }
        // Reset the flags of this node's primitives (right-only and straddling ones are still
        // in `right` and `both`; the left-only ones in `left`).
        for &e in &left[axis] {
            side[ev_prim(e) as usize] = BOTH;
        }
        for &e in &right[axis] {
            side[ev_prim(e) as usize] = BOTH;
        }
        for list in sc.new_ev.iter_mut().flatten() {
            list.clear();
        }
        for &prim in &sc.both {
            let lb = b.child_bounds(prim, lcell);
            if !lb.is_empty() {
                push_events(&mut sc.new_ev[0], prim, &lb);
                nl += 1;
            }
            let rb = b.child_bounds(prim, rcell);
            if !rb.is_empty() {
                push_events(&mut sc.new_ev[1], prim, &rb);
                nr += 1;
            }
        }
        for a in 0..3 {
            merge_into(&mut left[a], &mut sc.new_ev[0][a]);
            merge_into(&mut right[a], &mut sc.new_ev[1][a]);
        }
        (EventSet { ev: left, n: nl }, EventSet { ev: right, n: nr })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_order_matches_float_order() {
        let xs = [
            -3.5f32,
            -1.0,
            -f32::MIN_POSITIVE,
            0.0,
            f32::MIN_POSITIVE,
            1e-30,
            0.5,
            1.0,
            7.25e20,
        ];
        for w in xs.windows(2) {
            assert!(pos_key(w[0]) < pos_key(w[1]), "{w:?}");
        }
        for &x in &xs {
            assert_eq!(key_pos(pos_key(x)).to_bits(), x.to_bits());
            for kind in [END, PLANAR, START] {
                let e = event(x, kind, 12345);
                assert_eq!(
                    (ev_pos(e).to_bits(), ev_kind(e), ev_prim(e)),
                    (x.to_bits(), kind, 12345)
                );
            }
        }
        assert!(event(1.0, END, 9) < event(1.0, PLANAR, 0));
        assert!(event(1.0, PLANAR, 9) < event(1.0, START, 0));
        assert!(event(1.0, START, 9) < event(1.0f32.next_up(), END, 0));
    }

    #[test]
    fn merge_keeps_order() {
        let mut d = vec![1, 4, 6, 9];
        let mut x = vec![7, 0, 5, 10, 2];
        merge_into(&mut d, &mut x);
        assert_eq!(d, vec![0, 1, 2, 4, 5, 6, 7, 9, 10]);
        let mut e = vec![];
        merge_into(&mut e, &mut [3, 1]);
        assert_eq!(e, vec![1, 3]);
        let mut f = vec![5, 6];
        merge_into(&mut f, &mut []);
        assert_eq!(f, vec![5, 6]);
    }
}
