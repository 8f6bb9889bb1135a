//! Serial robots read from URDF: the file's links and joints ([`urdf`]), and the chain from
//! a base link to a tip link with its forward kinematics and Jacobian ([`chain`]).
//!
//! ```text
//!  URDF text ──urdf::parse──▶ Urdf (links, joints, spans) ──Chain::new(base, tip)──▶ Chain
//!                                                               pose(q), jacobian(q), frame(q, link)
//! ```
//! The frame tasks on a link ([`tasks`]): position, orientation, pose, look-at.
//! Only this module reads URDF; errors are diagnostics with a span in the URDF file.

pub mod chain;
pub mod tasks;
pub mod urdf;

pub use chain::{Chain, ChainJoint, JointMotion};
pub use urdf::{Geometry, Urdf};
