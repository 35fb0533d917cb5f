pub mod analysis;
pub mod model;
pub mod ode;
pub mod truncation;
