//! collisense-sim: data for every monitor. Rigid robots (1)/(5) and flexible-joint robots in
//! Spong's reduced model (13)-(17), integrated with fixed-step RK4 on the core's ABA;
//! controllers, trajectories, friction and external loads.

pub mod contact;
pub mod controller;
pub mod experiments;
pub mod friction;
pub mod load;
pub mod robot;
pub mod scenario;
pub mod sensors;
pub mod trajectory;

pub use contact::{ContactInfo, ContactWorld, Obstacle};
pub use controller::{CartesianImpedance, ComputedTorque, Controller, JointImpedance, PdGravity};
pub use friction::FrictionModel;
pub use load::PointForce;
pub use robot::{JointParams, SimState, Simulator};
pub use scenario::{RunSample, Runner, Scenario, Truth, known_robot};
pub use sensors::{Effects, SensorChain};
pub use trajectory::{Quintic, Sinusoid, Trajectory, Waypoints, WaypointsError};
