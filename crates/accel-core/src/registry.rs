//! The table of structures buildable by name.

use crate::accel::{Build, DynAccel};
use crate::kernel::{KernelKind, MollerTrumbore, Watertight};
use crate::scene::Scene;
use crate::spec::{ParamSet, SpecError, StructureInfo};
use crate::structures::bruteforce::{BruteForce, BruteForceParams};
use std::sync::Arc;

fn wrap<T: DynAccel + 'static>(
    name: &str,
    r: Result<T, crate::accel::BuildError>,
) -> Result<Box<dyn DynAccel>, SpecError> {
    r.map(|a| Box::new(a) as Box<dyn DynAccel>)
        .map_err(|error| SpecError::Build {
            structure: name.to_string(),
            error,
        })
}

fn build_bruteforce(
    scene: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    let p = BruteForceParams::from_pairs("bruteforce", BruteForceParams::default(), pairs)?;
    match p.kernel {
        KernelKind::MollerTrumbore => {
            wrap("bruteforce", BruteForce::<MollerTrumbore>::build(scene, &p))
        }
        KernelKind::Watertight => wrap("bruteforce", BruteForce::<Watertight>::build(scene, &p)),
    }
}

fn build_kdtree(
    scene: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    use crate::structures::kdtree::params::Layout;
    use crate::structures::kdtree::{CompactLayout, KdParams, KdTree, WideLayout};
    let p = KdParams::from_spec(pairs)?;
    match (p.kernel, p.layout) {
        (KernelKind::MollerTrumbore, Layout::Compact) => wrap(
            "kdtree",
            KdTree::<MollerTrumbore, CompactLayout>::build(scene, &p),
        ),
        (KernelKind::MollerTrumbore, Layout::Wide) => wrap(
            "kdtree",
            KdTree::<MollerTrumbore, WideLayout>::build(scene, &p),
        ),
        (KernelKind::Watertight, Layout::Compact) => wrap(
            "kdtree",
            KdTree::<Watertight, CompactLayout>::build(scene, &p),
        ),
        (KernelKind::Watertight, Layout::Wide) => {
            wrap("kdtree", KdTree::<Watertight, WideLayout>::build(scene, &p))
        }
    }
}

fn build_grid(
    scene: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    use crate::structures::grid::{Grid, GridParams};
    let p = GridParams::from_pairs("grid", GridParams::default(), pairs)?;
    match p.kernel {
        KernelKind::MollerTrumbore => wrap("grid", Grid::<MollerTrumbore>::build(scene, &p)),
        KernelKind::Watertight => wrap("grid", Grid::<Watertight>::build(scene, &p)),
    }
}

fn build_rgrid(
    scene: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    use crate::structures::rgrid::{RGrid, RGridParams};
    let p = RGridParams::from_pairs("rgrid", RGridParams::default(), pairs)?;
    match p.kernel {
        KernelKind::MollerTrumbore => wrap("rgrid", RGrid::<MollerTrumbore>::build(scene, &p)),
        KernelKind::Watertight => wrap("rgrid", RGrid::<Watertight>::build(scene, &p)),
    }
}

fn build_quadtree(
    scene: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    use crate::structures::quadtree::{QuadParams, QuadTree};
    let p = QuadParams::from_pairs("quadtree", QuadParams::default(), pairs)?;
    wrap("quadtree", QuadTree::build(scene, &p))
}

fn build_bruteforce2d(
    scene: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    use crate::structures::bruteforce2d::{SegmentBruteForce, SegmentBruteForceParams};
    let p = SegmentBruteForceParams::from_pairs(
        "bruteforce2d",
        SegmentBruteForceParams::default(),
        pairs,
    )?;
    wrap("bruteforce2d", SegmentBruteForce::build(scene, &p))
}

fn build_octree(
    scene: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    use crate::structures::octree::{Octree, OctreeParams};
    let p = OctreeParams::from_pairs("octree", OctreeParams::default(), pairs)?;
    match p.kernel {
        KernelKind::MollerTrumbore => wrap("octree", Octree::<MollerTrumbore>::build(scene, &p)),
        KernelKind::Watertight => wrap("octree", Octree::<Watertight>::build(scene, &p)),
    }
}

fn build_ray5d(
    scene: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    use crate::structures::ray5d::{Ray5d, Ray5dParams};
    let p = Ray5dParams::from_pairs("ray5d", Ray5dParams::default(), pairs)?;
    match p.kernel {
        KernelKind::MollerTrumbore => wrap("ray5d", Ray5d::<MollerTrumbore>::build(scene, &p)),
        KernelKind::Watertight => wrap("ray5d", Ray5d::<Watertight>::build(scene, &p)),
    }
}

/// All structures, in presentation order.
pub(crate) static STRUCTURES: &[StructureInfo] = &[
    StructureInfo {
        name: "bruteforce",
        about: "every ray against every triangle (the reference)",
        keys: BruteForceParams::KEYS,
        build: build_bruteforce,
    },
    StructureInfo {
        name: "kdtree",
        about: "kd-tree of the notes: naive/SAH builds, 8-byte or wide nodes, recursive/iterative/stackless traversal",
        keys: crate::structures::kdtree::KdParams::KEYS,
        build: build_kdtree,
    },
    StructureInfo {
        name: "grid",
        about: "uniform grid, conservative 3D-DDA (Amanatides & Woo), fat cells, exact triangle/cell overlap",
        keys: crate::structures::grid::GridParams::KEYS,
        build: build_grid,
    },
    StructureInfo {
        name: "rgrid",
        about: "recursive grid: crowded cells hold sub-grids, the grid's DDA at every level",
        keys: crate::structures::rgrid::RGridParams::KEYS,
        build: build_rgrid,
    },
    StructureInfo {
        name: "octree",
        about: "octree of the notes: 8 equal children, triangles in leaves or at inner nodes, front-to-back traversal",
        keys: crate::structures::octree::OctreeParams::KEYS,
        build: build_octree,
    },
    StructureInfo {
        name: "ray5d",
        about: "5-D ray classification (Arvo & Kirk): 32-way tree over origin x direction, lazily built, thread-safe, memory cap",
        keys: crate::structures::ray5d::Ray5dParams::KEYS,
        build: build_ray5d,
    },
    StructureInfo {
        name: "quadtree",
        about: "quadtree of the notes over 2-D segment scenes (segments2d, floorplan2d, cluster2d): leaves or inner placement",
        keys: crate::structures::quadtree::QuadParams::KEYS,
        build: build_quadtree,
    },
    StructureInfo {
        name: "bruteforce2d",
        about: "every ray against every segment's wall (the quadtree's reference; 2-D scenes only)",
        keys: crate::structures::bruteforce2d::SegmentBruteForceParams::KEYS,
        build: build_bruteforce2d,
    },
];
