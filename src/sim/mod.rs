pub mod analysis;
pub mod exact;
pub mod model;
pub mod ode;
pub mod truncation;
