//! `tinybvh-rs` (crates.io, bundles Jacco Bikker's tinybvh C++ library, compiled by its build script
//! with `-march=native`): the "Wald" binary BVH traversed by tinybvh's scalar `BVH::Intersect`, or
//! the 8-wide `BVH8_CPU` traversed by its AVX2 kernel.

use accel_core::accel::{Accel, Build, BuildError, BuildStats, Counters};
use accel_core::spec::{parse_choice, ParamSet};
use accel_core::{Hit, Ray, Scene};
use serde::Serialize;
use std::sync::Arc;
use tinybvh_rs::{bvh, bvh8_cpu, mbvh};

/// The stated limitation of `layout=bvh`, printed next to its results.
pub const CAVEAT_SCALAR: &str = "tinybvh's scalar Moller-Trumbore (BVH::Intersect) rejects |det| < 1e-6 absolutely (det scales with |dir| and the triangle's area): small triangles are skipped, e.g. real hits on the original stanford_bunny.obj (0.25 units across) are false misses; the same mesh scaled x100 agrees, and the SIMD BVH8_CPU kernel has no such cutoff";

/// The stated limitations of every tinybvh layout.
pub const CAVEAT_COMMON: &str = "any-hit is answered by a closest-hit query (tinybvh-rs exposes no IsOccluded); t_min > 0 is honoured by moving the origin to org + t_min*dir; equal-t ties are not broken by lowest id";

/// tinybvh layouts this adapter traverses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// The 32-byte-node binary BVH, scalar traversal (`BVH::Intersect`).
    Bvh,
    /// The 8-wide CPU BVH, AVX2 traversal (`BVH8_CPU::Intersect`), converted from an MBVH8 of
    /// the binary BVH with leaves split to at most 4 triangles.
    #[default]
    Bvh8Cpu,
}

/// tinybvh builders.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Builder {
    /// `BVH::Build` (binned SAH).
    #[default]
    Default,
    /// `BVH::BuildHQ` (SBVH: spatial splits).
    Hq,
}

/// Parameters of [`TinyBvh`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct TinyParams {
    /// Layout traversed.
    pub layout: Layout,
    /// Builder of the binary BVH every layout starts from.
    pub build: Builder,
}

impl ParamSet for TinyParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        (
            "layout",
            "bvh|bvh8_cpu (scalar binary BVH, or the AVX2 8-wide BVH; default bvh8_cpu)",
        ),
        (
            "build",
            "default|hq (binned SAH, or SBVH with spatial splits)",
        ),
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "layout" => {
                self.layout = parse_choice(
                    value,
                    &[("bvh", Layout::Bvh), ("bvh8_cpu", Layout::Bvh8Cpu)],
                )?
            }
            "build" => {
                self.build =
                    parse_choice(value, &[("default", Builder::Default), ("hq", Builder::Hq)])?
            }
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

// tinybvh-rs 0.1.0-beta.3's `Ray` is 64 bytes, the `Ray` of the tiny_bvh.h it bundles 128 (aligned
// to 64; its hit record, packed to 4 bytes, adds an aux pointer and 56 bytes of user data after the
// fields the crate mirrors): the crate's `Ray::new`, a C++ function returning that Ray by value,
// writes 128 bytes into the caller's 64-byte slot, and the crate's own README example segfaults
// here. The crate also implements `Intersector` for `bvh8_cpu::BVH` only when Rust is compiled with
// `target_feature = "avx2"` (the workspace is not: valgrind runs its binaries), although the C++ it
// bundles is compiled with `-march=native` and has the AVX2 kernel. So the adapter builds with the
// crate and traces through the same cxx shims the crate would call (their symbols in its bridge,
// cxx as pinned in Cargo.lock), with a ray laid out as tiny_bvh.h lays it out ([`CRay`], offsets
// checked against g++'s `offsetof` on this header: hit at 44, t at 48, prim at 60, size 128).

/// The ray of tiny_bvh.h (`struct ALIGNED(64) Ray` with its `Intersection`, `INST_IDX_BITS ==
/// 32`, `#pragma pack(4)`).
#[repr(C, align(64))]
#[derive(Clone, Copy)]
struct CRay {
    o: [f32; 3],
    mask: u32,
    d: [f32; 3],
    inst_idx: u32,
    rd: [f32; 3],
    hit_inst: u32,
    t: f32,
    u: f32,
    v: f32,
    prim: u32,
    aux: [u32; 2],
    user: [u32; 14],
}

const _: () = assert!(std::mem::size_of::<CRay>() == 128);
const _: () = assert!(std::mem::offset_of!(CRay, t) == 48);
const _: () = assert!(std::mem::offset_of!(CRay, prim) == 60);

/// tiny_bvh.h's `tinybvh_safercp`.
fn safercp(x: f32) -> f32 {
    if !(-1e-12..=1e-12).contains(&x) {
        1.0 / x
    } else if x >= 0.0 {
        tinybvh_rs::INFINITE
    } else {
        -tinybvh_rs::INFINITE
    }
}

#[cfg(target_arch = "x86_64")]
extern "C" {
    #[link_name = "tinybvh$cxxbridge1$205$BVH$Intersect"]
    fn tinybvh_bvh_intersect(this: *const std::ffi::c_void, ray: *mut CRay) -> i32;
    #[link_name = "tinybvh$cxxbridge1$205$BVH8_CPU$Intersect"]
    fn tinybvh_bvh8_cpu_intersect(this: *const std::ffi::c_void, ray: *mut CRay) -> i32;
}

// `bvh8_cpu::BVH` is one `cxx::UniquePtr` (one pointer to the C++ object).
const _: () = assert!(std::mem::size_of::<bvh8_cpu::BVH>() == std::mem::size_of::<usize>());

/// The fields of `tinybvh_rs::bvh::BVH` (its `BVHData`: the UniquePtr, the leaf limit, the
/// positions' length, then a zero-sized marker), types and order as declared there, so the same
/// compiler lays them out alike; [`binary_ptr`] checks the two known values before trusting it.
#[allow(dead_code)]
struct BinaryMirror {
    inner: *const std::ffi::c_void,
    max_primitives_per_leaf: Option<u32>,
    primitives_len: u32,
}

const _: () =
    assert!(std::mem::size_of::<BinaryMirror>() == std::mem::size_of::<bvh::BVH<'static>>());

/// The C++ `BVH` behind a binary BVH, when the mirror's known fields match.
fn binary_ptr(b: &bvh::BVH<'_>, positions: usize) -> Option<*const std::ffi::c_void> {
    // SAFETY: same size (checked above); only read, and trusted only when the two fields whose
    // values are known (no leaf limit after `BVH::new`, the positions' length) match.
    let m = unsafe { &*(b as *const bvh::BVH<'_> as *const BinaryMirror) };
    (m.max_primitives_per_leaf.is_none()
        && m.primitives_len as usize == positions
        && !m.inner.is_null())
    .then_some(m.inner)
}

/// The primitive id a ray starts with: still there after tracing means no hit.
const NO_PRIM: u32 = u32::MAX;

struct Wide {
    // Field order is drop order: the 8-wide BVH, then the MBVH8 it was converted from, then the
    // binary BVH that one refers to (the positions live in `TinyBvh` and are dropped last).
    bvh8: bvh8_cpu::BVH,
    mbvh: mbvh::BVH<'static>,
    _bvh: Box<bvh::BVH<'static>>,
}

enum Tree {
    /// The binary BVH and the C++ object behind it.
    Binary(bvh::BVH<'static>, *const std::ffi::c_void),
    Wide(Wide),
}

/// A tinybvh BVH over the scene's triangles.
pub struct TinyBvh {
    params: TinyParams,
    tree: Option<Tree>,
    // Borrowed (as 'static) by the BVHs in `tree`: declared after it, so dropped after it.
    positions: Box<[[f32; 4]]>,
}

// SAFETY: after the build nothing mutates the C++ objects; tinybvh's `Intersect` methods are `const`
// and keep their traversal state (stack, ray copy) on the calling thread's stack, so concurrent
// queries from several threads only read shared data. The objects are freed once, on drop.
unsafe impl Send for TinyBvh {}
// SAFETY: see `Send` above.
unsafe impl Sync for TinyBvh {}

impl Build for TinyBvh {
    type Params = TinyParams;
    fn build(scene: Arc<Scene>, p: &TinyParams) -> Result<Self, BuildError> {
        if !cfg!(target_arch = "x86_64") {
            return Err(BuildError::NotApplicable(
                "the tinybvh adapter calls tinybvh-rs's x86_64 shims".into(),
            ));
        }
        if p.layout == Layout::Bvh8Cpu && !avx2_fma() {
            return Err(BuildError::NotApplicable(
                "tinybvh layout=bvh8_cpu needs AVX2 and FMA".into(),
            ));
        }
        let positions: Box<[[f32; 4]]> = scene
            .triangle_soup()
            .iter()
            .flat_map(|t| t.iter().map(|v| [v.x, v.y, v.z, 0.0]))
            .collect();
        // SAFETY: `positions` is a boxed slice owned by the returned value, never moved out of its
        // allocation or mutated, and dropped after `tree` (field order), the only borrower.
        let view: &'static [[f32; 4]] =
            unsafe { std::mem::transmute::<&[[f32; 4]], _>(&positions) };
        let tree = if view.is_empty() {
            None
        } else {
            let mut b = match p.build {
                Builder::Default => bvh::BVH::new(view.into()),
                Builder::Hq => bvh::BVH::new_hq(view.into()),
            }
            .map_err(|e| BuildError::Backend(format!("tinybvh: {e}")))?;
            Some(match p.layout {
                Layout::Bvh => {
                    let ptr = binary_ptr(&b, view.len()).ok_or_else(|| {
                        BuildError::Backend(
                            "tinybvh-rs: the layout of bvh::BVH is not the one this adapter knows"
                                .into(),
                        )
                    })?;
                    Tree::Binary(b, ptr)
                }
                Layout::Bvh8Cpu => {
                    b.split_leaves(4);
                    let b = Box::new(b);
                    // SAFETY: the MBVH8 refers to the boxed binary BVH, kept in the same `Wide`
                    // and dropped after it (field order).
                    let b_ref: &'static bvh::BVH<'static> =
                        unsafe { std::mem::transmute::<&bvh::BVH<'static>, _>(&*b) };
                    let m = mbvh::BVH::new(b_ref);
                    let bvh8 = bvh8_cpu::BVH::new(&m)
                        .map_err(|e| BuildError::Backend(format!("tinybvh: {e}")))?;
                    Tree::Wide(Wide {
                        bvh8,
                        mbvh: m,
                        _bvh: b,
                    })
                }
            })
        };
        Ok(TinyBvh {
            params: *p,
            tree,
            positions,
        })
    }
}

fn avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

impl TinyBvh {
    /// Closest hit in `[t_min, t_max]` with tinybvh's traversal steps (0 for BVH8_CPU).
    fn trace(&self, ray: &Ray) -> (Option<Hit>, u32) {
        let Some(tree) = &self.tree else {
            return (None, 0);
        };
        let shift = ray.t_min.max(0.0);
        let org = if shift > 0.0 { ray.at(shift) } else { ray.org };
        let limit = (ray.t_max - shift).min(tinybvh_rs::INFINITE);
        let d = ray.dir.to_array();
        let mut r = CRay {
            o: org.to_array(),
            mask: 0xFFFF,
            d,
            inst_idx: 0,
            rd: d.map(safercp),
            hit_inst: 0,
            t: limit,
            u: 0.0,
            v: 0.0,
            prim: NO_PRIM,
            aux: [0; 2],
            user: [0; 14],
        };
        // SAFETY: `this` points to the live C++ object of the tree (see `binary_ptr`, and the
        // size check of `bvh8_cpu::BVH`); `r` is laid out as tiny_bvh.h's Ray; AVX2/FMA were
        // checked at build for BVH8_CPU.
        #[cfg(target_arch = "x86_64")]
        let steps = unsafe {
            match tree {
                Tree::Binary(_, this) => tinybvh_bvh_intersect(*this, &mut r) as u32,
                Tree::Wide(w) => {
                    let this = *(&w.bvh8 as *const bvh8_cpu::BVH as *const *const std::ffi::c_void);
                    tinybvh_bvh8_cpu_intersect(this, &mut r) as u32
                }
            }
        };
        #[cfg(not(target_arch = "x86_64"))]
        let steps: u32 = unreachable!("refused at build");
        let hit = (r.prim != NO_PRIM).then_some(Hit {
            t: r.t + shift,
            prim: r.prim,
            u: r.u,
            v: r.v,
        });
        (hit, steps)
    }
}

impl Accel for TinyBvh {
    fn name(&self) -> String {
        "tinybvh".into()
    }
    fn params(&self) -> serde_json::Value {
        serde_json::to_value(self.params).expect("plain data")
    }
    fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        let (h, steps) = self.trace(ray);
        for _ in 0..steps {
            c.node();
        }
        h
    }
    fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        self.intersect(ray, c).is_some()
    }
    fn stats(&self) -> BuildStats {
        let vert_bytes = std::mem::size_of_val(&*self.positions) as u64;
        match &self.tree {
            None => BuildStats::default(),
            Some(Tree::Binary(b, _)) => {
                let nodes = b.nodes();
                let (reached, leaves, max_depth, mean) = depth_of(nodes.len(), |i| {
                    let n = &nodes[i];
                    if n.is_leaf() {
                        None
                    } else {
                        Some(vec![n.left_first as usize, n.left_first as usize + 1])
                    }
                });
                BuildStats {
                    nodes: reached,
                    leaves,
                    references: b.indices().len() as u64,
                    bytes: (std::mem::size_of_val(nodes) + std::mem::size_of_val(b.indices()))
                        as u64
                        + vert_bytes,
                    max_depth,
                    mean_leaf_depth: mean,
                    sah_cost: Some(b.sah_cost(0) as f64),
                    ..BuildStats::default()
                }
            }
            Some(Tree::Wide(w)) => {
                // tinybvh-rs exposes no BVH8_CPU node array: counted on the MBVH8 it was converted
                // from, with BVH8_CPU's block sizes (256 B per interior node, 192 B per leaf of up
                // to 4 triangles, tiny_bvh.h).
                let nodes = w.mbvh.nodes();
                let (reached, leaves, max_depth, mean) = depth_of(nodes.len(), |i| {
                    let n = &nodes[i];
                    if n.is_leaf() {
                        None
                    } else {
                        Some(
                            n.child[..n.child_count as usize]
                                .iter()
                                .map(|&c| c as usize)
                                .collect(),
                        )
                    }
                });
                let interior = reached - leaves;
                BuildStats {
                    nodes: reached,
                    leaves,
                    references: leaf_refs(nodes),
                    bytes: interior * 256 + leaves * 192,
                    max_depth,
                    mean_leaf_depth: mean,
                    ..BuildStats::default()
                }
            }
        }
    }
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
    fn exact_contract(&self) -> bool {
        false
    }
    fn caveat(&self) -> Option<String> {
        Some(match self.params.layout {
            Layout::Bvh => format!("{CAVEAT_SCALAR}; {CAVEAT_COMMON}"),
            Layout::Bvh8Cpu => CAVEAT_COMMON.to_string(),
        })
    }
}

/// Nodes reachable from the root, leaves, maximum and mean leaf depth of a tree of `n` nodes
/// rooted at 0, `children(i)` `None` for a leaf.
fn depth_of(n: usize, children: impl Fn(usize) -> Option<Vec<usize>>) -> (u64, u64, u32, f64) {
    if n == 0 {
        return (0, 0, 0, 0.0);
    }
    let (mut reached, mut leaves, mut max_depth, mut sum) = (0u64, 0u64, 0u32, 0u64);
    let mut stack = vec![(0usize, 0u32)];
    while let Some((i, d)) = stack.pop() {
        reached += 1;
        match children(i) {
            None => {
                leaves += 1;
                max_depth = max_depth.max(d);
                sum += d as u64;
            }
            Some(cs) => stack.extend(cs.into_iter().filter(|&c| c < n).map(|c| (c, d + 1))),
        }
    }
    (
        reached,
        leaves,
        max_depth,
        sum as f64 / leaves.max(1) as f64,
    )
}

/// Triangle references in the leaves of an MBVH8 reachable from its root.
fn leaf_refs(nodes: &[mbvh::Node]) -> u64 {
    let mut refs = 0u64;
    let mut stack = if nodes.is_empty() {
        vec![]
    } else {
        vec![0usize]
    };
    while let Some(i) = stack.pop() {
        let n = &nodes[i];
        if n.is_leaf() {
            refs += n.tri_count as u64;
        } else {
            stack.extend(
                n.child[..n.child_count as usize]
                    .iter()
                    .map(|&c| c as usize)
                    .filter(|&c| c < nodes.len()),
            );
        }
    }
    refs
}
