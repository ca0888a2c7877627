//! Studies: what is computed from many runs of the run layer.
//!
//! * [`compare`]: Monte Carlo comparison of estimators on simulated records;
//! * [`fit`]: identification from one record — the delay's profile likelihood and
//!   maximum likelihood for constants (model.md §9, docs/identification.md);
//! * [`predictive`]: the predictive law of the samples — the innovations and their
//!   checks inside a record, the forecast past its end (model.md §11);
//! * [`exact`]: the order-independent sum their statistics are kept in.

pub mod compare;
pub mod exact;
pub mod fit;
pub mod predictive;
