//! Ground contact models. The thesis's model (5.4) is [`anderson`]: a nonlinear viscoelastic
//! vertical force and smoothed Coulomb friction, evaluated per contact point in the ground
//! frame (floor at `y = 0`, `y` up).

pub mod anderson;

pub use anderson::{contact_force, ContactParams, THESIS};
