//! Allan analysis of gyro rate records (IEEE Std 952, NIST SP 1065): from a record, simulated
//! or recorded, to its overlapping Allan deviation with confidence intervals and the fitted
//! noise parameters that a sweep can use.
//!
//! The pieces, in the order of the analysis:
//!
//! - [`record`]: the record's sampling checked (time stamps: monotonic, jitter, gaps) and its
//!   deterministic part (mean, optionally a linear trend) measured, in a first pass;
//! - [`stream`]: the overlapping Allan variance in one streaming pass and bounded memory
//!   ([`estimator`] is the in-memory reference it is tested against);
//! - [`theory`]: the Allan variance of each noise term; [`fit`]: the noise parameters by
//!   weighted least squares of the Allan variance, with intervals from [`covariance`] (the
//!   covariance of the estimates at different averaging times under the fitted model);
//! - [`confidence`]: each point's interval from its equivalent degrees of freedom;
//! - [`analyse`]: the whole analysis of `fogcal allan`, simulated or recorded, as table rows
//!   and fits; [`noise_block`]: the fitted parameters as a sweep file's `[noise]` block.
//!
//! Pure numerics: the records come from the caller as chunks ([`crate::store::gyro_record`]
//! reads files), and the results are values; nothing here writes a file.

pub mod analyse;
pub mod confidence;
pub mod covariance;
pub mod estimator;
pub mod fit;
pub mod noise_block;
pub mod record;
pub mod stream;
pub mod theory;

pub use estimator::{
    AllanPoint, TauSpacing, avar_from_autocovariance, cluster_sizes, overlapping_adev,
    relative_uncertainty,
};
