//! The acceleration structures, one module folder each. Shared parts (geometry, kernels, scenes,
//! ray sets, specs, the registry, conservative margins) stay at the crate root.

pub mod bruteforce;
pub mod bruteforce2d;
pub mod grid;
pub mod kdtree;
pub mod octree;
pub mod quadtree;
pub mod ray5d;
pub mod rgrid;

use serde::{Deserialize, Serialize};

/// Where the 2^D-ary trees (octree, quadtree) keep primitives: the notes' two placements.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// Only leaves hold primitives; a primitive is referenced by every leaf it overlaps.
    Leaves,
    /// A primitive overlapping more than one child stays at the inner node, tested on the way down.
    Inner,
}

impl Placement {
    /// The name used in parameters.
    pub fn name(self) -> &'static str {
        match self {
            Placement::Leaves => "leaves",
            Placement::Inner => "inner",
        }
    }

    /// Parse a parameter value (`leaves|inner`).
    pub fn parse(v: &str) -> Result<Placement, String> {
        crate::spec::parse_choice(
            v,
            &[("leaves", Placement::Leaves), ("inner", Placement::Inner)],
        )
    }
}
