//! The structures buildable by name: this crate's table of them, lookup by name, and the
//! extensible [`Registry`] a harness adds its own structures to. It stands above every structure
//! (it names each one); the parameter parsing they share is below them, in [`crate::spec`].

use crate::accel::{Build, DynAccel};
use crate::kernel::{KernelKind, MollerTrumbore, Watertight};
use crate::scene::Scene;
use crate::spec::{AccelSpec, ParamSet, SpecError};
use crate::structures::bruteforce::{BruteForce, BruteForceParams};
use std::sync::Arc;

/// Builds a structure over a scene from a spec's key/value pairs.
pub type BuildFn = fn(Arc<Scene>, &[(String, String)]) -> Result<Box<dyn DynAccel>, SpecError>;

/// A registered structure: its name, a one-line description and its builder.
#[derive(Clone, Copy)]
pub struct StructureInfo {
    /// Name used in specs.
    pub name: &'static str,
    /// One-line description.
    pub about: &'static str,
    /// Valid parameter keys.
    pub keys: &'static [(&'static str, &'static str)],
    /// Build from a scene and the spec's key/value pairs.
    pub build: BuildFn,
}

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

/// Every structure of this crate, in presentation order.
pub fn structures() -> &'static [StructureInfo] {
    STRUCTURES
}

/// Look up a structure by name, with an error listing the valid names.
pub fn find_structure(name: &str) -> Result<&'static StructureInfo, SpecError> {
    structures()
        .iter()
        .find(|s| s.name == name)
        .ok_or_else(|| SpecError::UnknownStructure {
            name: name.to_string(),
            valid: structures()
                .iter()
                .map(|s| s.name)
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// Parse and build a spec over a scene (this crate's structures only; a harness that knows more
/// structures resolves specs through its [`Registry`]).
pub fn build_spec(spec: &AccelSpec, scene: Arc<Scene>) -> Result<Box<dyn DynAccel>, SpecError> {
    (find_structure(&spec.name)?.build)(scene, &spec.params)
}

/// An extensible table of structures buildable by name: this crate's structures
/// ([`Registry::core`]) plus any registered by another crate (third-party adapters, a user's own
/// structure), with the same errors for unknown names and bad parameters.
#[derive(Clone)]
pub struct Registry {
    entries: Vec<StructureInfo>,
}

impl Registry {
    /// A registry holding nothing.
    pub fn empty() -> Registry {
        Registry {
            entries: Vec::new(),
        }
    }

    /// A registry holding this crate's structures ([`structures`]), in presentation order.
    pub fn core() -> Registry {
        Registry {
            entries: structures().to_vec(),
        }
    }

    /// Add a structure after those already held; a name already held is refused.
    pub fn register(&mut self, info: StructureInfo) -> Result<(), SpecError> {
        if self.entries.iter().any(|s| s.name == info.name) {
            return Err(SpecError::Duplicate {
                name: info.name.to_string(),
            });
        }
        self.entries.push(info);
        Ok(())
    }

    /// Every structure held, in presentation order.
    pub fn structures(&self) -> &[StructureInfo] {
        &self.entries
    }

    /// The names held, comma-separated (for messages).
    pub fn names(&self) -> String {
        self.entries
            .iter()
            .map(|s| s.name)
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Look up a structure by name, with an error listing the valid names.
    pub fn find(&self, name: &str) -> Result<&StructureInfo, SpecError> {
        self.entries
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| SpecError::UnknownStructure {
                name: name.to_string(),
                valid: self.names(),
            })
    }

    /// Build a spec over a scene.
    pub fn build(
        &self,
        spec: &AccelSpec,
        scene: Arc<Scene>,
    ) -> Result<Box<dyn DynAccel>, SpecError> {
        (self.find(&spec.name)?.build)(scene, &spec.params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registry_extends_the_core_table() {
        fn none(_: Arc<Scene>, _: &[(String, String)]) -> Result<Box<dyn DynAccel>, SpecError> {
            Err(SpecError::Malformed {
                spec: "x".into(),
                reason: "test".into(),
            })
        }
        let mut r = Registry::core();
        assert_eq!(r.structures().len(), structures().len());
        let info = StructureInfo {
            name: "mine",
            about: "a test entry",
            keys: &[],
            build: none,
        };
        r.register(info).unwrap();
        assert!(r.find("mine").is_ok() && r.find("kdtree").is_ok());
        assert!(matches!(r.register(info), Err(SpecError::Duplicate { .. })));
        let e = r.find("octopus").err().unwrap().to_string();
        assert!(e.contains("mine") && e.contains("bruteforce"), "{e}");
        assert!(Registry::empty().find("kdtree").is_err());
    }

    #[test]
    fn unknown_structure_lists_valid() {
        let e = find_structure("octopus").err().unwrap().to_string();
        assert!(e.contains("octopus") && e.contains("bruteforce"), "{e}");
    }
}
