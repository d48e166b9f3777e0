//! A deliberately wrong kd-tree, for mutation-testing the tools that must catch wrong traversals
//! (`accel-bench fuzz`, `validate`, the brute-force tests): [`SignByComparison`] wraps a node
//! layout and changes one thing, the sign rule of the near/far order, from the sign bit to the
//! comparison `d < 0.0`, which counts `-0.0` as positive. An axis-parallel ray with a `-0.0`
//! component then gets its near and far children swapped at planes of that axis while its `-inf`
//! reciprocal makes both crossings `-inf`: it descends into the child on the far side of its
//! origin and misses what lies on its side. The fuzzer's mutation test
//! (`crates/accel-bench/tests/fuzz_mutant.rs`) registers `KdTree<_, SignByComparison<CompactLayout>>`
//! through the harness's library API and checks that the fuzzer finds, shrinks and replays it.
//!
//! Nothing in the registry builds it: it is reachable only by naming the type. Why a layout
//! wrapper rather than a cargo feature (as it was): a feature changes accel-core, so the whole
//! workspace above it was compiled a second time for one test; the wrapper is one more
//! monomorphisation, compiled only where a test instantiates it, and the real layouts' traversal
//! is unchanged (the rule is a compile-time constant, [`KdLayout::SIGN_BY_COMPARISON`]).

use super::node::{KdLayout, NodeView};

/// Layout `L` with the near/far sign rule `d < 0.0` (wrong for `-0.0`): the mutant.
#[derive(Clone, Debug, Default)]
pub struct SignByComparison<L: KdLayout>(L);

impl<L: KdLayout> KdLayout for SignByComparison<L> {
    const NAME: &'static str = L::NAME;
    const INLINE_SINGLE: bool = L::INLINE_SINGLE;
    const NODE_BYTES: usize = L::NODE_BYTES;
    const SIGN_BY_COMPARISON: bool = true;

    fn new() -> Self {
        SignByComparison(L::new())
    }
    fn push_inner(&mut self, axis: usize, split: f32) -> u32 {
        self.0.push_inner(axis, split)
    }
    fn set_right(&mut self, node: u32, right: u32) {
        self.0.set_right(node, right)
    }
    fn push_leaf(&mut self, count: u32, index: u32) -> u32 {
        self.0.push_leaf(count, index)
    }
    fn len(&self) -> usize {
        self.0.len()
    }
    #[inline(always)]
    fn view(&self, i: u32) -> NodeView {
        self.0.view(i)
    }
    #[inline(always)]
    fn prefetch(&self, i: u32) {
        self.0.prefetch(i)
    }
}
