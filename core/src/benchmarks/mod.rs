//! Benchmarks with published answers the mechanics is verified against: the thesis's
//! cantilever beam (section 7.2) and the three problems of Land et al. (2015).
//!
//! Imports [`crate::numerics`], [`crate::mechanics`] and [`crate::model`].

pub mod cantilever;
pub mod land2015;
