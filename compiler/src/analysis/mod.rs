//! Analysis of a resolved [`Topology`](crate::topology::Topology): what the
//! shift matrix does before anything is simulated.
//!
//! - [`kinematics`]: the rigid form of eq. (1) (Δω = 0 in every gear set) and
//!   the engaged clutches as constraints on the member speeds of system (2):
//!   degrees of freedom, speeds, ratios, idle elements, and the checker's
//!   degree-of-freedom errors ([`gear_diagnostics`]);
//! - [`statics`]: system (2) at steady speed (J·ω̇ = 0), the torque of every
//!   gear-set element and shift element per unit input torque;
//! - [`powerflow`]: port powers, and the power-flow graph with its splits,
//!   merges and circulation loops (the paper's Fig. 4).
//!
//! Sign conventions are DESIGN.md's: a clutch `from X to Y` exerts +T on Y and
//! −T on X, a gear set exerts T_port = −n_port·λ on its members, a port power
//! is positive when it flows from the member into the element.

pub mod kinematics;
mod linalg;
pub mod powerflow;
pub mod statics;

pub use kinematics::{
    GearKinematics, GearRatio, MAX_COMBINATIONS, gear_diagnostics, kinematics, ratio_table,
};
pub use powerflow::{PortPower, PowerFlow, power_flow, static_port_powers};
pub use statics::{Statics, statics};
