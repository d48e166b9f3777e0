//! Intel Embree 4 and Debian's Embree 3 as oracles, and the per-ray comparison of a structure's
//! answers against them.
//!
//! [`rtc`] is the one Embree wrapper, generic over the API version; [`embree`] binds it to the
//! linked Embree 4, [`embree3`] to Embree 3 opened at run time.
#![warn(missing_docs)]
pub mod compare;
pub mod embree;
pub mod embree3;
pub mod rtc;
