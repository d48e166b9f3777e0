//! Per-ray pieces every traversal shares: the best-hit record with brute force's tie rule and the
//! mailbox of recently tested primitive ids.

use crate::geom::Hit;

/// Mailbox size (direct-mapped by the low bits of the primitive id).
pub(crate) const MAILBOX: usize = 32;

/// A per-call table of recently tested primitive ids; with `ON = false` it never reports one.
pub(crate) struct Mailbox<const ON: bool> {
    ids: [u32; MAILBOX],
}

impl<const ON: bool> Mailbox<ON> {
    /// An empty table.
    #[inline(always)]
    pub(crate) fn new() -> Self {
        Mailbox {
            ids: [u32::MAX; MAILBOX],
        }
    }

    /// Whether `id` was already tested by this ray (and record it otherwise).
    #[inline(always)]
    pub(crate) fn seen(&mut self, id: u32) -> bool {
        if !ON {
            return false;
        }
        let slot = &mut self.ids[id as usize % MAILBOX];
        if *slot == id {
            true
        } else {
            *slot = id;
            false
        }
    }
}

/// The best hit so far; `prim == u32::MAX` means none, and `t` is then the ray's `t_max`.
#[derive(Clone, Copy)]
pub(crate) struct Best {
    /// Distance of the best hit (the ray's `t_max` while there is none).
    pub(crate) t: f32,
    /// Its primitive id, `u32::MAX` for none.
    pub(crate) prim: u32,
    /// Barycentric weight of vertex 1.
    pub(crate) u: f32,
    /// Barycentric weight of vertex 2.
    pub(crate) v: f32,
}

impl Best {
    /// No hit yet over an interval ending at `t_max`.
    #[inline(always)]
    pub(crate) fn none(t_max: f32) -> Self {
        Best {
            t: t_max,
            prim: u32::MAX,
            u: 0.0,
            v: 0.0,
        }
    }

    /// The hit, if any.
    #[inline(always)]
    pub(crate) fn hit(&self) -> Option<Hit> {
        (self.prim != u32::MAX).then_some(Hit {
            t: self.t,
            prim: self.prim,
            u: self.u,
            v: self.v,
        })
    }
}
