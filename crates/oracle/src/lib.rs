//! Intel Embree 4 and Debian's Embree 3 as oracles, and the per-ray comparison of a structure's
//! answers against them.
#![warn(missing_docs)]
pub mod compare;
pub mod embree;
pub mod embree3;
