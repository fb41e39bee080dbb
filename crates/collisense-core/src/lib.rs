//! collisense-core: allocation-free rigid-body dynamics and collision monitoring after
//! Haddadin, De Luca and Albu-Schäffer, "Robot Collisions: A Survey on Detection,
//! Isolation, and Identification", IEEE T-RO 2017 (equation numbers in the docs are its).
//!
//! `#![no_std]`, no allocator, no panics on any input, a fixed cost per step. A [`Model`]
//! (immutable) holds the robot; a [`Workspace`] holds every temporary; algorithms are free
//! functions that take both and return a borrow into the workspace.
//!
//! ```
//! use collisense_core::{fixtures, dynamics, JointVector, Workspace};
//! # fn main() -> Result<(), collisense_core::ModelError> {
//! let model = fixtures::seven_dof_arm::<7>()?;
//! let mut ws = Workspace::new();
//! let q = JointVector::<7>::from_element(0.3);
//! let qd = JointVector::<7>::from_element(0.1);
//! let terms = dynamics::observer_terms(&model, &mut ws, &q, &qd);
//! assert!(terms.p.norm() > 0.0);
//! # Ok(())
//! # }
//! ```
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]
#![deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop)]
// `!(x <= t)` is deliberate: it is TRUE for NaN, so a broken signal never hides a crossing.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Fixed-size storage (the polytope) is the point of the no-alloc design.
#![allow(clippy::large_enum_variant)]

mod canonical_frames;
pub mod detection;
pub mod dynamics;
pub mod error;
#[cfg(feature = "fixtures")]
pub mod fixtures;
pub mod identification;
pub mod isolation;
pub mod linalg;
pub mod model;
pub mod monitor;
pub mod spatial;
pub mod workspace;

pub use error::{ModelError, SampleError};
pub use model::{
    Jacobian, Joint, JointMatrix, JointType, JointVector, Limits, Model, STANDARD_GRAVITY,
};
pub use monitor::{JointState, TorqueSource};
pub use workspace::Workspace;
